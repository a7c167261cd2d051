"""Faults: parsing and validation, and closed-loop DMPC runs through each fault.

Every faulty run must finish with finite values, commands inside the robot's limits,
and either a bounded error or a controlled stop (a watchdog) that the run reports.
Bounds are 2-6x what was measured on this machine (seed 0, default noisy sensors,
default DMPC; the measured values are in the comments).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from triswerve.analysis.metrics import metrics_from_log
from triswerve.config import RunConfig
from triswerve.control.factory import make_tracker
from triswerve.errors import ConfigError
from triswerve.reference import load_trajectory
from triswerve.robot.params import RobotParams
from triswerve.sim.check import check_plant
from triswerve.sim.faults import (
    FaultConfig,
    FaultyPlant,
    LowFriction,
    StuckModule,
    make_fault,
    make_faulty_plant,
)
from triswerve.sim.runlog import RunLog
from triswerve.sim.runner import run_closed_loop

PAPER = RobotParams.paper()


@pytest.fixture(scope="module")
def eight():  # type: ignore[no-untyped-def]
    return load_trajectory("figure-eight", PAPER)


def test_parse_cli_and_toml_forms() -> None:
    fc = FaultConfig.from_cli(["stuck_module:module=2,angle=0.3,start=1.5", "payload",
                               "stuck_module:angle=hold"])
    assert fc.faults[0] == StuckModule(module=2, angle=0.3, start=1.5)
    assert fc.faults[1].kind == "payload" and fc.faults[2] == StuckModule(angle=None)
    rc = RunConfig.from_dict({"faults": {"low_friction": [{"x_min": 0.0, "x_max": 1.0},
                                                          {"x_min": 3.0, "x_max": 4.0}]}})
    assert rc.faults.of(LowFriction)[1] == LowFriction(x_min=3.0, x_max=4.0)


@pytest.mark.parametrize(("spec", "message"), [
    ("stuck", "--fault stuck: unknown fault 'stuck'"),
    ("stuck_module:modul=1", r"--fault stuck_module\.modul: unknown field"),
    ("stuck_module:module=1.5", r"stuck_module\.module: expected an integer, got '1\.5'"),
    ("slow_steering:rate_scale=0", r"slow_steering\.rate_scale: expected a number in \(0, 1\]"),
    ("low_friction:x_min=2,x_max=1", r"low_friction\.x_max: expected > x_min"),
    ("pose_dropout:probability", "expected FIELD=VALUE"),
    ("noise_burst:std_xy=nan", r"noise_burst\.std_xy: expected a finite number"),
    # Python's float() and int() read "3_0" as 30; no table or option of triswerve does.
    ("noise_burst:std_xy=0_1", r"noise_burst\.std_xy: expected a number, got '0_1'"),
    ("stuck_module:module=1_0", r"stuck_module\.module: expected an integer, got '1_0'"),
])
def test_bad_faults_name_the_field(spec: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        FaultConfig.from_cli([spec])


def test_config_errors_name_the_file_and_field() -> None:
    with pytest.raises(ConfigError, match=r"run\.toml: faults\.payload\[1\]|at most one payload"):
        RunConfig.from_dict({"faults": {"payload": [{"mass": 1.0}, {"mass": 2.0}]}}, "run.toml")
    with pytest.raises(ConfigError, match=r"run\.toml: faults\.noise_burst\.start: expected"):
        RunConfig.from_dict({"faults": {"noise_burst": {"start": -1.0}}}, "run.toml")


def test_faults_need_a_plant_with_modules() -> None:
    with pytest.raises(ConfigError, match="plant 'kinematic' cannot take faults"):
        make_faulty_plant("kinematic", PAPER, None, FaultConfig.from_cli(["payload"]))
    with pytest.raises(ConfigError, match=r"stuck_module\.module: expected a module index"):
        make_faulty_plant("actuated", PAPER, None, FaultConfig.from_cli(["stuck_module:module=3"]))
    plain = make_faulty_plant("actuated", PAPER, None, FaultConfig())
    assert not isinstance(plain, FaultyPlant)


@pytest.mark.parametrize("plant", ["actuated", "mujoco"])
def test_faulty_plant_keeps_the_plant_contract(plant: str) -> None:
    faults = FaultConfig.from_cli(["noise_burst:start=0.05,duration=0.1",
                                   "pose_dropout:start=0.1,duration=0.1,probability=0.5",
                                   "low_friction:x_min=0.9,x_max=1.2"])
    check_plant(make_faulty_plant(plant, PAPER, None, faults))


def test_low_friction_patch_changes_the_wheels_on_it() -> None:
    fp = make_faulty_plant("mujoco", PAPER, None,
                           FaultConfig.from_cli(["low_friction:x_min=0.1,x_max=5,friction=0.1"]))
    from triswerve.types import Pose

    ps = fp.reset(seed=0, initial_state=Pose(0.0, 0.0, 0.0))
    # Module 1 sits at x = +0.15 (on the patch), modules 2 and 3 at x = -0.075 (off it).
    np.testing.assert_allclose(fp.plant.wheel_friction, [0.1, 0.8, 0.8])  # type: ignore[attr-defined]
    assert ps.info["wheels_on_patch"] == 1.0


def _check_run(log: RunLog, params: RobotParams) -> None:
    """Finite, and every command inside the robot's limits."""
    for name in ("true_pose", "cmd_twist", "set_speed", "set_angle", "act_speed", "act_angle"):
        assert np.all(np.isfinite(getattr(log, name))), name
    lim = params.limits
    assert np.max(np.abs(log.set_speed)) <= lim.max_wheel_speed + 1e-9
    steer_rate = np.abs(np.diff(log.set_angle, axis=0)) / 0.01
    assert np.max(steer_rate) <= lim.max_steer_rate * (1 + 1e-9)
    # The MPC bounds vx and vy each (a box), not their norm.
    assert np.max(np.abs(log.cmd_twist[:, :2])) <= lim.max_body_speed + 1e-6
    assert np.max(np.abs(log.cmd_twist[:, 2])) <= lim.max_yaw_rate + 1e-6


