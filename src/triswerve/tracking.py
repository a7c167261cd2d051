"""Track a reference on a simulated robot, as ``triswerve track`` does, from Python.

:func:`track` builds the tracker and the (faulty) plant, closes the loop, measures the run
and judges its health; the result carries the log, the metrics, the health verdict and the
JSON summary that ``track`` writes.  ``navigate`` and ``stress`` call it too, so every
command reports runs the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from triswerve.analysis.metrics import TrackingMetrics, metrics_from_log, summary_dict
from triswerve.config import RunConfig
from triswerve.control.base import Tracker
from triswerve.control.factory import make_tracker
from triswerve.io import ProgressFn
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.sim.base import Plant
from triswerve.sim.faults import FaultConfig, make_faulty_plant
from triswerve.sim.health import DEFAULT_MAX_DEVIATION_M, RunHealth, assess_run
from triswerve.sim.runlog import RunLog
from triswerve.sim.runner import OffsetFrame, run_closed_loop
from triswerve.types import JsonObject


@dataclass(frozen=True)
class TrackResult:
    """What one tracking run produced."""

    log: RunLog
    """Every step of the run."""
    metrics: TrackingMetrics
    """Lateral / heading / along-track errors and compute statistics."""
    health: RunHealth
    """Whether the run completed without divergence (and why not)."""
    summary: JsonObject
    """The JSON summary ``track`` writes (metadata, metrics, health, step times)."""

    @property
    def healthy(self) -> bool:
        """Shortcut for ``health.healthy``."""
        return self.health.healthy


def track(params: RobotParams, trajectory: Trajectory, *, controller: str = "dmpc",
          plant: str | Plant = "actuated", model: str | None = None,
          config: RunConfig | None = None, horizon: int | None = None,
          tracker: Tracker | None = None, faults: FaultConfig | None = None,
          seed: int | None = 0, initial_offset: Sequence[float] = (0.0, 0.0, 0.0),
          offset_frame: OffsetFrame = "reference",
          max_deviation_m: float = DEFAULT_MAX_DEVIATION_M,
          progress: ProgressFn | None = None, meta: JsonObject | None = None
          ) -> TrackResult:
    """Track ``trajectory`` on a simulated robot and judge the run.

    Parameters
    ----------
    params : RobotParams
        The robot.
    trajectory : Trajectory
        The reference (its ``dt`` is the control period).
    controller : {"dmpc", "mpc"}
        Which tracker to build (ignored when ``tracker`` is given).
    plant : str or Plant
        A plant name (``kinematic``, ``actuated``, ``mujoco``) or your own plant object.
    model : {"body", "module"}, optional
        Control model; default the config's.
    config : RunConfig, optional
        Tracker, plant and fault settings (default: all defaults).
    horizon : int, optional
        Fixed Np of ``mpc``.
    tracker : Tracker, optional
        Your own tracker instead of a built one.
    faults : FaultConfig, optional
        Faults added to the config's (named plants only).
    seed, initial_offset, offset_frame
        As in :func:`~triswerve.sim.runner.run_closed_loop`.
    max_deviation_m : float
        Divergence threshold beyond the start error [m] (see :mod:`triswerve.sim.health`).
    progress : ProgressFn, optional
        Step progress callback.
    meta : dict, optional
        Extra fields for the summary.
    """
    cfg = config or RunConfig()
    model_name = model or cfg.tracker.model
    if tracker is None:
        tracker = make_tracker(params, cfg.tracker, controller, horizon=horizon, model=model)
    if isinstance(plant, str):
        plant_name = plant
        merged = cfg.faults.merged(faults or FaultConfig())
        sim = make_faulty_plant(plant, params, cfg.plant, merged, dt=trajectory.dt)
    else:
        plant_name, sim = type(plant).__name__, plant
    log = run_closed_loop(sim, tracker, trajectory, seed=seed, initial_offset=initial_offset,
                          offset_frame=offset_frame, params=params, progress=progress)
    metrics = metrics_from_log(log, trajectory)
    fault_cfg = getattr(sim, "faults", None)
    fault_kinds = [f.kind for f in fault_cfg.faults] if fault_cfg is not None else []
    health = assess_run(log, trajectory, max_deviation_m=max_deviation_m,
                        stop_time_s=getattr(sim, "stop_time", None),
                        stop_reason=getattr(sim, "stop_reason", None), faults=fault_kinds)
    summary = summary_dict(
        metrics, controller=getattr(tracker, "name", controller), plant=plant_name,
        model=model_name, robot=params.name, trajectory=trajectory.name, seed=seed,
        initial_offset=[float(v) for v in initial_offset], offset_frame=offset_frame,
        horizon=horizon, faults=fault_kinds,
        safety_stop_time_s=getattr(sim, "stop_time", None),
        safety_stop_reason=getattr(sim, "stop_reason", None),
        fk_residual_max_mps=_finite_max(log.fk_residual),
        pose_updates_missing=int(len(log) - log.pose_valid.sum()),
        step_time_max_us=_finite_max(log.call_us),
        step_cpu_max_us=_finite_max(log.call_cpu_us), dt_s=trajectory.dt,
        **(meta or {}),
    )
    summary.update(health.as_dict())
    return TrackResult(log=log, metrics=metrics, health=health, summary=summary)


def _finite_max(a: Any) -> float | None:
    import numpy as np

    x = np.asarray(a, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.max(x)) if x.size else None
