"""Per-control-step cost of the trackers: ``triswerve benchmark control``.

A realistic closed loop (built-in ``figure-eight``, full speed, curvature 0–3 1/m; 2 cm /
3° start offset, 0.5 mm / 1 mrad pose noise, 20 ms first-order twist lag, integrated
exactly with :func:`triswerve.geometry.se2_exp_step`) is run for the fixed-horizon MPC
at Np = 5..15 with Nc = Np and Nc = min(5, Np), and for DMPC, with the body and the
module model.  Reported per configuration (microseconds):

* ``step``: build + solve (``SolveInfo.compute_time_s``) median and p99 — the
  linearisation along the reference and the condensed cost of every sample are built
  once per trajectory at reset, so a step looks the cost up and assembles the bounds
  (the reset cost is reported separately, ``reset_ms``);
* ``build`` and ``solve``: the split of that time (median);
* ``call``: the whole ``compute()`` call incl. the module commands (median), and the p99
  of its CPU time (``time.thread_time``), which leaves out the time the OS gave to other
  processes: on a shared 2-core machine the wall-clock p99 is set by preemption (~4 ms
  time slices), not by the controller;
* ``call_max``: the longest call (wall), and ``call_cpu_max`` its CPU time;
* ``bare``: the same QPs (recorded in one more run) solved by bare ``daqp.solve``, warm
  started from the previous QP's multipliers as the controller does, the minimum of
  three interleaved repeats per QP, median over the run — the lower bound of a step —
  and ``ratio`` = step median / bare median.

Beside them, the same loop runs the exported C step (``triswerve export-c``: body model,
DMPC, float32, built with the host's gcc, called through ctypes): ``tsw_step``'s own time
(online condensing, every limit row, DAQP, the module logic) and the whole Python call.

Targets (2-core machine, body model, from the task): step median <= 50 us at Nc <= 5,
<= 80 us at Np = Nc = 15, p99 <= 300 us.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from typing import Any, cast

import numpy as np

from triswerve.io import ProgressFn
from triswerve.types import DEFAULT_DT, JsonObject, SolveInfo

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


def _closed_loop(tracker: Any, traj: Any, seed: int,
                 record: Callable[[float, float, SolveInfo], None]) -> float:
    """The benchmark's loop (see the module docstring); ``record(call wall time, call CPU
    time, info)`` per step; returns the reset's wall time [s]."""
    from triswerve.geometry import se2_exp_step
    from triswerve.types import Pose

    rng = np.random.default_rng(seed)
    lag_gain = 1.0 - np.exp(-traj.dt / 0.02)
    x = traj.states[0] + np.array([0.02, -0.02, np.radians(3.0)])
    t0 = time.perf_counter()
    tracker.reset(traj, Pose.from_array(x))
    reset_s = time.perf_counter() - t0
    actual = np.zeros(3)
    for k in range(len(traj) - 1):
        meas = x + rng.normal(0.0, [5e-4, 5e-4, 1e-3])
        c0 = time.thread_time()
        t0 = time.perf_counter()
        cmd, info = tracker.compute(k, Pose.from_array(meas))
        record(time.perf_counter() - t0, time.thread_time() - c0, info)
        actual += (cmd.twist.as_array() - actual) * lag_gain
        x = se2_exp_step(x, actual, traj.dt)
    return reset_s


