"""Per-control-step cost of the trackers: ``triswerve benchmark control``.

A realistic closed loop (built-in ``figure-eight``, full speed, curvature 0–3 1/m; 2 cm /
3° start offset, 0.5 mm / 1 mrad pose noise, 20 ms first-order twist lag, integrated
exactly with :func:`triswerve.geometry.se2_exp_step`) is run for the fixed-horizon MPC
at Np = 5..15 with Nc = Np and Nc = min(5, Np), and for DMPC, with the body and the
module model.  Reported per configuration (microseconds):

* ``step``: linearise + build + solve (``SolveInfo.compute_time_s``) median and p99 — the
  linearisation along the reference is done once per trajectory at reset, so a step only
  slices it (the reset cost is reported separately);
* ``build`` and ``solve``: the split of that time (median);
* ``call``: the whole ``compute()`` call incl. the module commands (median), and the p99
  of its CPU time (``time.thread_time``), which leaves out the time the OS gave to other
  processes: on a shared 2-core machine the wall-clock p99 is set by preemption (~4 ms
  time slices), not by the controller.

Targets (2-core machine, body model, from the task): step median <= 50 us at Nc <= 5,
<= 80 us at Np = Nc = 15, p99 <= 300 us.
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import numpy as np

from triswerve.io import ProgressFn

TRAJECTORY = "figure-eight"


def _configs(quick: bool) -> list[tuple[str, str, int | None, int | None]]:
    """(model, controller, Np, Nc) rows; Np/Nc None for DMPC."""
    horizons = [5, 10, 15] if quick else list(range(5, 16))
    rows: list[tuple[str, str, int | None, int | None]] = []
    for model in ("body", "module"):
        for np_ in horizons:
            rows.append((model, "mpc", np_, np_))
            if np_ > 5:
                rows.append((model, "mpc", np_, 5))
        rows.append((model, "dmpc", None, None))
    return rows


def _run_one(params: Any, traj: Any, model: str, controller: str, np_: int | None,
             nc: int | None, repeats: int) -> dict[str, Any]:
    from triswerve.control.config import TrackerConfig
    from triswerve.control.factory import make_tracker
    from triswerve.geometry import se2_exp_step
    from triswerve.types import Pose

    cfg = TrackerConfig(model=model, prediction_horizon=np_ or 10, control_horizon=nc) \
        if controller == "mpc" else \
        TrackerConfig(model=model)
    tracker = make_tracker(params, cfg, controller, horizon=np_)
    rng = np.random.default_rng(7)
    step, build, solve, call, cpu, iters, horizon = [], [], [], [], [], [], []
    statuses: dict[str, int] = {}
    reset_s = []
    lag_gain = 1.0 - np.exp(-traj.dt / 0.02)
    for _ in range(repeats):
        x = traj.states[0] + np.array([0.02, -0.02, np.radians(3.0)])
        t0 = time.perf_counter()
        tracker.reset(traj, Pose.from_array(x))
        reset_s.append(time.perf_counter() - t0)
        actual = np.zeros(3)
        for k in range(len(traj) - 1):
            meas = x + rng.normal(0.0, [5e-4, 5e-4, 1e-3])
            c0 = time.thread_time()
            t0 = time.perf_counter()
            cmd, info = tracker.compute(k, Pose.from_array(meas))
            call.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
            step.append(info.compute_time_s)
            build.append(info.extra["build_time_s"])
            solve.append(info.extra["solve_time_s"])
            iters.append(info.iterations)
            horizon.append(info.horizon)
            statuses[info.status] = statuses.get(info.status, 0) + 1
            actual += (cmd.twist.as_array() - actual) * lag_gain
            x = se2_exp_step(x, actual, traj.dt)
    us = 1e6
    return {
        "model": model, "controller": controller,
        "np": np_ if np_ is not None else "dmpc", "nc": nc if nc is not None else "dmpc",
        "steps": len(step),
        "step_median_us": float(np.median(step) * us),
        "step_p99_us": float(np.percentile(step, 99) * us),
        "step_max_us": float(np.max(step) * us),
        "build_median_us": float(np.median(build) * us),
        "solve_median_us": float(np.median(solve) * us),
        "solve_p99_us": float(np.percentile(solve, 99) * us),
        "call_median_us": float(np.median(call) * us),
        "call_cpu_p99_us": float(np.percentile(cpu, 99) * us),
        "iterations_mean": float(np.mean(iters)),
        "horizon_mean": float(np.mean(horizon)),
        "reset_ms": float(np.median(reset_s) * 1e3),
        "statuses": statuses,
    }


def run_benchmark(*, quick: bool, progress: ProgressFn) -> dict[str, Any]:
    """Time every configuration; returns a JSON-ready dict (see the module docstring)."""
    import daqp  # noqa: F401 - its presence is part of the environment record
    import piqp

    from triswerve.reference import load_trajectory
    from triswerve.robot.params import RobotParams

    params = RobotParams.paper()
    traj = load_trajectory(TRAJECTORY, params, dt=0.01)
    configs = _configs(quick)
    repeats = 1 if quick else 3
    # Warm-up: imports, first allocations, CPU frequency.
    _run_one(params, traj, "body", "mpc", 10, 5, 1)
    rows = []
    for i, (model, controller, np_, nc) in enumerate(configs):
        label = f"{model} {controller} Np={np_ or 'dmpc'} Nc={nc or 'dmpc'}"
        progress(i, len(configs), label)
        rows.append(_run_one(params, traj, model, controller, np_, nc, repeats))
    progress(len(configs), len(configs), "done")
    return {
        "benchmark": "control",
        "quick": quick,
        "trajectory": TRAJECTORY,
        "trajectory_steps": len(traj) - 1,
        "repeats": repeats,
        "loop": "kinematic (se2_exp_step), 20 ms twist lag, pose noise 0.5 mm / 1 mrad, "
                "start offset 2 cm / 3 deg",
        "solver": "daqp (dual warm start)",
        "targets_body_us": {"median_nc_le_5": 50, "median_np_nc_15": 80, "p99": 300},
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "numpy": np.__version__, "piqp": piqp.__version__,
                    "processor": platform.processor() or platform.machine()},
        "rows": rows,
    }


def format_table(result: dict[str, Any]) -> str:
    """A fixed-width table of the rows (microseconds)."""
    head = (f"{'model':<7}{'ctrl':<6}{'Np':>5}{'Nc':>5} | {'step med':>9}{'p99':>8}"
            f"{'max':>8} | {'build':>7}{'solve':>7}{'s.p99':>7} | {'call':>7}{'cpu.p99':>8}"
            f"{'iters':>6}{'Np avg':>7}")
    lines = [f"control step time [us] on '{result['trajectory']}' "
             f"({result['trajectory_steps']} steps x {result['repeats']}; {result['loop']})",
             head, "-" * len(head)]
    for r in result["rows"]:
        lines.append(
            f"{r['model']:<7}{r['controller']:<6}{r['np']!s:>5}{r['nc']!s:>5} | "
            f"{r['step_median_us']:>9.1f}{r['step_p99_us']:>8.1f}{r['step_max_us']:>8.0f} | "
            f"{r['build_median_us']:>7.1f}{r['solve_median_us']:>7.1f}{r['solve_p99_us']:>7.1f} | "
            f"{r['call_median_us']:>7.1f}{r['call_cpu_p99_us']:>8.1f}"
            f"{r['iterations_mean']:>6.2f}{r['horizon_mean']:>7.2f}"
        )
    t = result["targets_body_us"]
    lines.append(f"targets (body): median <= {t['median_nc_le_5']} us at Nc <= 5, "
                 f"<= {t['median_np_nc_15']} us at Np = Nc = 15, p99 <= {t['p99']} us; "
                 "step = linearise + build + solve")
    return "\n".join(lines)
