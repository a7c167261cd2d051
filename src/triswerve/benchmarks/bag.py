"""``triswerve benchmark bag``: ``triswerve evaluate`` on a 10-minute 100 Hz Odometry bag.

Builds a rosbag2 (MCAP) with 60,000 ``nav_msgs/Odometry`` messages of a robot following
a 10-minute meander at about 0.5 m/s (the reference's poses plus a few mm of seeded
noise), the same poses as a CSV log, and the reference as a trajectory CSV; then runs
``triswerve evaluate`` on the bag and on the CSV as separate processes, interleaved, and
reports each one's wall and CPU time (min and max over the repeats) and peak resident memory
(the child's own ``VmHWM``, printed by it; Linux).  It also checks that the two summaries
agree (largest metric difference).  Target (issue 12): the bag in under 10 s and under 500 MB.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from triswerve.io import ProgressFn, no_progress, write_csv
from triswerve.reference import trajectory_from_path, write_trajectory_csv
from triswerve.robot.params import load_robot
from triswerve.types import JsonObject

DURATION_S = 600.0
RATE_HZ = 100
METRICS = ("lateral_error_max_m", "lateral_error_rmse_m", "heading_error_max_deg",
           "heading_error_rmse_deg", "along_track_error_max_m", "along_track_error_rmse_m")


def _inputs(folder: Path, duration_s: float) -> tuple[Path, Path, Path, int]:
    """Write the bag, the CSV log and the reference; return their paths and the count."""
    from triswerve.ros.write import _Messages  # the run bag's message builders

    params = load_robot("paper")
    length = 0.5 * duration_s
    x = np.linspace(0.0, length, int(length / 0.05) + 1)
    xy = np.column_stack([x, 0.5 * np.sin(x / 3.0)])
    ref = trajectory_from_path(params, xy, speed=0.5, dt=1.0 / RATE_HZ, name="meander")
    n = min(len(ref), int(duration_s * RATE_HZ))
    rng = np.random.default_rng(0)
    poses = ref.states[:n] + rng.normal(0.0, [0.003, 0.003, 0.005], (n, 3))
    t = np.arange(n) / RATE_HZ
    write_trajectory_csv(folder / "reference.csv", ref)
    write_csv(folder / "log.csv", ("t", "x", "y", "theta"), np.column_stack([t, poses]),
              fmt="%.17g")
    from rosbags.rosbag2 import StoragePlugin, Writer

    from triswerve.geometry import quaternion_from_yaw

    m = _Messages()
    q = quaternion_from_yaw(poses[:, 2])
    zero = np.zeros(3)
    epoch = 1_734_000_000 * 10**9
    with Writer(folder / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=m.store)
        for k in range(n):
            ns = epoch + k * (10**9 // RATE_HZ)
            w.write(conn, ns, m.store.serialize_cdr(m.odometry(ns, "odom", poses[k], q[k], zero),
                                                    "nav_msgs/msg/Odometry"))
    return folder / "bag", folder / "log.csv", folder / "reference.csv", n


def _run_child(args: list[str]) -> tuple[float, float, float]:
    """Wall time [s], CPU time [s] and peak RSS [MB] of ``triswerve ARGS`` in a new
    process (CPU time: less disturbed by other load on a shared machine)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    # VmHWM is the peak RSS of this process image (ru_maxrss would include the parent's
    # memory at the fork, which exec does not reset).
    code = ("import sys; from triswerve.cli import main; rc = main(sys.argv[1:]); "
            "print([ln.split()[1] for ln in open('/proc/self/status') "
            "if ln.startswith('VmHWM')][0], file=sys.stderr); sys.exit(rc)")
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        raise RuntimeError(f"evaluate failed: {proc.stderr.strip()}")
    rss_kb = float(proc.stderr.strip().splitlines()[-1])  # Linux: kilobytes
    return wall, cpu, rss_kb / 1024.0


def run_benchmark(*, quick: bool = False, progress: ProgressFn = no_progress) -> JsonObject:
    """Time evaluate on the bag and on the CSV (interleaved); see the module docstring."""
    duration = 60.0 if quick else DURATION_S
    repeats = 1 if quick else 3
    with tempfile.TemporaryDirectory(prefix="triswerve-bench-bag-") as tmp:
        folder = Path(tmp)
        t0 = time.perf_counter()
        bag, csv_log, ref, n = _inputs(folder, duration)
        build_s = time.perf_counter() - t0
        runs: dict[str, list[tuple[float, float, float]]] = {"bag": [], "csv": []}
        summaries: dict[str, dict[str, Any]] = {}
        total, done = 2 * repeats, 0
        for _ in range(repeats):
            for kind, log_args in (("bag", ["--log", str(bag), "--topic", "/odom"]),
                                   ("csv", ["--log", str(csv_log)])):
                out = folder / f"out-{kind}"
                runs[kind].append(_run_child(["evaluate", *log_args, "--reference", str(ref),
                                              "--out", str(out)]))
                summaries[kind] = json.loads((out / "summary.json").read_text())
                done += 1
                progress(done, total, "evaluate runs")
    diff = max(abs(summaries["bag"][k] - summaries["csv"][k]) for k in METRICS)
    rows = []
    for kind, vals in runs.items():
        walls = [w for w, _, _ in vals]
        cpus = [c for _, c, _ in vals]
        rows.append({"log": kind, "messages": n, "wall_min_s": min(walls),
                     "wall_max_s": max(walls), "cpu_min_s": min(cpus), "cpu_max_s": max(cpus),
                     "peak_rss_mb": max(r for _, _, r in vals), "repeats": len(vals)})
    return {"rows": rows, "samples": n, "duration_s": n / RATE_HZ, "build_s": build_s,
            "max_metric_difference": diff,
            "python": sys.version.split()[0],
            "targets": {"bag evaluate": "< 10 s and < 500 MB (60,000 messages)"}}


def format_table(result: JsonObject) -> str:
    """The benchmark result as a fixed-width text table."""
    doc: Any = result  # the JSON run_benchmark built, read by the keys it wrote
    head = (f"{'log':<5} {'messages':>9} {'wall min [s]':>13} {'wall max [s]':>13} "
            f"{'CPU min [s]':>12} {'CPU max [s]':>12} {'peak RSS [MB]':>14}")
    lines = [head, "-" * len(head)]
    for r in doc["rows"]:
        lines.append(f"{r['log']:<5} {r['messages']:>9} {r['wall_min_s']:>13.2f} "
                     f"{r['wall_max_s']:>13.2f} {r['cpu_min_s']:>12.2f} {r['cpu_max_s']:>12.2f} "
                     f"{r['peak_rss_mb']:>14.0f}")
    lines.append(f"bag vs CSV: largest metric difference {doc['max_metric_difference']:.3g}"
                 f" ({doc['samples']} samples, {doc['duration_s']:.0f} s)")
    lines.append("targets: " + "; ".join(f"{k} {v}" for k, v in doc["targets"].items()))
    return "\n".join(lines)
