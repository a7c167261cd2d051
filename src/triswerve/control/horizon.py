"""Prediction-horizon policies: fixed, curvature-adaptive (the paper's DMPC, SPEC §5), or
preview-demand (ours), and the protocol a user's own policy implements.

A policy is asked once per run, at the tracker's reset, for the (Np, Nc) of every
reference sample (:meth:`HorizonPolicy.tables`): the horizons are known ahead, so the
body model's condensed costs can be prebuilt (:mod:`triswerve.control.prebuilt`).  Any
object with an ``np_max`` attribute and that ``tables`` method plugs into
:class:`~triswerve.control.mpc.LtvMpc`, :class:`~triswerve.control.dmpc.Dmpc` and
:func:`~triswerve.control.factory.make_tracker` (``policy=``).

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
from typing import Protocol, runtime_checkable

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
            raise ConfigError(f"HorizonLaw.b0: expected a number > 0, got {self.b0!r}")
        if not np.isfinite(self.b1):
            raise ConfigError(f"HorizonLaw.b1: expected a finite number, got {self.b1!r}")
        if not 1 <= self.np_min <= self.np_max:
            raise ConfigError(
                f"HorizonLaw: expected 1 <= np_min <= np_max, got {self.np_min}, {self.np_max}"
            )
        if not self.kappa_max > 0:
            raise ConfigError(f"HorizonLaw.kappa_max: expected > 0, got {self.kappa_max!r}")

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


@runtime_checkable
class HorizonPolicy(Protocol):
    """What a horizon policy provides: per-sample (Np, Nc) tables, built at reset.

    Implement it to plug your own policy into the trackers: ``np_max`` sizes the
    reference padding (no Np in the tables may exceed it), and ``tables`` sees the whole
    reference of the run (the horizon of sample k may depend on the reference ahead of
    it, never on the measured state, so that the costs can be built ahead).
    """

    np_max: int
    """The largest Np the policy can ask for [steps] (sizes the reference padding)."""

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        """(Np, Nc) for every sample of ``traj``: integer arrays of shape (K,) with
        1 <= Nc <= Np <= ``np_max``."""
        ...


class FixedHorizon:
    """The same (Np, Nc) at every step."""

    def __init__(self, np_: int, nc: int) -> None:
        if not 1 <= nc <= np_:
            raise ConfigError(f"FixedHorizon: expected 1 <= nc <= np_ ({np_}), got {nc}")
        self.np, self.nc, self.np_max = int(np_), int(nc), int(np_)

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        k = len(traj)
        return np.full(k, self.np), np.full(k, self.nc)


class CurvatureHorizon:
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
            raise ConfigError(f"CurvatureHorizon.lookahead: expected >= 1, got {lookahead}")
        self.law = law
        self.lookahead = int(lookahead)
        self.control_horizon = control_horizon
        self.np_max = law.np_max

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        kap = lookahead_curvature(traj.kappa, self.lookahead)
        np_ = self.law.horizon(kap)
        return np_, _nc_table(np_, self.control_horizon)


class CheckedPolicy:
    """A user's policy whose tables are checked at every reset: integer arrays of the
    reference's length with 1 <= Nc <= Np <= np_max (what the trackers rely on)."""

    def __init__(self, policy: HorizonPolicy) -> None:
        self.policy = policy
        self.np_max = int(policy.np_max)

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        np_, nc = (np.asarray(a) for a in self.policy.tables(traj))
        name = type(self.policy).__name__
        k = len(traj)
        if np_.shape != (k,) or nc.shape != (k,):
            raise ConfigError(f"policy {name}: tables() must return two arrays of shape "
                              f"({k},), got {np_.shape} and {nc.shape}")
        if not (np.issubdtype(np_.dtype, np.integer) and np.issubdtype(nc.dtype, np.integer)):
            raise ConfigError(f"policy {name}: tables() must return integer arrays, got "
                              f"{np_.dtype} and {nc.dtype}")
        bad = (nc < 1) | (nc > np_) | (np_ > self.np_max)
        if bad.any():
            i = int(np.argmax(bad))
            raise ConfigError(f"policy {name}: sample {i} has Np={int(np_[i])}, "
                              f"Nc={int(nc[i])}; expected 1 <= Nc <= Np <= np_max "
                              f"({self.np_max})")
        return np_.astype(int), nc.astype(int)


def checked(policy: HorizonPolicy) -> HorizonPolicy:
    """``policy`` itself if it is a built-in one, else wrapped in :class:`CheckedPolicy`."""
    if isinstance(policy, (FixedHorizon, CurvatureHorizon, PreviewHorizon, CheckedPolicy)):
        return policy
    return CheckedPolicy(policy)


def _nc_table(np_: np.ndarray, control_horizon: int | None) -> np.ndarray:
    nc = np_ if control_horizon is None else np.minimum(np_, control_horizon)
    return np.asarray(nc, dtype=int)


