"""Offline fit of the horizon law's b0, b1 to (kappa, Np*) samples (SPEC §5, paper Eq. 28–31).

Both fits minimise phi = ½ Σ_i (Np(kappa_i) - Np*_i)² over the *continuous* law
Np(kappa) = Np_min + f(kappa; b0, b1) (Np_max - Np_min) of
:mod:`triswerve.control.horizon` (the rounding C* is not differentiable, so it is left
out of the fit, as in the paper):

* :func:`fit_gradient_descent` — the paper's method: b <- b - k·dphi/db with learning
  rates k1 (for b0) and k2 (for b1), stopping when both |dphi/db0| and |dphi/db1| < lambda.
* :func:`fit_least_squares` — ``scipy.optimize.least_squares`` (trust region, analytic
  Jacobian) as the cross-check.

Sample tables are CSV files with a header ``kappa_per_m,np_star`` (the paper's Table 1 as
shipped in ``triswerve/data/paper_table1.csv``) or ``kappa,np``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TypedDict

import numpy as np
from numpy.typing import ArrayLike

from triswerve.control.horizon import law_fraction, law_fraction_db1
from triswerve.errors import ConfigError
from triswerve.tables import parse_number, read_rows, read_text
from triswerve.types import FloatArray

HEADERS = (("kappa_per_m", "np_star"), ("kappa", "np"))


@dataclass(frozen=True)
class HorizonSamples:
    """(kappa, Np*) samples to fit."""

    kappa: FloatArray
    """Curvatures [1/m], shape (n,)."""
    np_star: FloatArray
    """Best horizon found at each curvature [steps], shape (n,)."""
    source: str
    """Where they came from (file name or ``paper Table 1``)."""
    skipped: int = 0
    """Rows without a horizon (``nan``: none met the threshold), left out [1]."""


class FitDict(TypedDict):
    """:class:`FitResult` as JSON (:meth:`FitResult.as_dict`)."""

    method: str
    b0: float
    b1: float
    residual_rms: float
    iterations: int
    converged: bool


@dataclass(frozen=True)
class FitResult:
    """One fit of (b0, b1)."""

    method: str
    """``"gradient_descent"`` or ``"least_squares"``."""
    b0: float
    """Fitted fraction of (Np_max - Np_min) reached at kappa_max."""
    b1: float
    """Fitted saturation rate."""
    residual_rms: float
    """RMS of Np(kappa_i) - Np*_i at the fit [steps]."""
    iterations: int
    """Gradient steps, or function evaluations of least_squares."""
    converged: bool
    """Stopping rule met (gradient below lambda / least_squares success)."""

    def as_dict(self) -> FitDict:
        """JSON-ready fields."""
        return {"method": self.method, "b0": self.b0, "b1": self.b1,
                "residual_rms": self.residual_rms, "iterations": self.iterations,
                "converged": self.converged}


def load_samples(path: str | Path | None = None) -> HorizonSamples:
    """Read a sample table; ``None`` loads the paper's Table 1.

    The table has a curvature column (``kappa`` or ``kappa_per_m``) and a horizon column
    (``np`` or ``np_star``), separated by commas or whitespace; other columns are
    ignored, so the ``table1.csv`` that ``triswerve reproduce`` writes loads as it is.
    Rows whose horizon is ``nan`` (no horizon met the threshold) are skipped and counted.

    Raises
    ------
    ConfigError
        Naming the file and line of a bad header, value or row.
    """
    if path is None:
        text = resources.files("triswerve.data").joinpath("paper_table1.csv").read_text()
        name = "paper Table 1"
    else:
        name = str(path)
        text = read_text(Path(path), ConfigError)
    header, header_line, rows = read_rows(text, name, ConfigError)
    cols = next(((header.index(k), header.index(n)) for k, n in HEADERS
                 if k in header and n in header), None)
    if cols is None:
        raise ConfigError(f"{name}:{header_line}: header {','.join(header)!r}; expected columns "
                          "'kappa,np' or 'kappa_per_m,np_star'")
    kap, nps, skipped = [], [], 0
    for i, row in rows:
        if len(row) != len(header):
            raise ConfigError(f"{name}:{i}: expected {len(header)} columns "
                              f"({','.join(header)}), got {len(row)}")
        try:
            k, n = parse_number(row[cols[0]]), parse_number(row[cols[1]])
        except ValueError:
            got = ",".join(row)
            raise ConfigError(f"{name}:{i}: expected two numbers, got {got!r}") from None
        if math.isnan(n) and math.isfinite(k):
            skipped += 1
            continue
        if not (math.isfinite(k) and k >= 0):
            raise ConfigError(
                f"{name}:{i}: kappa must be a finite number >= 0 [1/m], got {row[cols[0]]!r}")
        if not (math.isfinite(n) and n >= 1):
            raise ConfigError(
                f"{name}:{i}: np must be a finite number >= 1 [steps], got {row[cols[1]]!r}")
        kap.append(k)
        nps.append(n)
    if len(kap) < 2:
        raise ConfigError(
            f"{name}: expected at least 2 samples to fit 2 parameters, got {len(kap)}")
    return HorizonSamples(np.array(kap), np.array(nps), name, skipped)


def _residuals(b: FloatArray, kappa: FloatArray, target: FloatArray, np_min: int,
               np_max: int, kappa_max: float) -> FloatArray:
    f = law_fraction(kappa, b[0], b[1], kappa_max)
    return np_min + f * (np_max - np_min) - target


def _jacobian(b: FloatArray, kappa: FloatArray, target: FloatArray, np_min: int,
              np_max: int, kappa_max: float) -> FloatArray:
    span = np_max - np_min
    # f is linear in b0: df/db0 = f / b0 = f(kappa; 1, b1).
    d0 = law_fraction(kappa, 1.0, b[1], kappa_max) * span
    d1 = law_fraction_db1(kappa, b[0], b[1], kappa_max) * span
    return np.stack([d0, d1], axis=1)


def fit_gradient_descent(
    kappa: ArrayLike, np_star: ArrayLike, *, np_min: int = 5, np_max: int = 15,
    kappa_max: float = 4.0, b0_init: float = 1.0, b1_init: float = 1.0,
    k1: float | None = None, k2: float | None = None, tol: float = 1e-6,
    max_iter: int = 200_000,
) -> FitResult:
    """The paper's gradient descent on phi = ½ Σ (Np(kappa_i) - Np*_i)².

    b0 <- b0 - k1 dphi/db0, b1 <- b1 - k2 dphi/db1 until |dphi/db0| < tol and
    |dphi/db1| < tol (the paper's lambda).

    Parameters
    ----------
    k1, k2 : float, optional
        Learning rates of b0 and b1.  Default: 0.5 / (Σ (dr_i/db)²) at the start point,
        the largest stable step of each parameter, so the defaults work for any number
        and scale of samples.  A step that would increase phi halves both rates (the
        only departure from plain gradient descent; it never triggers on Table 1).
    tol : float
        lambda [steps² per unit of b].
    max_iter : int
        Give up (``converged=False``) after this many steps.
    """
    k = np.asarray(kappa, dtype=float)
    t = np.asarray(np_star, dtype=float)
    args = (k, t, np_min, np_max, kappa_max)
    b = np.array([b0_init, b1_init], dtype=float)
    jac = _jacobian(b, *args)
    curv = np.maximum(np.sum(jac**2, axis=0), 1e-12)
    rates = np.array([0.5 / curv[0] if k1 is None else k1, 0.5 / curv[1] if k2 is None else k2])
    r = _residuals(b, *args)
    phi = 0.5 * float(r @ r)
    converged = False
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        grad = _jacobian(b, *args).T @ r
        if np.all(np.abs(grad) < tol):
            converged = True
            break
        while True:
            trial = b - rates * grad
            trial[0] = max(trial[0], 1e-9)  # b0 > 0 keeps the law increasing
            with np.errstate(over="ignore", invalid="ignore"):
                r_new = _residuals(trial, *args)
            phi_new = 0.5 * float(r_new @ r_new)
            if np.isfinite(phi_new) and phi_new <= phi:
                break
            rates = rates * 0.5
            if np.all(rates < 1e-300):
                break
        b, r, phi = trial, r_new, phi_new
    return FitResult("gradient_descent", float(b[0]), float(b[1]),
                     float(np.sqrt(np.mean(r**2))), it, converged)


def fit_least_squares(
    kappa: ArrayLike, np_star: ArrayLike, *, np_min: int = 5, np_max: int = 15,
    kappa_max: float = 4.0, b0_init: float = 1.0, b1_init: float = 1.0,
) -> FitResult:
    """``scipy.optimize.least_squares`` fit of the same objective (the cross-check)."""
    from scipy.optimize import least_squares

    k = np.asarray(kappa, dtype=float)
    t = np.asarray(np_star, dtype=float)
    args = (k, t, np_min, np_max, kappa_max)
    sol = least_squares(_residuals, np.array([b0_init, b1_init]), jac=_jacobian, args=args,
                        bounds=([1e-9, -50.0], [np.inf, 50.0]), xtol=1e-14, ftol=1e-14,
                        gtol=1e-14)
    r = _residuals(sol.x, *args)
    return FitResult("least_squares", float(sol.x[0]), float(sol.x[1]),
                     float(np.sqrt(np.mean(r**2))), int(sol.nfev), bool(sol.success))


def local_best_horizons(lateral_by_np: dict[int, ArrayLike], window: int) -> np.ndarray:
    """Per-sample Np* from fixed-horizon runs of one reference: for each sample k, the Np
    whose run has the least squared lateral error over samples k .. k + window - 1 (what
    the horizon chosen at k influences).  The (demand, Np*) pairs this gives are what a
    preview law is fitted to (:func:`fit_least_squares`), as the paper fits its (kappa,
    Np*) pairs; ``scripts/preview_fronts.py --fit`` does it on four reference families.

    Parameters
    ----------
    lateral_by_np : dict of int to array (K,)
        |lateral error| [m] per step of the run with each fixed Np (runs of different
        lengths are cut to the shortest).
    window : int
        Samples ahead [steps], >= 1.

    Returns
    -------
    numpy.ndarray
        Np* per sample, integer, shape (K,) (ties: the smaller Np).
    """
    if window < 1:
        raise ConfigError(f"window: expected >= 1, got {window}")
    if not lateral_by_np:
        raise ConfigError("lateral_by_np: expected at least one fixed-Np run")
    nps = sorted(lateral_by_np)
    k = min(len(np.asarray(v)) for v in lateral_by_np.values())
    kernel = np.ones(window)
    local = np.stack([np.convolve(np.asarray(lateral_by_np[n], dtype=float)[:k] ** 2,
                                  kernel)[window - 1:][:k] for n in nps])
    return np.asarray(nps)[np.argmin(local, axis=0)].astype(int)
