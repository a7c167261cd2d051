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


DEMAND_TERMS = ("curvature", "yaw_rate", "yaw_rate_change", "speed_change", "heading")
"""The preview-demand terms :func:`demand_terms` computes."""
PREVIEW_TERMS = ("heading",)
"""The terms :class:`PreviewHorizon` reads by default: the heading rate beyond the path's
own turn (see :func:`preview_law` for how it was chosen)."""


def demand_terms(traj: Trajectory, tau: float = 0.1, v_floor: float = PREVIEW_V_FLOOR
                 ) -> dict[str, FloatArray]:
    """Per-sample preview-demand terms [1/m], each of shape (K,):

    * ``curvature``: |kappa|, the path's curvature;
    * ``yaw_rate``: |omega_r| / v, the reference yaw rate per metre travelled;
    * ``yaw_rate_change``: tau · |d omega_r / dt| / v, the change of the heading rate;
    * ``speed_change``: |dv_r / dt| / v², the change of the reference speed per metre;
    * ``heading``: |omega_r - v kappa| / v, the heading rate beyond the path's own turn
      per metre (0 with a tangent heading; a heading manoeuvre on any path).

    ``v`` is the reference speed, at least ``v_floor`` in the divisions.  The first
    three equal |kappa| on a steady arc with a tangent heading.
    """
    u = np.asarray(traj.controls, dtype=float)
    sp = np.hypot(u[:, 0], u[:, 1])
    v = np.maximum(sp, v_floor)
    dt = float(traj.dt)
    w = u[:, 2]
    kappa = np.asarray(traj.kappa, dtype=float)
    dw = np.abs(np.diff(w, append=w[-1:])) / dt if len(w) else np.zeros(0)
    dv = np.abs(np.diff(sp, append=sp[-1:])) / dt if len(sp) else np.zeros(0)
    return {"curvature": np.abs(kappa), "yaw_rate": np.abs(w) / v,
            "yaw_rate_change": tau * dw / v, "speed_change": dv / v**2,
            "heading": np.abs(w - sp * kappa) / v}


def preview_demand(traj: Trajectory, tau: float = 0.1, v_floor: float = PREVIEW_V_FLOOR,
                   terms: tuple[str, ...] = DEMAND_TERMS[:4]) -> FloatArray:
    """Per-sample demand for preview [1/m], shape (K,): the largest of ``terms``
    (:func:`demand_terms`; default the first four, which all equal |kappa| on a steady arc
    with a tangent heading, so the law that maps curvature to Np on the paper's arcs maps
    that demand to Np)."""
    bad = set(terms) - set(DEMAND_TERMS)
    if bad or not terms:
        raise ConfigError(f"preview horizon terms: expected some of {DEMAND_TERMS}, got "
                          f"{tuple(terms)}")
    t = demand_terms(traj, tau, v_floor)
    return np.maximum.reduce([t[name] for name in terms])


class PreviewHorizon:
    """Ours: Np from the largest *preview demand* (:func:`preview_demand` of ``terms``) in
    a look-ahead window, through a :class:`HorizonLaw` (its ``kappa_max`` read as the
    demand scale).

    Curvature alone misses the main demand of a reference whose heading turns on a gentle
    path (the built-in ``complex`` curve turns its heading by ±0.5 rad at up to 1.6 rad/s
    where kappa is 0.1 1/m).  By default the policy reads only that heading manoeuvre
    (``heading``: the heading rate beyond the path's own turn) through a law fitted on
    four reference families' fixed-horizon runs (:func:`preview_law`).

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
    terms : tuple of str
        The demand terms read (:data:`DEMAND_TERMS`); default :data:`PREVIEW_TERMS`.
    """

    def __init__(self, law: HorizonLaw, lookahead: int | None = None,
                 control_horizon: int | None = 5, tau: float = 0.1,
                 terms: tuple[str, ...] = PREVIEW_TERMS) -> None:
        look = law.np_max if lookahead is None else int(lookahead)
        if look < 1:
            raise ConfigError(f"preview horizon lookahead: expected >= 1, got {lookahead}")
        if not (tau >= 0 and np.isfinite(tau)):
            raise ConfigError(f"preview horizon tau: expected a number >= 0, got {tau!r}")
        if control_horizon is not None and control_horizon < 1:
            raise ConfigError(f"preview horizon control_horizon: expected >= 1 or None, got "
                              f"{control_horizon}")
        if not terms or set(terms) - set(DEMAND_TERMS):
            raise ConfigError(f"preview horizon terms: expected some of {DEMAND_TERMS}, got "
                              f"{tuple(terms)}")
        self.law = law
        self.lookahead = look
        self.control_horizon = control_horizon
        self.tau = float(tau)
        self.terms = tuple(terms)
        self.np_max = law.np_max

    def demand(self, traj: Trajectory) -> FloatArray:
        """max preview demand over the look-ahead window of every sample [1/m]."""
        return lookahead_curvature(preview_demand(traj, self.tau, terms=self.terms),
                                   self.lookahead)

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        np_ = self.law.horizon(self.demand(traj))
        return np_, _nc_table(np_, self.control_horizon)


def preview_law(b0: float = 1.0556, b1: float = 50.0, np_min: int = 5, np_max: int = 20,
                kappa_max: float = 4.0) -> HorizonLaw:
    """The default law of :class:`PreviewHorizon` (Np 5..20), fitted the way the paper
    fits b0, b1 to (kappa, Np*) pairs: ``scripts/preview_fronts.py --fit 210`` ran fixed
    Np 5..20 (Nc = 5) on four reference families (straight, ``complex``, ``complex`` with
    a tangent heading, an SE(2) lattice plan tracked as planned) on plant-noise seed 210,
    took each sample's Np* as the Np with the least lateral error over the next second,
    and least-squares fitted the law to the (look-ahead demand, Np*) pairs of every
    candidate demand; the ``heading`` demand alone fitted best (residual 4.2 steps
    against 5.4-6.1 for the others), at b1 = 50, the fit's bound: a step from Np 5 to 20
    at a heading demand of about 0.1 1/m.  On seed 10 (not used by the fit) its lateral
    RMSE is 0.0963 mm on the straight (fixed Np = 5: 0.0963), 0.493 mm on ``complex``
    (best fixed, Np = 20 Nc = 5: 0.510), 0.282 mm with the tangent heading (best fixed,
    Np = 10 Nc = 5: 0.284) and 2.254 mm on the lattice plan (best fixed, Np = 20
    Nc = 5: 2.252)."""
    return HorizonLaw(b0=b0, b1=b1, np_min=np_min, np_max=np_max, kappa_max=kappa_max)
