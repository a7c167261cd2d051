"""One closed-loop run as a self-contained, picklable task, and what it returns.

Every sweep of the reproduction is a list of :class:`RunTask`; the executor runs
:func:`run_task` on each in any process and returns the results in task order.  A task
carries everything it needs (robot, reference, plant, controller, its own seed), so its
result never depends on which worker ran it or what ran before.  Only the compute-time
fields depend on the machine's load: :func:`accuracy_view` leaves them out.
"""

from __future__ import annotations

import hashlib
import math
import pickle
from dataclasses import asdict, dataclass, field, replace
from typing import cast

import numpy as np

from triswerve.analysis.metrics import TrackingMetrics, metrics_from_log, path_errors
from triswerve.control.base import Tracker
from triswerve.control.config import BodyWeights, DmpcConfig, Increments, TrackerConfig
from triswerve.control.horizon import HorizonLaw, PreviewHorizon, lookahead_curvature, preview_law
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.sim.config import PlantConfig
from triswerve.sim.runlog import RunLog
from triswerve.types import FloatArray, JsonObject

TIMING_FIELDS = ("solve_time_median_us", "solve_time_p99_us", "solve_time_max_us")
"""Metric fields that measure the machine, not the controller's accuracy."""


@dataclass(frozen=True)
class ControllerSpec:
    """Which tracker a run uses (everything else is the library default)."""

    kind: str
    """``"mpc"`` (fixed horizon), ``"dmpc"`` (the paper's curvature-adaptive horizon) or
    ``"preview"`` (ours: :class:`~triswerve.control.horizon.PreviewHorizon`, the law's
    fields below read as its demand law)."""
    np: int | None = None
    """Np of ``"mpc"`` [steps]; None for ``"dmpc"``."""
    nc: int | None = None
    """Nc [steps]; None means Nc = Np (for DMPC: Nc follows the horizon)."""
    increments: str = "total"
    """Increment-bound semantics: ``"total"`` (physical, default) or ``"error"`` (paper)."""
    r_scale: float = 1.0
    """Factor on the default increment weights R."""
    law: tuple[float, float] | None = None
    """(b0, b1) of DMPC's horizon law; None = the library default (fit to the paper's
    Table 1)."""
    lookahead: int | None = None
    """DMPC's look-ahead window [steps]; None = the library default (Np_max)."""
    np_min: int = 5
    """Np_min of DMPC's law [steps]."""
    np_max: int = 15
    """Np_max of DMPC's law [steps]."""
    kappa_max: float = 4.0
    """kappa_max of DMPC's law [1/m]."""
    label: str = ""
    """Short name in tables and figures (default: built from the fields)."""

    @property
    def name(self) -> str:
        """The label, or one derived from the fields (e.g. ``MPC Np=10 Nc=5``)."""
        if self.label:
            return self.label
        if self.kind == "mpc":
            nc = "Np" if self.nc is None else str(self.nc)
            return f"MPC Np={self.np} Nc={nc}"
        nc = "Np" if self.nc is None else str(self.nc)
        return f"{'DMPC' if self.kind == 'dmpc' else 'Preview'} Nc={nc}"

    def make(self, params: RobotParams) -> Tracker:
        """A fresh tracker of this controller for ``params``."""
        from triswerve.control.factory import make_tracker

        cfg = self.tracker_config()
        if self.kind == "preview":
            d = cfg.dmpc
            law = HorizonLaw(b0=d.b0, b1=d.b1, np_min=d.np_min, np_max=d.np_max,
                             kappa_max=d.kappa_max)
            policy = PreviewHorizon(law, self.lookahead, self.nc)
            return make_tracker(params, cfg, "dmpc", policy=policy)
        return make_tracker(params, cfg, self.kind,
                            horizon=self.np if self.kind == "mpc" else None)

    def tracker_config(self) -> TrackerConfig:
        """The :class:`TrackerConfig` of this controller."""
        base = BodyWeights()
        body = BodyWeights(q=base.q, r=tuple(self.r_scale * r for r in base.r))  # type: ignore[arg-type]
        if self.kind in ("dmpc", "preview"):
            d = DmpcConfig()
            dflt = preview_law() if self.kind == "preview" else d
            b0, b1 = self.law if self.law is not None else (dflt.b0, dflt.b1)
            dmpc = DmpcConfig(b0=b0, b1=b1, np_min=self.np_min, np_max=self.np_max,
                              kappa_max=self.kappa_max, lookahead=self.lookahead,
                              control_horizon=self.nc)
            return TrackerConfig(increments=self._increments(), body=body, dmpc=dmpc)
        if self.np is None:
            raise ValueError("ControllerSpec: 'mpc' needs np")
        return TrackerConfig(prediction_horizon=self.np, control_horizon=self.nc,
                             increments=self._increments(), body=body)

    def _increments(self) -> Increments:
        """``increments`` as the config's option (TrackerConfig checks the value)."""
        return cast(Increments, self.increments)


