"""``triswerve reproduce``: every file, identical accuracy for any executor, DMPC's horizon.

The quick run (the CLI itself) runs once per module; the executor comparisons use the
tiny settings with figures off.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from triswerve.cli import main
from triswerve.control.config import DmpcConfig
from triswerve.control.horizon import HorizonLaw
from triswerve.experiments.executor import DaskExecutor, ProcessExecutor, SerialExecutor
from triswerve.experiments.report import findings
from triswerve.experiments.reproduce import TRACE_COLUMNS, reproduce
from triswerve.experiments.settings import tiny_settings
from triswerve.experiments.table1 import table1_tasks
from triswerve.experiments.table2 import COLUMNS as TABLE2_COLUMNS
from triswerve.experiments.tasks import accuracy_view, run_task
from triswerve.experiments.tradeoff import COLUMNS as TRADEOFF_COLUMNS
from triswerve.robot.params import load_robot

FILES = ["table1.csv", "table1.png", "table1_sweep.csv", "horizon_fit.json", "table2.csv",
         "table2.md", "tradeoff.csv", "tradeoff.png", "straight_overlay.png",
         "straight_heading.png", "complex_overlay.png", "complex_horizon.png",
         "complex_lateral.png", "complex_heading.png", "complex_manoeuvre.png",
         "complex_tangent_overlay.png", "complex_tangent_heading.png", "traces.csv",
         "results.json", "REPORT.md"]


def _read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    with open(path, newline="") as f:
        header = next(csv.reader(f))
    return header, rows


@pytest.fixture(scope="module")
def quick_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("quick")
    assert main(["reproduce", "--quick", "--jobs", "2", "--out", str(out)]) == 0
    return out


def test_quick_writes_every_file_with_its_columns(quick_out: Path) -> None:
    for name in FILES:
        p = quick_out / name
        assert p.is_file() and p.stat().st_size > 0, name
        if name.endswith(".png"):
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert p.stat().st_size < 300_000
    header, rows = _read_csv(quick_out / "table1.csv")
    assert header[:6] == ["kappa_per_m", "np_star", "np_star_paper", "lateral_max_at_np_star_m",
                          "lateral_max_at_np_min_m", "lateral_max_at_np_max_m"]
    assert [float(r["kappa_per_m"]) for r in rows] == [0.0, 2.0, 4.0, 5.0]
    for r in rows:  # Np* is a horizon tried, or NaN; never outside the range
        v = float(r["np_star"])
        assert math.isnan(v) or v in (5, 7, 9, 11, 13, 15)
        if not math.isnan(v):
            assert float(r["lateral_max_at_np_star_m"]) < 0.01
    header, rows = _read_csv(quick_out / "table2.csv")
    assert header == TABLE2_COLUMNS
    methods = {(r["source"], r["experiment"], r["method"], r["increments"]) for r in rows}
    four = ("MPC", "MPC Np=15", "DMPC", "Preview")
    for exp in ("complex", "complex_tangent", "straight"):
        assert {("ours", exp, m, "total") for m in four} <= methods
    # --quick runs the error-increment semantics on the complex curve only.
    assert {("ours", "complex", m, "error") for m in four} <= methods
    assert not any(m[1] != "complex" and m[3] == "error" for m in methods)
    assert ("paper", "complex", "DMPC", "") in methods
    for r in rows:
        if r["source"] == "ours" and r["increments"] == "total" \
                and r["experiment"] == "complex" and r["method"] in four:  # the timed runs
            med = float(r["compute_median_us"])
            assert med > 0 and float(r["compute_p99_us"]) >= med
            assert float(r["compute_max_us"]) >= float(r["compute_p999_us"]) >= \
                float(r["compute_p99_us"])
            assert float(r["prebuild_amortised_us"]) > 0 and float(r["online_median_us"]) > 0
            assert float(r["compute_spread_us"]) >= 0
        elif r["source"] == "ours":
            assert math.isnan(float(r["compute_median_us"]))
    header, rows = _read_csv(quick_out / "tradeoff.csv")
    assert header == TRADEOFF_COLUMNS
    assert {r["increments"] for r in rows} == {"total", "error"}
    names = {r["controller"] for r in rows}
    assert {"MPC Np=5 Nc=Np", "MPC Np=15 Nc=Np", "MPC Np=15 Nc=5", "MPC Np=20 Nc=5", "DMPC",
            "Preview"} <= names
    # One R factor: nothing is tuned, the sweep runs on the reported seed (with several,
    # R is chosen on seed 110 and the tuned rows rerun on 10: test_r_is_tuned_on_...).
    assert {(r["tuned"], r["seed"]) for r in rows} == {("0", "10"), ("1", "10")}
    header, _ = _read_csv(quick_out / "traces.csv")
    assert header == TRACE_COLUMNS
    fits = json.loads((quick_out / "horizon_fit.json").read_text())
    for which in ("paper", "ours"):
        for method in ("gradient_descent", "least_squares"):
            f = fits[which][method]
            assert {"b0", "b1", "residual_rms", "residuals_steps"} <= set(f)
    # Gradient descent and least squares agree on the paper's table.
    assert fits["paper"]["methods_agree"]["b0_diff"] < 1e-3
    report = (quick_out / "REPORT.md").read_text()
    for name in FILES:
        if name.endswith(".png"):
            assert f"]({name})" in report, name
    assert "62.94" in report and "MPC baseline" in report


def test_dmpc_horizon_follows_the_curvature_ahead(quick_out: Path) -> None:
    _, rows = _read_csv(quick_out / "traces.csv")
    run = [r for r in rows if r["experiment"] == "complex" and r["increments"] == "total"
           and r["controller"] == "DMPC"]
    assert len(run) > 1000
    np_ = np.array([float(r["np"]) for r in run])
    look = np.array([float(r["kappa_lookahead_per_m"]) for r in run])
    # The law saturates at kappa_max = 4 1/m, so compare with the clipped curvature.
    corr = np.corrcoef(np_, np.minimum(look, 4.0))[0, 1]
    assert corr > 0.8
    straight = look < 0.15  # law(0.15) rounds to Np_min
    assert straight.sum() > 100
    assert np.all(np_[straight] == 5)
    assert np_.max() > 8 and np.all((np_ >= 5) & (np_ <= 15))
    # Step by step it is the law of the library default at the look-ahead curvature
    # (the CSV rounds kappa to 1e-5 1/m, which may move a step across a rounding edge).
    d = DmpcConfig()
    law = HorizonLaw(b0=d.b0, b1=d.b1, np_min=d.np_min, np_max=d.np_max, kappa_max=d.kappa_max)
    diff = np.abs(np_ - law.horizon(look))
    assert diff.max() <= 1 and np.mean(diff == 0) > 0.99
    # Fixed-horizon MPC keeps its horizon.
    mpc = [float(r["np"]) for r in rows if r["experiment"] == "complex"
           and r["controller"] == "MPC"]
    assert set(mpc) == {10.0}


def _views(res) -> dict[str, dict]:  # type: ignore[no-untyped-def]
    return {k: accuracy_view(r) for k, r in res.runs.items()}


def _strip_compute(rows: list) -> list:  # type: ignore[type-arg]
    out = []
    for r in rows:
        d = dict(r.__dict__)
        d.pop("compute")
        out.append(d)
    return out


@pytest.fixture(scope="module")
def tiny_pair(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    tmp_path = tmp_path_factory.mktemp("tiny")
    s = tiny_settings()
    a = reproduce(tmp_path / "j1", settings=s, executor=SerialExecutor(), figures_on=False)
    b = reproduce(tmp_path / "j2", settings=s, executor=ProcessExecutor(2), figures_on=False)
    return tmp_path, a, b


def _with_timing(res, rng: np.random.Generator, noise: float):  # type: ignore[no-untyped-def]
    """``res`` with every compute number replaced by a model of the true cost (online
    grows 20 % of Np=5's per step of Np, prebuilt is flat) times (1 + U(-noise, noise)),
    and spreads of 4 % of the value times U(0.5, 1.5)."""
    def cost(np_mean: float, online: bool) -> float:
        true = 100.0 + (20.0 if online else 0.5) * (np_mean - 5.0)
        return true * (1.0 + rng.uniform(-noise, noise))

    def spread(v: float) -> float:
        return 0.04 * v * rng.uniform(0.5, 1.5)

    t2 = []
    for r in res.table2:
        if not math.isfinite(r.compute.median_us):
            t2.append(r)
            continue
        hz = float(r.horizon.split("mean ")[1].rstrip(")")) if "mean" in r.horizon else \
            float(r.horizon.split()[0].split("=")[1])
        pre, onl = cost(hz, False), cost(hz, True)
        t2.append(replace(r, compute=replace(r.compute, median_us=pre, spread_us=spread(pre),
                                             amortised_us=0.01 * pre, online_median_us=onl)))
    tr = []
    for r in res.tradeoff:
        if not r.tuned:
            tr.append(r)
            continue
        pre, onl = cost(r.horizon_mean, False), cost(r.horizon_mean, True)
        tr.append(replace(r, compute=replace(r.compute, median_us=pre, spread_us=spread(pre),
                                             amortised_us=0.0, online_median_us=onl,
                                             online_spread_us=spread(onl))))
    return replace(res, table2=t2, tradeoff=tr)


def test_findings_do_not_change_with_timing_noise(tiny_pair) -> None:  # type: ignore[no-untyped-def]
    _, a, _ = tiny_pair
    rng = np.random.default_rng(7)
    texts = [findings(_with_timing(a, rng, 0.02)) for _ in range(4)]
    assert all(t == texts[0] for t in texts)
    joined = "\n".join(texts[0])
    assert "µs" not in joined  # no raw compute number in the findings
    # ... while a real difference in compute is stated: the online cost grows with Np.
    assert "and dearer than it condensing online" in joined
    assert "on the front" in joined or "dominated" in joined


def test_results_identical_for_one_and_two_jobs(tiny_pair) -> None:  # type: ignore[no-untyped-def]
    tmp_path, a, b = tiny_pair
    assert _views(a) == _views(b)
    assert repr(a.table1) == repr(b.table1)  # NaN-aware exact comparison
    assert a.fits == b.fits
    assert repr(_strip_compute(a.table2)) == repr(_strip_compute(b.table2))
    assert repr(_strip_compute(a.tradeoff)) == repr(_strip_compute(b.tradeoff))
    assert (tmp_path / "j1" / "table1.csv").read_text() == \
        (tmp_path / "j2" / "table1.csv").read_text()


def test_dask_local_cluster_gives_the_same_sub_sweep() -> None:
    distributed = pytest.importorskip("distributed")
    tasks = table1_tasks(load_robot("paper"), "mujoco", tiny_settings())[:4]
    local = ProcessExecutor(2).map(run_task, tasks)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = DaskExecutor(client=client).map(run_task, tasks)
    assert [accuracy_view(r) for r in remote] == [accuracy_view(r) for r in local]


def test_every_builtin_robot_gets_a_complex_curve() -> None:
    from triswerve.experiments.reproduce import complex_poses, experiment_trajectories
    from triswerve.robot.params import BUILTIN_ROBOTS

    for name in BUILTIN_ROBOTS:
        params = load_robot(name)
        poses, scale = complex_poses(params)
        assert scale >= 1.0 and np.all(np.isfinite(poses))
        # The paper map's start (0, 0) and goal (0, 3), scaled with the map.
        assert np.allclose(poses[0, :2], 0.0, atol=1e-6)
        assert np.allclose(poses[-1, :2], (0.0, 3.0 * scale), atol=1e-6)
        trajs = experiment_trajectories(params, tiny_settings())
        assert set(trajs) == {"straight", "complex", "complex_tangent"}
        if name == "paper":
            assert scale == 1.0
        else:  # swerve4's square does not pass the triangle's gaps
            assert scale > 1.0 and "scaled" in trajs["complex"].name
