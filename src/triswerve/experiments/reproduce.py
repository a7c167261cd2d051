"""Reproduce the paper's experiments (Xu et al. 2025, §4): the Python API behind
``triswerve reproduce``.

:func:`reproduce` runs, in order (each distinct closed loop once,
:class:`~triswerve.experiments.cache.RunCache`):

1. through the executor (any number of workers, results in task order): the Table-1
   searches (per curvature, Np upward to the tightest threshold, and the largest Np),
   the straight-line, complex-curve and tangent-heading complex-curve experiments (MPC
   baseline, MPC Np = 15 Nc = 5, DMPC and our preview horizon, both increment
   semantics) and the trade-off's R sweep (on its own seed) — :func:`_untuned_runs`;
2. the fits of the horizon law to the paper's Table 1 and to ours (and of our preview
   law, over Np 5..20, to ours), then (executor again) DMPC with the law fitted to our
   table, and in the trade-off the preview horizon with its fitted law
   (:func:`_own_law_runs`);
3. (executor) every tuned trade-off controller on the reported seed (:func:`_tuned_runs`);
4. in this process, serially, the timing pass of the runs whose compute a finding
   compares, both accountings (:func:`_timings`, :mod:`~triswerve.experiments.timing`);
5. the files: tables (CSV / Markdown / JSON), figures and ``REPORT.md``.

Accuracy results depend only on the tasks (each seeded by itself), never on the
executor; only compute times do.
"""

from __future__ import annotations

import csv
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from triswerve.errors import ConfigError
from triswerve.experiments import figures, table1, table2, tradeoff
from triswerve.experiments.cache import RunCache
from triswerve.experiments.executor import Executor, SerialExecutor
from triswerve.experiments.fits import HorizonFits, fitted_law, horizon_fits
from triswerve.experiments.runs import (
    EXPERIMENT_SEED_STEP,
    EXPERIMENTS,
    experiment_key,
    plant_seeds,
    seed_key,
)
from triswerve.experiments.settings import (
    ReproductionSettings,
    default_settings,
    quick_settings,
)
from triswerve.experiments.tasks import (
    ControllerSpec,
    RunKey,
    RunResult,
    RunTask,
    TaskKey,
    run_task_log,
)
from triswerve.experiments.timing import ComputeSummary, TimingStats, timing_pass
from triswerve.io import ProgressFn, atomic_open, no_progress, write_csv, write_json
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams, load_robot
from triswerve.types import FloatArray

TIMED_SEMANTICS = "total"
"""The increment semantics whose runs are timed (see :func:`reproduce`, step 4)."""
STRAIGHT_ZOOM_X = (2.55, 2.80)
"""The paper's Fig. 7 zoom segment along the straight line [m]."""


@dataclass(frozen=True)
class PlantChoice:
    """The plant a reproduction ran on, and why."""

    name: str
    """Plant name."""
    reason: str
    """Why this plant (what the report says)."""


@dataclass(frozen=True)
class ReproductionResult:
    """Everything :func:`reproduce` measured and wrote."""

    out_dir: Path
    """Where the files are."""
    plant: PlantChoice
    """Plant used."""
    settings: ReproductionSettings
    """Sweep sizes and fixed choices."""
    executor: str
    """Executor description (e.g. ``processes x2``)."""
    table1: list[table1.Table1Row]
    """Our Table 1."""
    fits: HorizonFits
    """Content of ``horizon_fit.json``."""
    table2: list[table2.Table2Row]
    """Table 2 rows (paper and ours)."""
    tradeoff: list[tradeoff.TradeoffRow]
    """Trade-off rows."""
    runs: dict[TaskKey, RunResult]
    """Every run by task key."""
    timings: dict[TaskKey, dict[str, TimingStats]]
    """Serial-pass compute times by task key and accounting."""
    files: list[Path] = field(default_factory=list)
    """Files written."""
    wall_s: float = 0.0
    """Wall time of the whole reproduction [s]."""