RUN_GROUPS = ("exp", "seed", "table1", "tradeoff", "tuned")
"""The reproduction's run groups (:class:`RunKey`)."""


@dataclass(frozen=True)
class RunKey:
    """The name of one run of the reproduction, as a record: code reads its fields, never
    parses its text; ``str(key)`` is the name written into ``results.json``."""

    group: str
    """One of :data:`RUN_GROUPS`: ``exp`` (Table 2), ``seed`` (extra plant-noise seeds),
    ``table1`` (an arc run), ``tradeoff`` (the R sweep) or ``tuned`` (a tuned controller
    on the reported seed)."""
    experiment: str = ""
    """Experiment (``straight``, ``complex``, ``complex_tangent``); ``exp``, ``seed``."""
    semantics: str = ""
    """Increment-bound semantics (``total`` / ``error``); all groups but ``table1``."""
    controller: str = ""
    """Controller name; all groups but ``table1``."""
    seed: int | None = None
    """The extra seed (``seed``)."""
    kappa: float | None = None
    """Arc curvature [1/m] (``table1``)."""
    np: int | None = None
    """Fixed Np [steps] (``table1``)."""
    r_scale: float | None = None
    """Factor on R (``tradeoff``, ``tuned``)."""

    def __post_init__(self) -> None:
        if self.group not in RUN_GROUPS:
            raise ValueError(f"RunKey.group: expected one of {RUN_GROUPS}, got {self.group!r}")

    def __str__(self) -> str:
        if self.group == "exp":
            return f"exp/{self.experiment}/{self.semantics}/{self.controller}"
        if self.group == "seed":
            return f"seed/{self.experiment}/{self.semantics}/{self.controller}/s{self.seed}"
        if self.group == "table1":
            return f"table1/k{self.kappa:g}/np{self.np}"
        return f"{self.group}/{self.controller}/{self.semantics}/r{self.r_scale:g}"


TaskKey = RunKey | str
"""A task's key: a :class:`RunKey` in the reproduction, any string for a run of its own."""


@dataclass(frozen=True)
class RunTask:
    """One closed-loop run: a robot on a plant tracking a reference with a controller."""

    key: TaskKey
    """Unique name of the run within the reproduction."""
    params: RobotParams
    """The robot."""
    trajectory: Trajectory
    """The reference."""
    plant: str
    """Plant name (``kinematic``, ``actuated``, ``mujoco``)."""
    controller: ControllerSpec
    """The tracker."""
    seed: int = 0
    """Seed of the plant's noise generator."""
    plant_config: PlantConfig = field(default_factory=PlantConfig)
    """Plant settings (default: the robot's own lags and limits, noisy sensors)."""
    keep_trace: bool = False
    """Return the per-step trace (for figures) as well as the summary."""


@dataclass(frozen=True)
class RunTrace:
    """Per-step record of a run that the figures need (arrays of shape (K,) or (K, 3))."""

    t: FloatArray
    """Time [s]."""
    true_pose: FloatArray
    """Ground-truth pose [x, y, theta] in {W} [m, m, rad], shape (K, 3)."""
    lateral: FloatArray
    """Signed lateral error [m], left positive."""
    heading: FloatArray
    """Heading error [rad], wrapped."""
    kappa: FloatArray
    """Reference curvature at the time-indexed sample [1/m]."""
    kappa_lookahead: FloatArray
    """max |kappa| over the DMPC look-ahead window from each sample [1/m] (the window of
    the library default, Np_max samples, for fixed-horizon runs too)."""
    horizon: FloatArray
    """Prediction horizon used [steps]."""
    compute_us: FloatArray
    """Controller compute time per step [µs] (machine-dependent)."""
    omega_ref: FloatArray | None = None
    """Reference yaw rate at the time-indexed sample [rad/s]."""


