"""A campaign's files: ``stress.csv``, ``stress.json``, ``stress.png``, the cases and the
failures (see docs/stress.md for every column).

Layout of the output folder::

    stress.csv               one row per case
    stress.json              settings, totals per check, per plant / model / controller /
                             heading / combination, and every failure with its reasons
    stress.png               worst limit ratio and lateral max per case, pass / fail
    cases/<index>/           case.csv (t,x,y,theta) and command.txt, for every case
    failures/<index>/        the same plus summary.json (``track``'s) and checks.json,
                             for every failing case (and run.mcap with ``--mcap``:
                             :func:`write_case_bags`)

Every file is written atomically; failure folders of an earlier campaign in the same
place are removed first, so ``failures/`` lists exactly this campaign's failures.
"""

from __future__ import annotations

import csv
import math
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from triswerve.io import ProgressFn, atomic_open, no_progress, save_figure, write_json
from triswerve.robot.params import RobotParams
from triswerve.stress.campaign import CampaignResult, CaseOutcome
from triswerve.stress.cases import CASE_FILE
from triswerve.stress.checks import CHECKS, LIMIT_CHECKS
from triswerve.types import JsonObject
from triswerve.validation import is_real

INCREMENT_CHECKS = ("body_accel", "yaw_accel")
"""Limit checks that are the tracker's increment bounds, reported apart in the totals."""
_RATIO_CHECKS = (*LIMIT_CHECKS, "divergence", "convergence", "step_time")

CSV_COLUMNS = (
    "index", "seed", "run_seed", "plant", "model", "controller", "heading", "speed_cap_mps",
    "offset_x_m", "offset_y_m", "offset_theta_rad", "offset_m", "faults", "duration_s",
    "steps", "attempts", "reference_usage_max", "passed", "failures", "lateral_max_m",
    "deviation_max_m", "final_position_error_m", "final_heading_error_rad",
    "tail_lateral_max_m", "body_increment_ratio",
    *(c for name in CHECKS for c in ((name, f"{name}_worst") if name in _RATIO_CHECKS
                                     else (name,))),
    "step_max_us", "slow_steps", "slow_steps_confirmed", "tracker_lateral_max_m",
    "tracker_healthy", "error",
)
"""Columns of ``stress.csv`` (docs/stress.md)."""


def _num(v: float | None, fmt: str = ".6g") -> str:
    return "" if v is None or not math.isfinite(v) else format(v, fmt)


def case_row(o: CaseOutcome) -> dict[str, str]:
    """The ``stress.csv`` row of one case."""
    row = dict.fromkeys(CSV_COLUMNS, "")
    row["index"] = str(o.index)
    row["passed"] = "1" if o.passed else "0"
    row["failures"] = ";".join(o.kinds) if not o.passed else ""
    row["error"] = o.error or ""
    c = o.case
    if c is not None:
        dx, dy, dth = c.initial_offset
        allowed = max(c.usage.values()) if c.usage else math.nan
        row.update(seed=str(c.seed), run_seed=str(c.run_seed), plant=c.plant, model=c.model,
                   controller=c.controller, heading=c.heading,
                   speed_cap_mps=_num(c.speed_cap_mps), offset_x_m=_num(dx),
                   offset_y_m=_num(dy), offset_theta_rad=_num(dth), offset_m=_num(c.offset_m),
                   faults=" ".join(c.faults), duration_s=_num(c.reference.duration),
                   steps=str(len(c.reference)), attempts=str(c.attempts),
                   reference_usage_max=_num(allowed))
    v = o.verdict
    if v is not None:
        row.update(lateral_max_m=_num(v.lateral_max_m), deviation_max_m=_num(v.deviation_max_m),
                   final_position_error_m=_num(v.final_position_error_m),
                   final_heading_error_rad=_num(v.final_heading_error_rad),
                   tail_lateral_max_m=_num(v.tail_lateral_max_m),
                   body_increment_ratio=_num(v.body_increment_ratio),
                   step_max_us=_num(v.step_max_us, ".0f"), slow_steps=str(v.slow_steps),
                   slow_steps_confirmed=str(v.slow_steps_confirmed))
        for r in v.checks:
            row[r.name] = r.status
            if r.name in _RATIO_CHECKS:
                row[f"{r.name}_worst"] = _num(r.worst)
    if o.summary is not None:
        lateral = o.summary.get("lateral_error_max_m")
        row["tracker_lateral_max_m"] = _num(float(lateral) if is_real(lateral) else None)
        row["tracker_healthy"] = "1" if o.summary.get("healthy") else "0"
    return row


