"""Names and seeds of the reproduction's runs: the task keys of Table 2 and of the extra
seeds, the plant-noise seed of every run group, and the per-seed DMPC improvement.  Shared
by the runner (:mod:`triswerve.experiments.reproduce`) and the report
(:mod:`triswerve.experiments.report`), which therefore do not import each other."""

from __future__ import annotations

from triswerve.experiments import table2, tradeoff
from triswerve.experiments.settings import ReproductionSettings
from triswerve.experiments.tasks import RunKey, RunResult, TaskKey

EXPERIMENTS = ("straight", "complex", "complex_tangent")
"""The paper's two tracking experiments (§4.2, §4.3), and the complex curve's path with a
tangent heading (no heading manoeuvre: where the paper's curvature law sees the demand)."""
EXPERIMENT_SEED_STEP = 10
"""Plant-noise seed of experiment i: ``settings.seed + EXPERIMENT_SEED_STEP * i``."""
TUNE_SEED_OFFSET = 100
"""The trade-off's R sweep runs on seed ``complex seed + TUNE_SEED_OFFSET``; each tuned
controller is then run again on the complex experiment's own seed, which is reported (R is
never chosen on the runs it is reported on)."""


def experiment_key(exp: str, sem: str, name: str) -> RunKey:
    """Task key of one Table-2 run."""
    return RunKey("exp", experiment=exp, semantics=sem, controller=name)


def seed_key(sem: str, name: str, seed: int) -> RunKey:
    """Task key of one extra-seed complex-curve run."""
    return RunKey("seed", experiment="complex", semantics=sem, controller=name, seed=seed)


def seed_spread(runs: dict[TaskKey, RunResult], settings: ReproductionSettings
                ) -> dict[str, list[float]]:
    """Semantics -> DMPC's lateral-RMSE improvement over the MPC baseline [%] for the
    main seed and every extra seed (complex curve, default weights)."""
    out: dict[str, list[float]] = {}
    for sem in tradeoff.SEMANTICS:
        vals = []
        keys = [(experiment_key("complex", sem, "MPC"), experiment_key("complex", sem, "DMPC"))]
        keys += [(seed_key(sem, "MPC", s), seed_key(sem, "DMPC", s))
                 for s in settings.extra_seeds]
        for km, kd in keys:
            if km in runs and kd in runs:
                vals.append(table2.relative_improvement(
                    runs[km].metrics.lateral_error_rmse_m, runs[kd].metrics.lateral_error_rmse_m))
        out[sem] = vals
    return out


def plant_seeds(settings: ReproductionSettings) -> dict[str, int]:
    """The plant-noise seed of every run group (what the report labels).  With a single
    R factor nothing is tuned, and the sweep runs on the reported seed."""
    c = settings.seed + EXPERIMENT_SEED_STEP * EXPERIMENTS.index("complex")
    out = {exp: settings.seed + EXPERIMENT_SEED_STEP * i for i, exp in enumerate(EXPERIMENTS)}
    out["r_sweep"] = c + TUNE_SEED_OFFSET if len(settings.r_scales) > 1 else c
    for sd in settings.extra_seeds:
        out[f"extra_{sd}"] = sd + EXPERIMENT_SEED_STEP
    return out
