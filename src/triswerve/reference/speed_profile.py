"""Speed along a path that the robot can actually follow.

The robot moves along the path at speed ``v(s)`` [m/s] with heading ``theta(s)``.  In
{B}, module i then moves at ``v * c_i(s)`` with ``c_i = t_B + theta'(s) z x r_i``
(``t_B`` the path tangent in {B}): every velocity-type quantity is linear in ``v``, so
each limit is a closed-form cap per sample:

* body speed ``v <= f max_body_speed``, or the user's ``speed`` when given (capped by
  ``max_body_speed``: the paper's straight runs at its full 1.5 m/s on purpose),
* lateral acceleration ``v^2 |kappa| <= max_lateral_accel``,
* yaw rate ``v |theta'| <= f max_yaw_rate``,
* wheel speed ``v |c_i| <= f max_wheel_speed`` for every module,
* steering rate ``v |psi_i'| <= f max_steer_rate`` for every module, with ``psi_i`` the
  direction of ``c_i`` taken modulo pi (a module may reverse instead of turning),

with ``f = limits.reference_fraction`` (default 0.8) leaving the tracker room to correct
(a reference at the full body speed leaves a tracker that starts behind no way to catch
up; one at the full steering rate — a tight spiral asked for 12.6 rad/s of 10 — cannot
be followed at all).

Acceleration-type limits are linear in ``(a, x)`` with ``a = dv/dt`` and ``x = v^2``
(``dx/ds = 2a``): the body's inertial acceleration ``|(a, kappa x)| <= f max_body_accel``
(tangential and centripetal together, as a 16-gon of linear constraints: a tracker that
bounds the world-frame acceleration must find the reference inside it), yaw acceleration
``|theta' a + theta'' x| <= f max_yaw_accel``, and each wheel's speed change
``| |c_i| a + |c_i|' x | <= f max_wheel_accel``.  A forward pass (accelerate as hard as
allowed) and a backward pass (brake as late as allowed) on ``x`` give the fastest
profile within all of them; each grid step's acceleration is checked against the
constraints at both of its nodes, so between nodes (and where the passes meet) they
hold only approximately, to first order in the grid spacing.
Caps are taken as the minimum over each sample and its neighbours so that they also
hold between samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import TrajectoryError
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray

_FREE = 1e-9
"""|g| below this: the constraint does not involve the acceleration (only v^2)."""


@dataclass(frozen=True)
class SpeedProfile:
    """Speed along a path, sampled on an arc-length grid."""

    s: FloatArray
    """Arc length of each grid node [m], shape (K,)."""
    v: FloatArray
    """Speed along the path at each node [m/s], shape (K,)."""
    cap: FloatArray
    """Velocity-type cap at each node (min of all speed limits) [m/s], shape (K,)."""


def module_directions(
    params: RobotParams, tangent_angle: ArrayLike, heading: ArrayLike, dheading_ds: ArrayLike
) -> FloatArray:
    """Module velocities per unit path speed, ``c_i(s)`` in {B} [1], shape (K, N, 2)."""
    rel = np.asarray(tangent_angle, dtype=float) - np.asarray(heading, dtype=float)
    dth = np.asarray(dheading_ds, dtype=float)
    r = params.module_positions
    cx = np.cos(rel)[:, None] - dth[:, None] * r[None, :, 1]
    cy = np.sin(rel)[:, None] + dth[:, None] * r[None, :, 0]
    return np.stack([cx, cy], axis=-1)


def _one_sided(a: FloatArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Backward and forward differences d a / d s along axis 0 (one-sided at the ends)."""
    d = np.diff(a, axis=0) / np.diff(s).reshape(-1, *([1] * (a.ndim - 1)))
    back = np.concatenate([d[:1], d], axis=0)
    fwd = np.concatenate([d, d[-1:]], axis=0)
    return back, fwd


def _neighbour_min(a: FloatArray) -> FloatArray:
    """Each value lowered to its neighbours'; a zero (a cusp's single stop) does not
    spread, else the robot could never leave it."""
    b = np.where(a > 0, a, np.inf)
    out = a.copy()
    out[1:] = np.minimum(out[1:], b[:-1])
    out[:-1] = np.minimum(out[:-1], b[1:])
    return out


_CHUNK = 4096
"""Grid nodes per block of the pairwise interval test (keeps its memory linear in K)."""


def _interval_cap(slope: FloatArray, half: FloatArray) -> FloatArray:
    """Largest x at each node for which the a-intervals ``[-half + slope x, half + slope
    x]`` of all constraints intersect: ``-half_j + slope_j x <= half_k + slope_k x`` for
    every pair.  Computed in blocks of nodes: the pairs take C^2 values per node."""
    out = np.empty(slope.shape[0])
    for i in range(0, slope.shape[0], _CHUNK):
        sl, hf = slope[i:i + _CHUNK], half[i:i + _CHUNK]
        coef = sl[:, :, None] - sl[:, None, :]
        room = hf[:, :, None] + hf[:, None, :]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            pair = np.where(coef > 0, room / coef, np.inf)
        out[i:i + _CHUNK] = np.min(pair.reshape(len(sl), -1), axis=1)
    return out


