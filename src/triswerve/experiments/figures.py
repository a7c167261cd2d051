"""Figures of the reproduction: the paper's Figs. 7–12, Table 1 and the trade-off.

Every function writes one PNG atomically and returns its path.  Matplotlib is imported
inside each function with the Agg backend (no windows).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from triswerve.control.horizon import HorizonLaw
from triswerve.experiments.fits import HorizonFits, LawParams, Sample
from triswerve.experiments.settings import ReproductionSettings
from triswerve.experiments.table1 import Table1Row
from triswerve.experiments.tasks import RunTrace
from triswerve.experiments.tradeoff import TradeoffRow
from triswerve.io import save_figure
from triswerve.reference.trajectory import Trajectory

DPI = 100
STYLE = {"MPC": {"color": "C3", "ls": "--"}, "DMPC": {"color": "C0", "ls": "-"}}
"""Line styles as in the paper: DMPC blue solid, MPC red dashed."""


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _style(name: str) -> dict[str, Any]:
    if name in STYLE:
        return STYLE[name]
    if name.startswith("Preview"):
        return {"color": "C2", "ls": "-"}
    return {"color": "C1", "ls": ":"}


def _mm_formatter() -> Any:
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda v, _pos: f"{1e3 * v:g}")


def plot_overlay(trajectory: Trajectory, runs: Mapping[str, RunTrace], path: Path, *,
                 zoom: tuple[float, float, float, float] | None, title: str,
                 inset: tuple[float, float, float, float] = (0.56, 0.56, 0.42, 0.42)
                 ) -> Path:
    """Reference and robot paths with a zoomed inset (paper Figs. 7 and 9).

    ``zoom`` = (x0, x1, y0, y1) [m] of the inset; None picks a window around the
    sample of largest |kappa|; ``inset`` is its place in axes fractions
    (x, y, width, height).
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 5.2), layout="constrained")
    ref = trajectory.states
    ax.plot(ref[:, 0], ref[:, 1], color="0.2", lw=1.0, label="reference")
    for name, tr in runs.items():
        ax.plot(tr.true_pose[:, 0], tr.true_pose[:, 1], lw=1.1, label=name, **_style(name))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title(title, fontsize=10)
    if zoom is None:
        i = int(np.argmax(np.abs(trajectory.kappa)))
        cx, cy = ref[i, 0], ref[i, 1]
        zoom = (cx - 0.04, cx + 0.04, cy - 0.04, cy + 0.04)
    x0, x1, y0, y1 = zoom
    ins = ax.inset_axes(inset)
    ins.plot(ref[:, 0], ref[:, 1], color="0.2", lw=1.0)
    for name, tr in runs.items():
        ins.plot(tr.true_pose[:, 0], tr.true_pose[:, 1], lw=1.1, **_style(name))
    ins.set_xlim(x0, x1)
    ins.set_ylim(y0, y1)
    ins.set_aspect("auto")
    # The zoom spans millimetres: label it in mm, with units, at a readable size.
    mm = _mm_formatter()
    ins.xaxis.set_major_formatter(mm)
    ins.yaxis.set_major_formatter(mm)
    ins.set_xlabel("x [mm]", fontsize=8, labelpad=1)
    ins.set_ylabel("y [mm]", fontsize=8, labelpad=1)
    ins.tick_params(labelsize=8)
    ins.locator_params(nbins=4)
    ins.grid(alpha=0.3)
    ax.indicate_inset_zoom(ins, edgecolor="0.4")
    save_figure(fig, path, dpi=DPI)
    return path


def plot_error(runs: Mapping[str, RunTrace], path: Path, *, which: str, title: str) -> Path:
    """Lateral [mm] or heading [deg] error over time (paper Figs. 8, 11, 12)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 3.2), layout="constrained")
    for name, tr in runs.items():
        y = 1e3 * tr.lateral if which == "lateral" else np.degrees(tr.heading)
        ax.plot(tr.t, y, lw=0.9, label=name, **_style(name))
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("lateral error [mm]" if which == "lateral" else "heading error [deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    save_figure(fig, path, dpi=DPI)
    return path


def plot_horizon(trace: RunTrace, path: Path, *, title: str) -> Path:
    """Curvature and DMPC's horizon against time (paper Fig. 10, which uses the index)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 3.2), layout="constrained")
    idx = trace.t
    ax.plot(idx, np.abs(trace.kappa), color="C4", lw=0.9, label="|κ| at the sample")
    ax.plot(idx, trace.kappa_lookahead, color="C4", lw=0.8, ls=":",
            label="max |κ| over the look-ahead")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("curvature [1/m]", color="C4")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    ax2.step(idx, trace.horizon, where="post", color="C0", lw=1.0, label="DMPC Np")
    ax2.set_ylabel("prediction horizon Np [steps]", color="C0")
    lo, hi = float(np.min(trace.horizon)), float(np.max(trace.horizon))
    ax2.set_ylim(lo - 1, hi + 1)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper right")
    ax.set_title(title, fontsize=10)
    save_figure(fig, path, dpi=DPI)
    return path


