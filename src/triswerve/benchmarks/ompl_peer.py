"""OMPL as a side-by-side peer of the planning benchmark (optional: ``pip install
'triswerve[bench]'``).

OMPL plans in SE(2) with triswerve's own footprint checker: a state is valid when the
footprint keeps ``margin`` from everything (:meth:`CollisionChecker.collides`), a motion
when its straight SE(2) interpolation (shortest turn) is valid at <= 1 cm / <= 1 degree
-- the spacing triswerve's smoother verifies at -- checked in one batched call.  The
length compared is that of the path's (x, y) polyline, as for triswerve's paths; the
SO(2) part's weight in OMPL's distance is ``heading_weight`` (a small weight: the
objective is then essentially the (x, y) length too).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from triswerve.planning.collision import CollisionChecker
from triswerve.planning.maps import Map
from triswerve.planning.se2_astar import densify
from triswerve.types import FloatArray

MISSING = "OMPL peer skipped: install the 'bench' extra (pip install 'triswerve[bench]')"
"""What the benchmark says when OMPL is not installed."""


def ompl_modules() -> tuple[ModuleType, ModuleType] | None:
    """``(ompl.base, ompl.geometric)``, or None when OMPL is not installed."""
    try:
        from ompl import base, geometric, util
    except ImportError:
        return None
    util.setLogLevel(util.LOG_WARN)  # OMPL logs every improvement at INFO (library: quiet)
    return base, geometric


@dataclass(frozen=True)
class OmplResult:
    """One OMPL plan."""

    planner: str
    """OMPL planner name (``"BITstar"``, ``"RRTConnect"``)."""
    solved: bool
    """Whether an exact solution was found in the time budget."""
    time_s: float
    """Wall-clock time of the solve (and simplification) [s]."""
    length_m: float
    """Length of the (x, y) polyline [m] (NaN when not solved)."""
    poses: FloatArray
    """The path's states (N, 3) ``[x, y, theta]``, theta continuous (empty when not solved)."""


def plan_ompl(world_map: Map, footprint: FloatArray, start: FloatArray, goal: FloatArray, *,
              planner: str = "BITstar", time_s: float = 10.0, margin: float = 0.005,
              simplify: bool = False, heading_weight: float = 0.01) -> OmplResult:
    """Plan with OMPL's ``planner`` for ``time_s`` seconds (the whole budget for the
    asymptotically optimal BIT*, until the first solution for RRTConnect).

    Raises
    ------
    ImportError
        OMPL is not installed (the message names the extra).
    """
    mods = ompl_modules()
    if mods is None:
        raise ImportError(MISSING)
    ob, og = mods
    checker = CollisionChecker(world_map, footprint)
    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    xmin, xmax, ymin, ymax = world_map.bounds
    bounds.setLow(0, xmin)
    bounds.setHigh(0, xmax)
    bounds.setLow(1, ymin)
    bounds.setHigh(1, ymax)
    space.setBounds(bounds)
    space.setSubspaceWeight(1, heading_weight)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()

    def valid(s: Any) -> bool:
        return not bool(checker.collides(np.array([[s.getX(), s.getY(), s.getYaw()]]),
                                         margin)[0])

    class BatchedMotions(ob.MotionValidator):  # type: ignore[name-defined]
        """Straight SE(2) motions checked in one batched call."""

        def checkMotion(self, a: Any, b: Any) -> bool:
            pa = np.array([a.getX(), a.getY(), a.getYaw()])
            pb = np.array([b.getX(), b.getY(), pa[2] + math.remainder(b.getYaw() - pa[2],
                                                                        2 * math.pi)])
            return not bool(checker.collides(densify(np.vstack([pa, pb])), margin).any())

    ss.setStateValidityChecker(valid)
    validator = BatchedMotions(si)
    si.setMotionValidator(validator)
    st, gl = space.allocState(), space.allocState()
    for state, p in ((st, start), (gl, goal)):
        state.setX(float(p[0]))
        state.setY(float(p[1]))
        state.setYaw(float(math.remainder(p[2], 2 * math.pi)))
    ss.setStartAndGoalStates(st, gl)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(getattr(og, planner)(si))
    t0 = time.perf_counter()
    status = ss.solve(time_s)
    solved = bool(status) and ss.haveExactSolutionPath()
    if solved and simplify:
        ss.simplifySolution()
    dt = time.perf_counter() - t0
    if not solved:
        return OmplResult(planner, False, dt, math.nan, np.zeros((0, 3)))
    path = ss.getSolutionPath()
    poses = np.array([[path.getState(i).getX(), path.getState(i).getY(),
                       path.getState(i).getYaw()] for i in range(path.getStateCount())])
    poses[:, 2] = np.unwrap(poses[:, 2])
    length = float(np.hypot(*np.diff(poses[:, :2], axis=0).T).sum())
    return OmplResult(planner, True, dt, length, poses)
