"""The fault extension point: your own fault objects in the wrapper plant, your own
kinds in TOML and on the command line, and explicit (typed) field parsing."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
import pytest

from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.sim.base import Observation, PlantStep
from triswerve.sim.check import check_plant
from triswerve.sim.factory import make_plant
from triswerve.sim.faults import (
    FAULT_TYPES,
    FaultConfig,
    FaultyPlant,
    PlantFault,
    SafetyStop,
    register_fault,
)
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose

PAPER = RobotParams.paper()


@dataclass(frozen=True)
class YawBias:
    """A gyro offset plus measured-pose noise from ``start`` on, and (``brake``) wheels
    commanded to 0 from then on."""

    kind: ClassVar[str] = "yaw_bias"
    bias: float = 0.1
    start: float = 0.2
    brake: bool = False
    std_x: float | None = None

    def validate(self, where: str) -> None:
        if not self.start >= 0.0:
            raise ConfigError(f"{where}.start: expected a number >= 0, got {self.start}")

    def reset(self, *, seed: int | None, params: RobotParams) -> None:
        # A frozen dataclass: the run's generator is state, not a field.
        object.__setattr__(self, "_rng", np.random.default_rng(seed))

    def command(self, t: float, command: ControlCommand, last: PlantStep) -> ControlCommand:
        if self.brake and t >= self.start:
            return ControlCommand(command.twist, ModuleStates(
                np.zeros_like(command.modules.speeds), command.modules.angles))
        return command

    def observe(self, t: float, step: PlantStep) -> PlantStep:
        if t < self.start:
            return step
        obs = step.observation
        pose = obs.pose
        if pose is not None and self.std_x is not None:
            pose = Pose(pose.x + self.std_x * float(self._rng.standard_normal()), pose.y,
                        pose.theta)
        return replace(step, observation=Observation(obs.time, pose, obs.yaw_rate + self.bias,
                                                     obs.modules))

    def active(self, t: float) -> bool:
        return t >= self.start


@pytest.fixture
def registered() -> Iterator[None]:
    register_fault(YawBias)
    yield
    del FAULT_TYPES["yaw_bias"]


def _drive(plant: FaultyPlant | object, n: int, seed: int = 3) -> list[PlantStep]:
    cmd = ControlCommand(BodyTwist(0.3, 0.0, 0.0),
                         ModuleStates(np.full(3, 0.3), np.zeros(3)))
    steps = [plant.reset(seed=seed, initial_state=Pose(0.0, 0.0, 0.0))]  # type: ignore[attr-defined]
    steps += [plant.step(cmd) for _ in range(n)]  # type: ignore[attr-defined]
    return steps


def test_a_user_fault_satisfies_the_protocol_and_acts_on_the_observation() -> None:
    fault = YawBias(bias=0.25, start=0.2)
    assert isinstance(fault, PlantFault)
    plain = _drive(make_plant(PAPER, "actuated"), 50)
    faulty_plant = FaultyPlant(make_plant(PAPER, "actuated"), FaultConfig((fault,)), PAPER)
    faulty = _drive(faulty_plant, 50)
    for a, b in zip(plain, faulty, strict=True):
        t = a.observation.time
        # The ground truth is untouched (the fault only changes what is measured).
        assert a.true_pose == b.true_pose
        expected = a.observation.yaw_rate + (0.25 if t >= 0.2 - 1e-12 else 0.0)
        assert b.observation.yaw_rate == pytest.approx(expected, abs=1e-15)
        assert b.info["faults_active"] == (1.0 if t >= 0.2 - 1e-12 else 0.0)


def test_a_user_command_fault_reaches_the_plant_and_keeps_the_contract() -> None:
    fp = FaultyPlant(make_plant(PAPER, "actuated"),
                     FaultConfig((YawBias(bias=0.0, start=0.2, brake=True, std_x=0.01),
                                  SafetyStop(enabled=False))), PAPER)
    steps = _drive(fp, 150)
    # Braked from 0.2 s: the wheels ramp down (3 m/s^2 limit, 0.3 m/s) and stay at rest.
    assert np.max(np.abs(steps[-1].true_modules.speeds)) < 1e-6
    assert np.max(np.abs(steps[10].true_modules.speeds)) > 0.2
    # One seed, one run: the user's generator is seeded by reset.
    again = _drive(fp, 150)
    assert [s.observation.pose for s in steps] == [s.observation.pose for s in again]
    check_plant(fp)


def test_registered_kinds_parse_from_cli_and_toml(registered: None) -> None:
    fc = FaultConfig.from_cli(["yaw_bias:bias=0.5,brake=yes,std_x=none"])
    assert fc.faults == (YawBias(bias=0.5, brake=True, std_x=None),)
    fc = FaultConfig.from_dict({"yaw_bias": [{"bias": 1, "brake": False}, {"start": 2}]})
    assert fc.faults == (YawBias(bias=1.0), YawBias(start=2.0))
    assert isinstance(fc.faults[0].bias, float)  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match=r"faults\.yaw_bias\.brake: expected true or false"):
        FaultConfig.from_dict({"yaw_bias": {"brake": 2}})
    with pytest.raises(ConfigError, match=r"yaw_bias\.start: expected a number >= 0"):
        FaultConfig.from_cli(["yaw_bias:start=-1"])


def test_register_refuses_clashes_and_unparsable_fields() -> None:
    @dataclass(frozen=True)
    class Clash:
        kind: ClassVar[str] = "payload"

        def validate(self, where: str) -> None:
            pass

    with pytest.raises(ValueError, match="already registered"):
        register_fault(Clash)

    @dataclass(frozen=True)
    class Listy:
        kind: ClassVar[str] = "listy"
        items: tuple[float, ...] = ()

        def validate(self, where: str) -> None:
            pass

    with pytest.raises(TypeError, match=r"Listy\.items: no parser"):
        register_fault(Listy)
    assert "listy" not in FAULT_TYPES


def test_safety_enabled_is_a_bool_parsed_explicitly() -> None:
    assert SafetyStop().enabled is True
    for text, value in (("0", False), ("1", True), ("false", False), ("on", True)):
        assert FaultConfig.from_cli([f"safety:enabled={text}"]).safety.enabled is value
    assert FaultConfig.from_dict({"safety": {"enabled": False}}).safety.enabled is False
    assert FaultConfig.from_dict({"safety": {"enabled": 1}}).safety.enabled is True
    with pytest.raises(ConfigError, match=r"--fault safety\.enabled: expected true or false"):
        FaultConfig.from_cli(["safety:enabled=2"])
    with pytest.raises(ConfigError, match=r"faults\.safety\.enabled: expected true or false"):
        FaultConfig((SafetyStop(enabled=0),))  # type: ignore[arg-type]


def test_fault_config_refuses_objects_that_are_not_faults() -> None:
    with pytest.raises(ConfigError, match="expected fault objects"):
        FaultConfig(("payload",))  # type: ignore[arg-type]


@dataclass(frozen=True)
class PoseBias:
    """A localisation bias: the measured pose is ``dy`` [m] off in world y."""

    kind: ClassVar[str] = "pose_bias"
    dy: float = 0.02

    def validate(self, where: str) -> None:
        pass

    def reset(self, *, seed: int | None, params: RobotParams) -> None:
        pass

    def command(self, t: float, command: ControlCommand, last: PlantStep) -> ControlCommand:
        return command

    def observe(self, t: float, step: PlantStep) -> PlantStep:
        obs = step.observation
        if obs.pose is None:
            return step
        pose = Pose(obs.pose.x, obs.pose.y + self.dy, obs.pose.theta)
        return replace(step, observation=Observation(obs.time, pose, obs.yaw_rate,
                                                     obs.modules))

    def active(self, t: float) -> bool:
        return True


def test_a_user_fault_in_a_closed_loop_run() -> None:
    """DMPC tracks the biased measurement: the closed loop is translation invariant, so
    once the tracker has closed the step the true robot runs the unbiased run's path
    shifted by -dy in world y (same seed, same noise)."""
    from triswerve.control.factory import make_tracker
    from triswerve.reference import load_trajectory
    from triswerve.sim.faults import make_faulty_plant
    from triswerve.sim.runner import run_closed_loop

    traj = load_trajectory("circle", PAPER)
    logs = []
    for dy in (0.0, 0.02):
        fp = make_faulty_plant("actuated", PAPER, None, FaultConfig((PoseBias(dy=dy),)))
        assert isinstance(fp, FaultyPlant)
        logs.append(run_closed_loop(fp, make_tracker(PAPER, None, "dmpc"), traj, seed=0))
        assert len(logs[-1]) == len(traj) and fp.stop_time is None
    plain, biased = logs
    # Both start on the reference, 20 mm off the shifted path; the tracker closes that
    # step exponentially (measured: 5e-6 m at 1 s, 4e-13 m at 3 s), then the paths are
    # parallel to round-off.
    gap = np.abs(biased.true_pose - plain.true_pose - [0.0, -0.02, 0.0]).max(axis=1)
    assert gap[0] == pytest.approx(0.02, abs=1e-12)
    assert gap[100] < 1e-4
    assert np.max(gap[len(traj) // 2:]) < 1e-9
    np.testing.assert_allclose(biased.meas_pose[:, 1] - biased.true_pose[:, 1],
                               plain.meas_pose[:, 1] - plain.true_pose[:, 1] + 0.02,
                               rtol=0, atol=1e-9)
