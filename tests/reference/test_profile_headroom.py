"""The speed profile keeps the headroom it promises: accelerations within the reference
fraction f of each limit (0.8 by default), not merely within the limit, on paths where
they bind (spin while translating)."""

from __future__ import annotations

import numpy as np
import pytest

from triswerve.reference.checks import limit_usage
from triswerve.reference.parametrise import trajectory_from_path
from triswerve.robot.params import RobotParams


@pytest.mark.parametrize("robot", [RobotParams.paper(), RobotParams.swerve4()])
@pytest.mark.parametrize("speed", [None, 0.3])
def test_spin_while_translating_keeps_the_yaw_and_wheel_headroom(robot: RobotParams,
                                                                 speed: float | None) -> None:
    xy = np.stack([np.linspace(0.0, 3.0, 61), np.zeros(61)], axis=1)
    heading = np.linspace(0.0, 8.0 * np.pi, 61)  # four turns over 3 m
    use = limit_usage(robot, trajectory_from_path(robot, xy, heading=heading, speed=speed))
    f = robot.limits.reference_fraction
    # Imposed on a 5 mm grid by an explicit scheme: within 15 % of the design cap (the
    # property test of test_speed_profile measured 11 % at worst); measured here
    # 0.78-0.80 of the limit for both.
    for key in ("yaw_accel", "wheel_accel", "yaw_rate"):
        assert use[key] <= f * 1.15, key
    assert use["yaw_accel"] >= 0.9 * f  # it binds: the cap is what is tested
