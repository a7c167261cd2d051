"""``triswerve benchmark planning``: planning time on ``paper`` and a cluttered random map.

Times (min, median and p99 over repeats; for the side-by-side rows also this thread's
CPU time, what a plan costs when other processes load the cores) of: both planners end
to end as one-shot :func:`~triswerve.planning.planner.plan` calls (everything built
inside: checker, lattice or triangulation) and as a reused
:class:`~triswerve.planning.planner.FootprintPlanner` (lattice built once), timed
interleaved so that load on the machine hits all alike (and two reused ``se2``
variants that trade curvature or time for length:
:attr:`~triswerve.planning.smoothing.SmoothingConfig.tighten_sweeps` = 4, and
:attr:`~triswerve.planning.se2_astar.LatticeConfig.w_clear` = 0.3); the SE(2) planner at several
resolutions; the lattice build and search alone; the triangulation route alone.  With
OMPL installed (the ``bench`` extra), OMPL's BIT* (10 s budget) plans the same query with
the same footprint checker (:mod:`triswerve.benchmarks.ompl_peer`) and each planner's
length is reported against it.  Last, both planners on a generated 1000 x 1000 occupancy
grid at 5 cm (:func:`office_grid`), first plan and reused.  Targets: ``paper`` end to
end <= 100 ms for both planners; length within 1 % of BIT*'s.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from triswerve.benchmarks.ompl_peer import MISSING, ompl_modules, plan_ompl
from triswerve.io import ProgressFn, no_progress
from triswerve.planning.collision import CollisionChecker
from triswerve.planning.grid import OccupancyGrid
from triswerve.planning.maps import Map, load_map, map_from_dict
from triswerve.planning.planner import PLANNERS, FootprintPlanner, PlannedPath, plan
from triswerve.planning.se2_astar import LatticeConfig, build_lattice, plan_lattice
from triswerve.planning.smoothing import SmoothingConfig
from triswerve.planning.triangulation import find_route, triangulate_free_space
from triswerve.robot.params import RobotParams, load_robot
from triswerve.types import JsonObject


def cluttered_map(seed: int = 0, n: int = 25) -> Map:
    """A 6 m x 4 m room with ``n`` random circles, ellipses and boxes (seeded), kept off
    the start (0.5, 0.5) and goal (5.5, 3.5) corners."""
    rng = np.random.default_rng(seed)
    obstacles: list[dict[str, Any]] = []
    while len(obstacles) < n:
        c = rng.uniform([0.7, 0.7], [5.3, 3.3])
        if min(math.dist(c, (0.5, 0.5)), math.dist(c, (5.5, 3.5))) < 0.9:
            continue
        kind = ("circle", "ellipse", "polygon")[len(obstacles) % 3]
        if kind == "circle":
            obstacles.append({"type": "circle", "center": c.tolist(),
                              "radius": float(rng.uniform(0.1, 0.25))})
        elif kind == "ellipse":
            obstacles.append({"type": "ellipse", "center": c.tolist(),
                              "radii": rng.uniform(0.1, 0.3, 2).tolist(),
                              "angle": float(rng.uniform(0, math.pi))})
        else:
            w, h = rng.uniform(0.1, 0.4, 2)
            a = rng.uniform(0, math.pi)
            r = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
            v = c + np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) @ r.T
            obstacles.append({"type": "polygon", "vertices": v.tolist()})
    data = {"name": f"cluttered-{seed}", "bounds": {"xmin": 0.0, "xmax": 6.0, "ymin": 0.0,
                                                   "ymax": 4.0},
            "obstacles": obstacles, "start": [0.5, 0.5, 0.0], "goal": [5.5, 3.5, 0.0]}
    return map_from_dict(data, source="cluttered map")


def office_grid(n: int = 1000, resolution: float = 0.05, seed: int = 0) -> Map:
    """A SLAM-sized occupancy-grid map: ``n`` x ``n`` cells (50 m x 50 m at 5 cm) of 5 m
    rooms, 10 cm walls with a 1 m door in every wall segment, and 400 random furniture
    blocks (seeded)."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((n, n), dtype=bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    room = round(5.0 / resolution)
    door = round(1.0 / resolution)
    for k in range(room, n - 1, room):
        occ[k - 1:k + 1, :] = True
        occ[:, k - 1:k + 1] = True
    for k in range(room, n - 1, room):
        for j in range(0, n - room + 1, room):
            d = j + int(rng.integers(door, room - 2 * door))
            occ[k - 1:k + 1, d:d + door] = False
            d = j + int(rng.integers(door, room - 2 * door))
            occ[d:d + door, k - 1:k + 1] = False
    for _ in range(400):
        r, c = rng.integers(5, n - 25, 2)
        h, w = rng.integers(4, 20, 2)
        occ[r:r + h, c:c + w] = True
    grid = OccupancyGrid(occ, resolution, (0.0, 0.0), source="office grid")
    return Map(f"office-{n}", grid.extent, (), start=(2.5, 2.5, 0.0),
               goal=(n * resolution - 2.5, n * resolution - 2.5, 0.0), source="office grid",
               grid=grid)