@dataclass(frozen=True)
class RunResult:
    """What a task returns."""

    key: TaskKey
    """The task's key."""
    controller: ControllerSpec
    """The task's controller."""
    metrics: TrackingMetrics
    """Summary metrics on the ground-truth pose."""
    compute_mean_us: float
    """Mean controller compute time per step [µs] (machine-dependent)."""
    meas_pose: FloatArray | None = None
    """The pose the tracker was given at each step [m, m, rad], shape (K, 3): replaying
    it through a fresh tracker repeats the run's controller computations exactly
    (:func:`triswerve.experiments.timing.replay_timing`)."""
    cmd_twist: FloatArray | None = None
    """The commanded body twist at each step [m/s, m/s, rad/s], shape (K, 3) (what a
    replay must reproduce)."""
    trace: RunTrace | None = None
    """Per-step record when the task asked for it."""


def run_record(task: RunTask) -> str:
    """What determines a task's result, as a digest: the robot, reference, plant, plant
    settings, seed and controller, not the key, the controller's label nor whether a
    trace is kept.  Two tasks with the same record give the same result (each run is
    deterministic in its task), so a reproduction runs and times such a run once."""
    h = hashlib.sha256()
    traj = task.trajectory
    for a in (traj.t, traj.states, traj.controls, traj.kappa, traj.s):
        arr = np.ascontiguousarray(a, dtype=float)
        h.update(repr(arr.shape).encode())
        h.update(arr.tobytes())
    h.update(repr(float(traj.dt)).encode())
    h.update(pickle.dumps((task.params, task.plant, task.plant_config, task.seed,
                           replace(task.controller, label="")), protocol=4))
    return h.hexdigest()


def run_task_log(task: RunTask) -> RunLog:
    """The closed-loop run of one task, every step (what :func:`run_task` summarises)."""
    from triswerve.sim.factory import make_plant
    from triswerve.sim.runner import run_closed_loop

    spec = task.controller
    tracker = spec.make(task.params)
    plant = make_plant(task.params, task.plant, task.plant_config, dt=task.trajectory.dt)
    return run_closed_loop(plant, tracker, task.trajectory, seed=task.seed, params=task.params)


def run_task(task: RunTask) -> RunResult:
    """Run one task (module-level so that worker processes can import it)."""
    spec = task.controller
    cfg = spec.tracker_config()
    log = run_task_log(task)
    m = metrics_from_log(log, task.trajectory)
    trace = None
    if task.keep_trace:
        e = path_errors(log.t, log.true_pose, task.trajectory)
        look = cfg.dmpc.lookahead_steps
        kl = lookahead_curvature(task.trajectory.kappa, look)[: len(log.t)]
        trace = RunTrace(t=log.t.copy(), true_pose=log.true_pose.copy(), lateral=e.lateral,
                         heading=e.heading, kappa=log.kappa_ref.copy(), kappa_lookahead=kl,
                         horizon=log.horizon.astype(float), compute_us=log.compute_us.copy(),
                         omega_ref=log.ref_twist[:, 2].copy())
    mean_us = float(np.mean(log.compute_us)) if len(log.compute_us) else math.nan
    return RunResult(key=task.key, controller=spec, metrics=m, compute_mean_us=mean_us,
                     meas_pose=log.meas_pose.copy(), cmd_twist=log.cmd_twist.copy(),
                     trace=trace)


def accuracy_view(result: RunResult) -> JsonObject:
    """Everything in a result that must not depend on the executor (timings left out)."""
    d = asdict(result.metrics)
    for name in TIMING_FIELDS:
        d.pop(name)
    out: JsonObject = {"key": str(result.key), "controller": asdict(result.controller), **d}
    if result.cmd_twist is not None:
        out["cmd_twist"] = np.asarray(result.cmd_twist).tolist()
    if result.trace is not None:
        tr = result.trace
        for name in ("t", "true_pose", "lateral", "heading", "kappa", "kappa_lookahead",
                     "horizon"):
            out[f"trace_{name}"] = np.asarray(getattr(tr, name)).tolist()
    return out
