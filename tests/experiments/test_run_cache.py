"""Each distinct run of a reproduction runs (and is timed) once; Table 1's search gives the
table of the full grid; run keys are records with the names results.json always had."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from triswerve.analysis.metrics import TrackingMetrics
from triswerve.experiments import table1 as t1mod
from triswerve.experiments import timing as timing_mod
from triswerve.experiments.arcs import arc_trajectory
from triswerve.experiments.cache import RunCache
from triswerve.experiments.executor import SerialExecutor
from triswerve.experiments.runs import experiment_key, seed_key
from triswerve.experiments.settings import tiny_settings
from triswerve.experiments.tasks import (
    ControllerSpec,
    RunKey,
    RunResult,
    RunTask,
    accuracy_view,
    run_record,
    run_task,
)
from triswerve.experiments.timing import ComputeSummary, TimingStats, timing_pass
from triswerve.experiments.tradeoff import tradeoff_key, tuned_key
from triswerve.robot.params import load_robot

PARAMS = load_robot("paper")
TRAJ = arc_trajectory(2.0, lead_in=0.3, arc_length=0.3)


def _task(key: str, label: str = "", seed: int = 3, np_: int = 8,
          keep_trace: bool = False) -> RunTask:
    return RunTask(key, PARAMS, TRAJ, "kinematic", ControllerSpec("mpc", np=np_, nc=5,
                                                                  label=label),
                   seed=seed, keep_trace=keep_trace)


class CountingExecutor(SerialExecutor):
    def __init__(self) -> None:
        self.jobs = 0

    def map(self, fn, tasks, progress=lambda *a: None):  # type: ignore[no-untyped-def]
        self.jobs += len(tasks)
        return super().map(fn, tasks, progress)


def test_run_record_is_what_determines_the_result() -> None:
    a = _task("a")
    assert run_record(a) == run_record(_task("b", label="MPC long", keep_trace=True))
    assert run_record(a) != run_record(_task("a", seed=4))
    assert run_record(a) != run_record(_task("a", np_=9))
    other = replace(a, trajectory=arc_trajectory(2.5, lead_in=0.3, arc_length=0.3))
    assert run_record(a) != run_record(other)


def test_cache_runs_each_record_once_under_every_name() -> None:
    ex, cache = CountingExecutor(), RunCache()
    first = cache.run(ex, [_task("a"), _task("b", label="named"), _task("c", seed=4)])
    assert ex.jobs == 2 and cache.ran == 2 and cache.requested == 3
    assert first["b"].key == "b" and first["b"].controller.label == "named"
    assert accuracy_view(first["a"])["cmd_twist"] == accuracy_view(first["b"])["cmd_twist"]
    assert first["a"].trace is None
    # A later pass reuses known records; one that asks for a trace runs again, once.
    again = cache.run(ex, [_task("d"), _task("e", keep_trace=True),
                           _task("f", keep_trace=True)])
    assert ex.jobs == 3 and again["d"].trace is None and again["e"].trace is not None
    assert again["f"].trace is not None
    want = run_task(_task("x"))
    assert np.array_equal(again["d"].cmd_twist, want.cmd_twist)
    with pytest.raises(RuntimeError, match="duplicate"):
        cache.run(ex, [_task("a"), _task("a")])


def test_timing_replays_a_run_named_twice_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[str] = []

    def fake(task, meas, commands=None, accounting="prebuilt"):  # type: ignore[no-untyped-def]
        calls.append(accounting)
        return np.full(len(meas), 100.0), 10.0

    monkeypatch.setattr(timing_mod, "replay_timing", fake)
    tasks = [_task("a"), _task("b", label="named"), _task("c", seed=4)]
    results = RunCache().run(SerialExecutor(), tasks)
    stats = timing_pass(tasks, results, repeats=3)
    assert len(calls) == 2 * 3 * 2  # two records, three repeats, two accountings
    assert stats["a"] == stats["b"] and set(stats) == {"a", "b", "c"}


def _metrics(lat_max: float) -> TrackingMetrics:
    return TrackingMetrics(100, 1.0, lat_max, lat_max / 3, 0.1, 0.05, 0.0, 0.0, 0.0,
                           None, None, None, None, None, None, 0)


def test_table1_search_gives_the_full_grids_table(monkeypatch: pytest.MonkeyPatch) -> None:
    # Non-monotone errors per curvature over Np 5..10; thresholds 10 mm (main), 5, 20.
    errors = {0.0: [0.004, 0.003, 0.002, 0.002, 0.002, 0.002],
              2.0: [0.030, 0.015, 0.009, 0.012, 0.006, 0.0045],
              4.0: [0.050, 0.040, 0.030, 0.025, 0.022, 0.021]}
    cfg = replace(tiny_settings(), kappas=tuple(errors), table1_horizons=tuple(range(5, 11)))

    def fake(task: RunTask) -> RunResult:
        assert isinstance(task.key, RunKey) and task.key.kappa is not None
        lat = errors[task.key.kappa][task.controller.np - 5]  # type: ignore[operator]
        return RunResult(task.key, task.controller, _metrics(lat), 0.0)

    monkeypatch.setattr(t1mod, "run_task", fake)
    tasks = t1mod.table1_tasks(PARAMS, "kinematic", cfg)
    full = {t.key: fake(t) for t in tasks}
    found = {r.key: r for s in t1mod.table1_searches(PARAMS, "kinematic", cfg)
             for r in t1mod.run_arc_search(s)}
    assert repr(t1mod.build_table1(found, cfg)) == repr(t1mod.build_table1(full, cfg))
    ran = {(k.kappa, k.np) for k in found}  # type: ignore[union-attr]
    # kappa 0 meets 5 mm at once; kappa 2 at Np 10 (every Np); kappa 4 never: all run.
    assert ran == {(0.0, 5), (0.0, 10), *((2.0, n) for n in range(5, 11)),
                   *((4.0, n) for n in range(5, 11))}
    rows = t1mod.build_table1(found, cfg)
    assert rows[1].np_star == 7 and rows[1].np_star_extra == (10, 6)
    assert math.isnan(rows[2].np_star)
    sweep = t1mod.sweep_array(found, cfg)
    assert len(sweep) == len(ran)


def test_run_keys_are_records_with_the_old_names() -> None:
    spec = ControllerSpec("mpc", np=10, nc=5, increments="error", r_scale=0.1)
    assert str(experiment_key("complex", "total", "MPC")) == "exp/complex/total/MPC"
    assert str(seed_key("error", "DMPC", 2)) == "seed/complex/error/DMPC/s2"
    assert str(t1mod.table1_key(4.5, 12)) == "table1/k4.5/np12"
    assert str(tradeoff_key(spec)) == "tradeoff/MPC Np=10 Nc=5/error/r0.1"
    assert str(tuned_key(spec)) == "tuned/MPC Np=10 Nc=5/error/r0.1"
    k = experiment_key("straight", "total", "DMPC")
    assert (k.group, k.experiment, k.semantics, k.controller) == ("exp", "straight", "total",
                                                                  "DMPC")
    assert k == experiment_key("straight", "total", "DMPC") and len({k, k}) == 1
    with pytest.raises(ValueError, match="group"):
        RunKey("nonsense")


def test_compute_summary_of_both_accountings() -> None:
    pb = TimingStats(100.0, 4.0, 150.0, 180.0, 200.0, 110.0, 3000.0, 1000, 5)
    on = TimingStats(130.0, 6.0, 170.0, 190.0, 220.0, 135.0, 0.0, 1000, 5)
    c = ComputeSummary.from_stats({"prebuilt": pb, "online": on})
    assert c.cost("prebuilt") == (pytest.approx(103.0), 4.0)
    assert c.cost("online") == (130.0, 6.0)
    assert (c.p99_us, c.max_us, c.online_max_us) == (150.0, 200.0, 220.0)
    empty = ComputeSummary.from_stats(None)
    assert all(math.isnan(v) for v in (*empty.cost("prebuilt"), *empty.cost("online")))