def choose_plant(requested: str | None, params: RobotParams) -> PlantChoice:
    """The plant to use: ``requested``, or MuJoCo if it builds, else ``actuated``."""
    from triswerve.sim.factory import PLANTS, make_plant

    if requested is not None:
        if requested not in PLANTS:
            raise ConfigError(f"plant '{requested}': unknown; expected one of "
                              f"{', '.join(PLANTS)}")
        make_plant(params, requested)  # fail early with the plant's own error
        return PlantChoice(requested, "requested with --plant")
    try:
        make_plant(params, "mujoco")
    except Exception as e:  # any failure to build the physics model: fall back
        return PlantChoice("actuated", f"default; MuJoCo plant unavailable ({e})")
    return PlantChoice("mujoco", "default: the MuJoCo physics plant builds, and a run costs "
                                 "about as much as on the actuated plant (under 1 s for the "
                                 "complex curve), so the budget holds")


def truncate(traj: Trajectory, steps: int | None) -> Trajectory:
    """The first ``steps`` samples of ``traj`` (all of it for None)."""
    if steps is None or steps >= len(traj):
        return traj
    s = slice(0, steps)
    return Trajectory(t=traj.t[s], states=traj.states[s], controls=traj.controls[s],
                      kappa=traj.kappa[s], s=traj.s[s], dt=traj.dt,
                      name=f"{traj.name} (first {steps} samples)")


def experiment_trajectories(params: RobotParams, settings: ReproductionSettings
                            ) -> dict[str, Trajectory]:
    """The straight line (paper: 8 m, 1.5 m/s) and the complex curve."""
    from triswerve.reference import load_trajectory, trajectory_from_path

    if settings.straight_length is None:
        straight = load_trajectory("straight", params)
    else:
        straight = trajectory_from_path(
            params, np.array([[0.0, 0.0], [settings.straight_length, 0.0]]), speed=1.5,
            name=f"straight {settings.straight_length:g} m")
    from triswerve.reference.builtin import COMPLEX_SMOOTHING

    poses, scale = complex_poses(params)
    if scale == 1.0:
        complex_ = load_trajectory("complex", params)
    else:
        complex_ = trajectory_from_path(params, poses[:, :2], heading=poses[:, 2],
                                        smoothing=COMPLEX_SMOOTHING,
                                        name=f"complex (map scaled x{scale:.2f})")
    complex_ = truncate(complex_, settings.complex_steps)
    tangent = truncate(trajectory_from_path(params, poses[:, :2], heading="tangent",
                                            dt=complex_.dt, smoothing=COMPLEX_SMOOTHING,
                                            name="complex path, tangent heading"),
                       settings.complex_steps)
    return {"straight": straight, "complex": complex_, "complex_tangent": tangent}


def complex_poses(params: RobotParams) -> tuple[FloatArray, float]:
    """The complex curve's planned poses (M, 3) for ``params``, and the map's scale.

    The ``paper`` map's gaps are sized for the paper's triangle.  A robot whose footprint
    does not pass them gets the map scaled by its circumradius over the triangle's (and
    more, in steps of 10 %, until a path is found): the path is planned for the footprint
    shrunk by that factor on the original map, then its positions scaled back up, which is
    the same as planning the real footprint on the scaled map.
    """
    from triswerve.errors import NoValidPathCouldBeFound
    from triswerve.planning.builtin import complex_path_poses

    try:
        return np.asarray(complex_path_poses(params), dtype=float), 1.0
    except NoValidPathCouldBeFound:
        pass
    fp = np.asarray(params.footprint, dtype=float)
    pos = np.asarray(params.module_positions, dtype=float)
    ref = np.asarray(RobotParams.paper().footprint, dtype=float)
    scale = max(float(np.max(np.hypot(*fp.T)) / np.max(np.hypot(*ref.T))), 1.0)
    for _ in range(5):
        try:
            # The whole robot shrunk (modules with the footprint, so that it stays a
            # valid robot: its modules inside its footprint).
            small = replace(params, footprint=fp / scale, module_positions=pos / scale)
            poses = np.asarray(complex_path_poses(small), dtype=float).copy()
        except NoValidPathCouldBeFound:
            scale *= 1.1
            continue
        poses[:, :2] *= scale
        return poses, scale
    raise NoValidPathCouldBeFound(f"complex curve: no path on the paper map for robot "
                                  f"'{params.name}', even scaled x{scale:.2f}")


def baseline_spec(settings: ReproductionSettings) -> ControllerSpec:
    """The MPC baseline of Table 2 (the paper does not give its horizon)."""
    return ControllerSpec("mpc", np=settings.baseline_np, nc=settings.baseline_nc, label="MPC")