def _grid_rows(robot: RobotParams, reps: int) -> list[dict[str, Any]]:
    """Both planners on :func:`office_grid` (lattice 0.1 m: two cells), first plan
    (building the lattice or triangulation) and reused."""
    m = office_grid()
    start, goal = np.array(m.start), np.array(m.goal)
    cfg = LatticeConfig(resolution=0.1)
    rows = []
    for k in PLANNERS:
        p = FootprintPlanner(m, robot, method=k, lattice=cfg)
        t0 = time.perf_counter()
        path = p.plan(start, goal)
        first = time.perf_counter() - t0
        rows.append(_path_row(m, f"{k} plan (first: builds)", _stats([first]), path))
        rows.append(_path_row(m, f"{k} plan (reused planner)",
                              _time(partial(p.plan, start, goal), reps), path))
        rows[-1]["resolution_m"] = rows[-2]["resolution_m"] = 0.1
    return rows


def _stats(ts: list[float], cpu: list[float] | None = None) -> dict[str, float]:
    a = np.array(ts)
    out = {"min_s": float(a.min()), "median_s": float(np.median(a)),
           "p99_s": float(np.percentile(a, 99)), "max_s": float(a.max()),
           "repeats": len(ts)}
    if cpu:  # this thread's CPU time: what the work costs when other processes load the cores
        out |= {"cpu_min_s": float(min(cpu)), "cpu_median_s": float(np.median(cpu))}
    return out


def _time(fn: Callable[[], Any], repeats: int) -> dict[str, float]:
    return _interleaved([fn], repeats)[0]


def _interleaved(fns: list[Callable[[], Any]], repeats: int) -> list[dict[str, float]]:
    """Time each function ``repeats`` times, round-robin (load hits all alike)."""
    ts: list[list[float]] = [[] for _ in fns]
    cpu: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for f, t, c in zip(fns, ts, cpu, strict=True):
            c0, t0 = time.thread_time(), time.perf_counter()
            f()
            t.append(time.perf_counter() - t0)
            c.append(time.thread_time() - c0)
    return [_stats(t, c) for t, c in zip(ts, cpu, strict=True)]


def _path_row(m: Map, what: str, t: dict[str, float], path: PlannedPath) -> dict[str, Any]:
    return {"map": m.name, "what": what, "resolution_m": None, "heading_bins": None, **t,
            "length_m": path.length_m, "max_curvature_per_m": path.max_curvature_per_m,
            "min_clearance_m": path.min_clearance_m, "planner": path.planner}


def _compare(m: Map, robot: RobotParams, start: np.ndarray, goal: np.ndarray, reps: int,
             ompl_s: float) -> list[dict[str, Any]]:
    """Both planners one-shot and reused, interleaved; then OMPL BIT* if installed."""
    reused = {k: FootprintPlanner(m, robot, method=k) for k in PLANNERS}
    taut = FootprintPlanner(m, robot, smoothing=SmoothingConfig(tighten_sweeps=4))
    hug = FootprintPlanner(m, robot, lattice=LatticeConfig(w_clear=0.3))
    for p in (*reused.values(), taut, hug):
        p.plan(start, goal)  # builds (and caches) the lattice and triangulation
    fns: list[Callable[[], PlannedPath]] = []
    names = []
    for k in PLANNERS:
        fns += [partial(plan, m, robot, start, goal, planner=k),
                partial(reused[k].plan, start, goal)]
        names += [f"{k} plan (one-shot)", f"{k} plan (reused planner)"]
    fns += [partial(taut.plan, start, goal), partial(hug.plan, start, goal)]
    names += ["se2 plan (reused, tightened)", "se2 plan (reused, w_clear 0.3)"]
    paths = [f() for f in fns]
    rows = [_path_row(m, n, t, p)
            for n, t, p in zip(names, _interleaved(fns, reps), paths, strict=True)]
    if ompl_modules() is None:
        return rows
    res = plan_ompl(m, robot.footprint, start, goal, planner="BITstar", time_s=ompl_s)
    rows.append({"map": m.name, "what": f"OMPL BIT* ({ompl_s:g} s)", "resolution_m": None,
                 "heading_bins": None, "min_s": res.time_s, "median_s": res.time_s,
                 "p99_s": res.time_s, "max_s": res.time_s, "repeats": 1,
                 "length_m": res.length_m if res.solved else None, "solved": res.solved})
    if res.solved:
        for r in rows[:-1]:
            r["length_vs_bitstar"] = r["length_m"] / res.length_m
    return rows