class _Case:
    """One configuration: its tracker and the samples collected over the repeats."""

    def __init__(self, params: Any, model: str, controller: str, np_: int | None,
                 nc: int | None) -> None:
        from triswerve.control.config import ModelName, TrackerConfig
        from triswerve.control.factory import make_tracker

        name = cast(ModelName, model)  # one of MODELS (the benchmark's own rows)
        cfg = TrackerConfig(model=name, prediction_horizon=np_ or 10, control_horizon=nc) \
            if controller == "mpc" else TrackerConfig(model=name)
        self.tracker = make_tracker(params, cfg, controller, horizon=np_)
        self.model, self.controller, self.np, self.nc = model, controller, np_, nc
        self.samples: dict[str, list[float]] = {
            k: [] for k in ("step", "build", "solve", "call", "cpu", "iters", "horizon", "reset")}
        self.statuses: dict[str, int] = {}
        self.bare_us: float | None = None

    def run(self, traj: Any, seed: int) -> None:
        """One closed-loop run over the whole trajectory."""
        sm = self.samples

        def record(call_s: float, cpu_s: float, info: SolveInfo) -> None:
            sm["call"].append(call_s)
            sm["cpu"].append(cpu_s)
            sm["step"].append(info.compute_time_s)
            sm["build"].append(info.extra["build_time_s"])
            sm["solve"].append(info.extra["solve_time_s"])
            sm["iters"].append(info.iterations)
            sm["horizon"].append(info.horizon or 0)
            self.statuses[info.status] = self.statuses.get(info.status, 0) + 1

        sm["reset"].append(_closed_loop(self.tracker, traj, seed, record))

    def record_and_time_bare(self, traj: Any, seed: int) -> None:
        """Run once more recording every QP the solver sees, then time bare DAQP on them."""
        import daqp

        recorded: list[tuple[Any, ...]] = []
        solver = self.tracker.solver  # type: ignore[attr-defined]
        inner = solver.solve

        def recording(H: Any, g: Any, A: Any, lower: Any, upper: Any) -> Any:
            recorded.append((np.ascontiguousarray(H).copy(), np.ascontiguousarray(g).copy(),
                             np.ascontiguousarray(A).copy(), upper.copy(), lower.copy()))
            return inner(H, g, A, lower, upper)

        solver.solve = recording
        statuses = dict(self.statuses)
        kept = {key: len(v) for key, v in self.samples.items()}
        try:
            self.run(traj, seed)
        finally:
            del solver.solve
            # The recording run is not a timed sample.
            self.statuses = statuses
            for key, n in kept.items():
                del self.samples[key][n:]
        best = np.full(len(recorded), np.inf)
        for _ in range(3):
            lam = None
            shape = None
            for i, (H, g, A, hi, lo) in enumerate(recorded):
                warm = lam is not None and shape == (H.shape[0], hi.shape[0])
                t0 = time.perf_counter()
                if warm:
                    _, _, flag, info = daqp.solve(H, g, A, hi, lo, dual_start=lam)
                else:
                    _, _, flag, info = daqp.solve(H, g, A, hi, lo)
                best[i] = min(best[i], time.perf_counter() - t0)
                lam, shape = (info["lam"], (H.shape[0], hi.shape[0])) if flag >= 0 else \
                    (None, None)
        self.bare_us = float(np.median(best) * 1e6) if best.size else None

    def row(self) -> dict[str, Any]:
        sm = {k: np.asarray(v) for k, v in self.samples.items()}
        us = 1e6
        return {
            "model": self.model, "controller": self.controller,
            "np": self.np if self.np is not None else "dmpc",
            "nc": self.nc if self.nc is not None else "dmpc",
            "steps": int(sm["step"].size),
            "step_median_us": float(np.median(sm["step"]) * us),
            "step_p99_us": float(np.percentile(sm["step"], 99) * us),
            "step_max_us": float(np.max(sm["step"]) * us),
            "build_median_us": float(np.median(sm["build"]) * us),
            "solve_median_us": float(np.median(sm["solve"]) * us),
            "solve_p99_us": float(np.percentile(sm["solve"], 99) * us),
            "call_median_us": float(np.median(sm["call"]) * us),
            "call_cpu_p99_us": float(np.percentile(sm["cpu"], 99) * us),
            "call_max_us": float(np.max(sm["call"]) * us),
            "call_cpu_max_us": float(np.max(sm["cpu"]) * us),
            "bare_daqp_median_us": self.bare_us,
            "ratio_to_bare": (float(np.median(sm["step"]) * us) / self.bare_us
                              if self.bare_us else None),
            "iterations_mean": float(np.mean(sm["iters"])),
            "horizon_mean": float(np.mean(sm["horizon"])),
            "reset_ms": float(np.median(sm["reset"]) * 1e3),
            "statuses": self.statuses,
        }


def _native_peer(params: Any, traj: Any, repeats: int) -> dict[str, Any]:
    """The same loop with the exported C step (body model, DMPC, float32, host gcc)
    through ctypes: the C call's own time and the whole call's, or why it could not run."""
    import tempfile
    from pathlib import Path

    from triswerve.control.config import TrackerConfig
    from triswerve.export.generator import ExportSpec
    from triswerve.export.native import BuildError, CTracker

    with tempfile.TemporaryDirectory(prefix="triswerve-bench-c-") as tmp:
        try:
            tracker = CTracker(ExportSpec(params, TrackerConfig(), "dmpc"), Path(tmp) / "c")
        except BuildError as e:
            return {"available": False, "reason": str(e)}
        c_step: list[float] = []
        calls: list[float] = []
        statuses: dict[str, int] = {}

        def record(call_s: float, cpu_s: float, info: SolveInfo) -> None:
            c_step.append(tracker.last_step_s)
            calls.append(call_s)
            statuses[info.status] = statuses.get(info.status, 0) + 1

        for rep in range(repeats):
            _closed_loop(tracker, traj, 7 + rep, record)
    us = 1e6
    c = np.asarray(c_step)
    return {"available": True, "model": "body", "controller": "dmpc", "precision": "float32",
            "c_step_median_us": float(np.median(c) * us),
            "c_step_p99_us": float(np.percentile(c, 99) * us),
            "c_step_max_us": float(np.max(c) * us),
            "call_median_us": float(np.median(calls) * us), "statuses": statuses}


