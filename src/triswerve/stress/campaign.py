"""A stress campaign: generate N random cases, track each, check each, add it all up.

Each case runs through :func:`triswerve.tracking.track` exactly as
``triswerve track --trajectory case.csv ...`` runs it (same robot file, default run
config, reference read back from the same CSV), on any executor of
:mod:`triswerve.experiments.executor`: results depend only on ``(seed, index)`` and the
settings, never on the executor (step times aside).  A case with slow steps is run again
``replays`` times in the same worker to confirm them (:mod:`~triswerve.stress.checks`).
A case whose generation or run raises is recorded as a failure of kind ``error``; the
campaign goes on.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field

from triswerve.config import RunConfig
from triswerve.control.config import MODELS
from triswerve.errors import ConfigError
from triswerve.experiments.executor import Executor, SerialExecutor
from triswerve.io import ProgressFn, no_progress
from triswerve.robot.params import RobotParams, load_robot
from triswerve.sim.factory import PLANTS
from triswerve.sim.faults import FaultConfig
from triswerve.stress.cases import StressCase, generate_case
from triswerve.stress.checks import CHECKS, CheckSettings, RunVerdict, check_run, slow_steps
from triswerve.stress.references import CaseSpace
from triswerve.tracking import TrackResult, track
from triswerve.types import JsonObject

CONTROLLERS = ("dmpc", "mpc")
"""Controllers a campaign can stress."""


def _choices(values: tuple[str, ...], options: Iterable[str], where: str) -> None:
    opts = list(options)
    if not values or any(v not in opts for v in values) or len(set(values)) != len(values):
        raise ConfigError(f"{where}: expected distinct values from {opts}, got {list(values)}")


@dataclass(frozen=True)
class CampaignSettings:
    """What a campaign runs (the ``stress`` command's options)."""

    runs: int
    """Number of cases."""
    seed: int = 0
    """Campaign seed: case ``i`` follows from ``(seed, i)``."""
    plants: tuple[str, ...] = ("kinematic", "actuated")
    """Plants to cycle through."""
    models: tuple[str, ...] = ("body", "module")
    """Control models to cycle through."""
    controllers: tuple[str, ...] = CONTROLLERS
    """Controllers to cycle through."""
    faults: bool = False
    """Give cases on the actuated / mujoco plants a random fault (with
    ``space.fault_probability``)."""
    robot: str = "paper"
    """``--robot``: a built-in name or a robot TOML file."""
    replays: int = 2
    """Re-runs of a case with slow steps, to confirm them (0: count, never confirm)."""
    space: CaseSpace = field(default_factory=CaseSpace)
    """Ranges of the random cases."""
    checks: CheckSettings = field(default_factory=CheckSettings)
    """Thresholds of the run checks."""

    def __post_init__(self) -> None:
        for name in ("runs", "seed", "replays"):
            v = getattr(self, name)
            low = 1 if name == "runs" else 0
            if not isinstance(v, int) or isinstance(v, bool) or v < low:
                raise ConfigError(f"--{name}: expected an integer >= {low}, got {v!r}")
        for name, options in (("plants", PLANTS), ("models", MODELS),
                              ("controllers", CONTROLLERS)):
            object.__setattr__(self, name, tuple(getattr(self, name)))
            _choices(getattr(self, name), options, f"--{name[:-1]}")

    def as_dict(self) -> JsonObject:
        """JSON-ready settings."""
        return asdict(self)


@dataclass(frozen=True)
class CaseTask:
    """One unit of work for an executor (picklable)."""

    settings: CampaignSettings
    """The campaign."""
    params: RobotParams
    """The robot ``settings.robot`` names."""
    index: int
    """Which case."""


@dataclass(frozen=True)
class CaseOutcome:
    """What one case gave."""

    index: int
    """Position in the campaign."""
    case: StressCase | None
    """The case (None if its generation failed)."""
    verdict: RunVerdict | None
    """The checks (None if the case raised)."""
    summary: JsonObject | None
    """``track``'s summary of the run (None if the case raised)."""
    error: str | None
    """The exception a case raised, in one line, or None."""
    wall_s: float
    """Wall time of the case, replays included [s]."""

    @property
    def passed(self) -> bool:
        """True when the case ran and passed every check."""
        return self.error is None and self.verdict is not None and self.verdict.passed

    @property
    def kinds(self) -> tuple[str, ...]:
        """Failure kinds: the failed checks' names, or ``("error",)``."""
        if self.error is not None or self.verdict is None:
            return ("error",)
        return tuple(c.name for c in self.verdict.failures)

    @property
    def reasons(self) -> tuple[str, ...]:
        """One line per failure."""
        if self.error is not None or self.verdict is None:
            return (f"error: {self.error}",)
        return tuple(f"{c.name}: {c.reason}" for c in self.verdict.failures)


def track_case(case: StressCase, params: RobotParams) -> TrackResult:
    """Run ``case`` as its ``track`` command does."""
    return track(params, case.reference, controller=case.controller, plant=case.plant,
                 model=case.model, config=RunConfig(),
                 faults=FaultConfig.from_cli(list(case.faults)), seed=case.run_seed,
                 initial_offset=case.initial_offset, meta={"config": None})


def make_case(task: CaseTask) -> StressCase:
    """The case a task names."""
    s = task.settings
    return generate_case(s.seed, task.index, task.params, robot=s.robot, plants=s.plants,
                         models=s.models, controllers=s.controllers, faults=s.faults,
                         space=s.space)


def run_case(task: CaseTask) -> CaseOutcome:
    """Generate, run, replay if slow, and check one case (the executor's task function)."""
    t0 = time.perf_counter()
    s, params = task.settings, task.params
    case = None
    try:
        case = make_case(task)
        result = track_case(case, params)
        replays = []
        if s.replays and slow_steps(result.log, s.checks.slow_step_us).size:
            replays = [track_case(case, params).log for _ in range(s.replays)]
        verdict = check_run(result.log, params, reference_steps=len(case.reference),
                            faulted=bool(case.faults), settings=s.checks, replays=replays)
    except Exception as e:  # a stress campaign records what breaks and goes on
        return CaseOutcome(task.index, case, None, None, f"{type(e).__name__}: {e}",
                           time.perf_counter() - t0)
    return CaseOutcome(task.index, case, verdict, result.summary, None,
                       time.perf_counter() - t0)


def _group(outcomes: list[CaseOutcome]) -> JsonObject:
    kinds: Counter[str] = Counter(k for o in outcomes for k in o.kinds)
    return {"cases": len(outcomes), "failed": sum(not o.passed for o in outcomes),
            "kinds": dict(sorted(kinds.items()))}


@dataclass(frozen=True)
class CampaignResult:
    """Every case of a campaign, and how it ran."""

    settings: CampaignSettings
    """What was run."""
    outcomes: tuple[CaseOutcome, ...]
    """One per case, in index order."""
    executor: str
    """Where it ran."""
    wall_s: float
    """Wall time of the whole campaign [s]."""

    @property
    def failures(self) -> tuple[CaseOutcome, ...]:
        """The cases that failed."""
        return tuple(o for o in self.outcomes if not o.passed)

    def check_totals(self) -> dict[str, JsonObject]:
        """Per check: how many cases passed, failed or were excused, and the worst ratio."""
        out: dict[str, JsonObject] = {}
        verdicts = [o.verdict for o in self.outcomes if o.verdict is not None]
        for name in CHECKS:
            results = [v.check(name) for v in verdicts]
            counts = Counter(r.status for r in results)
            worst = [r.worst for r in results if r.worst == r.worst]
            out[name] = {"pass": counts["pass"], "fail": counts["fail"],
                         "excused": counts["excused"],
                         "worst": max(worst) if worst else None}
        out["error"] = {"pass": len(verdicts), "fail": len(self.outcomes) - len(verdicts),
                        "excused": 0, "worst": None}
        return out

    def by(self, key: Callable[[StressCase], str]) -> dict[str, JsonObject]:
        """Cases, failures and failure kinds grouped by ``key(case)``."""
        groups: dict[str, list[CaseOutcome]] = {}
        for o in self.outcomes:
            name = key(o.case) if o.case is not None else "(not generated)"
            groups.setdefault(name, []).append(o)
        return {k: _group(v) for k, v in groups.items()}

    def totals(self) -> JsonObject:
        """The campaign's numbers (``stress.json`` without the settings)."""
        return {
            "cases": len(self.outcomes),
            "passed": len(self.outcomes) - len(self.failures),
            "failed": len(self.failures),
            "failure_kinds": _group(list(self.outcomes))["kinds"],
            "checks": self.check_totals(),
            "by_plant": self.by(lambda c: c.plant),
            "by_model": self.by(lambda c: c.model),
            "by_controller": self.by(lambda c: c.controller),
            "by_heading": self.by(lambda c: c.heading),
            "by_combination": self.by(lambda c: f"{c.plant}/{c.model}/{c.controller}"),
            "failures": [{"index": o.index, "kinds": list(o.kinds), "reasons": list(o.reasons)}
                         for o in self.failures],
        }


def run_campaign(settings: CampaignSettings, *, params: RobotParams | None = None,
                 executor: Executor | None = None, progress: ProgressFn = no_progress
                 ) -> CampaignResult:
    """Run every case of ``settings`` on ``executor`` (default: serial, in this process).

    ``params`` defaults to the robot ``settings.robot`` names; pass the same robot or
    the cases' commands will not reproduce the runs.
    """
    params = params or load_robot(settings.robot)
    executor = executor or SerialExecutor()
    tasks = [CaseTask(settings, params, i) for i in range(settings.runs)]
    t0 = time.perf_counter()
    outcomes = executor.map(run_case, tasks, progress)
    return CampaignResult(settings, tuple(outcomes), executor.name, time.perf_counter() - t0)