def _route(m: Map, start: np.ndarray, goal: np.ndarray, fp: np.ndarray) -> Any:
    """The triangulation route alone: triangulate, A* over triangles, funnel."""
    return find_route(triangulate_free_space(m), start[:2], goal[:2], fp)


def run_benchmark(*, quick: bool = False, progress: ProgressFn = no_progress) -> JsonObject:
    """Time the planners; returns a JSON-ready dict (see :func:`format_table`)."""
    robot: RobotParams = load_robot("paper")
    fp = robot.footprint
    maps = [load_map("paper"), cluttered_map(0)]
    resolutions = (0.1, 0.05) if quick else (0.1, 0.05, 0.025)
    reps = 2 if quick else 7
    rows: list[dict[str, Any]] = []
    tasks = len(maps) * (2 * len(resolutions) + 2) + 1
    done = 0
    ompl_s = 2.0 if quick else 10.0
    for m in maps:
        start, goal = np.array(m.start), np.array(m.goal)
        rows += _compare(m, robot, start, goal, reps, ompl_s)
        done += 1
        progress(done, tasks, f"{m.name} planners side by side")
        for res in resolutions:
            path = plan(m, robot, start, goal, planner="se2", resolution=res)
            t = _time(partial(plan, m, robot, start, goal, planner="se2", resolution=res),
                      reps)
            rows.append({"map": m.name, "what": "se2 plan (end to end)", "resolution_m": res,
                         "heading_bins": 36, **t, "length_m": path.length_m,
                         "max_curvature_per_m": path.max_curvature_per_m,
                         "min_clearance_m": path.min_clearance_m})
            done += 1
            progress(done, tasks, f"{m.name} se2 {res}")
            cfg = LatticeConfig(resolution=res)
            ck = CollisionChecker(m, fp)
            lat = build_lattice(m, fp, cfg, ck)
            t_lat = _time(partial(build_lattice, m, fp, cfg, ck), reps)
            t_s = _time(partial(plan_lattice, m, fp, start, goal, cfg, ck, lat), reps)
            rows.append({"map": m.name, "what": "  lattice build", "resolution_m": res,
                         "heading_bins": 36, **t_lat})
            rows.append({"map": m.name, "what": "  lattice search", "resolution_m": res,
                         "heading_bins": 36, **t_s})
            done += 1
            progress(done, tasks, f"{m.name} lattice {res}")

        t = _time(partial(_route, m, start, goal, fp), reps * 3)
        rows.append({"map": m.name, "what": "triangulation route", "resolution_m": None,
                     "heading_bins": None, **t})
        done += 1
        progress(done, tasks, f"{m.name} triangulation route")
    rows += _grid_rows(robot, 1 if quick else 3)
    done += 1
    progress(done, tasks, "office grid")
    notes = [] if ompl_modules() is not None else [MISSING]
    return {"benchmark": "planning", "quick": quick, "robot": robot.name, "rows": rows,
            "notes": notes,
            "targets": {"paper end to end, both planners": "<= 100 ms",
                        "length vs OMPL BIT* (10 s)": "<= 1.01",
                        "triangulation route": "<= 50 ms"}}


def format_table(result: JsonObject) -> str:
    """The benchmark result as a fixed-width text table."""
    doc: Any = result  # the JSON run_benchmark built, read by the keys it wrote
    head = (f"{'map':<12} {'what':<34} {'res [m]':>8} {'min [ms]':>9} {'median [ms]':>12} "
            f"{'p99 [ms]':>10} {'cpu min [ms]':>12} {'length [m]':>10} {'vs BIT*':>8} "
            f"{'max k [1/m]':>11} {'min clr [mm]':>12}")
    lines = [head, "-" * len(head)]
    for r in doc["rows"]:
        res = "" if r.get("resolution_m") is None else f"{r['resolution_m']:.3f}"
        ln = "" if r.get("length_m") is None else f"{r['length_m']:.3f}"
        ratio = "" if "length_vs_bitstar" not in r else f"{r['length_vs_bitstar']:.4f}"
        k = "" if "max_curvature_per_m" not in r else f"{r['max_curvature_per_m']:.2f}"
        c = "" if "min_clearance_m" not in r else f"{r['min_clearance_m'] * 1000:.1f}"
        cpu = "" if "cpu_min_s" not in r else f"{r['cpu_min_s'] * 1e3:.1f}"
        lines.append(f"{r['map']:<12.12} {r['what']:<34} {res:>8} {r['min_s'] * 1e3:>9.1f} "
                     f"{r['median_s'] * 1e3:>12.1f} {r['p99_s'] * 1e3:>10.1f} {cpu:>12} {ln:>10} "
                     f"{ratio:>8} {k:>11} {c:>12}")
    lines += doc.get("notes", [])
    lines.append("targets: " + "; ".join(f"{k} {v}" for k, v in doc["targets"].items()))
    return "\n".join(lines)
