"""The plant registry and factory: names, MuJoCo model options, or your own plant; the
CLI's ``--plant`` choices come from the registry."""

from __future__ import annotations

import argparse
from collections.abc import Iterator

import pytest

from triswerve.cli.common import add_tracking_arguments
from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.sim.actuated import ActuatedPlant
from triswerve.sim.check import check_plant
from triswerve.sim.config import PlantConfig
from triswerve.sim.factory import PLANTS, make_plant, plant_names, register_plant
from triswerve.sim.kinematic import KinematicPlant
from triswerve.sim.mujoco_model import ModelOptions

PAPER = RobotParams.paper()


class SlowKinematic(KinematicPlant):
    """A user plant: the kinematic plant under another name."""

    name = "slow_kinematic"


@pytest.fixture
def registered() -> Iterator[None]:
    register_plant("slow_kinematic", SlowKinematic)
    yield
    del PLANTS["slow_kinematic"]


def test_names_build_their_plants_at_the_default_period() -> None:
    plant = make_plant(PAPER, "actuated")
    assert isinstance(plant, ActuatedPlant) and plant.dt == 0.01
    assert make_plant(PAPER, "kinematic", dt=0.02).dt == 0.02
    assert plant_names()[:3] == ("kinematic", "actuated", "mujoco")
    with pytest.raises(ConfigError, match="plant 'MuJoCo': unknown; expected one of kinematic"):
        make_plant(PAPER, "MuJoCo")


def test_model_options_build_a_mujoco_plant_with_them() -> None:
    opt = ModelOptions(payload_mass=1.5)
    plant = make_plant(PAPER, opt, PlantConfig(latency_steps=0))
    assert type(plant).__name__ == "MujocoPlant"
    assert plant.options is opt  # type: ignore[attr-defined]


def test_an_instance_passes_through_and_its_period_is_checked() -> None:
    mine = KinematicPlant(PAPER, dt=0.02)
    assert make_plant(PAPER, mine) is mine
    assert make_plant(PAPER, mine, dt=0.02) is mine
    with pytest.raises(ConfigError, match=r"plant dt: the plant steps 0\.02 s but the control "
                                          r"period is 0\.01 s"):
        make_plant(PAPER, mine, dt=0.01)
    with pytest.raises(ConfigError, match="already configured"):
        make_plant(PAPER, mine, PlantConfig())
    with pytest.raises(ConfigError, match="expected a name"):
        make_plant(PAPER, 3.0)  # type: ignore[arg-type]


def test_a_registered_plant_is_built_by_name_and_offered_by_the_cli(registered: None) -> None:
    plant = make_plant(PAPER, "slow_kinematic")
    assert isinstance(plant, SlowKinematic)
    check_plant(plant)
    with pytest.raises(ValueError, match="already registered"):
        register_plant("slow_kinematic", SlowKinematic)
    parser = argparse.ArgumentParser()
    add_tracking_arguments(parser)
    assert parser.parse_args(["--plant", "slow_kinematic"]).plant == "slow_kinematic"


def test_the_cli_refuses_unregistered_plants() -> None:
    parser = argparse.ArgumentParser(exit_on_error=False)
    add_tracking_arguments(parser)
    with pytest.raises(argparse.ArgumentError):
        parser.parse_args(["--plant", "slow_kinematic"])