def speed_profile(
    params: RobotParams,
    s: ArrayLike,
    tangent_angle: ArrayLike,
    heading: ArrayLike,
    kappa: ArrayLike,
    *,
    speed: float | None = None,
    v_start: float = 0.0,
    v_end: float = 0.0,
    extra_cap: FloatArray | None = None,
) -> SpeedProfile:
    """The fastest speed along a path within the robot's limits.

    Parameters
    ----------
    params : RobotParams
        Robot whose ``limits`` and module positions apply.
    s : array (K,)
        Increasing arc-length grid [m], K >= 2 (uniform spacing recommended).
    tangent_angle, heading : arrays (K,)
        Direction of travel and body heading in {W} [rad], both continuous.
    kappa : array (K,)
        Signed path curvature [1/m].
    speed : float, optional
        Extra cap on the body speed [m/s] (the user's ``--speed``).
    v_start, v_end : float
        Speed at the first and last node [m/s]; 0 starts and ends at rest.  Lowered if
        the limits do not allow them.
    extra_cap : array (K,), optional
        A further speed cap per node [m/s] (the repair of
        :func:`~triswerve.reference.parametrise.trajectory_from_path`).

    Returns
    -------
    SpeedProfile
    """
    s = np.asarray(s, dtype=float)
    if s.shape[0] < 2 or np.any(np.diff(s) <= 0):
        raise TrajectoryError("speed_profile: s must be increasing with at least 2 nodes")
    if speed is not None and not (np.isfinite(speed) and speed > 0):
        raise TrajectoryError(f"speed: expected a positive number [m/s], got {speed}")
    d = _PathRates.along(params, s, tangent_angle, heading)
    caps = _speed_caps(params, d, kappa, speed)
    if extra_cap is not None:
        caps.append(np.asarray(extra_cap, dtype=float))
    slope, half, x_free_cap = _acceleration_bounds(params, d, kappa)
    v_cap = np.minimum.reduce(caps)
    x_cap = _neighbour_min(np.minimum(v_cap**2, np.minimum(x_free_cap,
                                                           _interval_cap(slope, half))))
    x = _fastest_within(s, x_cap, slope, half, v_start, v_end)
    return SpeedProfile(s=s, v=np.sqrt(x), cap=np.sqrt(x_cap))


@dataclass(frozen=True)
class _PathRates:
    """How the heading and the module velocities change along the path (per metre)."""

    dth: FloatArray
    """theta'(s) [rad/m], (K,)."""
    ddth_back: FloatArray
    ddth_fwd: FloatArray
    """theta''(s) from either side [rad/m^2], (K,) each."""
    cn: FloatArray
    """|c_i(s)|: module speed per unit path speed [1], (K, N)."""
    dcn_back: FloatArray
    dcn_fwd: FloatArray
    """|c_i|'(s) from either side [1/m], (K, N) each."""
    dpsi: FloatArray
    """psi_i'(s): turn rate of each module's direction, modulo pi [rad/m], (K, N)."""

    @classmethod
    def along(cls, params: RobotParams, s: FloatArray, tangent_angle: ArrayLike,
              heading: ArrayLike) -> _PathRates:
        phi = np.asarray(tangent_angle, dtype=float)
        th = np.asarray(heading, dtype=float)
        dth = np.gradient(th, s)
        ddth_back, ddth_fwd = _one_sided(dth, s)
        c = module_directions(params, phi, th, dth)
        cn = np.hypot(c[..., 0], c[..., 1])  # (K, N)
        dcn_back, dcn_fwd = _one_sided(cn, s)
        # Each module's direction modulo pi along the path, and how fast it turns per metre.
        psi = np.unwrap(np.arctan2(c[..., 1], c[..., 0]), period=np.pi, axis=0)
        dpsi = np.gradient(psi, s, axis=0)  # one-sided at the ends (K >= 2 checked)
        return cls(dth, ddth_back, ddth_fwd, cn, dcn_back, dcn_fwd, dpsi)