def plot_table1(rows: Sequence[Table1Row], sweep: np.ndarray, fits: HorizonFits,
                settings: ReproductionSettings, path: Path) -> Path:
    """Left: max |lateral error| over (kappa, Np) with the threshold contour; right: Np*
    against kappa, ours and the paper's, with the fitted laws."""
    plt = _plt()
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    kap = np.array(sorted(set(sweep[:, 0])))
    nps = np.array(sorted(set(sweep[:, 1])))
    grid = np.full((len(nps), len(kap)), np.nan)
    for k, n, lat in sweep[:, :3]:
        grid[int(np.searchsorted(nps, n)), int(np.searchsorted(kap, k))] = lat
    # Cells the Table-1 search did not run (above its stop) stay blank.
    mm = np.ma.masked_invalid(1e3 * np.maximum(grid, 1e-5))
    im = a0.pcolormesh(np.arange(len(kap) + 1) - 0.5, np.arange(len(nps) + 1) - 0.5,
                       np.ma.log10(mm), cmap="viridis", shading="flat")
    cb = fig.colorbar(im, ax=a0)
    cb.set_label("log10 max |lateral error| [mm]")
    a0.set_xticks(range(len(kap)), [f"{k:g}" for k in kap], fontsize=7)
    step = max(1, len(nps) // 8)
    a0.set_yticks(range(0, len(nps), step), [f"{n:g}" for n in nps[::step]], fontsize=7)
    if len(kap) > 1 and len(nps) > 1:
        a0.contour(np.arange(len(kap)), np.arange(len(nps)), mm,
                   levels=[1e3 * settings.threshold_m], colors="w", linewidths=1.2)
    for j, r in enumerate(rows):
        if math.isfinite(r.np_star):
            a0.plot(j, int(np.searchsorted(nps, r.np_star)), "w*", ms=8)
    a0.set_xlabel("arc curvature κ [1/m]")
    a0.set_ylabel("fixed Np (Nc = Np)")
    a0.set_title(f"arc runs (blank: not run, above the search's stop); white: "
                 f"{1e3 * settings.threshold_m:g} mm threshold, ★ Np*",
                 fontsize=9)

    k_all = np.array([r.kappa_per_m for r in rows])
    ours = np.array([r.np_star for r in rows])
    pk = np.array(fits["paper"]["kappa_per_m"])
    pn = np.array(fits["paper"]["np_star"])
    a1.plot(pk, pn, "ks", mfc="none", label="paper Table 1")
    a1.plot(k_all, ours, "o", color="C0",
            label=f"ours, < {1e3 * settings.threshold_m:g} mm (main)")
    for t, mk in zip(settings.extra_thresholds_m, ("v", "^", "d"), strict=False):
        idx = settings.extra_thresholds_m.index(t)
        vals = np.array([r.np_star_extra[idx] for r in rows])
        a1.plot(k_all, vals, mk, color="0.55", ms=5, label=f"ours, < {1e3 * t:g} mm")
    top = max(settings.table1_horizons)
    miss = k_all[~np.isfinite(ours)]
    if miss.size:
        a1.plot(miss, np.full(miss.size, top + 0.7), "x", color="C3",
                label=f"ours: no Np ≤ {top} met it")
    kk = np.linspace(0.0, max(5.0, float(k_all.max())), 200)
    law_kw: LawParams = {"np_min": settings.np_min, "np_max": settings.np_max,
                         "kappa_max": settings.kappa_max}
    drawn: tuple[tuple[Sample, str], ...] = (("paper", "k"), ("ours", "C0"))
    for which, col in drawn:
        ls = fits[which].get("least_squares")
        if ls:
            law = HorizonLaw(b0=ls["b0"], b1=ls["b1"], **law_kw)
            a1.plot(kk, law.continuous(kk), color=col, lw=0.9, ls="--",
                    label=f"fit to {which}: b0={ls['b0']:.3f}, b1={ls['b1']:.3f}")
    a1.set_xlabel("κ [1/m]")
    a1.set_ylabel("Np* [steps]")
    a1.grid(alpha=0.3)
    a1.legend(fontsize=7)
    a1.set_title("smallest Np meeting the threshold", fontsize=9)
    save_figure(fig, path, dpi=DPI)
    return path


def plot_manoeuvre(runs: Mapping[str, RunTrace], path: Path, *, t_peak: float,
                   title: str, half_width: float = 1.0) -> Path:
    """Lateral error (top) and horizon with the reference's preview demand (bottom)
    against time, in a window of ± ``half_width`` [s] around ``t_peak``: where the
    curvature law loses."""
    plt = _plt()
    fig, (a0, a1) = plt.subplots(2, 1, figsize=(7.5, 5.0), sharex=True, layout="constrained")
    for name, tr in runs.items():
        sel = np.abs(tr.t - t_peak) <= half_width
        a0.plot(tr.t[sel], 1e3 * tr.lateral[sel], lw=1.0, label=name, **_style(name))
        if name in ("DMPC", "Preview"):
            a1.step(tr.t[sel], tr.horizon[sel], where="post", lw=1.1, label=f"{name} Np",
                    **_style(name))
    a0.axvline(t_peak, color="0.5", lw=0.7, ls=":")
    a0.axhline(0.0, color="0.5", lw=0.6)
    a0.set_ylabel("lateral error [mm]")
    a0.grid(alpha=0.3)
    a0.legend(fontsize=8, ncol=2)
    a0.set_title(title, fontsize=10)
    a1.set_ylabel("Np [steps]")
    a1.set_xlabel("t [s]")
    a1.grid(alpha=0.3)
    ref = next(iter(runs.values()), None)
    if ref is not None and ref.omega_ref is not None:
        sel = np.abs(ref.t - t_peak) <= half_width
        ax2 = a1.twinx()
        ax2.plot(ref.t[sel], np.abs(ref.kappa[sel]), color="C4", lw=0.9, label="|κ| [1/m]")
        ax2.plot(ref.t[sel], np.abs(ref.omega_ref[sel]), color="C5", lw=0.9, ls="--",
                 label="|ω_ref| [rad/s]")
        ax2.set_ylabel("|κ| [1/m], |ω_ref| [rad/s]")
        h1, l1 = a1.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        a1.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    a1.axvline(t_peak, color="0.5", lw=0.7, ls=":")
    save_figure(fig, path, dpi=DPI)
    return path


def plot_tradeoff(rows: Sequence[TradeoffRow], path: Path) -> Path:
    """Lateral RMSE against compute per step of the tuned controllers ('total'), one
    panel per accounting: prebuilt (per-step median plus the amortised prebuild) and
    online condensing.  Horizontal bars: the spread of the replays' medians."""
    plt = _plt()
    tuned = [r for r in rows if r.tuned and r.increments == "total"]
    accs = (("prebuilt", "costs prebuilt (per step + amortised prebuild)"),
            ("online", "cost condensed every step (paper, MCU)"))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), layout="constrained", sharey=True)
    for ax, (acc, what) in zip(axes, accs, strict=True):

        def line(sel: list[TradeoffRow], label: str, color: str, marker: str,
                 ax: Any = ax, acc: str = acc) -> None:
            sel = sorted(sel, key=lambda r: r.np)
            if not sel:
                return
            xs = [r.cost(acc) for r in sel]
            ys = [1e3 * r.lateral_rmse_m for r in sel]
            ax.errorbar([x for x, _ in xs], ys, xerr=[0.5 * sp for _, sp in xs],
                        marker=marker, color=color, lw=0.8, ms=5, capsize=2, label=label)
            for (x, _), y, r in zip(xs, ys, sel, strict=True):
                ax.annotate(f"{r.np:g}", (x, y), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")

        line([r for r in tuned if r.kind == "mpc" and not math.isfinite(r.nc)],
             "MPC Nc = Np (label: Np)", "C3", "o")
        line([r for r in tuned if r.kind == "mpc" and math.isfinite(r.nc)],
             "MPC Nc = 5 (label: Np)", "C1", "s")
        pol = [t for t in tuned if t.kind != "mpc"]
        for i, r in enumerate(pol):
            x, sp = r.cost(acc)
            ax.errorbar([x], [1e3 * r.lateral_rmse_m], xerr=[0.5 * sp], capsize=2,
                        marker="*DPXv^"[i % 6], ms=12 if r.controller == "Preview" else 8,
                        ls="none", color=("C0", "C9", "C4", "C8", "C2", "C5")[i % 6],
                        label=f"{r.controller} (mean Np {r.horizon_mean:.1f})")
        ax.set_xlabel("compute per step [µs] (serial replays, least disturbed)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title(what, fontsize=9)
    axes[0].set_ylabel("lateral RMSE [mm] (complex curve, tuned R)")
    save_figure(fig, path, dpi=DPI)
    return path