PREVIEW_V_FLOOR = 0.1
"""Speed below which the preview demand divides by this instead [m/s] (a robot turning on
the spot has |omega|/v unbounded; its demand is then set by this floor)."""


def preview_demand(traj: Trajectory, tau: float = 0.1, v_floor: float = PREVIEW_V_FLOOR
                   ) -> FloatArray:
    """Per-sample demand for preview [1/m], shape (K,): the largest of

    * |kappa|, the path's curvature;
    * |omega_r| / v, the reference yaw rate per metre travelled (a heading manoeuvre on a
      gentle path, which curvature does not see);
    * tau · |d omega_r / dt| / v, the change of the heading rate ahead;
    * |dv_r / dt| / v², the change of the reference speed per metre.

    Every term has units of 1/m and equals |kappa| on a steady arc with a tangent heading,
    so the same law that maps curvature to Np on the paper's arcs (Table 1) maps demand to
    Np.  ``v`` is the reference speed, at least ``v_floor``.
    """
    u = np.asarray(traj.controls, dtype=float)
    v = np.maximum(np.hypot(u[:, 0], u[:, 1]), v_floor)
    dt = float(traj.dt)
    w = u[:, 2]
    dw = np.abs(np.diff(w, append=w[-1:])) / dt if len(w) else np.zeros(0)
    sp = np.hypot(u[:, 0], u[:, 1])
    dv = np.abs(np.diff(sp, append=sp[-1:])) / dt if len(sp) else np.zeros(0)
    terms = (np.abs(np.asarray(traj.kappa, dtype=float)), np.abs(w) / v, tau * dw / v,
             dv / v**2)
    return np.maximum.reduce(terms)


class PreviewHorizon:
    """Ours: Np from the largest *preview demand* (:func:`preview_demand`) in a look-ahead
    window, through a :class:`HorizonLaw` (its ``kappa_max`` read as the demand scale).

    Curvature alone misses the main demand of a reference whose heading turns on a gentle
    path (the built-in ``complex`` curve turns its heading by ±0.5 rad at up to 1.6 rad/s
    where kappa is 0.1 1/m).  The law is fitted the way the paper fits its b0, b1 (the
    demand equals kappa on the paper's arcs), over a wider range (Np_max = 20 by default,
    see :func:`preview_law`).

    Parameters
    ----------
    law : HorizonLaw
        demand -> Np.
    lookahead : int or None
        Window [steps] from the current sample; None = ``law.np_max``.
    control_horizon : int or None
        Nc = min(this, Np); None for Nc = Np.
    tau : float
        Time scale of the heading-rate-change term [s].
    """

    def __init__(self, law: HorizonLaw, lookahead: int | None = None,
                 control_horizon: int | None = 5, tau: float = 0.1) -> None:
        look = law.np_max if lookahead is None else int(lookahead)
        if look < 1:
            raise ConfigError(f"preview horizon lookahead: expected >= 1, got {lookahead}")
        if not (tau >= 0 and np.isfinite(tau)):
            raise ConfigError(f"preview horizon tau: expected a number >= 0, got {tau!r}")
        if control_horizon is not None and control_horizon < 1:
            raise ConfigError(f"preview horizon control_horizon: expected >= 1 or None, got "
                              f"{control_horizon}")
        self.law = law
        self.lookahead = look
        self.control_horizon = control_horizon
        self.tau = float(tau)
        self.np_max = law.np_max

    def demand(self, traj: Trajectory) -> FloatArray:
        """max preview demand over the look-ahead window of every sample [1/m]."""
        return lookahead_curvature(preview_demand(traj, self.tau), self.lookahead)

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        np_ = self.law.horizon(self.demand(traj))
        return np_, _nc_table(np_, self.control_horizon)


def preview_law(b0: float = 1.0, b1: float = 3.0, np_min: int = 5, np_max: int = 20,
                kappa_max: float = 4.0) -> HorizonLaw:
    """The default law of :class:`PreviewHorizon`: the paper's law shape over Np 5..20
    with a strong saturation (b1 = 3: 63 % of the range at a quarter of the demand scale
    ``kappa_max`` = 4 1/m, 1/m demand -> Np 15).  Chosen from a sweep on the MuJoCo plant
    (complex curve and straight, seed 10, default weights; kappa_max 0.5, 1, 2, 4 and
    b1 1, 3 all within 1 % on the complex curve): lateral RMSE 0.544 mm on ``complex``
    (mean Np 11.7) against 0.552 mm for fixed Np = 20, Nc = 5 and 0.575 mm for Np = 15,
    Nc = 5, and 0.105 mm on the straight against 0.116 mm for Np = 10, Nc = 5."""
    return HorizonLaw(b0=b0, b1=b1, np_min=np_min, np_max=np_max, kappa_max=kappa_max)
