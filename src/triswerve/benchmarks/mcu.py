"""The exported C step on an emulated Cortex-M4F: ``triswerve benchmark mcu``.

For each horizon setting the library is exported, a closed-loop run of its native
build on the actuated plant is recorded (built-in ``figure-eight``, 5 cm / 5 cm / 0.1 rad
start offset), and the recording is replayed bare metal in QEMU's ``netduinoplus2``
(STM32F405, Cortex-M4F) with ``-icount shift=0`` (see :mod:`triswerve.export.mcu`).
Instruction counts are exact and deterministic (the emulator's virtual clock), so one
run per setting suffices.  Reported per setting: instructions per step (median, p99,
worst, and the worst after the first, cold, step), the phases' medians and worsts
(condensing, limit rows, DAQP, module logic), the share of a 10 ms period at 180 MHz
for 1 and 2 cycles per instruction, flash and RAM, and the largest difference between
the MCU's and the native build's commands.  The settings: DMPC with Np_max 10, 15, 20
and Nc 5, 10 (Nc = min(Nc, Np)), and the fixed-horizon MPC at Np = 15, Nc = 5 (what
the horizon policy saves), and the default setting without ``tsw_warm_up`` (its first
period solved cold, as the Python tracker's is).

Targets (the task): worst step at Np_max = 15, Nc = 5 <= 450k instructions, RAM <= 64 KB,
flash <= 128 KB.
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from triswerve.io import ProgressFn
from triswerve.types import JsonObject

TRAJECTORY = "figure-eight"
CLOCK_HZ = 180e6
PERIOD_S = 0.01
SETTINGS: tuple[tuple[str, int, int, bool], ...] = (
    ("dmpc", 10, 5, True), ("dmpc", 15, 5, True), ("dmpc", 20, 5, True),
    ("dmpc", 10, 10, True), ("dmpc", 15, 10, True), ("dmpc", 20, 10, True),
    ("mpc", 15, 5, True), ("dmpc", 15, 5, False))
"""(controller, Np_max (the fixed Np for mpc), Nc, warm-up at reset)."""
TARGETS = {"worst_instructions_np15_nc5": 450_000, "ram_bytes": 64 * 1024,
           "flash_bytes": 128 * 1024}


def _config(controller: str, np_max: int, nc: int):
    from triswerve.control.config import DmpcConfig, TrackerConfig

    base = TrackerConfig()
    if controller == "dmpc":
        return dataclasses.replace(base, dmpc=dataclasses.replace(
            DmpcConfig(), np_max=np_max, control_horizon=nc))
    return dataclasses.replace(base, prediction_horizon=np_max, control_horizon=nc)


def _stats(v: list[int]) -> dict[str, float]:
    a = np.asarray(v, dtype=float)
    return {"median": float(np.median(a)), "p99": float(np.quantile(a, 0.99)),
            "max": float(a.max())}


def run_benchmark(*, quick: bool = False, progress: ProgressFn | None = None
                  ) -> JsonObject:
    """Measure every setting (``quick``: the default setting on 150 steps)."""
    from triswerve.export.generator import ExportSpec
    from triswerve.export.mcu import emulate
    from triswerve.reference.builtin import builtin_trajectory
    from triswerve.robot.params import load_robot

    params = load_robot("paper")
    traj = builtin_trajectory(TRAJECTORY, params)
    settings = (("dmpc", 15, 5, True),) if quick else SETTINGS
    steps = 150 if quick else None
    rows: list[JsonObject] = []
    with tempfile.TemporaryDirectory(prefix="tsw-bench-mcu-") as tmp:
        for i, (ctrl, np_max, nc, warm) in enumerate(settings):
            if progress is not None:
                progress(i, len(settings), "settings")
            spec = ExportSpec(params, _config(ctrl, np_max, nc), controller=ctrl)
            res = emulate(spec, traj, Path(tmp) / f"{ctrl}{np_max}_{nc}_{int(warm)}",
                          steps=steps, warm_up=warm)
            ins = res.run.instructions
            worst = max(ins)
            rows.append({
                "controller": ctrl, "np_max": np_max, "nc": nc, "warm_up": warm,
                "steps": len(ins),
                "instructions": _stats(ins),
                "instructions_max_after_first": float(max(ins[1:])) if len(ins) > 1
                else float(worst),
                "phases": {k: _stats(v) for k, v in res.run.phases.items()},
                "iterations": _stats(res.run.iterations),
                "horizon_mean": float(np.mean(res.run.horizons)),
                "period_share_cpi1": {"median": float(np.median(ins)) / (CLOCK_HZ * PERIOD_S),
                                      "max": worst / (CLOCK_HZ * PERIOD_S)},
                "period_share_cpi2": {"median": 2 * float(np.median(ins))
                                      / (CLOCK_HZ * PERIOD_S),
                                      "max": 2 * worst / (CLOCK_HZ * PERIOD_S)},
                "flash_bytes": res.size.flash, "ram_bytes": res.size.ram,
                "ram_static_bytes": res.size.ram_static, "stack_bytes": res.size.stack,
                "workspace_bytes": res.size.workspace, "arena_bytes": res.size.arena,
                "arena_peak_bytes": res.run.arena_peak,
                "max_speed_diff_mps": res.max_speed_diff,
                "max_angle_diff_rad": res.max_angle_diff,
                "statuses": sorted({int(s) for s in res.run.status}),
            })
    if progress is not None:
        progress(len(settings), len(settings), "settings")
    return {"benchmark": "mcu", "trajectory": TRAJECTORY, "plant": "actuated",
            "emulator": "qemu-system-arm -M netduinoplus2 -icount shift=0",
            "cpu": "Cortex-M4F (-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard, -O3)",
            "clock_hz": CLOCK_HZ, "period_s": PERIOD_S, "quick": quick, "targets": TARGETS,
            "rows": rows}


def format_table(result: JsonObject) -> str:
    """A fixed-width table: thousands of instructions per step, period shares, bytes."""
    doc: Any = result  # the JSON run_benchmark built, read by the keys it wrote
    head = (f"{'ctrl':<5}{'Np':>4}{'Nc':>4}{'warm':>5}{'steps':>6} | {'med':>6}{'p99':>6}{'max':>6}"
            f"{'max>0':>6} | {'cond':>5}{'rows':>5}{'qp':>6}{'qpmax':>6}{'mod':>4} |"
            f" {'cpi1':>6}{'cpi2':>6}{'cpi2mx':>7} | {'flash':>6}{'RAM':>6} | {'dv':>7}")
    lines = [f"tracker step on an emulated Cortex-M4F ('{doc['trajectory']}', "
             f"{doc['plant']} plant; {doc['emulator']}); instructions in thousands, "
             f"shares of a {doc['period_s'] * 1e3:.0f} ms period at "
             f"{doc['clock_hz'] / 1e6:.0f} MHz (median at CPI 1 and 2, worst at CPI 2), "
             "KB", head, "-" * len(head)]
    for r in doc["rows"]:
        ins, ph = r["instructions"], r["phases"]
        np_txt = f"{r['np_max']}" if r["controller"] == "mpc" else f"<={r['np_max']}"
        lines.append(
            f"{r['controller']:<5}{np_txt:>4}{r['nc']:>4}{'yes' if r['warm_up'] else 'no':>5}"
            f"{r['steps']:>6} | "
            f"{ins['median'] / 1e3:>6.0f}{ins['p99'] / 1e3:>6.0f}{ins['max'] / 1e3:>6.0f}"
            f"{r['instructions_max_after_first'] / 1e3:>6.0f} | "
            f"{ph['condensing']['median'] / 1e3:>5.0f}{ph['rows']['median'] / 1e3:>5.0f}"
            f"{ph['solve']['median'] / 1e3:>6.0f}{ph['solve']['max'] / 1e3:>6.0f}"
            f"{ph['modules']['median'] / 1e3:>4.0f} | "
            f"{100 * r['period_share_cpi1']['median']:>5.1f}%"
            f"{100 * r['period_share_cpi2']['median']:>5.1f}%"
            f"{100 * r['period_share_cpi2']['max']:>6.1f}% | "
            f"{r['flash_bytes'] / 1024:>6.1f}{r['ram_bytes'] / 1024:>6.1f} | "
            f"{r['max_speed_diff_mps']:>7.1e}")
    t = doc["targets"]
    lines.append(f"targets: worst step at Np_max = 15, Nc = 5 <= "
                 f"{t['worst_instructions_np15_nc5'] / 1e3:.0f}k instructions, RAM <= "
                 f"{t['ram_bytes'] // 1024} KB, flash <= {t['flash_bytes'] // 1024} KB; "
                 "max>0 = worst after the first step; warm = tsw_warm_up at reset (the first "
                 "period starts warm); dv = largest |MCU - native| wheel speed [m/s]")
    return "\n".join(lines)