# (fault spec, plant, lateral bound [m] if the run completes, or "stop" if a watchdog
# must stop it).  Measured lateral max, seed 0: see the comment at each line.
CASES = [
    ("low_friction:x_min=0.3,x_max=0.9,friction=0.2", "mujoco", 0.08),    # 39 mm
    # 231 mm since the body's world-frame acceleration is a limit row of the QP (it was
    # 29-42 mm when the per-axis body-frame box allowed 1.4x the limit and the curve's
    # centripetal acceleration for free): the slip patch leaves the robot behind on a
    # curve, and catching up takes the 20 % of the limit the reference leaves.
    ("low_friction:x_min=0.3,x_max=0.9", "actuated", 0.3),
    ("low_friction:x_min=0.3,x_max=0.9,friction=0.05", "mujoco", "stop"),  # spins out
    ("slow_steering:rate_scale=0.25", "mujoco", 0.01),                    # 1.7 mm
    ("slow_steering:rate_scale=0.25", "actuated", 0.01),                  # 1.7 mm
    ("stuck_module:module=1,angle=0.5,start=1", "mujoco", "stop"),
    ("stuck_module:module=1,angle=0.5,start=1", "actuated", "stop"),
    ("pose_dropout:start=1,duration=0.5", "mujoco", 0.01),                # 1.7 mm
    ("pose_dropout:start=0.5,duration=4,probability=0.5", "actuated", 0.01),  # 1.6 mm
    ("noise_burst", "mujoco", 0.02),                                      # 7.5 mm
    ("noise_burst", "actuated", 0.02),                                    # 7.3 mm
    ("payload:mass=3,x=0.05", "mujoco", 0.01),                            # 1.8 mm
    ("payload:mass=3,x=0.05", "actuated", 0.01),                          # 2.4 mm
]


@pytest.mark.parametrize(("spec", "plant", "bound"), CASES,
                         ids=[f"{p}-{s.split(':')[0]}-{i}" for i, (s, p, _) in enumerate(CASES)])
def test_dmpc_runs_through_each_fault(spec: str, plant: str, bound: float | str,
                                      eight) -> None:  # type: ignore[no-untyped-def]
    fp = make_faulty_plant(plant, PAPER, None, FaultConfig.from_cli([spec]))
    log = run_closed_loop(fp, make_tracker(PAPER, None, "dmpc"), eight, seed=0)
    _check_run(log, PAPER)
    lateral = metrics_from_log(log, eight).lateral_error_max_m
    assert isinstance(fp, FaultyPlant)
    if bound == "stop":
        assert fp.stop_time is not None and fp.stop_reason in ("steering", "slip")
        assert len(log) < len(eight)  # the run ended at the stop
        # Stopped: at rest, within the stop's time-out.
        speed = math.hypot(*log.true_twist[-1, :2])
        assert speed < 0.05, f"still moving at {speed:.3f} m/s"
        assert log.t[-1] - fp.stop_time <= fp.faults.safety.stop_timeout + 0.02
        assert lateral < 0.5  # the watchdog acted before the robot got far off
    else:
        assert fp.stop_time is None, f"unexpected {fp.stop_reason} stop at {fp.stop_time} s"
        assert len(log) == len(eight)
        assert lateral < bound, f"lateral max {lateral * 1e3:.1f} mm"


def test_stuck_module_watchdog_disabled_keeps_going(eight) -> None:  # type: ignore[no-untyped-def]
    """With the watchdog off the run completes (controller fights on), commands still valid."""
    fp = make_faulty_plant("actuated", PAPER, None, FaultConfig.from_cli(
        ["stuck_module:module=1,angle=0.5,start=1", "safety:enabled=0"]))
    log = run_closed_loop(fp, make_tracker(PAPER, None, "dmpc"), eight, seed=0)
    _check_run(log, PAPER)
    assert len(log) == len(eight) and fp.stop_time is None  # type: ignore[attr-defined]
    # The stuck module really stayed at 0.5 rad from 1 s on (plus the servo's settling).
    k = np.searchsorted(log.t, 1.3)
    np.testing.assert_allclose(log.act_angle[k:, 1], 0.5, atol=0.01)


def test_healthy_runs_never_trip_the_watchdogs() -> None:
    for name in ("circle", "complex"):
        traj = load_trajectory(name, PAPER)
        fp = make_faulty_plant("mujoco", PAPER, None, FaultConfig.from_cli(["safety"]))
        log = run_closed_loop(fp, make_tracker(PAPER, None, "dmpc"), traj, seed=1)
        assert len(log) == len(traj) and fp.stop_time is None  # type: ignore[attr-defined]


def test_make_fault_direct() -> None:
    f = make_fault("payload", {"mass": 1.5, "z": 0.1})
    assert f.mass == 1.5 and f.z == 0.1  # type: ignore[union-attr]
