"""Stress cases: one random, feasible, reproducible tracking job per (seed, index).

A case is a reference (time-stamped poses, written as a ``t,x,y,theta`` CSV), a plant,
a control model, a controller, a start offset, a plant seed and optionally one fault.
Everything follows from ``(seed, index)`` and the campaign's lists of plants, models,
controllers and heading profiles:

- the categorical choices cycle with the index, so every plant × model × controller
  combination gets every heading profile in turn (a balanced design, not a lottery);
- the continuous ones (path, speed cap, offset, fault) come from a generator seeded
  with ``(seed, index, attempt)``; a reference that fails its limit check
  (:func:`~triswerve.stress.feasibility.reference_violations`) is drawn again with
  the next attempt.

The reference a case tracks is the one read back from its CSV by the same loader
``triswerve track --trajectory case.csv`` uses, so :meth:`StressCase.command` reproduces
the campaign's run exactly.
"""

from __future__ import annotations

import math
import shlex
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from itertools import product
from pathlib import Path

import numpy as np

from triswerve.errors import ConfigError, TrajectoryError
from triswerve.io import write_csv
from triswerve.reference.csv_io import load_trajectory_csv
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.sim.faults import FAULTY_PLANTS
from triswerve.stress.feasibility import DEFAULT_TOLERANCE, ratio_violations, reference_ratios
from triswerve.stress.references import CaseSpace, random_reference
from triswerve.types import DEFAULT_DT, FloatArray

CASE_FILE = "case.csv"
"""Name of a case's reference file, as its command refers to it."""
MAX_ATTEMPTS = 25
"""Draws of a case's reference before generation gives up (a generator bug, not luck:
typically fewer than 1 in 20 draws is rejected)."""
FAULT_KINDS = ("slow_steering", "stuck_module", "pose_dropout", "noise_burst", "payload",
               "low_friction")
"""Faults a case may get (``--fault`` names, see :mod:`triswerve.sim.faults`)."""


@dataclass(frozen=True)
class StressCase:
    """One stress job: what to track, on what, and how to reproduce it."""

    index: int
    """Position in the campaign (0-based)."""
    seed: int
    """The campaign's seed."""
    run_seed: int
    """Seed of the plant's noise and faults (``track --seed``)."""
    plant: str
    """``kinematic``, ``actuated`` or ``mujoco``."""
    model: str
    """Control model, ``body`` or ``module``."""
    controller: str
    """``dmpc`` or ``mpc``."""
    heading: str
    """Heading profile (:data:`~triswerve.stress.references.HEADING_PROFILES`)."""
    speed_cap_mps: float
    """Cap on the reference's body speed [m/s]."""
    initial_offset: tuple[float, float, float]
    """Start offset (dx forward, dy left in the reference start frame, dθ) [m, m, rad]."""
    faults: tuple[str, ...]
    """``--fault`` specs (empty: none)."""
    robot: str
    """``--robot`` argument (built-in name or file)."""
    t: FloatArray
    """Sample times of the written reference [s], shape (K,)."""
    poses: FloatArray
    """Written reference poses [x, y, θ] in {W} [m, m, rad], shape (K, 3)."""
    reference: Trajectory
    """The reference as ``track`` reads it back from the CSV."""
    usage: dict[str, float]
    """The reference's largest value of each limited quantity over its limit
    (:func:`~triswerve.stress.feasibility.reference_ratios`)."""
    attempts: int
    """Draws it took to get a feasible reference (1: the first)."""

    @property
    def offset_m(self) -> float:
        """Start position offset [m]."""
        return math.hypot(self.initial_offset[0], self.initial_offset[1])

    def track_args(self, trajectory: str = CASE_FILE, out: str = "run") -> list[str]:
        """The ``triswerve track`` arguments that reproduce this case."""
        dx, dy, dth = self.initial_offset
        args = ["track", "--trajectory", trajectory, "--plant", self.plant,
                "--model", self.model, "--controller", self.controller,
                # '=' form: argparse would read a leading '-0.1,...' as an option.
                f"--initial-offset={dx!r},{dy!r},{dth!r}", "--seed", str(self.run_seed),
                "--robot", self.robot]
        for f in self.faults:
            args += ["--fault", f]
        return [*args, "--out", out]

    def command(self, trajectory: str = CASE_FILE, out: str = "run") -> str:
        """The shell command that reproduces this case (run it where the CSV is)."""
        return shlex.join(["triswerve", *self.track_args(trajectory, out)])

    def write_csv(self, path: str | Path) -> None:
        """Write the reference as ``t,x,y,theta`` (exact: 17 significant digits)."""
        write_reference_csv(path, self.t, self.poses)


def write_reference_csv(path: str | Path, t: FloatArray, poses: FloatArray) -> None:
    """Time-stamped poses as a ``t,x,y,theta`` CSV whose values read back exactly."""
    write_csv(path, ("t", "x", "y", "theta"), np.column_stack([t, poses]), fmt="%.17g")


