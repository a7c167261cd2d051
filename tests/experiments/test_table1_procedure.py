"""Table 1 the paper's way: the test arcs and the smallest-horizon rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from triswerve.analysis.metrics import TrackingMetrics
from triswerve.errors import ConfigError
from triswerve.experiments.arcs import arc_trajectory
from triswerve.experiments.executor import SerialExecutor
from triswerve.experiments.settings import tiny_settings
from triswerve.experiments.table1 import (
    build_table1,
    smallest_horizon,
    table1_key,
    table1_tasks,
)
from triswerve.experiments.tasks import ControllerSpec, RunResult, run_task
from triswerve.geometry import se2_exp_step
from triswerve.robot.params import load_robot


def test_smallest_horizon_takes_the_first_that_meets_the_threshold() -> None:
    # Non-monotone errors: Np 7 meets 0.01, Np 9 misses again, Np 11 meets.
    hs = [5, 7, 9, 11]
    errs = [0.02, 0.009, 0.012, 0.004]
    assert smallest_horizon(hs, errs, 0.01) == 7
    assert smallest_horizon(hs, errs, 0.005) == 11
    # Order of the inputs does not matter; NaN is a miss; equality is a miss (strict).
    assert smallest_horizon([11, 9, 7, 5], errs[::-1], 0.01) == 7
    assert smallest_horizon([5, 7], [math.nan, 0.003], 0.01) == 7
    assert math.isnan(smallest_horizon([5, 7], [0.01, 0.01], 0.01))
    assert math.isnan(smallest_horizon([5, 7], [0.02, 0.03], 0.01))
    with pytest.raises(ValueError):
        smallest_horizon([5, 7], [0.1], 0.01)


def _metrics(lat_max: float) -> TrackingMetrics:
    return TrackingMetrics(100, 1.0, lat_max, lat_max / 3, 0.1, 0.05, 0.0, 0.0, 0.0,
                           None, None, None, None, None, None, 0)


def test_build_table1_on_a_controlled_sweep() -> None:
    s = tiny_settings()  # kappas (0, 4), horizons (5, 15), threshold 0.01
    fake = {
        table1_key(0.0, 5): 0.002, table1_key(0.0, 15): 0.001,
        table1_key(4.0, 5): 0.030, table1_key(4.0, 15): 0.008,
    }
    results = {k: RunResult(k, ControllerSpec("mpc", np=5), _metrics(v), 0.0)
               for k, v in fake.items()}
    rows = build_table1(results, s)
    assert [r.np_star for r in rows] == [5, 15]
    assert [r.np_star_paper for r in rows] == [5, 15]  # the paper's Table 1 at 0 and 4
    assert rows[1].lateral_max_at_np_star_m == pytest.approx(0.008)
    # Extra thresholds 5 mm and 20 mm: at kappa 4 nothing is below 5 mm -> NaN.
    assert rows[0].np_star_extra == (5, 5)
    assert math.isnan(rows[1].np_star_extra[0]) and rows[1].np_star_extra[1] == 15


def test_arc_geometry_and_controls() -> None:
    v, kappa = 0.6, 4.0
    tr = arc_trajectory(kappa, speed=v, lead_in=1.0, arc_length=1.0)
    # The controls take each sample exactly to the next.
    nxt = se2_exp_step(tr.states[:-1], tr.controls[:-1], tr.dt)
    np.testing.assert_allclose(nxt, tr.states[1:], atol=1e-12)
    on_arc = tr.kappa > 0
    # Curvature steps from 0 to kappa where the arc begins; cruise speed on the arc.
    assert set(np.unique(tr.kappa)) == {0.0, kappa}
    assert np.all(tr.s[on_arc] >= 1.0) and np.all(tr.s[~on_arc] < 1.0)
    inner = np.flatnonzero(on_arc)[1:-1]
    np.testing.assert_allclose(tr.speed[inner], v, rtol=1e-9)
    np.testing.assert_allclose(tr.controls[inner, 2], v * kappa, rtol=1e-9)  # omega = v kappa
    # Every arc point is 1/kappa from the centre (1, 1/kappa).
    r = np.hypot(tr.states[on_arc, 0] - 1.0, tr.states[on_arc, 1] - 1.0 / kappa)
    np.testing.assert_allclose(r, 1.0 / kappa, atol=1e-12)
    with pytest.raises(ConfigError, match="lead_in"):
        arc_trajectory(1.0, speed=1.5, lead_in=0.5, accel=1.0)


def test_procedure_on_a_perfect_plant_picks_np_min() -> None:
    """On the kinematic plant a straight 'arc' is tracked exactly by every horizon, so the
    smallest horizon tried is Np*."""
    params = load_robot("paper")
    s = tiny_settings()
    tasks = [t for t in table1_tasks(params, "kinematic", s) if str(t.key).startswith("table1/k0/")]
    assert [t.controller.np for t in tasks] == [5, 15]
    results = dict(zip([t.key for t in tasks], SerialExecutor().map(run_task, tasks),
                       strict=True))
    for r in results.values():
        assert r.metrics.lateral_error_max_m < 1e-9
    results.update({table1_key(4.0, n): RunResult("x", ControllerSpec("mpc", np=n),
                                                  _metrics(1.0), 0.0) for n in (5, 15)})
    rows = build_table1(results, s)
    assert rows[0].np_star == 5
    assert math.isnan(rows[1].np_star)  # nothing met it: reported as NaN, not invented
