"""Table 1 the paper's way: for each curvature, the smallest fixed Np that tracks an arc
with max |lateral error| below a threshold (paper §4.3: 0.01 m).

The arcs are :func:`triswerve.experiments.arcs.arc_trajectory` (straight lead-in, then a
curvature step): the entry transient is where the horizon matters.  Every (kappa, Np)
pair is one task; all runs of one curvature share one noise seed (common random
numbers), so horizons are compared on the same disturbance.

The paper's procedure is a search: Np rises until the error is below the threshold.
:class:`ArcSearch` does that per curvature, up to the first Np that meets the tightest
threshold (then it meets every looser one too, so each threshold's smallest Np is among
the runs made), and runs the largest Np as well (the table reports its error).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources

import numpy as np

from triswerve.experiments.arcs import arc_trajectory
from triswerve.experiments.settings import ReproductionSettings
from triswerve.experiments.tasks import (
    ControllerSpec,
    RunKey,
    RunResult,
    RunTask,
    TaskKey,
    run_task,
)
from triswerve.robot.params import RobotParams


def smallest_horizon(horizons: Sequence[int], errors: Sequence[float],
                     threshold: float) -> float:
    """The smallest horizon whose error is strictly below ``threshold``.

    The errors need not fall monotonically with the horizon: the smallest horizon that
    meets the threshold is taken even if a larger one misses it again.

    Parameters
    ----------
    horizons : sequence of int
        Horizons tried [steps], any order.
    errors : sequence of float
        The error [m] measured with each (NaN counts as a miss).
    threshold : float
        Threshold [m].

    Returns
    -------
    float
        The horizon [steps], or NaN when none meets the threshold (reported as
        "> largest horizon tried", never extrapolated).
    """
    if len(horizons) != len(errors):
        raise ValueError(f"{len(horizons)} horizons but {len(errors)} errors")
    ok = [h for h, e in zip(horizons, errors, strict=True) if math.isfinite(e) and e < threshold]
    return float(min(ok)) if ok else math.nan


@dataclass(frozen=True)
class Table1Row:
    """One curvature of Table 1."""

    kappa_per_m: float
    """Arc curvature [1/m]."""
    np_star: float
    """Smallest Np meeting the main threshold [steps]; NaN if none tried did."""
    np_star_paper: float
    """The paper's Np* at this curvature [steps]; NaN if the paper has no entry."""
    lateral_max_at_np_star_m: float
    """max |lateral error| with Np* [m] (NaN when Np* is NaN)."""
    lateral_max_at_np_min_m: float
    """max |lateral error| with the smallest Np tried [m]."""
    lateral_max_at_np_max_m: float
    """max |lateral error| with the largest Np tried [m]."""
    np_star_extra: tuple[float, ...]
    """Np* under each extra threshold (``settings.extra_thresholds_m``) [steps]."""