def write_csv_table(result: CampaignResult, path: Path) -> None:
    """``stress.csv``."""
    with atomic_open(path, newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for o in result.outcomes:
            w.writerow(case_row(o))


def campaign_json(result: CampaignResult) -> JsonObject:
    """The content of ``stress.json``."""
    totals = result.totals()
    del totals["checks"]
    checks = result.check_totals()  # the same numbers, typed per check
    return {
        "settings": result.settings.as_dict(),
        "executor": result.executor,
        "wall_s": result.wall_s,
        **{k: totals.pop(k) for k in ("cases", "passed", "failed", "failure_kinds")},
        "limit_checks": {k: checks[k] for k in LIMIT_CHECKS if k not in INCREMENT_CHECKS},
        "increment_checks": {k: checks[k] for k in INCREMENT_CHECKS},
        "run_checks": {k: v for k, v in checks.items() if k not in LIMIT_CHECKS},
        **totals,
    }


def _write_case(o: CaseOutcome, folder: Path) -> None:
    c = o.case
    if c is None:
        return
    c.write_csv(folder / CASE_FILE)
    with atomic_open(folder / "command.txt") as f:
        f.write(f"# stress case {c.index} (seed {c.seed}); run in this folder:\n")
        f.write(c.command() + "\n")


def write_report(result: CampaignResult, out: str | Path) -> list[Path]:
    """Write every file of the campaign into ``out`` (see the module docstring).

    Returns the paths of the table, the JSON and the figure.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _remove_old_failures(out / "failures")
    for o in result.outcomes:
        _write_case(o, out / "cases" / str(o.index))
    for o in result.failures:
        folder = out / "failures" / str(o.index)
        _write_case(o, folder)
        if o.summary is not None:
            write_json(folder / "summary.json", o.summary)
        write_json(folder / "checks.json", {
            "index": o.index, "kinds": list(o.kinds), "reasons": list(o.reasons),
            "verdict": o.verdict.as_dict() if o.verdict is not None else None,
            "error": o.error})
    files = [out / "stress.csv", out / "stress.json", out / "stress.png"]
    write_csv_table(result, files[0])
    write_json(files[1], campaign_json(result))
    plot_campaign(result, files[2])
    return files


def _remove_old_failures(folder: Path) -> None:
    """Remove failure folders an earlier campaign wrote here (only ours: numbered, with
    a command.txt)."""
    if not folder.is_dir():
        return
    for sub in folder.iterdir():
        if sub.is_dir() and sub.name.isdigit() and (sub / "command.txt").is_file():
            shutil.rmtree(sub)


def _colour(o: CaseOutcome) -> str:
    if o.passed:
        excused = o.verdict is not None and any(c.status == "excused" for c in o.verdict.checks)
        return "tab:orange" if excused else "tab:green"
    return "black" if o.verdict is None else "tab:red"


def _for_log_axis(values: list[float], floor: float) -> list[float]:
    """Values for a log axis: below ``floor`` drawn at it, non-finite ones (a raised
    case) at the top."""
    finite = [v for v in values if math.isfinite(v)]
    top = max([*finite, floor]) * 2
    return [max(v, floor) if math.isfinite(v) else top for v in values]


def plot_campaign(result: CampaignResult, path: str | Path) -> Path:
    """``stress.png``: worst command / limit (top) and lateral error (bottom) per case.

    Top: circles the hard limits (speeds, wheel acceleration, steering rate), triangles
    the increment bounds (body and yaw acceleration).  Bottom: circles the lateral max
    (start offset included), crosses its max in the run's last 20 %.  Colour: green
    passed, red failed, orange passed with a fault-excused failure, black raised (drawn
    at the top of the axis).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_l) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True,
                                     layout="constrained")
    idx = [o.index for o in result.outcomes]
    colours = [_colour(o) for o in result.outcomes]

    def per_case(fn: Any) -> list[float]:
        return [fn(o.verdict) if o.verdict is not None else math.nan for o in result.outcomes]

    hard = [n for n in LIMIT_CHECKS if n not in INCREMENT_CHECKS]
    # Floors: 1 % of a limit; 1 um of lateral error (a perfect run's is ~1e-13 mm).
    series = (
        (ax_r, per_case(lambda v: max(v.check(n).worst for n in hard)), "o", 1e-2),
        (ax_r, per_case(lambda v: max(v.check(n).worst for n in INCREMENT_CHECKS)), "^", 1e-2),
        (ax_l, per_case(lambda v: 1e3 * v.lateral_max_m), "o", 1e-3),
        (ax_l, per_case(lambda v: 1e3 * v.tail_lateral_max_m), "x", 1e-3),
    )
    for ax, values, marker, floor in series:
        ax.scatter(idx, _for_log_axis(values, floor), c=colours, marker=marker, s=22,
                   zorder=3)
    ax_r.axhline(1.0, color="tab:red", lw=1, ls="--")
    ax_r.set_ylabel("worst command / limit [-]")
    ax_l.set_ylabel("lateral error [mm]")
    ax_l.set_xlabel("case index")
    for ax in (ax_r, ax_l):
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    handles = [plt.Line2D([], [], ls="", marker=m, color="0.3", label=lab) for m, lab in (
        ("o", "hard limits / lateral max"), ("^", "increment bounds"),
        ("x", "lateral max, last 20 % (floor 1 um)"))]
    handles += [plt.Line2D([], [], ls="", marker="s", color=c, label=lab) for c, lab in (
        ("tab:green", "passed"), ("tab:red", "failed"), ("tab:orange", "fault excused"),
        ("black", "raised"))]
    s = result.settings
    fig.suptitle(f"stress: {len(result.failures)} of {len(result.outcomes)} cases failed "
                 f"(seed {s.seed}; {', '.join(s.plants)}; {', '.join(s.models)}; "
                 f"{', '.join(s.controllers)}{'; faults' if s.faults else ''})")
    fig.legend(handles=handles, loc="outside lower center", ncol=7, fontsize=8)
    save_figure(fig, path, dpi=110)
    return Path(path)


