"""Accuracy against compute: every fixed Np (Nc = Np and a small Nc) and DMPC variants on
the complex curve, under both increment-bound semantics, over a sweep of R.

SPEC §5: untuned short horizons make any adaptive horizon look good, so each
controller is reported at its own best R (lowest lateral RMSE over the sweep) and the
whole sweep is kept in ``tradeoff.csv``.  R is chosen on a sweep run with its own noise
seed, and the tuned controller is then run again on the reported seed (rows with
``tuned`` = 1), so the reported accuracy is not the best of five noisy draws.  Compute
per step is measured for each tuned controller in a serial pass in the main process,
under both accountings (see :mod:`triswerve.experiments.timing`); it depends on (Np, Nc)
far more than on R.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

from triswerve.experiments.fits import LawParams
from triswerve.experiments.settings import ReproductionSettings
from triswerve.experiments.table2 import CsvCell
from triswerve.experiments.tasks import ControllerSpec, RunKey, RunResult, TaskKey
from triswerve.experiments.timing import ComputeSummary, TimingStats

SEMANTICS = ("total", "error")
"""Increment-bound semantics: the physical default and the paper's."""


def tradeoff_controllers(settings: ReproductionSettings,
                         own_law: tuple[float, float] | None,
                         preview_law: tuple[float, float] | None = None
                         ) -> list[ControllerSpec]:
    """The controllers of the sweep, at R factor 1 and ``total`` semantics.

    Fixed Np in ``settings.tradeoff_horizons`` with Nc = Np and with Nc =
    ``settings.small_nc`` (when smaller than Np), DMPC with the library's law (fit to
    the paper's Table 1) with Nc = small_nc (the default) and Nc = Np, DMPC without
    look-ahead (current curvature only), DMPC with the law fitted to our Table 1, and
    our preview-demand horizon (``Preview``: its default law; ``Preview own law``: the
    law fitted to our Table 1 over its range, ``preview_law``).
    """
    lawkw: LawParams = {"np_min": settings.np_min, "np_max": settings.np_max,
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
    dmpc.append(ControllerSpec("preview", nc=settings.small_nc, label="Preview",
                               np_min=settings.np_min, np_max=settings.preview_np_max,
                               kappa_max=settings.kappa_max))
    if preview_law is not None:
        dmpc.append(ControllerSpec("preview", nc=settings.small_nc, law=preview_law,
                                   label="Preview own law", np_min=settings.np_min,
                                   np_max=settings.preview_np_max,
                                   kappa_max=settings.kappa_max))
    out += [c for c in dmpc if c.label in settings.dmpc_variants]
    return out


def sweep(controllers: Sequence[ControllerSpec], settings: ReproductionSettings
          ) -> list[ControllerSpec]:
    """Every controller under every semantics and R factor."""
    return [replace(c, increments=sem, r_scale=r) for c in controllers for sem in SEMANTICS
            for r in settings.r_scales]


def tradeoff_key(spec: ControllerSpec) -> RunKey:
    """Task key of one run of the R sweep."""
    return RunKey("tradeoff", semantics=spec.increments, controller=spec.name,
                  r_scale=spec.r_scale)


def tuned_key(spec: ControllerSpec) -> RunKey:
    """Task key of a tuned controller's run on the reported seed."""
    return RunKey("tuned", semantics=spec.increments, controller=spec.name,
                  r_scale=spec.r_scale)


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
    """True: the tuned controller (R chosen on the sweep) run on the reported seed; False:
    a run of the R sweep (tuning seed)."""
    seed: int
    """Plant-noise seed of the run."""
    compute: ComputeSummary = field(default_factory=ComputeSummary)
    """Compute per step under both accountings (tuned rows; NaN on the sweep's)."""

    def cost(self, accounting: str) -> tuple[float, float]:
        """(compute [µs/step], spread [µs]) under ``accounting``
        (:meth:`~triswerve.experiments.timing.ComputeSummary.cost`)."""
        return self.compute.cost(accounting)


COMPUTE_COLUMNS = {"compute_us": "median_us", "compute_spread_us": "spread_us",
                   "compute_p999_us": "p999_us", "amortised_us": "amortised_us",
                   "online_us": "online_median_us", "online_spread_us": "online_spread_us",
                   "online_p999_us": "online_p999_us"}
"""``tradeoff.csv``'s compute columns -> the :class:`ComputeSummary` field each holds."""
COLUMNS = ["controller", "kind", "np", "nc", "increments", "r_scale", "lateral_rmse_m",
           "lateral_max_m", "heading_rmse_deg", "heading_max_deg", "horizon_mean", "tuned",
           "seed", *COMPUTE_COLUMNS]
"""Header of ``tradeoff.csv``."""


def csv_values(row: TradeoffRow) -> list[CsvCell]:
    """The cells of ``row`` in :data:`COLUMNS` order."""
    return [getattr(row.compute, COMPUTE_COLUMNS[c]) if c in COMPUTE_COLUMNS
            else getattr(row, c) for c in COLUMNS]


def tuned_specs(specs: Sequence[ControllerSpec], results: dict[TaskKey, RunResult]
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


def _row(s: ControllerSpec, r: RunResult, tuned: bool, seed: int,
         ts: dict[str, TimingStats] | None) -> TradeoffRow:
    m = r.metrics
    nan = math.nan
    return TradeoffRow(
        controller=s.name, kind=s.kind, np=float(s.np) if s.np is not None else nan,
        nc=float(s.nc) if s.nc is not None else nan, increments=s.increments,
        r_scale=s.r_scale, lateral_rmse_m=m.lateral_error_rmse_m,
        lateral_max_m=m.lateral_error_max_m, heading_rmse_deg=m.heading_error_rmse_deg,
        heading_max_deg=m.heading_error_max_deg,
        horizon_mean=m.horizon_mean if m.horizon_mean is not None else nan, tuned=tuned,
        seed=seed, compute=ComputeSummary.from_stats(ts))


def tradeoff_rows(specs: Sequence[ControllerSpec], results: dict[TaskKey, RunResult],
                  timings: dict[TaskKey, dict[str, TimingStats]], sweep_seed: int,
                  report_seed: int) -> list[TradeoffRow]:
    """Rows of ``tradeoff.csv``: the whole R sweep, then each tuned controller's run on
    the reported seed (with its compute from ``timings``, keyed by :func:`tuned_key`)."""
    rows = [_row(s, results[tradeoff_key(s)], False, sweep_seed, None) for s in specs]
    for s in tuned_specs(specs, results).values():
        k = tuned_key(s)
        if k in results:
            rows.append(_row(s, results[k], True, report_seed, timings.get(k)))
    return rows