def long_spec(settings: ReproductionSettings) -> ControllerSpec:
    """MPC Np = 15, Nc = 5: the strongest fixed horizon at about DMPC's compute."""
    return ControllerSpec("mpc", np=settings.np_max, nc=settings.small_nc,
                          label=f"MPC Np={settings.np_max}")


def preview_spec(settings: ReproductionSettings, law: tuple[float, float] | None = None,
                 label: str = "Preview") -> ControllerSpec:
    """Our preview-demand horizon (:class:`~triswerve.control.horizon.PreviewHorizon`,
    default law :func:`~triswerve.control.horizon.preview_law`), Nc = small_nc."""
    return ControllerSpec("preview", nc=settings.small_nc, law=law, label=label,
                          np_min=settings.np_min, np_max=settings.preview_np_max,
                          kappa_max=settings.kappa_max)


def dmpc_spec(settings: ReproductionSettings, law: tuple[float, float] | None = None,
              label: str = "DMPC") -> ControllerSpec:
    """DMPC with the library defaults (law fit to the paper's Table 1, look-ahead
    Np_max, Nc = 5), or with ``law`` = (b0, b1)."""
    return ControllerSpec("dmpc", nc=settings.small_nc, law=law, label=label,
                          np_min=settings.np_min, np_max=settings.np_max,
                          kappa_max=settings.kappa_max)


def _experiment_tasks(params: RobotParams, plant: str, trajs: dict[str, Trajectory],
                      specs: list[ControllerSpec], seed: int,
                      experiments: tuple[str, ...] = EXPERIMENTS,
                      semantics: tuple[str, ...] = tradeoff.SEMANTICS) -> list[RunTask]:
    tasks = []
    for i, exp in enumerate(EXPERIMENTS):
        if exp not in experiments:
            continue
        for sem in semantics:
            for spec in specs:
                s = replace(spec, increments=sem)
                tasks.append(RunTask(key=experiment_key(exp, sem, s.name), params=params,
                                     trajectory=trajs[exp], plant=plant, controller=s,
                                     seed=seed + EXPERIMENT_SEED_STEP * i,
                                     keep_trace=True))
    return tasks


def _seed_tasks(params: RobotParams, plant: str, traj: Trajectory,
                specs: list[ControllerSpec], seeds: tuple[int, ...]) -> list[RunTask]:
    return [RunTask(key=seed_key(sem, spec.name, sd), params=params, trajectory=traj,
                    plant=plant, controller=replace(spec, increments=sem),
                    seed=sd + EXPERIMENT_SEED_STEP)
            for sd in seeds for sem in tradeoff.SEMANTICS for spec in specs]


def _tradeoff_tasks(params: RobotParams, plant: str, traj: Trajectory,
                    specs: list[ControllerSpec], settings: ReproductionSettings, *,
                    tuned: bool = False) -> list[RunTask]:
    """The R sweep's runs (on the tuning seed) or, ``tuned``, the tuned controllers' runs
    on the complex experiment's seed."""
    seeds = plant_seeds(settings)
    key = tradeoff.tuned_key if tuned else tradeoff.tradeoff_key
    return [RunTask(key=key(s), params=params, trajectory=traj, plant=plant, controller=s,
                    seed=seeds["complex"] if tuned else seeds["r_sweep"]) for s in specs]


def _staged(progress: ProgressFn, stage: str) -> ProgressFn:
    def report(done: int, total: int, what: str) -> None:
        progress(done, total, f"{what} ({stage})")

    return report


def _table2_rows(runs: dict[TaskKey, RunResult],
                 timings: dict[TaskKey, dict[str, TimingStats]],
                 specs: list[ControllerSpec]) -> list[table2.Table2Row]:
    rows = table2.paper_rows()
    for exp in ("complex", "complex_tangent", "straight"):
        for sem in tradeoff.SEMANTICS:
            for spec in specs:
                key = experiment_key(exp, sem, spec.name)
                if key not in runs:
                    continue
                m = runs[key].metrics
                if spec.kind == "mpc":
                    hz = f"Np={spec.np} Nc={spec.nc if spec.nc is not None else spec.np}"
                else:
                    hz = f"{m.horizon_min}..{m.horizon_max} (mean {m.horizon_mean:.1f})"
                rows.append(table2.Table2Row(
                    exp, "ours", spec.name, sem, hz, m.lateral_error_max_m,
                    m.lateral_error_rmse_m, m.heading_error_max_deg, m.heading_error_rmse_deg,
                    compute=ComputeSummary.from_stats(timings.get(key))))
    return table2.with_improvements(rows)


