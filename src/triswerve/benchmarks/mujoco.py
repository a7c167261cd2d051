"""Speed of the physics closed loop: ``triswerve benchmark mujoco``.

DMPC (default config, body model) tracks built-in trajectories on the ``mujoco`` plant
(default noisy sensors, 2 ms physics step, 100 Hz control) through the ordinary runner
(:func:`triswerve.sim.runner.run_closed_loop`).  Timers wrapped around the plant and the
tracker split every control step into

* ``physics``: ``plant.step`` — MuJoCo's five 2 ms steps plus the plant's own Python
  (set points, ground truth, sensors); ``mj_step`` alone is timed separately on the same
  model, so ``plant_python`` = physics − mj_step;
* ``controller``: ``tracker.compute`` (linearise, build, solve, module commands);
* ``logging``: everything else in the runner's loop (pose estimate, recording the row).

Reported: real-time factor (simulated time / wall time; target >= 50x) and the median
and p99 of each part per step [µs].  Wall time is the machine's, shared with whatever
else runs: read the table with that in mind; tests never assert it.
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import numpy as np

from triswerve.io import ProgressFn, no_progress

TARGET_REALTIME = 50.0
"""Real-time factor the closed loop should reach (from the task)."""


class _Timed:
    """Forwards one method of an object and records when each call starts and ends."""

    def __init__(self, inner: Any, method: str) -> None:
        self._inner = inner
        self._method = getattr(inner, method)
        self.starts: list[float] = []
        self.ends: list[float] = []
        setattr(self, method, self._call)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def _call(self, *args: Any, **kw: Any) -> Any:
        t0 = time.perf_counter()
        out = self._method(*args, **kw)
        self.ends.append(time.perf_counter())
        self.starts.append(t0)
        return out


def _stats(x_s: np.ndarray) -> dict[str, float]:
    us = np.asarray(x_s, dtype=float) * 1e6
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
            "mean_us": float(np.mean(us))}


def _mj_step_cost(params: Any, repeats: int) -> np.ndarray:
    """Wall time of one control period of bare ``mj_step`` (no Python around it) [s]."""
    from triswerve.sim.mujoco_plant import MujocoPlant
    from triswerve.types import BodyTwist, ControlCommand, ModuleStates

    plant = MujocoPlant(params)
    plant.reset(seed=0)
    n = params.n_modules
    plant.step(ControlCommand(BodyTwist(0.5, 0.0, 0.5), ModuleStates(np.full(n, 0.5),
                                                                     np.zeros(n))))
    mj, m, d, k = plant._mj, plant.model, plant.data, plant.n_substeps
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        mj.mj_step(m, d, nstep=k)
        out[i] = time.perf_counter() - t0
    return out


def _run_one(params: Any, name: str, seed: int) -> dict[str, Any]:
    from triswerve.control.factory import make_tracker
    from triswerve.reference import load_trajectory
    from triswerve.sim.factory import make_plant
    from triswerve.sim.runner import run_closed_loop

    traj = load_trajectory(name, params)
    plant = _Timed(make_plant("mujoco", params), "step")
    tracker = _Timed(make_tracker(params, None, "dmpc"), "compute")
    t0 = time.perf_counter()
    log = run_closed_loop(plant, tracker, traj, seed=seed)
    wall = time.perf_counter() - t0
    steps = len(log) - 1  # the last command is recorded, not applied
    ps, pe = np.array(plant.starts), np.array(plant.ends)
    cs, ce = np.array(tracker.starts), np.array(tracker.ends)
    physics = pe - ps
    controller = (ce - cs)[:steps]
    # Step k: compute_k ... step_k ... compute_{k+1}; the rest of that span is the runner.
    span = cs[1:steps + 1] - cs[:steps]
    logging = span - controller - physics[:steps]
    return {
        "trajectory": name, "seed": seed, "steps": steps, "sim_time_s": steps * traj.dt,
        "wall_s": wall, "realtime_factor": steps * traj.dt / wall,
        "step_total": _stats(span), "physics": _stats(physics),
        "controller": _stats(controller), "logging": _stats(logging),
    }


def run_benchmark(*, quick: bool = False, progress: ProgressFn = no_progress) -> dict[str, Any]:
    """Time the DMPC + MuJoCo closed loop; see the module docstring.

    Parameters
    ----------
    quick : bool
        One run of ``figure-eight`` instead of three runs each of ``straight``,
        ``figure-eight`` and ``complex``.
    progress : ProgressFn
        Called after each run.
    """
    from triswerve.robot.params import RobotParams
    from triswerve.sim.mujoco_model import import_mujoco

    mujoco = import_mujoco()
    params = RobotParams.paper()
    names = ["figure-eight"] if quick else ["straight", "figure-eight", "complex"]
    seeds = [0] if quick else [0, 1, 2]
    total = len(names) * len(seeds) + 1
    runs = []
    done = 0
    for name in names:
        for seed in seeds:
            runs.append(_run_one(params, name, seed))
            done += 1
            progress(done, total, f"{name} seed {seed}")
    mj = _mj_step_cost(params, 500 if quick else 3000)
    progress(total, total, "mj_step")
    phys_med = float(np.median([r["physics"]["median_us"] for r in runs]))
    sim = sum(r["sim_time_s"] for r in runs)
    wall = sum(r["wall_s"] for r in runs)
    return {
        "benchmark": "mujoco",
        "quick": quick,
        "robot": params.name,
        "controller": "dmpc (default config, body model)",
        "plant": "mujoco (2 ms physics step, 100 Hz control, default noisy sensors)",
        "mujoco_version": mujoco.__version__,
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(),
                    "processor": platform.processor() or platform.machine()},
        "target_realtime_factor": TARGET_REALTIME,
        "realtime_factor": sim / wall,
        "runs": runs,
        "mj_step_per_period": _stats(mj),
        "plant_python_median_us": phys_med - float(np.median(mj)) * 1e6,
    }


def format_table(result: dict[str, Any]) -> str:
    """A fixed-width table of :func:`run_benchmark`'s result."""
    lines = [
        f"DMPC on the MuJoCo plant ({result['robot']} robot), mujoco "
        f"{result['mujoco_version']}; per control step [us] median / p99",
        f"{'trajectory':14s}{'seed':>5s}{'steps':>7s}{'RTF':>8s}"
        f"{'total':>16s}{'physics':>16s}{'controller':>16s}{'logging':>16s}",
    ]
    for r in result["runs"]:
        def mp(key: str, r: dict[str, Any] = r) -> str:
            return f"{r[key]['median_us']:7.0f} /{r[key]['p99_us']:6.0f}"

        lines.append(f"{r['trajectory']:14s}{r['seed']:5d}{r['steps']:7d}"
                     f"{r['realtime_factor']:7.1f}x{mp('step_total'):>16s}{mp('physics'):>16s}"
                     f"{mp('controller'):>16s}{mp('logging'):>16s}")
    mj = result["mj_step_per_period"]
    rtf = result["realtime_factor"]
    verdict = "meets" if rtf >= result["target_realtime_factor"] else "misses"
    lines += [
        f"mj_step alone (5 x 2 ms): median {mj['median_us']:.0f} us, p99 {mj['p99_us']:.0f} us;"
        f" plant Python around it: {result['plant_python_median_us']:.0f} us (median)",
        f"overall real-time factor {rtf:.1f}x ({verdict} the "
        f"{result['target_realtime_factor']:.0f}x target)",
    ]
    return "\n".join(lines)
