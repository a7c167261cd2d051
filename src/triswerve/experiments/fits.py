"""Fit the horizon law's b0, b1 to the paper's Table 1 and to ours (``horizon_fit.json``).

Both fits are the control package's (:mod:`triswerve.control.horizon_fit`): the paper's
gradient descent and scipy's least squares, on the continuous law with the paper's
Np_min, Np_max and kappa_max.  Curvatures where no horizon met the threshold (NaN) are
left out of our fit, and the JSON says which.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from triswerve.control.horizon import HorizonLaw
from triswerve.control.horizon_fit import FitResult, fit_gradient_descent, fit_least_squares
from triswerve.experiments.settings import ReproductionSettings
from triswerve.experiments.table1 import Table1Row, paper_table1

LAW_TEXT = ("Np = clamp(np_min + round(b0 (1 - exp(-b1 k/kappa_max)) / (1 - exp(-b1)) "
            "(np_max - np_min)), np_min, np_max)")


def _fit_one(kappa: np.ndarray, nps: np.ndarray, settings: ReproductionSettings,
             source: str, np_max: int | None = None) -> dict[str, Any]:
    kw: dict[str, Any] = {"np_min": settings.np_min,
                          "np_max": settings.np_max if np_max is None else np_max,
                          "kappa_max": settings.kappa_max}
    out: dict[str, Any] = {"source": source, "kappa_per_m": kappa.tolist(),
                           "np_star": nps.tolist()}
    if len(kappa) < 2:
        out["error"] = f"only {len(kappa)} usable samples; 2 parameters need at least 2"
        return out
    fits: list[FitResult] = [fit_gradient_descent(kappa, nps, **kw),
                             fit_least_squares(kappa, nps, **kw)]
    for f in fits:
        law = HorizonLaw(b0=f.b0, b1=f.b1, **kw)
        d = f.as_dict()
        d["residuals_steps"] = (law.continuous(kappa) - nps).tolist()
        d["np_rounded"] = law.horizon(kappa).tolist()
        out[f.method] = d
    out["methods_agree"] = {"b0_diff": abs(fits[0].b0 - fits[1].b0),
                            "b1_diff": abs(fits[0].b1 - fits[1].b1)}
    return out


def horizon_fits(rows: Sequence[Table1Row], settings: ReproductionSettings) -> dict[str, Any]:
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


def fitted_law(fits: dict[str, Any], which: str = "ours") -> tuple[float, float] | None:
    """(b0, b1) of the least-squares fit of ``which`` (None if it could not be fitted)."""
    ls = fits[which].get("least_squares")
    if not ls:
        return None
    return float(ls["b0"]), float(ls["b1"])
