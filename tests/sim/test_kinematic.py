"""The kinematic plant integrates the commanded twist exactly."""

from __future__ import annotations

import numpy as np

from triswerve.geometry import se2_exp_step
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.sim.check import check_plant
from triswerve.sim.config import PlantConfig, SensorConfig
from triswerve.sim.kinematic import KinematicPlant
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose


def cmd(params, u):
    sp, an = inverse_kinematics_many(params, np.asarray(u, float))
    return ControlCommand(BodyTwist.from_array(u), ModuleStates(sp, an))


def test_check_plant_passes(paper):
    check_plant(KinematicPlant(paper, PlantConfig()))
    check_plant(KinematicPlant(paper, PlantConfig(sensors=SensorConfig())))


def test_exact_integration_and_ideal_sensors_by_default(paper):
    plant = KinematicPlant(paper, PlantConfig())
    plant.reset(seed=0, initial_state=Pose(1.0, 2.0, 3.0))
    x = np.array([1.0, 2.0, 3.0])
    rng = np.random.default_rng(0)
    for _ in range(50):
        u = rng.normal(size=3)
        ps = plant.step(cmd(paper, u))
        x = se2_exp_step(x, u, 0.01)
        np.testing.assert_array_equal(ps.true_pose.as_array(), x)
        np.testing.assert_array_equal(ps.observation.pose.as_array(), x)
        assert ps.observation.yaw_rate == u[2]


def test_noise_is_seeded(paper):
    plant = KinematicPlant(paper, PlantConfig(sensors=SensorConfig()))

    def run(seed):
        plant.reset(seed=seed)
        return np.array([plant.step(cmd(paper, (0.3, 0, 0))).observation.pose.as_array()
                         for _ in range(10)])

    a, b, c = run(1), run(1), run(2)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    # A reset without a seed continues the generator (Gymnasium semantics): new noise.
    run(1)
    plant.reset()
    d = np.array([plant.step(cmd(paper, (0.3, 0, 0))).observation.pose.as_array()
                  for _ in range(10)])
    assert not np.allclose(a, d)
