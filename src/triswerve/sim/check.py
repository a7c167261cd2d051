"""A conformance check any plant can be run through (in the spirit of Gymnasium's
``check_env``): types, seeding, finiteness, ground truth kept apart from observations."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.sim.base import Observation, Plant, PlantStep
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose


class PlantCheckFailed(AssertionError):
    """A plant broke the :class:`~triswerve.sim.base.Plant` contract; the message says how."""


def _fail(msg: str) -> None:
    raise PlantCheckFailed(msg)


def _finite(name: str, *values: float | np.ndarray) -> None:
    for v in values:
        if not np.all(np.isfinite(np.asarray(v, dtype=float))):
            _fail(f"{name} is not finite: {v!r}")


def _check_step(ps: object, n: int, where: str) -> PlantStep:
    if not isinstance(ps, PlantStep):
        _fail(f"{where}: expected a PlantStep, got {type(ps).__name__}")
    assert isinstance(ps, PlantStep)  # for the type checker; _fail raised otherwise
    obs = ps.observation
    if not isinstance(obs, Observation):
        _fail(f"{where}: observation is {type(obs).__name__}, expected Observation")
    for name, val, cls in (("true_pose", ps.true_pose, Pose),
                           ("true_twist", ps.true_twist, BodyTwist),
                           ("true_modules", ps.true_modules, ModuleStates),
                           ("observation.modules", obs.modules, ModuleStates)):
        if not isinstance(val, cls):
            _fail(f"{where}: {name} is {type(val).__name__}, expected {cls.__name__}")
    if obs.pose is not None and not isinstance(obs.pose, Pose):
        _fail(f"{where}: observation.pose is {type(obs.pose).__name__}, expected Pose or None")
    if ps.true_modules.n != n or obs.modules.n != n:
        _fail(f"{where}: module states have {ps.true_modules.n}/{obs.modules.n} modules, "
              f"expected {n}")
    _finite(f"{where}: true_pose", ps.true_pose.as_array())
    _finite(f"{where}: true_twist", ps.true_twist.as_array())
    _finite(f"{where}: true_modules", ps.true_modules.speeds, ps.true_modules.angles)
    _finite(f"{where}: observation", obs.time, obs.yaw_rate, obs.modules.speeds, obs.modules.angles)
    if obs.pose is not None:
        _finite(f"{where}: observation.pose", obs.pose.as_array())
    if not isinstance(ps.terminated, bool):
        _fail(f"{where}: terminated is {type(ps.terminated).__name__}, expected bool")
    for k, v in ps.info.items():
        if not isinstance(k, str) or not isinstance(v, (int, float)) or not math.isfinite(v):
            _fail(f"{where}: info[{k!r}] = {v!r}; expected str -> finite number")
    # Ground truth must not alias what the controller sees (a caller mutating one array
    # must not be able to change the other, or the plant's own state).
    for a, b, what in ((ps.true_modules.speeds, obs.modules.speeds, "speeds"),
                       (ps.true_modules.angles, obs.modules.angles, "angles")):
        if np.shares_memory(a, b):
            _fail(f"{where}: observation.modules.{what} shares memory with true_modules")
    return ps


def _commands(plant: Plant, n: int, steps: int) -> list[ControlCommand]:
    params = getattr(plant, "params", None)
    out = []
    for k in range(steps):
        u = np.array([0.3 * min(1.0, k / 10), 0.1, 0.5 * math.sin(0.1 * k)])
        if params is not None:
            sp, an = inverse_kinematics_many(params, u)
        else:
            sp, an = np.zeros(n), np.zeros(n)
        out.append(ControlCommand(BodyTwist.from_array(u), ModuleStates(sp, an)))
    return out


def _trace(plant: Plant, seed: int, commands: Sequence[ControlCommand]) -> np.ndarray:
    rows = []
    for ps in [plant.reset(seed=seed)] + [plant.step(c) for c in commands]:
        o = ps.observation
        pose = o.pose.as_array() if o.pose is not None else np.full(3, np.nan)
        rows.append(np.concatenate([ps.true_pose.as_array(), pose, [o.yaw_rate, o.time],
                                    o.modules.speeds, o.modules.angles, ps.true_modules.speeds]))
    return np.array(rows)


def check_plant(plant: Plant, *, n_modules: int | None = None, steps: int = 30) -> None:
    """Run ``plant`` through the Plant contract; raise :class:`PlantCheckFailed` if broken.

    Checks: ``dt`` is a positive float; ``reset`` / ``step`` return well-typed,
    finite :class:`PlantStep` objects; ``reset(initial_state=p)`` starts at p;
    observation times advance by ``dt``; the same seed gives an identical run (bit
    for bit, observations included); observations do not alias ground truth; the
    plant moves when commanded.

    Parameters
    ----------
    plant : Plant
        The plant under test (it is reset several times).
    n_modules : int, optional
        Module count; default ``plant.params.n_modules``.
    steps : int
        Steps per trial run.
    """
    dt = getattr(plant, "dt", None)
    if not isinstance(dt, float) or not dt > 0:
        _fail(f"plant.dt must be a positive float, got {dt!r}")
    assert isinstance(dt, float)
    if n_modules is None:
        n_modules = plant.params.n_modules  # type: ignore[attr-defined]
    n = int(n_modules)

    start = Pose(1.0, -2.0, 0.7)
    ps = _check_step(plant.reset(seed=0, initial_state=start), n, "reset")
    if not np.allclose(ps.true_pose.as_array(), start.as_array(), atol=1e-12):
        _fail(f"reset(initial_state={start}) started at {ps.true_pose}")
    if abs(ps.observation.time) > 1e-12:
        _fail(f"reset: observation.time = {ps.observation.time}, expected 0")

    cmds = _commands(plant, n, steps)
    for k, c in enumerate(cmds, start=1):
        ps = _check_step(plant.step(c), n, f"step {k}")
        if abs(ps.observation.time - k * dt) > 1e-9:
            _fail(f"step {k}: observation.time = {ps.observation.time}, expected {k * dt}")
        if ps.terminated:
            break
    if np.allclose(ps.true_pose.as_array(), start.as_array(), atol=1e-6):
        _fail(f"the plant did not move under {steps} non-zero commands")

    a = _trace(plant, 12345, cmds)
    b = _trace(plant, 12345, cmds)
    if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
        _fail("two runs with the same seed and commands differ")
