"""``REPORT.md`` of a reproduction: the tables, the figures (relative links), and what
agrees with the paper and what does not — every comparison sentence is computed from
the numbers of this run, so the report cannot claim what the run did not show.
"""

from __future__ import annotations

import datetime as _dt
import itertools
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from triswerve.experiments import table2 as t2mod
from triswerve.io import atomic_open

if TYPE_CHECKING:
    from triswerve.experiments.reproduce import ReproductionResult
    from triswerve.experiments.table2 import Table2Row
    from triswerve.experiments.tradeoff import TradeoffRow


def _f(v: float, spec: str, unit: str = "") -> str:
    return "–" if not math.isfinite(v) else format(v, spec) + unit


def _pct(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{v:+.1f} %"


def _row(rows: list[Table2Row], exp: str, sem: str, method: str) -> Table2Row | None:
    for r in rows:
        if r.source == "ours" and r.experiment == exp and r.increments == sem \
                and r.method == method:
            return r
    return None


def _table1_md(res: ReproductionResult) -> str:
    cfg = res.settings
    extra = [f"Np* < {1e3 * t:g} mm" for t in cfg.extra_thresholds_m]
    head = ["κ [1/m]", "paper Np*", f"ours Np* (< {1e3 * cfg.threshold_m:g} mm)",
            "lat. max at our Np* [mm]", f"lat. max at Np={min(cfg.table1_horizons)} [mm]",
            f"lat. max at Np={max(cfg.table1_horizons)} [mm]", *extra]
    top = max(cfg.table1_horizons)

    def np_cell(v: float) -> str:
        return f"{v:g}" if math.isfinite(v) else f"> {top}"

    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in res.table1:
        cells = [f"{r.kappa_per_m:g}", _f(r.np_star_paper, "g"), np_cell(r.np_star),
                 _f(1e3 * r.lateral_max_at_np_star_m, ".2f"),
                 _f(1e3 * r.lateral_max_at_np_min_m, ".2f"),
                 _f(1e3 * r.lateral_max_at_np_max_m, ".2f"),
                 *(np_cell(v) for v in r.np_star_extra)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _fits_md(fits: dict[str, Any]) -> str:
    lines = ["| samples | method | b0 | b1 | residual RMS [steps] | iterations | converged |",
             "|---|---|---|---|---|---|---|"]
    for which in ("paper", "ours"):
        d = fits[which]
        for method in ("gradient_descent", "least_squares"):
            f = d.get(method)
            if not f:
                lines.append(f"| {d['source']} | {method} | – | – | – | – | "
                             f"{d.get('error', 'not fitted')} |")
                continue
            lines.append(f"| {d['source']} | {method} | {f['b0']:.4f} | {f['b1']:.4f} | "
                         f"{f['residual_rms']:.3f} | {f['iterations']} | {f['converged']} |")
    return "\n".join(lines) + "\n"


def _tuned_md(rows: list[TradeoffRow]) -> str:
    lines = ["| increments | controller | tuned R factor | lat. RMSE [mm] | lat. max [mm] | "
             "head. RMSE [deg] | mean Np | mean compute [µs] |",
             "|---|---|---|---|---|---|---|---|"]
    for r in sorted((r for r in rows if r.tuned), key=lambda r: (r.increments != "total",
                                                                 r.kind, r.compute_mean_us)):
        lines.append(f"| {r.increments} | {r.controller} | {r.r_scale:g} | "
                     f"{1e3 * r.lateral_rmse_m:.2f} | {1e3 * r.lateral_max_m:.2f} | "
                     f"{r.heading_rmse_deg:.3f} | {r.horizon_mean:.1f} | "
                     f"{r.compute_mean_us:.0f} |")
    return "\n".join(lines) + "\n"


COMPUTE_TOLERANCE = 0.10
"""Compute times within this fraction count as equal (timing noise on a shared machine)."""


def _dominating(rows: list[TradeoffRow], sem: str, name: str) -> list[TradeoffRow]:
    """Tuned fixed-horizon controllers at least as accurate as ``name`` and no more than
    :data:`COMPUTE_TOLERANCE` slower."""
    tuned = [r for r in rows if r.tuned and r.increments == sem]
    me = next((r for r in tuned if r.controller == name), None)
    if me is None:
        return []
    return [r for r in tuned if r.kind == "mpc" and r.lateral_rmse_m <= me.lateral_rmse_m
            and r.compute_mean_us <= me.compute_mean_us * (1.0 + COMPUTE_TOLERANCE)]


def _findings(res: ReproductionResult) -> list[str]:
    rows, cfg = res.table2, res.settings
    out: list[str] = []
    check = t2mod.paper_claim_check()
    imp = check["implied_by_table2_pct"]
    mpc_c, dmpc_c = _row(rows, "complex", "total", "MPC"), _row(rows, "complex", "total", "DMPC")
    if mpc_c and dmpc_c:
        il, ih = dmpc_c.improvement_pct[1], dmpc_c.improvement_pct[3]
        verdict = ("agrees in direction" if il > 0 else "does NOT agree") + \
            " with the paper"
        out.append(
            f"**Complex curve, total-increment bounds (default):** DMPC changes the lateral "
            f"RMSE by {_pct(il)} and the heading RMSE by {_pct(ih)} against the MPC baseline "
            f"(Np={cfg.baseline_np}, Nc={cfg.baseline_nc}); positive = DMPC better. This "
            f"{verdict} (claimed +62.94 % lateral, +34.81 % heading; its Table 2 implies "
            f"{imp['lateral_rmse_m']:+.1f} % / {imp['heading_rmse_deg']:+.1f} % on RMSE, "
            f"{imp['lateral_max_m']:+.1f} % / {imp['heading_max_deg']:+.1f} % on max).")
    mpc_e, dmpc_e = _row(rows, "complex", "error", "MPC"), _row(rows, "complex", "error", "DMPC")
    if mpc_e and dmpc_e:
        out.append(
            f"**Complex curve, the paper's error-increment bounds:** DMPC changes lateral "
            f"RMSE by {_pct(dmpc_e.improvement_pct[1])} and heading RMSE by "
            f"{_pct(dmpc_e.improvement_pct[3])}. Under these bounds the feedforward passes "
            f"unbounded (SPEC §5) and only the plant's own rate limits slow the command."
            + _preview_gain(res))
    if mpc_c and dmpc_c:
        out.append(
            f"**Magnitude:** our complex-curve lateral errors are "
            f"{1e3 * mpc_c.lateral_max_m:.1f} mm (MPC) and {1e3 * dmpc_c.lateral_max_m:.1f} mm "
            f"(DMPC) at most, against the paper's 4 mm and 2 mm. Our curve, speed profile, "
            f"plant and tuning are not the paper's robot, so only the comparison between "
            f"controllers, not the absolute numbers, can be expected to carry over.")
    mpc_s, dmpc_s = _row(rows, "straight", "total", "MPC"), _row(rows, "straight", "total", "DMPC")
    if mpc_s and dmpc_s:
        same = abs(dmpc_s.lateral_rmse_m - mpc_s.lateral_rmse_m) <= \
            0.2 * max(mpc_s.lateral_rmse_m, 1e-12)
        out.append(
            f"**Straight line:** lateral RMSE {1e3 * mpc_s.lateral_rmse_m:.2f} mm (MPC) vs "
            f"{1e3 * dmpc_s.lateral_rmse_m:.2f} mm (DMPC), heading max "
            f"{mpc_s.heading_max_deg:.3f}° vs {dmpc_s.heading_max_deg:.3f}°. The paper "
            f"reports both nearly identical (0.1° vs 0.05°): "
            + ("ours agree (within 20 %)." if same else "ours differ by more than 20 %.")
            + " On a straight DMPC runs at Np_min, so it is a shorter-horizon MPC there.")
    if mpc_c and dmpc_c and math.isfinite(mpc_c.compute_median_us):
        ratio = dmpc_c.compute_median_us / mpc_c.compute_median_us
        out.append(
            f"**Compute:** median per step {mpc_c.compute_median_us:.0f} µs (MPC) vs "
            f"{dmpc_c.compute_median_us:.0f} µs (DMPC), ratio {ratio:.2f}; p99 "
            f"{mpc_c.compute_p99_us:.0f} vs {dmpc_c.compute_p99_us:.0f} µs. The condensed cost of "
            f"every sample is prebuilt ahead of use, and with Nc fixed at 5 the QP has the same "
            f"size for every Np, so a shorter horizon saves little time.")
    for sem in ("total", "error"):
        dom = _dominating(res.tradeoff, sem, "DMPC")
        tuned = [r for r in res.tradeoff if r.tuned and r.increments == sem]
        me = next((r for r in tuned if r.controller == "DMPC"), None)
        if me is None:
            continue
        fixed = [r for r in tuned if r.kind == "mpc"]
        best = min(fixed, key=lambda r: r.lateral_rmse_m) if fixed else None
        if dom:
            top = min(dom, key=lambda r: r.lateral_rmse_m)
            cheap = min(dom, key=lambda r: r.compute_mean_us)
            out.append(f"**Trade-off ('{sem}'):** tuned DMPC ({1e3 * me.lateral_rmse_m:.2f} mm, "
                       f"{me.compute_mean_us:.0f} µs) is matched or beaten on accuracy, at "
                       f"a compute within {100 * COMPUTE_TOLERANCE:.0f} % of DMPC's or less, "
                       f"by {len(dom)} tuned fixed-horizon MPCs; the most accurate of them is "
                       f"{top.controller} ({1e3 * top.lateral_rmse_m:.2f} mm, "
                       f"{top.compute_mean_us:.0f} µs), the cheapest {cheap.controller} "
                       f"({1e3 * cheap.lateral_rmse_m:.2f} mm, {cheap.compute_mean_us:.0f} µs).")
        elif best is not None:
            out.append(f"**Trade-off ('{sem}'):** no tuned fixed-horizon MPC is both as "
                       f"accurate and as cheap (within {100 * COMPUTE_TOLERANCE:.0f} %) as "
                       f"tuned DMPC ({1e3 * me.lateral_rmse_m:.2f} mm, "
                       f"{me.compute_mean_us:.0f} µs); the most accurate fixed one is "
                       f"{best.controller} ({1e3 * best.lateral_rmse_m:.2f} mm, "
                       f"{best.compute_mean_us:.0f} µs).")
    if res.settings.extra_seeds:
        from triswerve.experiments.reproduce import seed_spread

        spread = seed_spread(res.runs, res.settings)
        seeds = ", ".join(str(s) for s in (res.settings.seed, *res.settings.extra_seeds))
        parts = [f"'{sem}' {min(v):+.1f} % to {max(v):+.1f} %" for sem, v in spread.items() if v]
        out.append(f"**Noise seeds {seeds}:** DMPC's lateral-RMSE change against the MPC "
                   f"baseline on the complex curve ranges " + "; ".join(parts) + ".")
    out.extend(_tradeoff_findings(res))
    t1 = [r for r in res.table1 if math.isfinite(r.np_star_paper)]
    if t1:
        both = [r for r in t1 if math.isfinite(r.np_star)]
        equal = sum(1 for r in both if r.np_star == r.np_star_paper)
        rising = all(b.np_star >= a.np_star for a, b in itertools.pairwise(both))
        mad = float(np.mean([abs(r.np_star - r.np_star_paper) for r in both])) if both \
            else math.nan
        out.append(
            f"**Table 1:** our Np* equals the paper's at {equal} of {len(t1)} curvatures "
            f"(mean |difference| {mad:.1f} steps over the {len(both)} where ours is defined); "
            f"ours {'rises monotonically' if rising else 'does not rise monotonically'} with "
            f"κ. Np* depends on the threshold, the speed on the arc and the entry transient, "
            f"none of which the paper states beyond the 0.01 m threshold.")
    return out


def _preview_gain(res: ReproductionResult) -> str:
    """How much the longest fixed horizon gains over the shortest (tuned, Nc = Np), per
    semantics: the value of preview that any adaptive horizon can at best recover."""
    lo, hi = min(res.settings.tradeoff_horizons), max(res.settings.tradeoff_horizons)
    parts = []
    for sem in ("total", "error"):
        a = _tuned(res.tradeoff, sem, f"MPC Np={lo} Nc=Np")
        b = _tuned(res.tradeoff, sem, f"MPC Np={hi} Nc=Np")
        if a is not None and b is not None:
            gain = t2mod.relative_improvement(a.lateral_rmse_m, b.lateral_rmse_m)
            parts.append(f"{_pct(gain)} under '{sem}'")
    if not parts:
        return ""
    return (f" Going from Np = {lo} to Np = {hi} (tuned, Nc = Np) changes the lateral RMSE by "
            + " and ".join(parts) + ".")


def _tuned(rows: list[TradeoffRow], sem: str, name: str) -> TradeoffRow | None:
    return next((r for r in rows if r.tuned and r.increments == sem and r.controller == name),
                None)


def _tradeoff_findings(res: ReproductionResult) -> list[str]:
    """Tuned comparisons: DMPC against the tuned baseline, the look-ahead, Np=15 Nc=5."""
    cfg, rows, out = res.settings, res.tradeoff, []
    base = f"MPC Np={cfg.baseline_np} Nc={cfg.baseline_nc}"
    long_ = f"MPC Np={max(cfg.tradeoff_horizons)} Nc={cfg.small_nc}"
    for sem in ("total", "error"):
        d = _tuned(rows, sem, "DMPC")
        if d is None:
            continue
        parts = []
        for name in (base, long_):
            b = _tuned(rows, sem, name)
            if b is not None:
                gain = t2mod.relative_improvement(b.lateral_rmse_m, d.lateral_rmse_m)
                parts.append(f"{_pct(gain)} lateral RMSE against tuned {name} "
                             f"({b.compute_mean_us:.0f} µs vs DMPC's {d.compute_mean_us:.0f} µs)")
        nl = _tuned(rows, sem, "DMPC no look-ahead")
        if nl is not None:
            gain = t2mod.relative_improvement(nl.lateral_rmse_m, d.lateral_rmse_m)
            parts.append(f"{_pct(gain)} against DMPC without look-ahead")
        if parts:
            out.append(f"**Tuned ('{sem}'), positive = DMPC better:** " + "; ".join(parts) + ".")
        dn = _tuned(rows, sem, "DMPC Nc=Np")
        family = [r for r in rows if r.tuned and r.increments == sem and r.kind == "mpc"
                  and not math.isfinite(r.nc)]
        if dn is not None and family:
            near = min(family, key=lambda r: abs(r.compute_mean_us - dn.compute_mean_us))
            better = [r for r in family if r.lateral_rmse_m <= dn.lateral_rmse_m]
            cheapest = min(better, key=lambda r: r.compute_mean_us) if better else None
            out.append(
                f"**Nc = Np family ('{sem}'):** DMPC Nc=Np {1e3 * dn.lateral_rmse_m:.2f} mm at "
                f"{dn.compute_mean_us:.0f} µs; the fixed Nc = Np horizon of nearest compute, "
                f"{near.controller}, {1e3 * near.lateral_rmse_m:.2f} mm at "
                f"{near.compute_mean_us:.0f} µs; "
                + (f"the cheapest fixed one at least as accurate, {cheapest.controller}, needs "
                   f"{cheapest.compute_mean_us:.0f} µs." if cheapest is not None else
                   "no fixed Nc = Np horizon is as accurate."))
    out.extend(_why_adaptive_findings(res))
    if len(cfg.r_scales) > 1:
        out.extend(_r_sweep_findings(rows, sorted(cfg.r_scales)))
    return out


def _why_adaptive_findings(res: ReproductionResult) -> list[str]:
    """Does accuracy keep rising with Np, and does compute depend on Np at fixed Nc?"""
    cfg, out = res.settings, []
    for sem in ("total",):
        fam = sorted((r for r in res.tradeoff if r.tuned and r.increments == sem
                      and r.kind == "mpc" and (r.nc == cfg.small_nc or r.np == cfg.small_nc)),
                     key=lambda r: r.np)
        if len(fam) < 2:
            continue
        errs = [r.lateral_rmse_m for r in fam]
        falling = sum(1 for a, b in itertools.pairwise(errs) if b < a)
        us = [r.compute_mean_us for r in fam]
        flat = max(us) <= 1.25 * min(us)
        out.append(
            f"**Accuracy and compute against Np ('{sem}', Nc = {cfg.small_nc}):** "
            f"the tuned lateral RMSE falls with Np in {falling} of {len(fam) - 1} steps from "
            f"Np = {fam[0].np:g} ({1e3 * errs[0]:.2f} mm) to Np = {fam[-1].np:g} "
            f"({1e3 * errs[-1]:.2f} mm), while the mean compute goes from {us[0]:.0f} to "
            f"{us[-1]:.0f} µs (range over the family {min(us):.0f}–{max(us):.0f} µs)"
            + (": with Nc fixed the QP has the same size for every Np, so a shorter horizon "
               "on gentle parts gives up accuracy and saves almost no time."
               if flat and errs[-1] < errs[0] else "."))
    return out


def _r_sweep_findings(rows: list[TradeoffRow], scales: list[float]) -> list[str]:
    """Where the tuned R lies in the sweep, and whether the sweep's edge is flat there."""
    tuned = [r for r in rows if r.tuned]
    edge, steep = 0, []
    for t in tuned:
        if t.r_scale not in (scales[0], scales[-1]):
            continue
        edge += 1
        nb = scales[1] if t.r_scale == scales[0] else scales[-2]
        other = next(r for r in rows if r.controller == t.controller
                     and r.increments == t.increments and r.r_scale == nb)
        if other.lateral_rmse_m > t.lateral_rmse_m * 1.01:
            steep.append(f"{t.controller} ({t.increments})")
    worst: dict[float, list[float]] = {r.r_scale: [] for r in rows}
    for r in rows:
        best = next(t for t in tuned if t.controller == r.controller
                    and t.increments == r.increments)
        worst[r.r_scale].append(r.lateral_rmse_m / best.lateral_rmse_m - 1.0)
    spread = ", ".join(f"R×{s:g}: +{100 * float(np.median(worst[s])):.0f} %" for s in scales)
    text = (f"**R sweep:** {edge} of {len(tuned)} controllers are best at an end of the sweep "
            f"({scales[0]:g} or {scales[-1]:g}); "
            + (f"for {len(steep)} of them ({', '.join(steep[:4])}"
               f"{', ...' if len(steep) > 4 else ''}) the error still falls by more than 1 % "
               f"towards that end, so their optimum may lie beyond it"
               if steep else "for all of them the error changes by less than 1 % from the "
                             "next factor: the sweep has reached the plateau")
            + f". Median lateral-RMSE penalty against each controller's own best: {spread}.")
    return [text]


def _complex_kappa_max(res: ReproductionResult) -> float:
    """Largest |kappa| of the complex curve as run [1/m]."""
    for key, r in res.runs.items():
        if key.startswith("exp/complex/") and r.trace is not None:
            return float(np.max(np.abs(r.trace.kappa)))
    return math.nan


def write_report(res: ReproductionResult, path: Path, *, figures_on: bool = True) -> Path:
    """Write ``REPORT.md`` for ``res``."""
    cfg = res.settings
    check = t2mod.paper_claim_check()
    imp = check["implied_by_table2_pct"]
    date = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    fig = (lambda name, alt: f"![{alt}]({name})\n") if figures_on else \
        (lambda name, alt: f"(figure {name} not written: figures were switched off)\n")
    s: list[str] = []
    s.append("# Reproduction of Xu et al. 2025 (DMPC for a 3WID3WIS robot)\n")
    s.append(f"Generated {date} by `triswerve reproduce` (settings **{cfg.name}**, plant "
             f"**{res.plant.name}**, executor {res.executor}, "
             f"{res.wall_s:.0f} s before this report).\n")
    s.append(f"Plant: **{res.plant.name}** — {res.plant.reason}.\n")
    s.append("## Findings\n")
    s.extend(f"- {line}\n" for line in _findings(res))
    s.append("\n## Table 1: horizon against curvature, generated the paper's way\n")
    s.append(
        f"Each curvature κ is an arc after a {cfg.arc_lead_in:g} m straight lead-in "
        f"({cfg.arc_length:g} m of arc, cruise {cfg.arc_speed:g} m/s, tangent heading) on "
        f"the {res.plant.name} plant. The curvature steps from 0 to κ at the arc: the entry "
        f"transient, limited by the yaw-acceleration bound, is what a longer horizon "
        f"shortens (with a perfect model every horizon tracks a steady arc exactly). Fixed-Np "
        f"MPC (Nc = Np, total-increment bounds) for Np in {min(cfg.table1_horizons)}.."
        f"{max(cfg.table1_horizons)}; Np* is the smallest Np whose max |lateral error| over "
        f"the run stays below **{1e3 * cfg.threshold_m:g} mm** (the paper's 0.01 m; the "
        f"other thresholds show how much Np* depends on that choice). "
        f"'> {max(cfg.table1_horizons)}' means no horizon tried met the threshold; it is "
        f"left out of our fit rather than invented.\n")
    s.append(_table1_md(res))
    s.append(fig("table1.png", "Table 1 sweep and Np* against curvature"))
    s.append("Every run: [table1_sweep.csv](table1_sweep.csv); table: "
             "[table1.csv](table1.csv).\n")
    s.append("\n## Horizon-law fits ([horizon_fit.json](horizon_fit.json))\n")
    s.append(f"Law: `{res.fits['law']}`, Np_min = {cfg.np_min}, Np_max = {cfg.np_max}, "
             f"κ_max = {cfg.kappa_max:g} 1/m. Gradient descent is the paper's method; "
             f"least squares (scipy) is the cross-check.\n\n")
    s.append(_fits_md(res.fits))
    s.append("\n## Table 2: MPC against DMPC\n")
    s.append(
        f"MPC baseline: **Np = {cfg.baseline_np}, Nc = {cfg.baseline_nc}** (the paper does "
        f"not give its MPC horizon; this is the library default, midway between Np_min and "
        f"Np_max; every other fixed horizon is in the trade-off below). DMPC: the library "
        f"default (law fitted to the paper's Table 1, look-ahead Np_max samples, Nc = "
        f"{cfg.small_nc}); 'DMPC own law' uses the law fitted to our Table 1. Δ columns: "
        f"(MPC − method)/MPC as the paper computes its improvements, positive = better than "
        f"the MPC row of the same experiment and semantics. Compute: the controller's own "
        f"time per step, measured in a serial pass in the main process after the parallel "
        f"sweeps ({cfg.timing_repeats} repetition(s) pooled); other programs on the machine "
        f"still add noise.\n\n")
    with open(path.parent / "table2.md") as f:
        s.append(f.read())
    s.append(
        f"\n**The paper's own numbers:** (MPC − DMPC)/MPC from its Table 2 is "
        f"{imp['lateral_max_m']:.1f} % (lateral max), {imp['lateral_rmse_m']:.1f} % (lateral "
        f"RMSE), {imp['heading_max_deg']:.1f} % (heading max) and {imp['heading_rmse_deg']:.1f} "
        f"% (heading RMSE); none is the claimed 62.94 % (lateral) or 34.81 % (heading). Its "
        f"lateral RMSE (0.0261 / 0.0105 m) also exceeds its lateral max (0.004 / 0.002 m), "
        f"which no error sequence can do, so at least one of those columns is wrong.\n")
    s.append("\n## Figures (paper Figs. 7–12)\n")
    for name, alt in (("straight_overlay.png", "Fig. 7: straight line, zoomed segment"),
                      ("straight_heading.png", "Fig. 8: straight-line heading error"),
                      ("complex_overlay.png", "Fig. 9: complex curve, zoom at max curvature"),
                      ("complex_horizon.png", "Fig. 10: curvature and DMPC horizon"),
                      ("complex_lateral.png", "Fig. 11: complex-curve lateral error"),
                      ("complex_heading.png", "Fig. 12: complex-curve heading error")):
        s.append(f"{alt}\n\n")
        s.append(fig(name, alt))
        s.append("\n")
    s.append("Per-step data of these runs: [traces.csv](traces.csv).\n")
    s.append("\n## Trade-off: accuracy against compute ([tradeoff.csv](tradeoff.csv))\n")
    s.append(
        f"Every fixed Np in {min(cfg.tradeoff_horizons)}..{max(cfg.tradeoff_horizons)} with "
        f"Nc = Np and with Nc = {cfg.small_nc}, and DMPC variants, on the complex curve, under "
        f"both increment semantics, each with R scaled by "
        f"{', '.join(f'{r:g}' for r in cfg.r_scales)} "
        f"(Q/R = {1000 / max(cfg.r_scales):g}..{1000 / min(cfg.r_scales):g} on position). Each "
        f"controller is shown at its own best R (tuned); the bars span the R sweep. Compute is "
        f"measured once per controller at its tuned R in the serial pass.\n\n")
    s.append(fig("tradeoff.png", "accuracy against compute"))
    s.append("\n" + _tuned_md(res.tradeoff))
    s.append("\n## Why results differ from the paper\n")
    s.append(
        "- Simulation, not the paper's robot: the plant's lags, latency, limits and noise "
        "are ours (robot file and `PlantConfig` defaults); the paper gives none of its own.\n"
        "- The paper's complex curve is not available as data; ours is planned on the "
        "reconstructed map (its |κ| reaches "
        f"{_complex_kappa_max(res):.2f} "
        "1/m; the paper's about 4 1/m) with a speed profile that respects the robot's "
        "limits.\n"
        "- The MPC baseline's horizon and both controllers' weights are not given by the "
        "paper; the trade-off shows every horizon, tuned, so the comparison does not rest on "
        "one baseline.\n"
        "- Which increment bound the paper means is ambiguous; its Eq. 26 bounds the error "
        "increment, which lets the feedforward jump (SPEC §5). Both are reported.\n"
        "- The paper's Table 2 is internally inconsistent (above), so its improvement "
        "percentages cannot be checked against it.\n")
    # Every piece is its own Markdown block (headings, paragraphs, tables, images).
    text = "\n".join(b.strip("\n") + "\n" for b in s if b.strip())
    with atomic_open(path) as f:
        f.write(text)
    return path
