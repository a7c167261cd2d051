"""Path shortcutting and curvature-continuous smoothing, verified for the real footprint.

A planner's raw pose path (lattice nodes or a funnel polyline) is (1) shortcut: greedily
joined to the farthest later pose whose straight SE(2) interpolation keeps ``margin``
from everything; (2) fitted with a quintic smoothing spline in (x, y, r*theta) over a
combined arc-length parameter (r = footprint circumradius, so a heading change counts
as the distance the footprint's farthest vertex travels); the spline is C^4, hence the
curvature is continuous; (3) verified at <= 1 cm / <= 1 degree spacing with the exact
clearance.  Where the check fails the fit is pulled back to the (collision-free)
shortcut path *locally*, by raising the spline weights around the failing samples,
and refitted; after ``max_relax`` rounds the smoothing is tightened globally.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import splev, splprep

from triswerve.errors import NoValidPathCouldBeFound
from triswerve.planning.collision import CollisionChecker
from triswerve.planning.se2_astar import densify
from triswerve.types import FloatArray

DENSE_STEP_M = 0.01
"""Spacing of the verification and output samples along the path [m]."""
DENSE_STEP_RAD = math.radians(1.0)
"""Largest heading change between verification and output samples [rad]."""


@dataclass(frozen=True)
class SmoothingConfig:
    """Settings of shortcutting and spline smoothing."""

    shortcut_margin: float = 0.12
    """Clearance shortcut segments keep [m] (less where the raw path keeps less): room for
    the spline to round corners."""
    tolerance: float = 0.03
    """RMS deviation the smoothing spline may take from the shortcut path [m]; larger
    rounds corners more (lower curvature) where clearance allows."""
    sample_step: float = 0.02
    """Spacing of the shortcut path's samples the spline is fitted to [m]."""
    min_clearance: float = 0.0
    """Clearance the verified smoothed path must keep [m] (0: touching allowed)."""
    max_relax: int = 12
    """Rounds of local relaxation before the smoothing is tightened globally."""


@dataclass(frozen=True)
class SmoothedPath:
    """A dense smoothed pose path with arc length and curvature."""

    poses: FloatArray
    """Poses (M, 3) ``[x, y, theta]`` in {W} [m, m, rad]; theta continuous (unwrapped)."""
    s: FloatArray
    """Arc length of (x, y) from the start [m], shape (M,), non-decreasing."""
    kappa: FloatArray
    """Signed curvature of the (x, y) path [1/m], shape (M,) (0 where it does not move)."""
    clearance: FloatArray
    """Exact signed clearance of the footprint at each pose [m], shape (M,)."""


def shortcut(poses: FloatArray, checker: CollisionChecker, margin: float) -> FloatArray:
    """Greedy shortcutting: from each kept pose jump to the farthest later pose whose
    straight SE(2) segment keeps ``margin`` (exponential then binary search)."""
    p = np.asarray(poses, dtype=float)
    n = len(p)
    if n <= 2:
        return p.copy()
    # Where the raw path itself is tighter than the margin, ask only for what it keeps.
    raw_clear = checker.clearance(p)

    def ok(i: int, j: int) -> bool:
        need = min(margin, 0.8 * float(raw_clear[i:j + 1].min()))
        seg = densify(p[[i, j]], DENSE_STEP_M, DENSE_STEP_RAD)
        return not bool(checker.collides(seg, max(need, 0.0)).any())

    keep = [0]
    i = 0
    while i < n - 1:
        step = 1
        good = i + 1
        while i + step * 2 < n and ok(i, i + step * 2):
            good = i + step * 2
            step *= 2
        hi = min(n - 1, i + step * 4)
        lo = good
        if hi > lo and ok(i, hi):
            lo = hi
        else:
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if ok(i, mid):
                    lo = mid
                else:
                    hi = mid
        i = lo
        keep.append(i)
    return p[keep]


def _resample(poly: FloatArray, step: float, r: float) -> tuple[FloatArray, FloatArray]:
    """Samples of a pose polyline at about ``step`` of the combined parameter
    ``sqrt(ds^2 + (r dtheta)^2)``; returns (samples (N, 3), parameter (N,))."""
    d = np.diff(poly, axis=0)
    seg = np.hypot(np.hypot(d[:, 0], d[:, 1]), r * d[:, 2])
    u = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(math.ceil(u[-1] / step)), 8)
    uu = np.linspace(0.0, u[-1], n + 1)
    out = np.column_stack([np.interp(uu, u, poly[:, c]) for c in range(3)])
    return out, uu


