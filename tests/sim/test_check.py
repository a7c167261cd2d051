"""check_plant accepts conforming plants and rejects broken ones."""

from __future__ import annotations

import numpy as np
import pytest

from triswerve.sim.base import Observation, PlantStep
from triswerve.sim.check import PlantCheckFailed, check_plant
from triswerve.sim.config import PlantConfig, SensorConfig
from triswerve.sim.factory import make_plant
from triswerve.sim.kinematic import KinematicPlant
from triswerve.types import ModuleStates


@pytest.mark.parametrize("name", ["kinematic", "actuated"])
def test_every_builtin_plant_conforms(paper, name):
    check_plant(make_plant(paper, name, PlantConfig()))
    check_plant(make_plant(paper, name, PlantConfig(sensors=SensorConfig(pose_rate_hz=30.0,
                                                                       pose_dropout_prob=0.2))))


class AliasingPlant(KinematicPlant):
    """Hands the controller the ground-truth arrays themselves."""

    def _result(self) -> PlantStep:
        ps = super()._result()
        obs = Observation(ps.observation.time, ps.observation.pose, 0.0, ps.true_modules)
        return PlantStep(obs, ps.true_pose, ps.true_twist, ps.true_modules)


class UnseededPlant(KinematicPlant):
    """Draws noise from a generator that reset's seed does not control."""

    def _result(self) -> PlantStep:
        ps = super()._result()
        noisy = ModuleStates(ps.true_modules.speeds + np.random.default_rng().normal(size=3),
                             ps.true_modules.angles.copy())
        obs = Observation(ps.observation.time, ps.observation.pose, 0.0, noisy)
        return PlantStep(obs, ps.true_pose, ps.true_twist, ps.true_modules)


class NaNPlant(KinematicPlant):
    def _result(self) -> PlantStep:
        ps = super()._result()
        return PlantStep(ps.observation, ps.true_pose, ps.true_twist, ps.true_modules,
                         info={"slip": float("nan")})


@pytest.mark.parametrize(("cls", "match"), [(AliasingPlant, "shares memory"),
                                           (UnseededPlant, "same seed"),
                                           (NaNPlant, "info")])
def test_broken_plants_are_caught(paper, cls, match):
    with pytest.raises(PlantCheckFailed, match=match):
        check_plant(cls(paper, PlantConfig()))


def test_unknown_plant_name(paper):
    from triswerve.errors import ConfigError

    with pytest.raises(ConfigError, match="plant 'wobbly'"):
        make_plant(paper, "wobbly", PlantConfig())