def read_back(t: FloatArray, poses: FloatArray, params: RobotParams, dt: float = DEFAULT_DT
              ) -> Trajectory:
    """The trajectory ``track`` builds from these poses' CSV (named ``case.csv``)."""
    with tempfile.TemporaryDirectory(prefix="triswerve-stress-") as tmp:
        path = Path(tmp) / CASE_FILE
        write_reference_csv(path, t, poses)
        traj = load_trajectory_csv(path, params, dt=dt)
    return replace(traj, name=CASE_FILE)


def combinations(plants: Sequence[str], models: Sequence[str], controllers: Sequence[str]
                 ) -> list[tuple[str, str, str]]:
    """Plant × model × controller in the order cases cycle through them."""
    return list(product(plants, models, controllers))


def generate_case(seed: int, index: int, params: RobotParams, *, robot: str = "paper",
                  plants: Sequence[str] = ("kinematic", "actuated"),
                  models: Sequence[str] = ("body", "module"),
                  controllers: Sequence[str] = ("dmpc", "mpc"), faults: bool = False,
                  space: CaseSpace | None = None, tolerance: float = DEFAULT_TOLERANCE,
                  dt: float = DEFAULT_DT) -> StressCase:
    """The stress case ``index`` of the campaign seeded ``seed`` (see the module doc).

    Raises
    ------
    ConfigError
        No feasible reference for the robot (its limits, the case space) within
        :data:`MAX_ATTEMPTS` draws.
    """
    space = space or CaseSpace()
    combos = combinations(plants, models, controllers)
    plant, model, controller = combos[index % len(combos)]
    heading = space.headings[(index // len(combos)) % len(space.headings)]
    run_seed = int(np.random.SeedSequence([seed, index]).generate_state(1)[0])
    problems: list[str] = []
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng(np.random.SeedSequence([seed, index, attempt]))
        cap = min(float(rng.uniform(*space.speed_cap_mps)), params.limits.max_body_speed)
        t, poses = random_reference(rng, params, space, heading, cap, dt)
        try:
            reference = read_back(t, poses, params, dt)
        except TrajectoryError as e:  # beyond the limits: refused, as track would refuse it
            problems = [str(e)]
            continue
        usage = reference_ratios(params, reference)
        problems = ratio_violations(usage, params, tolerance)
        if problems:
            continue
        r = space.max_offset_m * math.sqrt(rng.random())
        phi = rng.uniform(-math.pi, math.pi)
        # Rounded to the micrometre / microradian: the command stays readable.
        offset = (round(r * math.cos(phi), 6), round(r * math.sin(phi), 6),
                  round(float(rng.uniform(-space.max_offset_rad, space.max_offset_rad)), 6))
        fault: tuple[str, ...] = ()
        if faults and plant in FAULTY_PLANTS and rng.random() < space.fault_probability:
            fault = (random_fault(rng, params, reference),)
        return StressCase(index=index, seed=seed, run_seed=run_seed, plant=plant, model=model,
                          controller=controller, heading=heading, speed_cap_mps=cap,
                          initial_offset=offset,
                          faults=fault, robot=robot, t=t, poses=poses, reference=reference,
                          usage=usage, attempts=attempt + 1)
    raise ConfigError(f"stress case {index} (seed {seed}, {heading}): no feasible reference "
                      f"for robot '{params.name}' in {MAX_ATTEMPTS} draws; last: "
                      f"{'; '.join(problems)}")


def _num(v: float) -> str:
    return repr(round(float(v), 4))


def random_fault(rng: np.random.Generator, params: RobotParams, reference: Trajectory) -> str:
    """One random ``--fault`` spec acting during the middle of ``reference``."""
    kind = str(rng.choice(FAULT_KINDS))
    duration = reference.duration
    start = _num(rng.uniform(0.2, 0.6) * duration)
    n = params.n_modules
    if kind == "slow_steering":
        return (f"slow_steering:rate_scale={_num(rng.uniform(0.3, 0.9))},"
                f"module={int(rng.integers(-1, n))},start={start}")
    if kind == "stuck_module":
        return f"stuck_module:module={int(rng.integers(0, n))},start={start}"
    if kind == "pose_dropout":
        return (f"pose_dropout:start={start},duration={_num(rng.uniform(0.1, 1.0))},"
                f"probability={_num(rng.uniform(0.3, 1.0))}")
    if kind == "noise_burst":
        return (f"noise_burst:start={start},duration={_num(rng.uniform(0.2, 1.5))},"
                f"std_xy={_num(rng.uniform(0.002, 0.02))},"
                f"std_theta={_num(rng.uniform(0.005, 0.05))}")
    if kind == "payload":
        return (f"payload:mass={_num(rng.uniform(0.5, 4.0))},x={_num(rng.uniform(-0.05, 0.05))},"
                f"y={_num(rng.uniform(-0.05, 0.05))}")
    # low_friction: a 1 m square of floor around a point of the middle half of the path.
    k = int(rng.integers(len(reference) // 4, max(3 * len(reference) // 4, 1)))
    x, y = reference.states[k, :2]
    return (f"low_friction:x_min={_num(x - 0.5)},x_max={_num(x + 0.5)},y_min={_num(y - 0.5)},"
            f"y_max={_num(y + 0.5)},friction={_num(rng.uniform(0.1, 0.5))},"
            f"actuated_slip_scale={_num(rng.uniform(0.5, 0.9))}")