def _evaluate(tck: object, u_end: float,
              r: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Dense samples of the spline: poses, arc length, curvature and spline parameter."""
    # Sample finely in the parameter, then pick samples <= 1 cm / 1 degree apart.
    n = max(int(math.ceil(u_end / (0.25 * DENSE_STEP_M))), 16)
    uu = np.linspace(0.0, u_end, n + 1)
    x, y, rt = splev(uu, tck)
    dx, dy, _ = splev(uu, tck, der=1)
    ddx, ddy, _ = splev(uu, tck, der=2)
    th = np.asarray(rt) / r
    ds = np.hypot(np.diff(x), np.diff(y))
    s = np.concatenate([[0.0], np.cumsum(ds)])
    # Combined progress so that samples are dense in both position and heading.
    prog = np.concatenate([[0.0], np.cumsum(np.maximum(ds / DENSE_STEP_M,
                                                        np.abs(np.diff(th)) / DENSE_STEP_RAD))])
    m = max(int(math.ceil(prog[-1] / 0.7)), 2)
    idx = np.unique(np.searchsorted(prog, np.linspace(0.0, prog[-1], m + 1)).clip(0, n))
    sp = np.hypot(dx, dy)
    kappa = np.where(sp > 1e-9, (np.asarray(dx) * ddy - np.asarray(dy) * ddx)
                     / np.maximum(sp, 1e-9) ** 3, 0.0)
    poses = np.column_stack([x, y, th])[idx]
    return poses, s[idx], kappa[idx], uu[idx]


def smooth_path(raw: FloatArray, checker: CollisionChecker,
                cfg: SmoothingConfig | None = None) -> SmoothedPath:
    """Shortcut, smooth and verify a collision-free raw pose path (N, 3).

    The raw path's consecutive poses must be joined by collision-free straight SE(2)
    segments (the planners guarantee it).  The result is verified at <= 1 cm and
    <= 1 degree spacing: every returned pose has clearance >= ``cfg.min_clearance``.

    Raises
    ------
    NoValidPathCouldBeFound
        No smoothed path passed verification (not even an interpolating one).
    """
    cfg = cfg or SmoothingConfig()
    raw = np.asarray(raw, dtype=float).copy()
    raw[:, 2] = np.unwrap(raw[:, 2])
    r = max(checker.radius, 1e-3)
    short = shortcut(raw, checker, cfg.shortcut_margin)
    if checker.collides(densify(short, DENSE_STEP_M, DENSE_STEP_RAD), cfg.min_clearance).any():
        short = raw  # the margin-keeping shortcut failed: fall back on the raw path itself
    samples, u = _resample(short, cfg.sample_step, r)
    if u[-1] <= 1e-9:
        poses = samples[:1]
        return SmoothedPath(poses, np.zeros(1), np.zeros(1), checker.clearance(poses))
    data = [samples[:, 0], samples[:, 1], r * samples[:, 2]]
    w = np.ones(len(u))
    w[0] = w[-1] = 1e3  # pin the exact start and goal
    tol = cfg.tolerance
    k = 5 if len(u) > 6 else min(3, len(u) - 1)
    for _tighten in range(6):
        wl = w.copy()
        for _relax in range(cfg.max_relax + 1):
            # splprep's s bounds sum((w * residual)^2): with unit weights, n * tol^2.
            tck, _ = splprep(data, u=u, w=wl, s=len(u) * tol * tol, k=k)
            poses, s, kappa, us = _evaluate(tck, float(u[-1]), r)
            clear = checker.clearance(poses)
            bad = clear < cfg.min_clearance
            if not bad.any():
                return SmoothedPath(poses, s, kappa, clear)
            # Pull the fit back towards the shortcut path around the failing poses.
            near = np.zeros(len(u), dtype=bool)
            for hu in np.unique(np.round(us[bad] / cfg.sample_step)):
                near |= np.abs(u - hu * cfg.sample_step) < 0.3
            wl[near] *= 3.0
        tol *= 0.5
    raise NoValidPathCouldBeFound("smoothing could not keep the path collision-free for the "
                                  "footprint; try a larger planner margin")
