"""PlantConfig / SensorConfig validation names the offending field."""

from __future__ import annotations

import math

import pytest

from triswerve.errors import ConfigError
from triswerve.sim.config import PlantConfig, SensorConfig


def test_defaults_and_plant_specific_sensors():
    cfg = PlantConfig.from_dict({})
    assert cfg == PlantConfig()
    assert cfg.sensors_for("kinematic") == SensorConfig.ideal()
    assert cfg.sensors_for("actuated") == SensorConfig()
    cfg = PlantConfig.from_dict({"latency_steps": 2, "max_steer_rate": math.inf,
                                 "slip_scale": [1.0, 0.9, 1.0],
                                 "sensors": {"pose_noise_std": [0.0, 0.0, 0.0]}})
    assert cfg.latency_steps == 2 and cfg.slip_scale == (1.0, 0.9, 1.0)
    assert cfg.sensors_for("kinematic").pose_noise_std == (0.0, 0.0, 0.0)


@pytest.mark.parametrize(("table", "field"), [
    ({"latncy_steps": 1}, "plant.latncy_steps"),
    ({"latency_steps": -1}, "plant.latency_steps"),
    ({"latency_steps": 1.5}, "plant.latency_steps"),
    ({"substep": 0}, "plant.substep"),
    ({"steer_time_constant": "fast"}, "plant.steer_time_constant"),
    ({"max_wheel_accel": -2.0}, "plant.max_wheel_accel"),
    ({"slip_scale": [1.0, -0.5]}, r"plant.slip_scale\[1\]"),
    ({"sensors": {"pose_noise_std": [0.1, 0.1]}}, "plant.sensors.pose_noise_std"),
    ({"sensors": {"pose_dropout_prob": 1.0}}, "plant.sensors.pose_dropout_prob"),
    ({"sensors": {"gps": 1}}, "plant.sensors.gps"),
    ({"sensors": 3}, "plant.sensors"),
])
def test_bad_values_name_the_field(table, field):
    with pytest.raises(ConfigError, match=f"^{field}"):
        PlantConfig.from_dict(table)
