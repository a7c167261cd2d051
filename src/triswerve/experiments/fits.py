"""Fit the horizon law's b0, b1 to the paper's Table 1 and to ours (``horizon_fit.json``).

Both fits are the control package's (:mod:`triswerve.control.horizon_fit`): the paper's
gradient descent and scipy's least squares, on the continuous law with the paper's
Np_min, Np_max and kappa_max.  Curvatures where no horizon met the threshold (NaN) are
left out of our fit, and the JSON says which.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, NotRequired, TypedDict

import numpy as np

from triswerve.control.horizon import HorizonLaw
from triswerve.control.horizon_fit import (
    FitDict,
    FitResult,
    fit_gradient_descent,
    fit_least_squares,
)
from triswerve.experiments.settings import ReproductionSettings
from triswerve.experiments.table1 import Table1Row, paper_table1

LAW_TEXT = ("Np = clamp(np_min + round(b0 (1 - exp(-b1 k/kappa_max)) / (1 - exp(-b1)) "
            "(np_max - np_min)), np_min, np_max)")


Sample = Literal["paper", "ours", "preview"]
"""Which samples a fit is of: the paper's Table 1, ours, ours for the preview law."""
SAMPLES: tuple[Sample, ...] = ("paper", "ours", "preview")


class LawParams(TypedDict):
    """The law's fixed parameters of a fit."""

    np_min: int
    np_max: int
    kappa_max: float


class MethodFit(FitDict):
    """One method's fit and the law it gives on the samples."""

    residuals_steps: list[float]
    """Continuous law minus Np* at each sample [steps]."""
    np_rounded: list[int]
    """The law's (rounded) horizon at each sample [steps]."""


class MethodsAgree(TypedDict):
    """|gradient descent - least squares| of each parameter."""

    b0_diff: float
    b1_diff: float


class SampleFit(TypedDict):
    """Both fits to one set of (kappa, Np*) samples."""

    source: str
    kappa_per_m: list[float]
    np_star: list[float]
    error: NotRequired[str]
    """Why nothing was fitted (then no fits below)."""
    gradient_descent: NotRequired[MethodFit]
    least_squares: NotRequired[MethodFit]
    methods_agree: NotRequired[MethodsAgree]
    left_out_kappa_per_m: NotRequired[list[float]]
    """Curvatures left out of the samples (ours)."""
    left_out_reason: NotRequired[str]
    params: NotRequired[LawParams]
    """The law's parameters where they differ from the document's (the preview law)."""


class HorizonFits(TypedDict):
    """The content of ``horizon_fit.json``."""

    law: str
    params: LawParams
    paper: SampleFit
    ours: SampleFit
    preview: SampleFit


def _method_fit(f: FitResult, law: HorizonLaw, kappa: np.ndarray, nps: np.ndarray
                ) -> MethodFit:
    return {**f.as_dict(), "residuals_steps": (law.continuous(kappa) - nps).tolist(),
            "np_rounded": law.horizon(kappa).tolist()}


def _fit_one(kappa: np.ndarray, nps: np.ndarray, settings: ReproductionSettings,
             source: str, np_max: int | None = None) -> SampleFit:
    kw: LawParams = {"np_min": settings.np_min,
                     "np_max": settings.np_max if np_max is None else np_max,
                     "kappa_max": settings.kappa_max}
    out: SampleFit = {"source": source, "kappa_per_m": kappa.tolist(), "np_star": nps.tolist()}
    if len(kappa) < 2:
        out["error"] = f"only {len(kappa)} usable samples; 2 parameters need at least 2"
        return out
    gd = fit_gradient_descent(kappa, nps, **kw)
    ls = fit_least_squares(kappa, nps, **kw)
    out["gradient_descent"] = _method_fit(gd, HorizonLaw(b0=gd.b0, b1=gd.b1, **kw), kappa, nps)
    out["least_squares"] = _method_fit(ls, HorizonLaw(b0=ls.b0, b1=ls.b1, **kw), kappa, nps)
    out["methods_agree"] = {"b0_diff": abs(gd.b0 - ls.b0), "b1_diff": abs(gd.b1 - ls.b1)}
    return out


def horizon_fits(rows: Sequence[Table1Row], settings: ReproductionSettings) -> HorizonFits:
    """The content of ``horizon_fit.json``."""
    paper = paper_table1()
    pk = np.array(sorted(paper), dtype=float)
    pn = np.array([paper[k] for k in pk], dtype=float)
    ok = [r for r in rows if math.isfinite(r.np_star)]
    missing = [r.kappa_per_m for r in rows if not math.isfinite(r.np_star)]
    ours = _fit_one(np.array([r.kappa_per_m for r in ok], dtype=float),
                    np.array([r.np_star for r in ok], dtype=float), settings,
                    f"this run's Table 1 (threshold {settings.threshold_m} m)")
    ours["left_out_kappa_per_m"] = missing
    ours["left_out_reason"] = ("no Np in the tried range met the threshold"
                               if missing else "")
    # Our preview horizon's law, the same way over its wider range: on the Table-1 arcs
    # (tangent heading, constant speed) the preview demand is the curvature.
    preview = _fit_one(np.array([r.kappa_per_m for r in ok], dtype=float),
                       np.array([r.np_star for r in ok], dtype=float), settings,
                       f"this run's Table 1, Np {settings.np_min}..{settings.preview_np_max} "
                       f"(preview-demand law)", np_max=settings.preview_np_max)
    preview["params"] = {"np_min": settings.np_min, "np_max": settings.preview_np_max,
                         "kappa_max": settings.kappa_max}
    return {
        "law": LAW_TEXT,
        "params": {"np_min": settings.np_min, "np_max": settings.np_max,
                   "kappa_max": settings.kappa_max},
        "paper": _fit_one(pk, pn, settings, "paper Table 1"),
        "ours": ours,
        "preview": preview,
    }


def fitted_law(fits: HorizonFits, which: Sample = "ours") -> tuple[float, float] | None:
    """(b0, b1) of the least-squares fit of ``which`` (None if it could not be fitted)."""
    ls = fits[which].get("least_squares")
    if not ls:
        return None
    return float(ls["b0"]), float(ls["b1"])
