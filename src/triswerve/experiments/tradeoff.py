"""Accuracy against compute: every fixed Np (Nc = Np and a small Nc) and DMPC variants on
the complex curve, under both increment-bound semantics, over a sweep of R.

SPEC §5: untuned short horizons make any adaptive horizon look good, so each
controller is reported at its own best R (lowest lateral RMSE over the sweep) and the
whole sweep is kept in ``tradeoff.csv``.  Compute per step is measured for each
controller at its tuned R in a serial pass in the main process (see
:mod:`triswerve.experiments.timing`); it depends on (Np, Nc) far more than on R.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from triswerve.experiments.settings import ReproductionSettings
from triswerve.experiments.tasks import ControllerSpec, RunResult

SEMANTICS = ("total", "error")
"""Increment-bound semantics: the physical default and the paper's."""


def tradeoff_controllers(settings: ReproductionSettings,
                         own_law: tuple[float, float] | None) -> list[ControllerSpec]:
    """The controllers of the sweep, at R factor 1 and ``total`` semantics.

    Fixed Np in ``settings.tradeoff_horizons`` with Nc = Np and with Nc =
    ``settings.small_nc`` (when smaller than Np), DMPC with the library's law (fit to
    the paper's Table 1) with Nc = small_nc (the default) and Nc = Np, DMPC without
    look-ahead (current curvature only), and DMPC with the law fitted to our Table 1.
    """
    lawkw: dict[str, Any] = {"np_min": settings.np_min, "np_max": settings.np_max,
                             "kappa_max": settings.kappa_max}
    out = [ControllerSpec("mpc", np=n, nc=None) for n in settings.tradeoff_horizons]
    out += [ControllerSpec("mpc", np=n, nc=settings.small_nc)
            for n in settings.tradeoff_horizons if n > settings.small_nc]
    dmpc = [ControllerSpec("dmpc", nc=settings.small_nc, label="DMPC", **lawkw),
            ControllerSpec("dmpc", nc=None, label="DMPC Nc=Np", **lawkw),
            ControllerSpec("dmpc", nc=settings.small_nc, lookahead=1,
                           label="DMPC no look-ahead", **lawkw)]
    if own_law is not None:
        dmpc.append(ControllerSpec("dmpc", nc=settings.small_nc, law=own_law,
                                   label="DMPC own law", **lawkw))
    out += [c for c in dmpc if c.label in settings.dmpc_variants]
    return out


def sweep(controllers: Sequence[ControllerSpec], settings: ReproductionSettings
          ) -> list[ControllerSpec]:
    """Every controller under every semantics and R factor."""
    return [replace(c, increments=sem, r_scale=r) for c in controllers for sem in SEMANTICS
            for r in settings.r_scales]


def tradeoff_key(spec: ControllerSpec) -> str:
    """Task key of one trade-off run."""
    return f"tradeoff/{spec.name}/{spec.increments}/r{spec.r_scale:g}"


@dataclass(frozen=True)
class TradeoffRow:
    """One (controller, semantics, R factor) of the sweep."""

    controller: str
    """Controller name (e.g. ``MPC Np=10 Nc=5``, ``DMPC``)."""
    kind: str
    """``mpc`` or ``dmpc``."""
    np: float
    """Fixed Np [steps] (NaN for DMPC)."""
    nc: float
    """Fixed Nc [steps] (NaN when Nc = Np)."""
    increments: str
    """Increment-bound semantics."""
    r_scale: float
    """Factor on the default R."""
    lateral_rmse_m: float
    """RMS lateral error [m]."""
    lateral_max_m: float
    """max |lateral error| [m]."""
    heading_rmse_deg: float
    """RMS heading error [deg]."""
    heading_max_deg: float
    """max |heading error| [deg]."""
    horizon_mean: float
    """Mean Np used [steps]."""
    tuned: bool
    """True on the R factor with the lowest lateral RMSE of this (controller, semantics)."""
    compute_mean_us: float
    """Mean compute per step [µs] of this controller at its tuned R, from the serial
    timing pass (the same value on every R row of the controller and semantics)."""


COLUMNS = ["controller", "kind", "np", "nc", "increments", "r_scale", "lateral_rmse_m",
           "lateral_max_m", "heading_rmse_deg", "heading_max_deg", "horizon_mean", "tuned",
           "compute_mean_us"]
"""Header of ``tradeoff.csv``."""


def tuned_specs(specs: Sequence[ControllerSpec], results: dict[str, RunResult]
                ) -> dict[tuple[str, str], ControllerSpec]:
    """(controller name, semantics) -> the spec with the best lateral RMSE over R (ties:
    the smaller R factor, so the choice is deterministic)."""
    best: dict[tuple[str, str], ControllerSpec] = {}
    for s in specs:
        k = (s.name, s.increments)
        e = results[tradeoff_key(s)].metrics.lateral_error_rmse_m
        cur = best.get(k)
        if cur is None:
            best[k] = s
            continue
        ec = results[tradeoff_key(cur)].metrics.lateral_error_rmse_m
        if e < ec or (e == ec and s.r_scale < cur.r_scale):
            best[k] = s
    return best


def tradeoff_rows(specs: Sequence[ControllerSpec], results: dict[str, RunResult],
                  compute_us: dict[tuple[str, str], float]) -> list[TradeoffRow]:
    """Rows of ``tradeoff.csv`` (``compute_us`` keyed like :func:`tuned_specs`)."""
    best = tuned_specs(specs, results)
    rows = []
    for s in specs:
        m = results[tradeoff_key(s)].metrics
        k = (s.name, s.increments)
        rows.append(TradeoffRow(
            controller=s.name, kind=s.kind, np=float(s.np) if s.np is not None else math.nan,
            nc=float(s.nc) if s.nc is not None else math.nan, increments=s.increments,
            r_scale=s.r_scale, lateral_rmse_m=m.lateral_error_rmse_m,
            lateral_max_m=m.lateral_error_max_m, heading_rmse_deg=m.heading_error_rmse_deg,
            heading_max_deg=m.heading_error_max_deg,
            horizon_mean=m.horizon_mean if m.horizon_mean is not None else math.nan,
            tuned=best[k] == s, compute_mean_us=compute_us.get(k, math.nan)))
    return rows