def _speed_caps(params: RobotParams, d: _PathRates, kappa: ArrayLike,
                speed: float | None) -> list[FloatArray]:
    """The velocity-type caps per node [m/s]: body speed, lateral acceleration, yaw
    rate, wheel speed, steering rate."""
    lim = params.limits
    # Rate, speed and acceleration limits leave the tracker room for corrections; an
    # explicit speed (the paper's 1.5 m/s straight) and lateral acceleration (traction)
    # apply in full.
    frac = lim.reference_fraction
    # A cusp has infinite (or 0/0) curvature: the robot must stop there.
    kap = np.nan_to_num(np.asarray(kappa, dtype=float), nan=np.inf)
    body = frac * lim.max_body_speed if speed is None else min(speed, lim.max_body_speed)
    with np.errstate(divide="ignore", over="ignore"):
        return [
            np.full(d.dth.shape[0], body),
            np.sqrt(lim.max_lateral_accel / np.abs(kap)),
            frac * lim.max_yaw_rate / np.abs(d.dth),
            frac * lim.max_wheel_speed / np.max(d.cn, axis=1),
            frac * lim.max_steer_rate / np.max(np.abs(d.dpsi), axis=1),
        ]


def _acceleration_bounds(params: RobotParams, d: _PathRates, kappa: ArrayLike
                         ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The acceleration-type constraints ``|g a + h x| <= A`` (one column each) as
    a-intervals ``[-half + slope x, half + slope x]`` per node, and the cap on x of
    the columns that do not involve a (``|h x| <= A``)."""
    lim = params.limits
    frac = lim.reference_fraction
    k = d.dth.shape[0]
    # The second derivatives jump where the heading or the path is only C1 (PCHIP
    # headings, spline knots): each constraint is imposed with the derivative from
    # either side.
    n_mod = params.n_modules
    # The body's inertial acceleration (a, kappa x) in the path frame, tangential and
    # centripetal, within a 16-gon inscribed in the circle of f max_body_accel: one pair
    # of faces |cos(phi) a + sin(phi) kappa x| <= f A cos(pi/16) each.
    ang = (np.arange(8) + 0.5) * (np.pi / 8)
    kap_f = np.clip(np.nan_to_num(np.asarray(kappa, dtype=float), nan=0.0), -1e6, 1e6)
    g_acc = np.broadcast_to(np.cos(ang), (k, 8))
    h_acc = np.sin(ang)[None, :] * kap_f[:, None]
    g = np.column_stack([g_acc, d.dth, d.dth, d.cn, d.cn])
    h = np.column_stack([h_acc, d.ddth_back, d.ddth_fwd, d.dcn_back, d.dcn_fwd])
    big_a = frac * np.concatenate([np.full(8, lim.max_body_accel * np.cos(np.pi / 16)),
                                   np.full(2, lim.max_yaw_accel),
                                   np.full(2 * n_mod, lim.max_wheel_accel)])[None, :]
    big_a = np.broadcast_to(big_a, g.shape)
    free = np.abs(g) <= _FREE
    gs = np.where(free, 1.0, g)
    slope = np.where(free, 0.0, -h / gs)  # d(bound on a)/dx, same for lower and upper
    half = np.where(free, np.inf, big_a / np.abs(gs))  # a in [-half + slope x, half + slope x]
    with np.errstate(divide="ignore", over="ignore"):
        x_free_cap = np.min(np.where(free, big_a / np.abs(h), np.inf), axis=1)
    return slope, half, x_free_cap


def _fastest_within(s: FloatArray, x_cap: FloatArray, slope: FloatArray, half: FloatArray,
                    v_start: float, v_end: float) -> FloatArray:
    """x = v^2 at each node: a forward pass (accelerate as hard as allowed) then a
    backward pass (brake as late as allowed), within ``x_cap`` and the a-intervals."""
    k = s.shape[0]
    ds = np.diff(s)
    lo0, hi0 = -half, half
    x = np.empty(k)
    x[0] = min(v_start**2, x_cap[0])
    # Each step's acceleration a must satisfy the constraints at both of its nodes; at
    # the far node x depends on a itself (x_next = x + 2 ds a), which is linear, so the
    # bound stays closed-form: a (1 -+ 2 ds slope) <= ... where that factor is positive.
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(k - 1):
            fac = 1.0 - 2.0 * ds[i] * slope[i + 1]
            far = np.where(fac > 0, (hi0[i + 1] + slope[i + 1] * x[i]) / fac, np.inf)
            a_hi = min(float(np.min(hi0[i] + slope[i] * x[i])), float(np.min(far)))
            x[i + 1] = min(x_cap[i + 1], max(x[i] + 2.0 * ds[i] * a_hi, 0.0))
        x[-1] = min(x[-1], v_end**2)
        for i in range(k - 2, -1, -1):
            fac = 1.0 + 2.0 * ds[i] * slope[i]
            far = np.where(fac > 0, (lo0[i] + slope[i] * x[i + 1]) / fac, -np.inf)
            a_lo = max(float(np.max(lo0[i + 1] + slope[i + 1] * x[i + 1])), float(np.max(far)))
            x[i] = min(x[i], max(x[i + 1] - 2.0 * ds[i] * a_lo, 0.0))
    return x
