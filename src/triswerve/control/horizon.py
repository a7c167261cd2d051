"""Prediction-horizon policies: fixed, or curvature-adaptive (DMPC, SPEC §5).

The horizon law used here (the paper's Eq. 27 lost its form in extraction)::

    f(kappa; b0, b1) = b0 · (1 - exp(-b1 · kappa/kappa_max)) / (1 - exp(-b1))
    Np(kappa)        = clamp(Np_min + round(f(|kappa|) · (Np_max - Np_min)), Np_min, Np_max)

f is a saturating exponential, smooth and monotone in kappa for b0 > 0 and any b1
(b1 > 0 saturates, b1 -> 0 is the linear law b0·kappa/kappa_max, b1 < 0 accelerates).
The denominator normalises it so that f(kappa_max) = b0 exactly: b0 is the fraction of
(Np_max - Np_min) reached at kappa_max (≈ 1 means Np(kappa_max) ≈ Np_max) and b1 only
shapes the curve.  This keeps the two parameters nearly independent, which is what lets
the paper's plain gradient descent converge.  Rounding is to the nearest integer,
halves away from zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import ConfigError
from triswerve.reference.trajectory import Trajectory
from triswerve.types import FloatArray

_B1_SMALL = 1e-6


def law_fraction(kappa: ArrayLike, b0: float, b1: float, kappa_max: float) -> FloatArray:
    """f(kappa) of the module docstring (unclamped, unrounded), for |kappa| [1/m]."""
    x = np.abs(np.asarray(kappa, dtype=float)) / kappa_max
    if abs(b1) < _B1_SMALL:
        # Limit b1 -> 0, to first order: x + (b1/2) x (1 - x).
        return b0 * (x + 0.5 * b1 * x * (1.0 - x))
    return b0 * np.expm1(-b1 * x) / np.expm1(-b1)


def law_fraction_db1(kappa: ArrayLike, b0: float, b1: float, kappa_max: float) -> FloatArray:
    """d f / d b1 (used by the fits)."""
    x = np.abs(np.asarray(kappa, dtype=float)) / kappa_max
    if abs(b1) < _B1_SMALL:
        return b0 * 0.5 * x * (1.0 - x)
    num, den = -np.expm1(-b1 * x), -np.expm1(-b1)
    dnum, dden = x * np.exp(-b1 * x), np.exp(-b1)
    return b0 * (dnum * den - num * dden) / den**2


@dataclass(frozen=True)
class HorizonLaw:
    """Np as a function of curvature (see the module docstring)."""

    b0: float
    """Fraction of (Np_max - Np_min) reached at kappa_max."""
    b1: float
    """Saturation rate (0 = linear)."""
    np_min: int = 5
    """Horizon at zero curvature [steps]."""
    np_max: int = 15
    """Largest horizon [steps]."""
    kappa_max: float = 4.0
    """Curvature scale of the law [1/m]."""

    def __post_init__(self) -> None:
        if not (self.b0 > 0 and np.isfinite(self.b0)):
            raise ConfigError(f"tracker.dmpc.b0: expected a number > 0, got {self.b0!r}")
        if not np.isfinite(self.b1):
            raise ConfigError(f"tracker.dmpc.b1: expected a finite number, got {self.b1!r}")
        if not 1 <= self.np_min <= self.np_max:
            raise ConfigError(
                f"tracker.dmpc: expected 1 <= np_min <= np_max, got {self.np_min}, {self.np_max}"
            )
        if not self.kappa_max > 0:
            raise ConfigError(f"tracker.dmpc.kappa_max: expected > 0, got {self.kappa_max!r}")

    def continuous(self, kappa: ArrayLike) -> FloatArray:
        """Np_min + f(kappa) (Np_max - Np_min), unrounded and unclamped (what is fitted)."""
        f = law_fraction(kappa, self.b0, self.b1, self.kappa_max)
        return self.np_min + f * (self.np_max - self.np_min)

    def horizon(self, kappa: ArrayLike) -> np.ndarray:
        """The integer horizon for curvature(s) ``kappa`` [1/m]."""
        v = self.continuous(kappa)
        r = np.floor(v + 0.5)  # halves up (v >= Np_min > 0)
        return np.clip(r, self.np_min, self.np_max).astype(int)


def lookahead_curvature(kappa: ArrayLike, window: int) -> FloatArray:
    """max |kappa| over samples k .. k + window - 1 (clipped at the end), shape (K,)."""
    a = np.abs(np.asarray(kappa, dtype=float))
    w = max(int(window), 1)
    padded = np.concatenate([a, np.full(w - 1, a[-1] if a.size else 0.0)])
    return np.lib.stride_tricks.sliding_window_view(padded, w).max(axis=1)


class HorizonPolicy:
    """Base of the horizon policies: per-sample (Np, Nc) tables built at reset."""

    np_max: int
    """The largest Np the policy can ask for [steps] (sizes the reference padding)."""

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        """(Np, Nc) for every sample of ``traj``, integer arrays of shape (K,)."""
        raise NotImplementedError


class FixedHorizon(HorizonPolicy):
    """The same (Np, Nc) at every step."""

    def __init__(self, np_: int, nc: int) -> None:
        if not 1 <= nc <= np_:
            raise ConfigError(f"tracker.control_horizon: expected 1 <= Nc <= Np ({np_}), got {nc}")
        self.np, self.nc, self.np_max = int(np_), int(nc), int(np_)

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        k = len(traj)
        return np.full(k, self.np), np.full(k, self.nc)


class CurvatureHorizon(HorizonPolicy):
    """DMPC: Np from the largest |kappa| in a look-ahead window of the reference.

    Parameters
    ----------
    law : HorizonLaw
        kappa -> Np.
    lookahead : int
        Window length [steps] from the current sample (1 = current curvature only).
    control_horizon : int or None
        Nc = min(this, Np); None for Nc = Np.
    """

    def __init__(self, law: HorizonLaw, lookahead: int, control_horizon: int | None) -> None:
        if lookahead < 1:
            raise ConfigError(f"tracker.dmpc.lookahead: expected >= 1, got {lookahead}")
        self.law = law
        self.lookahead = int(lookahead)
        self.control_horizon = control_horizon
        self.np_max = law.np_max

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        kap = lookahead_curvature(traj.kappa, self.lookahead)
        np_ = self.law.horizon(kap)
        nc = np_ if self.control_horizon is None else np.minimum(np_, self.control_horizon)
        return np_, np.asarray(nc, dtype=int)
