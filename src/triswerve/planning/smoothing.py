"""Path shortcutting and curvature-continuous smoothing, verified for the real footprint.

A planner's raw pose path (lattice nodes or a funnel polyline) is (1) shortcut: greedily
joined to the farthest later pose whose straight SE(2) interpolation keeps ``margin``
from everything; (2) fitted with a quintic smoothing spline in (x, y, r*theta) over a
combined arc-length parameter (r = footprint circumradius, so a heading change counts
as the distance the footprint's farthest vertex travels); the spline is C^4, hence the
curvature is continuous; (3) verified with the exact clearance at the output poses (<= 1
cm / <= 1 degree apart) and along the straight segments between them (<= 5 mm / <= 1
degree).  Where the check fails the fit is pulled back to the (collision-free)
shortcut path *locally*, by raising the spline weights around the failing samples,
and refitted; after ``max_relax`` rounds the smoothing is tightened globally.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from scipy.interpolate import BSpline, splprep

from triswerve.errors import ConfigError, NoValidPathCouldBeFound
from triswerve.planning.collision import CollisionChecker
from triswerve.planning.se2_astar import densify
from triswerve.types import FloatArray

DENSE_STEP_M = 0.01
"""Spacing of the verification and output samples along the path [m]."""
DENSE_STEP_RAD = math.radians(1.0)
"""Largest heading change between verification and output samples [rad]."""
CLEARANCE_STEP_M = 0.005
"""Spacing at which the straight SE(2) segments between output poses are checked [m]
(together with :data:`DENSE_STEP_RAD`): what ``min_clearance`` is the minimum over."""
EXACT_BELOW_M = 0.05
"""Pose clearances below this are computed exactly [m]; larger ones may be lower bounds
(:meth:`~triswerve.planning.collision.CollisionChecker.clearance`'s ``cap``): the
smoother only compares clearances with margins of a few millimetres."""


def segment_clearance(checker: CollisionChecker, poses: FloatArray, clear: FloatArray,
                      below: float) -> FloatArray:
    """Smallest clearance over each straight SE(2) segment between consecutive poses
    (M - 1,) [m], sampled at <= :data:`CLEARANCE_STEP_M` and <= :data:`DENSE_STEP_RAD`.

    Only segments that could go below ``below`` are sampled: moving the footprint by
    ``dp`` in position and ``dtheta`` in heading moves none of its points by more than
    ``|dp| + r |dtheta|`` (r its circumradius), and the distance to a set is 1-Lipschitz,
    so ``(c_a + c_b - |dp| - r |dtheta|) / 2`` bounds the segment's clearance from below;
    segments whose bound is >= ``below`` get the bound instead (>= ``below``), and so do
    sampled segments that keep at least ``below``.  ``clear`` is the clearance at ``poses``
    (M,), or lower bounds of it.
    """
    p = np.asarray(poses, dtype=float)
    if len(p) < 2:
        return np.zeros(0)
    d = np.diff(p, axis=0)
    reach = np.hypot(d[:, 0], d[:, 1]) + checker.radius * np.abs(d[:, 2])
    out = 0.5 * (clear[:-1] + clear[1:] - reach)
    sel = np.flatnonzero(out < below)
    if len(sel):
        seg = np.column_stack([p[sel], p[sel + 1]]).reshape(-1, 2, 3)
        n = np.maximum(1, np.ceil(np.maximum(np.hypot(d[sel, 0], d[sel, 1]) / CLEARANCE_STEP_M,
                                             np.abs(d[sel, 2]) / DENSE_STEP_RAD))).astype(int)
        which = np.repeat(np.arange(len(sel)), n - 1)
        frac = np.concatenate([np.arange(1, m) / m for m in n]) if np.any(n > 1) else np.zeros(0)
        inner = seg[which, 0] + frac[:, None] * (seg[which, 1] - seg[which, 0])
        # Only values below ``below`` matter (the others are reported as bounds >= it).
        ci = checker.clearance(inner, max(below, 1e-9)) if len(inner) else np.zeros(0)
        lo = np.minimum(clear[sel], clear[sel + 1])
        np.minimum.at(lo, which, ci)
        out[sel] = lo
    return out


@dataclass(frozen=True)
class SmoothingConfig:
    """Settings of shortcutting and spline smoothing."""

    shortcut_margin: float = 0.12
    """Clearance shortcut segments keep [m] (less where the raw path keeps less): room for
    the spline to round corners."""
    tolerance: float = 0.04
    """RMS deviation the smoothing spline may take from the shortcut path [m]; larger
    rounds corners more (lower curvature) where clearance allows."""
    sample_step: float = 0.02
    """Spacing of the shortcut path's samples the spline is fitted to [m]."""
    min_clearance: float = 0.005
    """Clearance the verified smoothed path must keep [m]; where the raw path itself keeps
    less (a tight door), half of the raw path's smallest clearance is required instead."""
    tighten_sweeps: int = 0
    """Sweeps of vertex tightening after shortcutting (:func:`tighten`; 0: none).  Off by
    default: on ``paper`` 4 sweeps shorten the ``se2`` path by about 1.5 % (20.13 m to
    19.84 m) for about 45 ms more (the spline then has less room and needs more
    relaxation rounds); see ``triswerve benchmark planning``."""
    tighten_margin: float = 0.02
    """Clearance the tightened segments keep [m] (less where the shortcut kept less)."""
    max_relax: int = 12
    """Rounds of local relaxation before the smoothing is tightened globally."""
    relax_factor: float = 3.0
    """Factor on the spline weights near failing poses per relaxation round."""

    def __post_init__(self) -> None:
        t = self.tighten_sweeps
        if not (isinstance(t, int) and not isinstance(t, bool) and t >= 0):
            raise ConfigError(
                f"SmoothingConfig.tighten_sweeps: expected an integer >= 0, got {t!r}")
        m = self.tighten_margin
        if not (isinstance(m, (int, float)) and math.isfinite(m) and m >= 0):
            raise ConfigError(f"SmoothingConfig.tighten_margin: expected a number >= 0, got {m!r}")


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
    """Signed clearance of the footprint at each pose [m], shape (M,): exact below
    :data:`EXACT_BELOW_M` and at the smallest, elsewhere possibly a lower bound."""
    min_clearance: float
    """Smallest clearance over the whole path [m]: at the poses and along the straight
    SE(2) segments between them, sampled at <= 5 mm and <= 1 degree
    (:func:`segment_clearance`)."""


def path_min_clearance(checker: CollisionChecker, poses: FloatArray, clear: FloatArray
                       ) -> float:
    """Smallest clearance [m] at ``poses`` (clearance ``clear``) and along the straight
    segments between them (:func:`segment_clearance`)."""
    lo = float(clear.min())
    return min(lo, float(segment_clearance(checker, poses, clear, lo).min(initial=np.inf)))


def _fan_pairs(starts: FloatArray, ends: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """Samples of the straight SE(2) segments from each of ``starts`` to each of ``ends``
    (J, 3; or one start (3,)), both ends included, <= :data:`DENSE_STEP_M` and <=
    :data:`DENSE_STEP_RAD` apart (as :func:`~triswerve.planning.se2_astar.densify` of each
    pair); returns the samples and the segment index of each."""
    d = ends - starts
    n = np.maximum(1, np.ceil(np.maximum(np.hypot(d[:, 0], d[:, 1]) / DENSE_STEP_M,
                                         np.abs(d[:, 2]) / DENSE_STEP_RAD))).astype(int)
    which = np.repeat(np.arange(len(ends)), n + 1)
    frac = np.concatenate([np.arange(m + 1) / m for m in n])
    a = starts if np.ndim(starts) == 1 else starts[which]
    return a + frac[:, None] * d[which], which


def _failing(checker: CollisionChecker, samples: FloatArray, which: np.ndarray,
             need: FloatArray) -> np.ndarray:
    """Which sampled segments come closer than their margin (boolean (J,)): ``samples``
    (S, 3) of segment ``which`` (S,) each, margins ``need`` (J,).  Long queries test every
    8th sample first (a failing segment mostly shows there, and its other samples then
    need no test); short ones go in one query (a query's fixed cost is that of a few
    hundred samples).  One query per distinct margin (collides takes one)."""
    bad = np.zeros(len(need), dtype=bool)
    coarse = np.zeros(len(samples), dtype=bool)
    coarse[::8] = True
    stages = (coarse, ~coarse) if len(samples) > 400 else (np.ones(len(samples), dtype=bool),)
    for stage in stages:
        for m in np.unique(need):
            sel = np.flatnonzero(stage & (need[which] == m) & ~bad[which])
            if len(sel):
                bad[np.unique(which[sel][checker.collides(samples[sel], float(m))])] = True
    return bad


def shortcut(poses: FloatArray, checker: CollisionChecker, margin: float) -> FloatArray:
    """Greedy shortcutting (:func:`shortcut_with_margins`); the kept poses only."""
    return shortcut_with_margins(poses, checker, margin)[0]


def shortcut_with_margins(poses: FloatArray, checker: CollisionChecker, margin: float
                          ) -> tuple[FloatArray, FloatArray]:
    """Greedy shortcutting: from each kept pose jump to the farthest later pose whose
    straight SE(2) segment keeps ``margin`` (where the raw path is tighter, 0.8 of its
    clearance there).  The jump is found by an exponential search (jumps of 2, 4, 8, ...
    poses while they pass) and then a binary search between the last good and the first
    failing jump: one segment per query, every 8th of its samples first (the samples,
    not the queries, cost the time, and a failing segment mostly fails there).

    Returns the kept poses (K, 3) and the margin each of their segments keeps (K - 1,)."""
    p = np.asarray(poses, dtype=float)
    n = len(p)
    if n < 2:
        return p.copy(), np.zeros(0)
    # Where the raw path itself is tighter than the margin, ask only for what it keeps
    # (exact below margin / 0.8: larger values ask for the full margin anyway).
    raw_clear = checker.clearance(p, max(margin / 0.8, 1e-9))

    def need_of(i: int, j: int) -> float:
        return max(min(margin, 0.8 * float(raw_clear[i:j + 1].min())), 0.0)

    if n == 2:
        return p.copy(), np.array([need_of(0, 1)])

    def ok(i: int, js: list[int]) -> np.ndarray:
        need = np.array([need_of(i, j) for j in js])
        samples, which = _fan_pairs(p[i], p[js])
        return ~_failing(checker, samples, which, need)

    keep = [0]
    i = 0
    while i < n - 1:
        # Jumps of 2, 4, 8, ... poses while they pass, then a binary search between the
        # last good and the first failing one.
        cands = []
        step = 2
        # The near jumps (up to 32 poses and 1.6 m) in one query, farther ones one by one.
        while i + step < n - 1 and step <= 32 and (
                step == 2 or float(np.hypot(*(p[i + step, :2] - p[i, :2]))) <= 1.6):
            cands.append(i + step)
            step *= 2
        if i + step >= n - 1:
            cands.append(n - 1)
        res = ok(i, cands)
        fail = np.flatnonzero(~res)
        if len(fail):
            lo = i + 1 if fail[0] == 0 else cands[fail[0] - 1]
            hi = cands[fail[0]]
        else:
            lo, hi = cands[-1], -1
            while lo < n - 1:  # all near jumps pass: double while the far ones do too
                j = min(i + 2 * (lo - i), n - 1)
                if not ok(i, [j])[0]:
                    hi = j
                    break
                lo = j
            if hi < 0:
                keep.append(n - 1)
                break
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if ok(i, [mid])[0]:
                lo = mid
            else:
                hi = mid
        i = lo
        keep.append(i)
    return p[keep], np.array([need_of(a, b) for a, b in pairwise(keep)])


def tighten(poses: FloatArray, checker: CollisionChecker, margins: FloatArray,
            sweeps: int = 6, split: float = 0.6) -> FloatArray:
    """Pull a shortcut path taut: each interior vertex moves (x, y only, its heading kept)
    towards the midpoint of its neighbours -- the whole way, half or a quarter of it,
    the largest that keeps both adjacent straight SE(2) segments their margin
    (``margins``, one per segment of ``poses``) from everything -- alternately for the
    odd and the even vertices (so no segment has both ends moved at once), for ``sweeps``
    sweeps or until nothing moves.  Segments longer than ``split`` [m] get a midpoint
    vertex first (with the segment's margin), so that corners can slide along the
    obstacles.  The end vertices and the vertices next to rotations in place stay; the
    segments of every move are checked at <= 1 cm / <= 1 degree (one batched query per
    half sweep and margin), so every segment keeps its margin if it did before.
    """
    p = np.asarray(poses, dtype=float)
    if len(p) < 3 or sweeps <= 0:
        return p.copy()
    d = np.diff(p, axis=0)
    long_ = np.hypot(d[:, 0], d[:, 1]) > split
    rows = [p[0]]
    seg_m: list[float] = []
    for a, b, lg, mg in zip(p[:-1], p[1:], long_, margins, strict=True):
        rows += [0.5 * (a + b), b] if lg else [b]
        seg_m += [float(mg)] * (2 if lg else 1)
    p = np.array(rows)
    m_seg = np.array(seg_m)
    n = len(p)
    d = np.diff(p, axis=0)
    still = np.hypot(d[:, 0], d[:, 1]) < 1e-9  # rotations in place: their ends stay
    fixed = np.zeros(n, dtype=bool)
    fixed[[0, -1]] = True
    fixed[:-1] |= still
    fixed[1:] |= still
    active = ~fixed
    fractions = np.array([1.0, 0.5, 0.25])
    for _ in range(sweeps):
        moved = np.zeros(n, dtype=bool)
        for parity in (1, 2):
            ks = np.arange(parity, n - 1, 2)
            ks = ks[active[ks]]
            if len(ks) == 0:
                continue
            step = 0.5 * (p[ks - 1, :2] + p[ks + 1, :2]) - p[ks, :2]
            big = np.hypot(step[:, 0], step[:, 1]) > 1e-4
            ks, step = ks[big], step[big]
            if len(ks) == 0:
                continue
            nf = len(fractions)
            cand = np.repeat(p[ks], nf, axis=0)
            cand[:, :2] += (fractions[None, :, None] * step[:, None, :]).reshape(-1, 2)
            starts = np.vstack([np.repeat(p[ks - 1], nf, axis=0), cand])
            ends = np.vstack([cand, np.repeat(p[ks + 1], nf, axis=0)])
            samples, which = _fan_pairs(starts, ends)
            need = np.concatenate([np.repeat(m_seg[ks - 1], nf), np.repeat(m_seg[ks], nf)])
            bad = _failing(checker, samples, which, need)
            good = ~(bad[:len(cand)] | bad[len(cand):]).reshape(len(ks), nf)
            has = good.any(axis=1)
            first = np.argmax(good, axis=1)
            for v in np.flatnonzero(has):
                p[ks[v]] = cand[v * nf + first[v]]
            moved[ks[has]] = True
        if not moved.any():
            break
        # Try again where a vertex or a neighbour moved.
        active = ~fixed & (moved | np.roll(moved, 1) | np.roll(moved, -1))
    return p


def _resample(poly: FloatArray, step: float, r: float,
              keep: tuple[int, int]) -> tuple[FloatArray, FloatArray, tuple[float, float]]:
    """Samples of a pose polyline at about ``step`` of the combined parameter
    ``sqrt(ds^2 + (r dtheta)^2)``, always including the vertices ``keep``; returns
    (samples (N, 3), parameter (N,), parameters of the two kept vertices)."""
    d = np.diff(poly, axis=0)
    seg = np.hypot(np.hypot(d[:, 0], d[:, 1]), r * d[:, 2])
    u = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(math.ceil(u[-1] / step), 8)
    ends = (float(u[keep[0]]), float(u[keep[1]]))
    uu = np.linspace(0.0, u[-1], n + 1)
    uu = np.unique(np.concatenate([uu[(np.abs(uu - ends[0]) > 0.3 * step)
                                      & (np.abs(uu - ends[1]) > 0.3 * step)], ends]))
    out = np.column_stack([np.interp(uu, u, poly[:, c]) for c in range(3)])
    return out, uu, ends


@dataclass(frozen=True)
class _Fine:
    """The fitted spline on a fine parameter grid (<= 2.5 mm)."""

    x: FloatArray
    y: FloatArray
    th_plan: FloatArray
    tangent: FloatArray
    moving: np.ndarray
    s: FloatArray
    kappa: FloatArray
    u: FloatArray


@dataclass(frozen=True)
class _Curve:
    """A fitted (x, y, r theta) spline and its first two derivatives (``BSpline``: one
    call evaluates all three coordinates, an order of magnitude faster than ``splev``
    coordinate by coordinate, with the same values)."""

    b0: BSpline
    b1: BSpline
    b2: BSpline

    @classmethod
    def of(cls, tck: tuple[FloatArray, list[FloatArray], int]) -> _Curve:
        t, c, k = tck
        b = BSpline(t, np.column_stack(c), k)
        return cls(b, b.derivative(1), b.derivative(2))


def _fine(curve: _Curve, u_start: float, u_end: float, r: float) -> _Fine:
    n = max(math.ceil((u_end - u_start) / (0.25 * DENSE_STEP_M)), 16)
    uu = np.linspace(u_start, u_end, n + 1)
    x, y, rt = curve.b0(uu).T
    dx, dy, _ = curve.b1(uu).T
    ddx, ddy, _ = curve.b2(uu).T
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    sp = np.hypot(dx, dy)
    moving = sp > 1e-3 * max(float(sp.max()), 1e-12)
    kappa = np.where(moving, (dx * ddy - dy * ddx) / np.maximum(sp, 1e-12) ** 3, 0.0)
    tangent = np.unwrap(np.arctan2(dy, dx))
    return _Fine(x, y, rt / r, tangent, moving, s, kappa, uu)


def _select(f: _Fine, th: FloatArray) -> np.ndarray:
    """Indices of fine samples <= 0.9 cm and <= 0.9 degree apart (both ends included):
    greedily the farthest fine sample within that reach, so every output pose lies on
    the spline (no interpolated poses, whose corners would show as curvature kinks)."""
    ds = np.diff(f.s)
    prog = np.concatenate([[0.0], np.cumsum(np.maximum(ds / DENSE_STEP_M,
                                                        np.abs(np.diff(th)) / DENSE_STEP_RAD))])
    n = len(prog)
    # The farthest reachable sample from every sample at once; then follow the chain.
    nxt = np.searchsorted(prog, prog + 0.9, side="right") - 1
    nxt = np.minimum(np.maximum(nxt, np.arange(1, n + 1)), n - 1).tolist()
    out = [0]
    i = 0
    while i < n - 1:
        i = nxt[i]
        out.append(i)
    return np.array(out)


def _fill(cols: FloatArray, curve: _Curve) -> FloatArray:
    """Insert rows (x, y, theta, s, kappa, u) where neighbours are more than 0.9 cm or
    0.9 degree apart -- only where one fine step is itself that large (fast heading
    blends).  Positions and curvature of the inserted rows are evaluated on the spline
    (so the poses stay on one smooth curve); theta and s are interpolated."""
    d = np.diff(cols, axis=0)
    n = np.maximum(1, np.ceil(np.maximum(np.hypot(d[:, 0], d[:, 1]) / (0.9 * DENSE_STEP_M),
                                         np.abs(d[:, 2]) / (0.9 * DENSE_STEP_RAD)))).astype(int)
    if np.all(n == 1):
        return cols
    seg = np.repeat(np.arange(len(d)), n)
    frac = np.concatenate([np.arange(m) / m for m in n])
    out = np.vstack([cols[seg] + frac[:, None] * d[seg], cols[-1:]])
    new = np.append(frac > 0, False)
    x, y, _ = curve.b0(out[new, 5]).T
    dx, dy, _ = curve.b1(out[new, 5]).T
    ddx, ddy, _ = curve.b2(out[new, 5]).T
    sp = np.maximum(np.hypot(dx, dy), 1e-12)
    out[new, 0], out[new, 1] = x, y
    out[new, 4] = (dx * ddy - dy * ddx) / sp**3
    return out


def _smoothstep(t: FloatArray) -> FloatArray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _tangent_headings(f: _Fine, checker: CollisionChecker, min_clear: float
                      ) -> FloatArray | None:
    """Tangent-aligned headings (apex forward), blended into the planned start and goal
    headings over the first and last 0.3 m and, where the footprint does not fit, into
    the planner's headings; None when no blend fits."""
    th0, th1 = float(f.th_plan[0]), float(f.th_plan[-1])
    tan = f.tangent + 2.0 * math.pi * round((th0 - f.tangent[0]) / (2.0 * math.pi))
    length = float(f.s[-1])
    lb = min(0.3, length / 3.0)
    if lb <= 0:
        return None
    d0 = math.remainder(th0 - tan[0], 2.0 * math.pi)
    d1 = math.remainder(th1 - tan[-1], 2.0 * math.pi)
    base = (tan + d0 * _smoothstep(1.0 - f.s / lb) + d1 * _smoothstep(1.0 - (length - f.s) / lb))
    diff = np.unwrap(np.remainder(f.th_plan - base + math.pi, 2.0 * math.pi) - math.pi)
    alpha = np.where(f.moving, 0.0, 1.0)
    # Clearance of the fine samples at the heading they were last checked with: a round
    # re-checks only the samples whose heading changed (the blend is local).
    seen_th = np.full(len(f.s), np.nan)
    seen_c = np.zeros(len(f.s))
    for it in range(6):
        th = base + alpha * diff
        idx = _select(f, th)
        new = idx[~(seen_th[idx] == th[idx])]
        if len(new):
            seen_c[new] = checker.clearance(np.column_stack([f.x[new], f.y[new], th[new]]),
                                            max(min_clear, 1e-9))
            seen_th[new] = th[new]
        bad = seen_c[idx] < min_clear
        if not bad.any():
            return th
        bad_s = np.sort(f.s[idx][bad])
        j = np.clip(np.searchsorted(bad_s, f.s), 1, len(bad_s) - 1) if len(bad_s) > 1 else None
        if j is None:
            dist = np.abs(f.s - bad_s[0])
        else:
            dist = np.minimum(np.abs(f.s - bad_s[j - 1]), np.abs(f.s - bad_s[j]))
        alpha = np.maximum(alpha, _smoothstep(1.0 - (dist - 0.15 * (it + 1)) / 0.3))
    return None


def smooth_path(raw: FloatArray, checker: CollisionChecker,
                cfg: SmoothingConfig | None = None, heading: str = "planner") -> SmoothedPath:
    """Shortcut, smooth and verify a collision-free raw pose path (N, 3).

    The raw path's consecutive poses must be joined by collision-free straight SE(2)
    segments (the planners guarantee it).  ``heading="planner"`` smooths the raw path's
    headings; ``"tangent"`` points the footprint's apex along the smoothed path wherever
    that fits (blending into the planner's headings elsewhere and into the start and goal
    headings at the ends).  Where the (shortcut) path rotates in place it is split: the
    pieces between are smoothed separately and the rotation is kept as a stop-and-turn
    (constant position, curvature 0), rather than a near-stop of huge curvature.
    The result is verified along the whole path: every returned pose (<= 1 cm and <= 1
    degree apart) and every straight SE(2) segment between consecutive poses, sampled at
    <= 5 mm and <= 1 degree (:func:`segment_clearance`), keeps clearance >=
    ``min(cfg.min_clearance, c_raw / 2)`` where ``c_raw`` is the smallest clearance of the
    raw path (densely sampled); the result's ``min_clearance`` is that minimum.

    Raises
    ------
    NoValidPathCouldBeFound
        No smoothed path passed verification (not even an interpolating one).
    """
    if heading not in ("planner", "tangent"):
        raise ConfigError(f"heading: expected 'planner' or 'tangent', got {heading!r}")
    cfg = cfg or SmoothingConfig()
    raw = np.asarray(raw, dtype=float).copy()
    raw[:, 2] = np.unwrap(raw[:, 2])
    c_raw = float(checker.clearance(densify(raw, DENSE_STEP_M, DENSE_STEP_RAD),
                                    max(2.0 * cfg.min_clearance, 1e-9)).min())
    need = max(min(cfg.min_clearance, 0.5 * c_raw), 0.0)
    short, margins = shortcut_with_margins(raw, checker, cfg.shortcut_margin)
    if cfg.tighten_sweeps:
        short = tighten(short, checker, np.minimum(margins, cfg.tighten_margin),
                        cfg.tighten_sweeps)
    if checker.collides(densify(short, DENSE_STEP_M, DENSE_STEP_RAD), need).any():
        short = raw  # the margin-keeping shortcut failed: fall back on the raw path itself
    parts = _pieces(short, checker, cfg, heading, need, raw_rotations=short is raw)
    if parts is None and short is not raw:
        # A rotation in place of the shortcut path, sampled as it is output, came closer
        # than ``need``: the raw path's own rotations instead.
        short = raw
        parts = _pieces(short, checker, cfg, heading, need, raw_rotations=True)
    if parts is None:
        raise NoValidPathCouldBeFound(
            "smoothing: a rotation in place of the path comes closer than "
            f"{1e3 * need:.2f} mm to an obstacle between its sampled headings")
    if not parts:
        poses = short[:1]
        c_one = checker.clearance(poses)
        return SmoothedPath(poses, np.zeros(1), np.zeros(1), c_one, float(c_one[0]))
    poses_l: list[FloatArray] = []
    s_l: list[FloatArray] = []
    k_l: list[FloatArray] = []
    c_l: list[FloatArray] = []
    s0 = 0.0
    for k, part in enumerate(parts):
        first = 0 if k == 0 else 1  # consecutive parts share their joint pose
        pp = part.poses.copy()
        if poses_l:  # keep theta continuous across the joint
            pp[:, 2] += 2.0 * math.pi * round((poses_l[-1][-1, 2] - pp[0, 2]) / (2.0 * math.pi))
        poses_l.append(pp[first:])
        s_l.append(part.s[first:] + s0)
        k_l.append(part.kappa[first:])
        c_l.append(part.clearance[first:])
        s0 += float(part.s[-1])
    return SmoothedPath(np.vstack(poses_l), np.concatenate(s_l), np.concatenate(k_l),
                        np.concatenate(c_l), min(p.min_clearance for p in parts))


def _pieces(short: FloatArray, checker: CollisionChecker, cfg: SmoothingConfig,
            heading: str, need: float, raw_rotations: bool = False
            ) -> list[SmoothedPath] | None:
    """``short`` split at its rotations in place: the rotations as they are (sampled at
    0.9 of the verification's angular step), the moving pieces smoothed.  None when a
    rotation's output samples come closer than ``need``: the whole path was verified at
    other samples, and a footprint corner 0.35 m from the centre moves 6 mm per degree,
    so a rotation next to an obstacle could pass that check and collide at the poses it
    outputs (found by the narrow-door property test: -0.65 mm, the 4-module robot)."""
    d = np.diff(short, axis=0)
    spin = np.hypot(d[:, 0], d[:, 1]) < 1e-9
    parts: list[SmoothedPath] = []
    i = 0
    n = len(short)
    while i < n - 1:
        j = i
        if spin[i]:
            while j < n - 1 and spin[j]:
                j += 1
            rot = densify(short[i:j + 1], DENSE_STEP_M, 0.9 * DENSE_STEP_RAD)
            c_rot = checker.clearance(rot)
            c_min = path_min_clearance(checker, rot, c_rot)
            # The raw path's own rotations are checked continuously by the planner; a
            # shortcut's must keep the smoother's margin.
            if not c_min >= (0.0 if raw_rotations else need):
                return None
            parts.append(SmoothedPath(rot, np.zeros(len(rot)), np.zeros(len(rot)), c_rot,
                                      c_min))
        else:
            while j < n - 1 and not spin[j]:
                j += 1
            parts.append(_smooth_piece(short[i:j + 1], checker, cfg, heading, need))
        i = j
    return parts


def _smooth_piece(short: FloatArray, checker: CollisionChecker, cfg: SmoothingConfig,
                  heading: str, need: float) -> SmoothedPath:
    """Spline-smooth one piece of the shortcut path that moves at every step."""
    r = max(checker.radius, 1e-3)
    # Straight lead-in and lead-out (along the first and last moves, never output or
    # checked) make the path's ends interior points of the spline: the fit then ends
    # straight instead of curling into the pinned end points.
    lead = 0.3
    d0, d1 = short[1, :2] - short[0, :2], short[-1, :2] - short[-2, :2]
    pre = np.append(short[0, :2] - lead * d0 / np.hypot(*d0), short[0, 2])[None]
    post = np.append(short[-1, :2] + lead * d1 / np.hypot(*d1), short[-1, 2])[None]
    ext_path = np.vstack([pre, short, post])
    i0, i1 = 1, len(short)
    samples, u, (u0, u1) = _resample(ext_path, cfg.sample_step, r, (i0, i1))
    data = [samples[:, 0], samples[:, 1], r * samples[:, 2]]
    w = np.ones(len(u))
    w[np.isin(u, [u0, u1])] = 1e4  # pin the piece's ends (to well under a micrometre)
    tol = cfg.tolerance
    k = 5 if len(u) > 6 else min(3, len(u) - 1)
    for _tighten in range(6):
        wl = w.copy()
        for _relax in range(cfg.max_relax + 1):
            # splprep's s bounds sum((w * residual)^2): with unit weights, n * tol^2.
            tck, _ = splprep(data, u=u, w=wl, s=len(u) * tol * tol, k=k)
            curve = _Curve.of(tck)
            f = _fine(curve, u0, u1, r)
            th = _tangent_headings(f, checker, need) if heading == "tangent" else None
            if th is None:
                th = f.th_plan
            idx = _select(f, th)
            cols = _fill(np.column_stack([f.x[idx], f.y[idx], th[idx], f.s[idx], f.kappa[idx],
                                          f.u[idx]]), curve)
            poses = cols[:, :3]
            # Exact piece end positions, so that pieces join without a gap (headings
            # agree modulo 2 pi; the caller aligns the turns).
            poses[0, :2], poses[-1, :2] = short[0, :2], short[-1, :2]
            clear = checker.clearance(poses, EXACT_BELOW_M)
            if clear.min() >= EXACT_BELOW_M:  # far from everything: the exact minimum
                clear = checker.clearance(poses)
            # Segments that could dip below need or below the poses' minimum are sampled:
            # the others' bounds exceed both, so the minimum below is the path's.
            seg = segment_clearance(checker, poses, clear, max(need, float(clear.min())))
            bad = clear < need
            bad[:-1] |= seg < need
            bad[1:] |= seg < need
            if not bad.any():
                return SmoothedPath(poses, cols[:, 3] - cols[0, 3], cols[:, 4], clear,
                                    min(float(clear.min()), float(seg.min(initial=np.inf))))
            # Pull the fit back towards the shortcut path around the failing poses.
            near = np.zeros(len(u), dtype=bool)
            for hu in np.unique(np.round(cols[bad, 5] / cfg.sample_step)):
                near |= np.abs(u - hu * cfg.sample_step) < 0.3
            wl[near] *= cfg.relax_factor
        tol *= 0.5
    raise NoValidPathCouldBeFound("smoothing could not keep the path collision-free for the "
                                  "footprint; try a larger planner margin")
