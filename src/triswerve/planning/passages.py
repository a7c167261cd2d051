"""Narrow passages the lattice cannot resolve: crossed exactly, the rooms on the lattice.

A door a little wider than the footprint's smallest width is passable only at (nearly)
one heading and one lateral position; a lattice of 5 cm and 10 degrees rarely has a
node line there.  When the lattice finds no path, :func:`bridge_passages` takes the
free-space triangulation's route (whose edges are all at least the footprint's smallest
width plus twice the margin: a necessary condition), finds the *narrow* stretches of it
(consecutive crossed edges shorter than the footprint's largest width plus twice the
margin plus two lattice steps: where not every heading and position fits), and crosses
each with an exact straight translation: along the stretch's centre line (the midpoints
of edges joining two parallel wall faces lie on it), at the heading that puts the
footprint's narrowest width across it (then headings by increasing width), shifted
sideways so that the footprint's extent is centred on the line.  The crossing is checked
exactly with the margin; the lattice plans the wide parts between the crossings (from
start to the first crossing's entry pose, between crossings, to the goal).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from triswerve.errors import NoValidPathCouldBeFound, PlanningError
from triswerve.geometry import rotation
from triswerve.planning.collision import CollisionChecker, footprint_width, max_width, min_width
from triswerve.planning.se2_astar import LatticeConfig, segments_hit
from triswerve.planning.triangulation import FreeSpaceTriangulation, find_route
from triswerve.types import FloatArray

LatticePlanner = Callable[[FloatArray, FloatArray], FloatArray]
"""``(start, goal) -> raw pose path (N, 3)`` on the lattice (raises PlanningError)."""


def _stretches(widths: FloatArray, narrow: float) -> list[tuple[int, int]]:
    """Index ranges ``[i, j]`` of consecutive portals shorter than ``narrow`` [m]."""
    short = widths < narrow
    out, i = [], 0
    while i < len(short):
        if short[i]:
            j = i
            while j + 1 < len(short) and short[j + 1]:
                j += 1
            out.append((i, j))
            i = j + 1
        else:
            i += 1
    return out


def _crossings(footprint: FloatArray, checker: CollisionChecker, a: FloatArray,
               b: FloatArray, normal: FloatArray, margin: float,
               n_headings: int = 72) -> list[FloatArray]:
    """Collision-free straight crossings ``[[entry], [exit]]`` (2, 3) of the stretch from
    centre point ``a`` to ``b`` (``normal``: the stretch's direction when a == b), the
    narrowest across first."""
    d = b - a
    length = float(np.hypot(d[0], d[1]))
    u = d / length if length > 1e-6 else normal / np.linalg.norm(normal)
    n = np.array([-u[1], u[0]])
    across = math.atan2(n[1], n[0])
    _, phi_min = min_width(footprint)
    # Headings th with the body direction phi across the stretch: th = across - phi.
    cands = [across - phi_min, across - phi_min + math.pi]
    scan = across - np.linspace(-math.pi, math.pi, n_headings, endpoint=False)
    cands += list(scan[np.argsort(footprint_width(footprint, across - scan))])
    out = []
    for th in cands:
        fp = footprint @ rotation(th).T
        pn, pu = fp @ n, fp @ u
        off = -0.5 * float(pn.max() + pn.min())
        # Out of the stretch far enough that the footprint has left it, plus the margin
        # and a lattice-independent 3 cm.
        p_in = a + off * n - (float(pu.max()) + margin + 0.03) * u
        p_out = b + off * n - (float(pu.min()) - margin - 0.03) * u
        seg = np.array([[*p_in, th], [*p_out, th]])
        if not segments_hit(checker, seg, margin).any():
            out.append(seg)
            if len(out) >= 3:
                break
    return out


def bridge_passages(footprint: FloatArray, checker: CollisionChecker,
                    ft: FreeSpaceTriangulation, start: FloatArray, goal: FloatArray,
                    cfg: LatticeConfig, lattice: LatticePlanner) -> FloatArray:
    """A raw pose path (N, 3) through the narrow stretches of the triangulation route,
    every segment collision-free (the crossings checked here, the rest by the lattice).

    Raises
    ------
    NoValidPathCouldBeFound
        No route, or a stretch has no crossing the lattice can join.
    """
    route = find_route(ft, start[:2], goal[:2], footprint, cfg.margin)
    narrow = max_width(footprint) + 2.0 * cfg.margin + 2.0 * cfg.resolution
    stretches = _stretches(route.portal_widths, narrow)
    if not stretches:
        raise NoValidPathCouldBeFound("the lattice found no path and the triangulation route "
                                      "has no narrow passage to cross exactly")
    pieces: list[FloatArray] = []
    cur = start
    for i, j in stretches:
        pa, pb = route.portals[i], route.portals[j]
        a, b = pa.mean(axis=0), pb.mean(axis=0)
        edge = pa[0] - pa[1]
        normal = np.array([edge[1], -edge[0]])  # right-handed: (left - right) turned -90
        last_err: PlanningError | None = None
        for seg in _crossings(footprint, checker, a, b, normal, cfg.margin):
            th = float(seg[0, 2])
            seg[:, 2] = cur[2] + math.remainder(th - cur[2], 2 * math.pi)
            try:
                before = lattice(cur, seg[0])
            except PlanningError as e:
                last_err = e
                continue
            pieces += [before, seg[1:]]
            cur = seg[1]
            break
        else:
            raise NoValidPathCouldBeFound(
                f"no exact crossing of the narrow passage near ({a[0]:.2f}, {a[1]:.2f}) "
                f"that the lattice can join" + (f" ({last_err})" if last_err else ""))
    pieces.append(lattice(cur, goal))
    out = pieces[0]
    for p in pieces[1:]:
        q = p.copy()
        q[:, 2] += 2 * math.pi * round((out[-1, 2] - q[0, 2]) / (2 * math.pi))
        same = np.allclose(q[0], out[-1], atol=1e-12)
        out = np.vstack([out, q[1:] if same else q])
    return out