def run_benchmark(*, quick: bool, progress: ProgressFn) -> JsonObject:
    """Time every configuration; returns a JSON-ready dict (see the module docstring)."""
    import daqp  # noqa: F401 - its presence is part of the environment record
    import piqp

    from triswerve.reference import load_trajectory
    from triswerve.robot.params import RobotParams

    params = RobotParams.paper()
    traj = load_trajectory(TRAJECTORY, params, dt=DEFAULT_DT)
    configs = _configs(quick)
    repeats = 1 if quick else 3
    cases = [_Case(params, *c) for c in configs]
    _Case(params, "body", "mpc", 10, 5).run(traj, 0)  # warm-up: imports, allocations
    # Round-robin over the repeats, so that a burst of load from other processes on a
    # shared machine spreads over all configurations instead of spoiling one.
    total, done = repeats * len(cases), 0
    for rep in range(repeats):
        for case in cases:
            progress(done, total, f"{case.model} {case.controller} Np={case.np or 'dmpc'} "
                                  f"Nc={case.nc or 'dmpc'}")
            case.run(traj, seed=7 + rep)
            done += 1
    for case in cases:
        progress(total, total, f"bare DAQP on the recorded QPs: {case.model} "
                               f"{case.controller} Np={case.np or 'dmpc'}")
        case.record_and_time_bare(traj, seed=7)
    progress(total, total, "the exported C step (native build)")
    native = _native_peer(params, traj, repeats)
    progress(total, total, "done")
    rows = [c.row() for c in cases]
    return {
        "benchmark": "control",
        "quick": quick,
        "trajectory": TRAJECTORY,
        "trajectory_steps": len(traj) - 1,
        "repeats": repeats,
        "load_average": list(os.getloadavg()),
        "loop": "kinematic (se2_exp_step), 20 ms twist lag, pose noise 0.5 mm / 1 mrad, "
                "start offset 2 cm / 3 deg",
        "solver": "daqp (dual warm start)",
        "kernels": _kernels(),
        "targets_body_us": {"median_nc_le_5": 50, "median_np_nc_15": 80, "p99": 300},
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "numpy": np.__version__, "piqp": piqp.__version__,
                    "processor": platform.processor() or platform.machine()},
        "rows": rows,
        "native_c": native,
    }


def _kernels() -> str:
    """Which form of the step's loop kernels ran (triswerve.control.jit)."""
    from triswerve.control import jit

    if not jit.enabled():
        return "numpy (numba not installed or TRISWERVE_JIT=0; pip install 'triswerve[fast]')"
    import numba

    return f"compiled (numba {numba.__version__})"


def _num(v: Any, fmt: str) -> str:
    return "n/a" if v is None else format(v, fmt)


def format_table(result: JsonObject) -> str:
    """A fixed-width table of the rows (microseconds)."""
    doc: Any = result  # the JSON run_benchmark built, read by the keys it wrote
    head = (f"{'model':<7}{'ctrl':<6}{'Np':>5}{'Nc':>5} | {'step med':>9}{'p99':>8}"
            f"{'max':>8} | {'build':>7}{'solve':>7}{'s.p99':>7} | {'call':>7}{'cpu.p99':>8}"
            f"{'max':>8} | {'bare':>6}{'ratio':>6}{'iters':>6}{'Np avg':>7}")
    load = ", ".join(f"{v:.2f}" for v in doc.get("load_average", []))
    lines = [f"control step time [us] on '{doc['trajectory']}' "
             f"({doc['trajectory_steps']} steps x {doc['repeats']}; {doc['loop']})",
             f"machine: {doc['machine']['cpus']} CPUs, load average {load} at the end; "
             f"kernels: {doc.get('kernels', 'numpy')}",
             head, "-" * len(head)]
    for r in doc["rows"]:
        lines.append(
            f"{r['model']:<7}{r['controller']:<6}{r['np']!s:>5}{r['nc']!s:>5} | "
            f"{r['step_median_us']:>9.1f}{r['step_p99_us']:>8.1f}{r['step_max_us']:>8.0f} | "
            f"{r['build_median_us']:>7.1f}{r['solve_median_us']:>7.1f}{r['solve_p99_us']:>7.1f} | "
            f"{r['call_median_us']:>7.1f}{r['call_cpu_p99_us']:>8.1f}"
            f"{r['call_max_us']:>8.0f} | {_num(r['bare_daqp_median_us'], '.1f'):>6}"
            f"{_num(r['ratio_to_bare'], '.1f'):>6}"
            f"{r['iterations_mean']:>6.2f}{r['horizon_mean']:>7.2f}"
        )
    t = doc["targets_body_us"]
    lines.append(f"targets (body): median <= {t['median_nc_le_5']} us at Nc <= 5, "
                 f"<= {t['median_np_nc_15']} us at Np = Nc = 15, p99 <= {t['p99']} us; "
                 "step = build + solve (body cost prebuilt ahead, module cost condensed "
                 "each step); bare = DAQP alone on the same QPs, ratio = step / bare")
    nat = doc.get("native_c")
    if nat and nat.get("available"):
        lines.append(f"exported C step (body dmpc, float32, host build, through ctypes): "
                     f"tsw_step median {nat['c_step_median_us']:.1f} us, p99 "
                     f"{nat['c_step_p99_us']:.1f}, max {nat['c_step_max_us']:.0f}; whole "
                     f"Python call {nat['call_median_us']:.1f} us")
    elif nat:
        lines.append(f"exported C step: not measured ({nat.get('reason')})")
    return "\n".join(lines)