def _write_text_csv(path: Path, header: list[str], rows: list[list[str]]) -> None:
    with atomic_open(path, newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def _fmt_cell(v: table2.CsvCell) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return format(v, ".9g")
    return str(v)


def reproduce(out_dir: str | Path, *, plant: str | None = None, quick: bool = False,
              settings: ReproductionSettings | None = None, robot: str | RobotParams = "paper",
              executor: Executor | None = None, progress: ProgressFn = no_progress,
              figures_on: bool = True, bags: bool = False) -> ReproductionResult:
    """Run the reproduction and write its files into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created if missing).
    plant : {"mujoco", "actuated", "kinematic"}, optional
        Simulated robot; default MuJoCo if it builds, else ``actuated``.
    quick : bool
        Use :func:`~triswerve.experiments.settings.quick_settings` (ignored when
        ``settings`` is given).
    settings : ReproductionSettings, optional
        Explicit sweep sizes (e.g. ``tiny_settings()`` in tests).
    robot : str or RobotParams
        A built-in robot name, a robot TOML file, or parameters.
    executor : Executor, optional
        Runs the sweeps (default: serial in this process).
    progress : ProgressFn
        ``(done, total, label)`` callback.
    figures_on : bool
        Write the PNG figures (tests that only compare numbers switch them off).
    bags : bool
        Also write every Table-2 run as a ROS 2 bag, ``bags/<run>.mcap``
        (:func:`write_task_bags`; the ``[ros]`` extra).

    Returns
    -------
    ReproductionResult
    """
    t_start = time.perf_counter()
    cfg = settings or (quick_settings() if quick else default_settings())
    params = robot if isinstance(robot, RobotParams) else load_robot(robot)
    choice = choose_plant(plant, params)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sn = _Session(params, choice.name, cfg, experiment_trajectories(params, cfg),
                  executor or SerialExecutor(), progress)
    runs, base_specs, trade_specs = _untuned_runs(sn)
    t1 = table1.build_table1(runs, cfg)
    fits = horizon_fits(t1, cfg)
    own_specs, own_trade = _own_law_runs(sn, runs, fits)
    specs, trade_specs = base_specs + own_specs, trade_specs + own_trade
    tuned_tasks = _tuned_runs(sn, runs, trade_specs)
    timings = _timings(sn, runs, base_specs, tuned_tasks)
    seeds = plant_seeds(cfg)
    parts = _Parts(t1=t1, fits=fits, t2=_table2_rows(runs, timings, specs),
                   trows=tradeoff.tradeoff_rows(trade_specs, runs, timings, seeds["r_sweep"],
                                                seeds["complex"]), runs=runs, specs=specs)
    files = _write_tables(out, sn, parts)

    def wrote(path: Path) -> Path:
        files.append(path)
        return path

    if figures_on:
        _write_figures(out, runs, sn.trajs, t1, table1.sweep_array(runs, cfg), fits,
                       parts.trows, cfg, wrote)
    if bags:
        files += write_task_bags(sn.experiment_tasks(specs, semantics=(TIMED_SEMANTICS,)),
                                 out / "bags", _staged(progress, "bags"))
    result = ReproductionResult(out_dir=out, plant=choice, settings=cfg,
                                executor=sn.executor.name, table1=t1, fits=fits,
                                table2=parts.t2, tradeoff=parts.trows, runs=runs,
                                timings=timings, files=files,
                                wall_s=time.perf_counter() - t_start)
    write_json(wrote(out / "results.json"), _results_json(result))
    from triswerve.experiments.report import write_report

    wrote(write_report(result, out / "REPORT.md", figures_on=figures_on))
    return replace(result, files=files, wall_s=time.perf_counter() - t_start)


@dataclass
class _Session:
    """What every step of one :func:`reproduce` shares: the robot, plant, settings and
    references, and the runs so far (each distinct run once, :class:`RunCache`)."""

    params: RobotParams
    plant: str
    cfg: ReproductionSettings
    trajs: dict[str, Trajectory]
    executor: Executor
    progress: ProgressFn
    cache: RunCache = field(default_factory=RunCache)

    def run(self, tasks: list[RunTask], stage: str,
            searches: list[table1.ArcSearch] | None = None) -> dict[TaskKey, RunResult]:
        """Results of ``tasks`` (and ``searches``) through the executor."""
        return self.cache.run(self.executor, tasks, _staged(self.progress, stage),
                              searches or [])

    def experiment_tasks(self, specs: list[ControllerSpec],
                         experiments: tuple[str, ...] = EXPERIMENTS,
                         semantics: tuple[str, ...] = tradeoff.SEMANTICS) -> list[RunTask]:
        """Table 2's runs of ``specs`` ('error' semantics on ``cfg.error_experiments``)."""
        tasks = []
        for exp in experiments:
            sems = tuple(sem for sem in semantics
                         if sem != "error" or exp in self.cfg.error_experiments)
            tasks += _experiment_tasks(self.params, self.plant, self.trajs, specs,
                                       self.cfg.seed, (exp,), sems)
        return tasks

    def tradeoff_tasks(self, specs: list[ControllerSpec], *, tuned: bool = False
                       ) -> list[RunTask]:
        """The trade-off's runs of ``specs`` on the complex curve."""
        return _tradeoff_tasks(self.params, self.plant, self.trajs["complex"], specs,
                               self.cfg, tuned=tuned)


@dataclass(frozen=True)
class _Parts:
    """The tables of one reproduction, before they are written."""

    t1: list[table1.Table1Row]
    fits: HorizonFits
    t2: list[table2.Table2Row]
    trows: list[tradeoff.TradeoffRow]
    runs: dict[TaskKey, RunResult]
    specs: list[ControllerSpec]


def _untuned_runs(sn: _Session) -> tuple[dict[TaskKey, RunResult], list[ControllerSpec],
                                         list[ControllerSpec]]:
    """Step 1, everything that does not need our Table 1: the Table-1 searches, Table 2's
    runs, the trade-off's R sweep and the extra seeds.  Returns the runs, Table 2's
    controllers and the sweep's."""
    cfg = sn.cfg
    base_specs = [baseline_spec(cfg), long_spec(cfg), dmpc_spec(cfg), preview_spec(cfg)]
    trade_specs = tradeoff.sweep(tradeoff.tradeoff_controllers(cfg, None), cfg)
    tasks = (sn.experiment_tasks(base_specs) + sn.tradeoff_tasks(trade_specs)
             + _seed_tasks(sn.params, sn.plant, sn.trajs["complex"],
                           [baseline_spec(cfg), dmpc_spec(cfg)], cfg.extra_seeds))
    runs = sn.run(tasks, "table 1, experiments, trade-off",
                  table1.table1_searches(sn.params, sn.plant, cfg))
    return runs, base_specs, trade_specs


def _own_law_runs(sn: _Session, runs: dict[TaskKey, RunResult], fits: HorizonFits
                  ) -> tuple[list[ControllerSpec], list[ControllerSpec]]:
    """Step 2: DMPC with the law fitted to our Table 1 in Table 2, and the trade-off's
    variants with our fitted laws (added to ``runs``).  Returns the added Table-2
    controllers and sweep controllers (none when our table could not be fitted)."""
    cfg = sn.cfg
    own = fitted_law(fits, "ours")
    if own is None:
        return [], []
    own_spec = dmpc_spec(cfg, own, "DMPC own law")
    own_trade = [s for s in tradeoff.sweep(tradeoff.tradeoff_controllers(
                     cfg, own, fitted_law(fits, "preview")), cfg)
                 if s.label in ("DMPC own law", "Preview own law")]
    runs.update(sn.run(sn.experiment_tasks([own_spec]) + sn.tradeoff_tasks(own_trade),
                       "DMPC with our law"))
    return [own_spec], own_trade


def _tuned_runs(sn: _Session, runs: dict[TaskKey, RunResult],
                trade_specs: list[ControllerSpec]) -> list[RunTask]:
    """Step 3: every tuned controller (R chosen on the sweep's seed) on the reported seed
    (added to ``runs``; with one R the sweep ran on the reported seed, and its runs are
    these).  Returns their tasks."""
    tuned = tradeoff.tuned_specs(trade_specs, runs)
    tasks = sn.tradeoff_tasks(list(tuned.values()), tuned=True)
    runs.update(sn.run(tasks, "tuned controllers"))
    return tasks


def _timings(sn: _Session, runs: dict[TaskKey, RunResult], base_specs: list[ControllerSpec],
             tuned_tasks: list[RunTask]) -> dict[TaskKey, dict[str, TimingStats]]:
    """Step 4, compute times: replayed serially here, after the parallel work, under both
    accountings, for the runs whose compute a finding compares (Table 2's controllers on
    the timed experiments, every tuned trade-off controller); 'total' semantics only (the
    QP's shape, not the bound's semantics, sets the compute; timing both would double
    the pass).  A run asked for under two names is replayed once."""
    cfg = sn.cfg
    exp_tasks = sn.experiment_tasks(base_specs, cfg.timed_experiments, (TIMED_SEMANTICS,))
    trade_timed = [t for t in tuned_tasks if t.controller.increments == TIMED_SEMANTICS]
    if cfg.timing_repeats == cfg.tradeoff_timing_repeats:
        return timing_pass(exp_tasks + trade_timed, runs, cfg.timing_repeats,
                           _staged(sn.progress, "timing"))
    timings = timing_pass(exp_tasks, runs, cfg.timing_repeats,
                          _staged(sn.progress, "timing, Table 2"))
    timings.update(timing_pass(trade_timed, runs, cfg.tradeoff_timing_repeats,
                               _staged(sn.progress, "timing, trade-off")))
    return timings


def _write_tables(out: Path, sn: _Session, parts: _Parts) -> list[Path]:
    """Step 5: the CSV, Markdown and JSON tables and the traces; the files written."""
    cfg = sn.cfg
    write_csv(out / "table1.csv", table1.table1_columns(cfg), table1.table1_array(parts.t1))
    write_csv(out / "table1_sweep.csv", table1.SWEEP_COLUMNS,
              table1.sweep_array(parts.runs, cfg))
    write_json(out / "horizon_fit.json", parts.fits)
    _write_text_csv(out / "table2.csv", table2.COLUMNS, table2.csv_rows(parts.t2))
    with atomic_open(out / "table2.md") as f:
        f.write(table2.markdown(parts.t2))
    _write_text_csv(out / "tradeoff.csv", tradeoff.COLUMNS,
                    [[_fmt_cell(v) for v in tradeoff.csv_values(r)] for r in parts.trows])
    traces = _write_traces(out, parts.runs)
    return [out / n for n in ("table1.csv", "table1_sweep.csv", "horizon_fit.json",
                              "table2.csv", "table2.md", "tradeoff.csv")] + [traces]


def bag_name(key: TaskKey) -> str:
    """A file name for a run key (``exp/straight/total/MPC Np=10 Nc=Np`` ->
    ``straight-total-MPC-Np=10-Nc=Np.mcap``)."""
    return re.sub(r"[^\w.=]+", "-", str(key).removeprefix("exp/")).strip("-") + ".mcap"


def write_task_bags(tasks: list[RunTask], folder: Path, progress: ProgressFn = no_progress
                    ) -> list[Path]:
    """Re-run ``tasks`` here (each is deterministic: its own seed) and write each run as
    ``folder/<run>.mcap`` (:func:`triswerve.ros.write_run_mcap`); the sweeps keep no
    logs, their workers may be on other machines."""
    from triswerve.ros import write_run_mcap

    files = []
    for done, task in enumerate(tasks, start=1):
        path = folder / bag_name(task.key)
        write_run_mcap(path, run_task_log(task), task.trajectory, task.params)
        files.append(path)
        progress(done, len(tasks), "bags")
    return files


TRACE_COLUMNS = ["experiment", "increments", "controller", "k", "t", "x", "y", "theta",
                 "lateral_m", "heading_rad", "kappa_per_m", "kappa_lookahead_per_m", "np"]
"""Header of ``traces.csv``: every step of every Table-2 run."""


def _write_traces(out: Path, runs: dict[TaskKey, RunResult]) -> Path:
    path = out / "traces.csv"
    with atomic_open(path, newline="") as f:
        w = csv.writer(f)
        w.writerow(TRACE_COLUMNS)
        for key, r in runs.items():
            if not isinstance(key, RunKey) or key.group != "exp" or r.trace is None:
                continue
            exp, sem, name = key.experiment, key.semantics, key.controller
            tr = r.trace
            for k in range(len(tr.t)):
                w.writerow([exp, sem, name, k, f"{tr.t[k]:.2f}",
                            *(f"{v:.6f}" for v in tr.true_pose[k]), f"{tr.lateral[k]:.7f}",
                            f"{tr.heading[k]:.7f}", f"{tr.kappa[k]:.5f}",
                            f"{tr.kappa_lookahead[k]:.5f}", int(tr.horizon[k])])
    return path


def _write_figures(out: Path, runs: dict[TaskKey, RunResult], trajs: dict[str, Trajectory],
                   t1: list[table1.Table1Row], sweep: np.ndarray, fits: HorizonFits,
                   trows: list[tradeoff.TradeoffRow], cfg: ReproductionSettings,
                   wrote: Callable[[Path], Path]) -> None:
    figures.plot_table1(t1, sweep, fits, cfg, wrote(out / "table1.png"))
    figures.plot_tradeoff(trows, wrote(out / "tradeoff.png"))
    sem = "total"
    for exp in EXPERIMENTS:
        pair = {n: runs[experiment_key(exp, sem, n)].trace for n in ("MPC", "DMPC", "Preview")
                if experiment_key(exp, sem, n) in runs}
        tr = {n: t for n, t in pair.items() if t is not None}
        traj = trajs[exp]
        if exp == "straight":
            x0, x1 = STRAIGHT_ZOOM_X
            if traj.states[-1, 0] < x1:  # short test straights: zoom on their middle
                mid = 0.5 * traj.states[-1, 0]
                x0, x1 = mid - 0.125, mid + 0.125
            ys = np.concatenate([t.true_pose[:, 1][(t.true_pose[:, 0] > x0)
                                                   & (t.true_pose[:, 0] < x1)]
                                 for t in tr.values()] + [np.zeros(1)])
            h = max(float(np.max(np.abs(ys))) * 1.3, 5e-4)
            zoom: tuple[float, float, float, float] | None = (x0, x1, -h, h)
        else:
            zoom = None
        what = (f"{traj.name}: MPC Np={cfg.baseline_np} Nc={cfg.baseline_nc}, DMPC, "
                f"Preview")
        figures.plot_overlay(traj, tr, wrote(out / f"{exp}_overlay.png"), zoom=zoom,
                             title=f"tracking, {what}",
                             inset=(0.52, 0.55, 0.45, 0.4) if exp == "straight"
                             else (0.56, 0.56, 0.42, 0.42))
        figures.plot_error(tr, wrote(out / f"{exp}_heading.png"), which="heading",
                           title=f"heading error: {what}")
        if exp == "complex":
            figures.plot_error(tr, wrote(out / "complex_lateral.png"), which="lateral",
                               title=f"lateral error: {what}")
            figures.plot_horizon(tr["DMPC"], wrote(out / "complex_horizon.png"),
                                 title="curvature and DMPC horizon along the complex curve")
            man = {n: runs[experiment_key(exp, sem, n)].trace
                   for n in ("MPC", long_spec(cfg).name, "DMPC", "Preview")
                   if experiment_key(exp, sem, n) in runs}
            d = tr["DMPC"]
            t_peak = float(d.t[int(np.argmax(np.abs(d.lateral)))])
            figures.plot_manoeuvre({n: t for n, t in man.items() if t is not None},
                                   wrote(out / "complex_manoeuvre.png"), t_peak=t_peak,
                                   title=f"{traj.name}: around DMPC's largest lateral error")


def _results_json(r: ReproductionResult) -> dict[str, object]:
    def nan_none(v: object) -> object:
        return None if isinstance(v, float) and not math.isfinite(v) else v

    from dataclasses import asdict

    runs = {}
    for key, res in r.runs.items():
        d = {k: nan_none(v) for k, v in asdict(res.metrics).items()}
        d["compute_mean_us_in_worker"] = nan_none(res.compute_mean_us)
        d["controller"] = asdict(res.controller)
        runs[str(key)] = d
    return {
        "settings": {k: nan_none(v) for k, v in asdict(r.settings).items()},
        "plant": asdict(r.plant), "executor": r.executor,
        "paper_claim_check": table2.paper_claim_check(),
        "timings_serial_us": {str(k): {acc: {kk: nan_none(vv) for kk, vv in asdict(v).items()}
                                  for acc, v in d.items()}
                              for k, d in r.timings.items()},
        "plant_seeds": plant_seeds(r.settings),
        "runs": runs,
        "wall_s_before_report": r.wall_s,
    }