def format_table(result: CampaignResult) -> str:
    """A plain-text table of the totals per check and per combination (for the CLI)."""
    checks = result.check_totals()
    lines = [f"{'check':<14}{'fail':>6}{'excused':>9}{'pass':>6}{'worst':>10}"]
    for name in (*CHECKS, "error"):
        c = checks[name]
        worst = "" if c["worst"] is None else f"{c['worst']:.3g}"
        tag = "  (increment bound)" if name in INCREMENT_CHECKS else ""
        lines.append(f"{name:<14}{c['fail']:>6}{c['excused']:>9}{c['pass']:>6}{worst:>10}{tag}")
    lines.append("")
    lines.append(f"{'plant/model/controller':<30}{'cases':>6}{'failed':>8}  kinds")
    for key, g in result.by(lambda c: f"{c.plant}/{c.model}/{c.controller}").items():
        counts = g["kinds"]
        assert isinstance(counts, Mapping)  # _group's count per failure kind
        kinds = ", ".join(f"{k} {n}" for k, n in counts.items())
        lines.append(f"{key:<30}{g['cases']:>6}{g['failed']:>8}  {kinds}")
    return "\n".join(lines)


def write_case_bags(outcomes: tuple[CaseOutcome, ...] | list[CaseOutcome], out: str | Path,
                    params: RobotParams, progress: ProgressFn = no_progress) -> list[Path]:
    """Re-run each case (deterministic: the case's own seed) and write its run as
    ``failures/<index>/run.mcap`` (:func:`triswerve.ros.write_run_mcap`, the ``[ros]``
    extra); the campaign keeps no logs, its workers may be on other machines.

    Cases that raised (no case, or no summary) are skipped: there is no run to write.
    """
    from triswerve.ros import write_run_mcap
    from triswerve.stress.campaign import track_case

    todo = [o for o in outcomes if o.case is not None and o.summary is not None]
    files = []
    for done, o in enumerate(todo, start=1):
        assert o.case is not None
        result = track_case(o.case, params)
        path = Path(out) / "failures" / str(o.index) / "run.mcap"
        write_run_mcap(path, result.log, o.case.reference, params)
        files.append(path)
        progress(done, len(todo), "failure bags")
    return files
