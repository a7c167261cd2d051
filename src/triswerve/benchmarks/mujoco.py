"""Speed of the physics closed loop: ``triswerve benchmark mujoco``.

DMPC (default config, body model) tracks built-in trajectories on the ``mujoco`` plant
(default noisy sensors, 2 ms physics step, 100 Hz control) through the ordinary runner
(:func:`triswerve.sim.runner.run_closed_loop`).  Timers wrapped around the plant and the
tracker split every control step into

* ``physics``: ``plant.step`` — MuJoCo's five 2 ms steps (``mj_step``, timed inside
  the loop) plus the plant's own Python (``plant_python``: set points, ground truth,
  sensors);
* ``controller``: ``tracker.compute`` (cost lookup, bounds, solve, module commands);
* ``logging``: everything else in the runner's loop (pose estimate, recording the row).

Reported: real-time factor (simulated time / wall time of the whole run, the plant's and
the tracker's resets included, which prebuild the QP costs; target >= 50x) and the
median and p99 of each part per step [µs].  Wall time is the machine's, shared with whatever
else runs: read the table with that in mind; tests never assert it.
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import numpy as np

from triswerve.io import ProgressFn, no_progress
from triswerve.types import JsonObject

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


class _TimedMujoco:
    """Stands in for the ``mujoco`` module inside the plant and times ``mj_step``."""

    def __init__(self, mujoco: Any) -> None:
        self._mujoco = mujoco
        self.times: list[float] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self._mujoco, name)

    def mj_step(self, model: Any, data: Any, nstep: int = 1) -> None:
        t0 = time.perf_counter()
        self._mujoco.mj_step(model, data, nstep=nstep)
        self.times.append(time.perf_counter() - t0)


def _run_one(params: Any, name: str, seed: int) -> dict[str, Any]:
    from triswerve.control.factory import make_tracker
    from triswerve.reference import load_trajectory
    from triswerve.sim.factory import make_plant
    from triswerve.sim.runner import run_closed_loop

    traj = load_trajectory(name, params)
    inner = make_plant("mujoco", params)
    # The plant calls MuJoCo through its ``_mj`` attribute: time mj_step in the loop,
    # where caches are shared with the controller (a bare loop runs it ~2x faster).
    mj = _TimedMujoco(inner._mj)  # type: ignore[attr-defined]
    inner._mj = mj  # type: ignore[attr-defined]
    plant = _Timed(inner, "step")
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
    mj_times = np.array(mj.times)[-len(physics):]  # the first call settles the reset
    return {
        "trajectory": name, "seed": seed, "steps": steps, "sim_time_s": steps * traj.dt,
        "wall_s": wall, "realtime_factor": steps * traj.dt / wall,
        "step_total": _stats(span), "physics": _stats(physics),
        "controller": _stats(controller), "logging": _stats(logging),
        "mj_step": _stats(mj_times),
        "plant_python": _stats(physics - mj_times),
    }


def run_benchmark(*, quick: bool = False, progress: ProgressFn = no_progress) -> JsonObject:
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
    total = len(names) * len(seeds)
    runs = []
    done = 0
    for name in names:
        for seed in seeds:
            runs.append(_run_one(params, name, seed))
            done += 1
            progress(done, total, f"{name} seed {seed}")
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
    }


def format_table(result: JsonObject) -> str:
    """A fixed-width table of :func:`run_benchmark`'s result."""
    doc: Any = result  # the JSON run_benchmark built, read by the keys it wrote
    parts = ("step_total", "physics", "mj_step", "plant_python", "controller", "logging")
    heads = ("total", "physics", "(mj_step)", "(plant py)", "controller", "logging")
    lines = [
        f"DMPC on the MuJoCo plant ({doc['robot']} robot), mujoco "
        f"{doc['mujoco_version']}; per control step [us] median / p99",
        f"{'trajectory':14s}{'seed':>5s}{'steps':>7s}{'RTF':>8s}"
        + "".join(f"{h:>15s}" for h in heads),
    ]
    for r in doc["runs"]:
        cells = "".join(f"{r[k]['median_us']:7.0f} /{r[k]['p99_us']:6.0f}" for k in parts)
        lines.append(f"{r['trajectory']:14s}{r['seed']:5d}{r['steps']:7d}"
                     f"{r['realtime_factor']:7.1f}x{cells}")
    rtf = doc["realtime_factor"]
    verdict = "meets" if rtf >= doc["target_realtime_factor"] else "misses"
    lines.append(f"overall real-time factor {rtf:.1f}x ({verdict} the "
                 f"{doc['target_realtime_factor']:.0f}x target); physics = mj_step "
                 "(5 x 2 ms) + plant Python (set points, truth, sensors)")
    return "\n".join(lines)