def paper_table1() -> dict[float, float]:
    """The paper's Table 1 as printed: kappa [1/m] -> Np* [steps]."""
    text = resources.files("triswerve.data").joinpath("paper_table1.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    return {float(r["kappa_per_m"]): float(r["np_star"]) for r in rows}


def table1_key(kappa: float, np_: int) -> RunKey:
    """Task key of one arc run."""
    return RunKey("table1", kappa=float(kappa), np=int(np_))


@dataclass(frozen=True)
class ArcSearch:
    """The arc runs of one curvature: Np upward until one meets ``threshold_m``, then the
    largest Np (:func:`run_arc_search`)."""

    tasks: tuple[RunTask, ...]
    """One run per Np tried, in ascending Np (the last one, the largest, always runs)."""
    threshold_m: float
    """The tightest threshold [m]: the search stops at the first Np below it."""


def run_arc_search(search: ArcSearch) -> list[RunResult]:
    """The runs of ``search`` (module-level so that worker processes can import it)."""
    *lower, top = search.tasks
    out = []
    for task in lower:
        out.append(run_task(task))
        if out[-1].metrics.lateral_error_max_m < search.threshold_m:
            break
    out.append(run_task(top))
    return out


def table1_searches(params: RobotParams, plant: str, settings: ReproductionSettings
                    ) -> list[ArcSearch]:
    """One :class:`ArcSearch` per curvature, over :func:`table1_tasks`."""
    tasks = table1_tasks(params, plant, settings)
    n = len(settings.table1_horizons)
    order = sorted(range(n), key=lambda j: settings.table1_horizons[j])
    return [ArcSearch(tuple(tasks[i * n + j] for j in order), min(settings.thresholds_m))
            for i in range(len(settings.kappas))]


def table1_tasks(params: RobotParams, plant: str, settings: ReproductionSettings
                 ) -> list[RunTask]:
    """One fixed-Np MPC run (Nc = Np, total-increment bounds) per (kappa, Np)."""
    tasks = []
    for i, kappa in enumerate(settings.kappas):
        traj = arc_trajectory(kappa, speed=settings.arc_speed, lead_in=settings.arc_lead_in,
                              arc_length=settings.arc_length)
        for np_ in settings.table1_horizons:
            spec = ControllerSpec("mpc", np=np_, nc=None)
            tasks.append(RunTask(key=table1_key(kappa, np_), params=params, trajectory=traj,
                                 plant=plant, controller=spec, seed=settings.seed + 1000 + i))
    return tasks


def build_table1(results: dict[TaskKey, RunResult], settings: ReproductionSettings
                 ) -> list[Table1Row]:
    """Table 1 from the finished arc runs (every Np of the grid, or those an
    :class:`ArcSearch` ran: the same table)."""
    paper = paper_table1()
    rows = []
    for kappa in settings.kappas:
        horizons = [n for n in sorted(settings.table1_horizons)
                    if table1_key(kappa, n) in results]
        errs = [results[table1_key(kappa, n)].metrics.lateral_error_max_m for n in horizons]
        star = smallest_horizon(horizons, errs, settings.threshold_m)
        extra = tuple(smallest_horizon(horizons, errs, t) for t in settings.extra_thresholds_m)
        at_star = errs[horizons.index(int(star))] if math.isfinite(star) else math.nan
        rows.append(Table1Row(kappa_per_m=float(kappa), np_star=star,
                              np_star_paper=paper.get(float(kappa), math.nan),
                              lateral_max_at_np_star_m=at_star,
                              lateral_max_at_np_min_m=errs[0],
                              lateral_max_at_np_max_m=errs[-1], np_star_extra=extra))
    return rows


def table1_columns(settings: ReproductionSettings) -> list[str]:
    """Header of ``table1.csv``."""
    extra = [f"np_star_below_{1e3 * t:g}mm" for t in settings.extra_thresholds_m]
    return ["kappa_per_m", "np_star", "np_star_paper", "lateral_max_at_np_star_m",
            "lateral_max_at_np_min_m", "lateral_max_at_np_max_m", *extra]


def table1_array(rows: Sequence[Table1Row]) -> np.ndarray:
    """The rows of ``table1.csv`` as a float array (NaN where no Np met a threshold)."""
    return np.array([[r.kappa_per_m, r.np_star, r.np_star_paper, r.lateral_max_at_np_star_m,
                      r.lateral_max_at_np_min_m, r.lateral_max_at_np_max_m, *r.np_star_extra]
                     for r in rows], dtype=float)


def sweep_array(results: dict[TaskKey, RunResult], settings: ReproductionSettings) -> np.ndarray:
    """Every arc run: kappa, Np, lateral max / RMSE [m], heading max [deg]."""
    out = []
    for kappa in settings.kappas:
        for n in sorted(settings.table1_horizons):
            if table1_key(kappa, n) not in results:  # above the search's stop
                continue
            m = results[table1_key(kappa, n)].metrics
            out.append([kappa, n, m.lateral_error_max_m, m.lateral_error_rmse_m,
                        m.heading_error_max_deg])
    return np.array(out, dtype=float)


SWEEP_COLUMNS = ["kappa_per_m", "np", "lateral_max_m", "lateral_rmse_m", "heading_max_deg"]
"""Header of ``table1_sweep.csv``."""
