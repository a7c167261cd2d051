"""Stress cases: references within the robot's limits, reproducible from (seed, index),
written so that ``track`` reads back exactly the reference the campaign ran."""

from __future__ import annotations

import math
import shlex

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.cli import build_parser
from triswerve.errors import ConfigError
from triswerve.reference import load_trajectory, trajectory_from_samples
from triswerve.robot.params import RobotParams
from triswerve.sim.faults import FaultConfig
from triswerve.stress import cases as cases_module
from triswerve.stress.cases import generate_case
from triswerve.stress.feasibility import (
    DEFAULT_TOLERANCE,
    allowed_fractions,
    reference_ratios,
    reference_violations,
)
from triswerve.stress.references import (
    HEADING_PROFILES,
    CaseSpace,
    random_path,
    rotation_in_place,
)

PAPER = RobotParams.paper()


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), index=st.integers(0, 1000),
       heading=st.sampled_from(HEADING_PROFILES), robot=st.sampled_from(["paper", "swerve4"]))
def test_generated_references_respect_the_limits(seed, index, heading, robot):
    params = RobotParams.paper() if robot == "paper" else RobotParams.swerve4()
    case = generate_case(seed, index, params, robot=robot,
                         space=CaseSpace(headings=(heading,)))
    assert case.heading == heading
    ratios = reference_ratios(params, case.reference)
    assert ratios == case.usage
    for q, allowed in allowed_fractions(params).items():
        assert ratios[q] <= allowed * (1 + DEFAULT_TOLERANCE), q
        assert ratios[q] <= 1.0, q  # and so within the robot's own limit
    # Feasible does not mean idle: the reference moves, at most at its cap.
    assert 0.2 * case.speed_cap_mps < float(np.max(case.reference.speed))
    assert float(np.max(case.reference.speed)) <= case.speed_cap_mps * (1 + 1e-6)
    assert math.hypot(*case.initial_offset[:2]) <= 0.5 + 1e-6
    assert abs(case.initial_offset[2]) <= 0.5 * math.pi


def test_a_case_is_reproducible_from_seed_and_index():
    a = generate_case(11, 5, PAPER, faults=True, plants=("actuated",))
    b = generate_case(11, 5, PAPER, faults=True, plants=("actuated",))
    assert np.array_equal(a.poses, b.poses) and a.command() == b.command()
    assert a.faults == b.faults and a.run_seed == b.run_seed
    c = generate_case(11, 6, PAPER, faults=True, plants=("actuated",))
    assert not np.array_equal(a.poses[:5], c.poses[:5]) or a.run_seed != c.run_seed


def test_cases_cycle_through_combinations_and_headings():
    seen = set()
    for i in range(32):
        c = generate_case(2, i, PAPER) if i % 9 == 0 else None
        if c is not None:
            seen.add((c.plant, c.model, c.controller, c.heading))
    combos = cases_module.combinations(("kinematic", "actuated"), ("body", "module"),
                                       ("dmpc", "mpc"))
    assert len(combos) == 8 and combos[0] == ("kinematic", "body", "dmpc")
    # Index i: combination i % 8, heading (i // 8) % 4.
    assert ("kinematic", "body", "dmpc", "tangent") in seen      # i = 0
    assert ("kinematic", "body", "mpc", "fixed") in seen         # i = 9
    assert ("kinematic", "module", "dmpc", "spin") in seen       # i = 18
    assert ("kinematic", "module", "mpc", "stop-and-turn") in seen  # i = 27


def test_written_csv_reads_back_as_the_tracked_reference(tmp_path):
    case = generate_case(4, 3, PAPER, space=CaseSpace(headings=("stop-and-turn",)))
    path = tmp_path / "case.csv"
    case.write_csv(path)
    assert path.read_text().splitlines()[0] == "t,x,y,theta"
    back = load_trajectory(str(path), PAPER)
    for field in ("t", "states", "controls", "kappa", "s"):
        assert np.array_equal(getattr(back, field), getattr(case.reference, field)), field
    # The poses survive the CSV exactly, and the loader's resampling keeps them.
    np.testing.assert_allclose(back.states, case.poses, atol=1e-12)


def test_command_parses_as_the_track_command():
    case = generate_case(0, 4, PAPER, faults=True, plants=("actuated",),
                         space=CaseSpace(fault_probability=1.0))
    argv = shlex.split(case.command())
    assert argv[:2] == ["triswerve", "track"]
    args = build_parser().parse_args(argv[1:])
    assert (args.trajectory, args.plant, args.model, args.controller, args.seed) == (
        "case.csv", case.plant, case.model, case.controller, case.run_seed)
    offset = tuple(float(v) for v in args.initial_offset.split(","))
    assert offset == case.initial_offset
    assert FaultConfig.from_cli(args.fault).faults == FaultConfig.from_cli(
        list(case.faults)).faults
    assert len(case.faults) == 1


def test_faults_only_on_plants_that_take_them():
    for i in range(8):
        c = generate_case(3, i, PAPER, faults=True, space=CaseSpace(fault_probability=1.0))
        assert bool(c.faults) == (c.plant == "actuated")


def test_a_reference_beyond_the_limits_is_flagged():
    # A fixed-heading square corner taken at 0.5 m/s: the modules must turn 90 degrees
    # at once.
    t = np.arange(0, 4.0, 0.01)
    x = np.where(t < 2, 0.5 * t, 1.0)
    y = np.where(t < 2, 0.0, 0.5 * (t - 2))
    traj = trajectory_from_samples(t, np.column_stack([x, y, np.zeros_like(t)]))
    problems = reference_violations(PAPER, traj)
    assert any(p.startswith("steer_rate") for p in problems)
    assert any(p.startswith("body_accel") for p in problems)


def test_an_infeasible_draw_is_drawn_again(monkeypatch):
    real = cases_module.random_reference
    calls = []

    def first_bad(rng, params, space, heading, cap, dt):
        t, poses = real(rng, params, space, heading, cap, dt)
        calls.append(1)
        if len(calls) == 1:
            poses = poses.copy()
            poses[len(poses) // 2:, 1] += 0.05  # a 5 cm jump in one period: 5 m/s
        return t, poses

    monkeypatch.setattr(cases_module, "random_reference", first_bad)
    case = generate_case(5, 0, PAPER)
    assert case.attempts == 2 and len(calls) == 2
    assert not reference_violations(PAPER, case.reference)


def test_stop_and_turn_rotates_in_place_and_spin_turns_while_moving():
    st_case = generate_case(8, 0, PAPER, space=CaseSpace(headings=("stop-and-turn",)))
    u = st_case.reference.controls
    in_place = (np.hypot(u[:, 0], u[:, 1]) < 1e-9) & (np.abs(u[:, 2]) > 0.1)
    assert np.count_nonzero(in_place) > 20
    turned = np.sum(u[in_place, 2]) * 0.01
    assert abs(turned) >= 0.25 * math.pi - 0.05
    spin = generate_case(8, 0, PAPER, space=CaseSpace(headings=("spin",)))
    u = spin.reference.controls
    moving = np.hypot(u[:, 0], u[:, 1]) > 0.1
    assert np.median(np.abs(u[moving, 2])) > 0.2


def test_rotation_in_place_profile_is_within_the_yaw_limits():
    dt = 0.01
    th = rotation_in_place(0.3, 0.3 - 2.5, PAPER, dt)
    assert th[0] == 0.3 and th[-1] == pytest.approx(0.3 - 2.5, abs=1e-12)
    w = np.diff(th) / dt
    f = PAPER.limits.reference_fraction
    assert np.max(np.abs(w)) <= f * PAPER.limits.max_yaw_rate
    assert np.max(np.abs(np.diff(w))) / dt <= f * PAPER.limits.max_yaw_accel * (1 + 1e-9)


def test_random_path_curvature_stays_within_bounds():
    space = CaseSpace(max_curvature=2.0, max_sharpness=4.0)
    xy = random_path(np.random.default_rng(1), 5.0, space)
    d = np.diff(xy, axis=0)
    assert np.allclose(np.hypot(*d.T)[:-1], 0.01, atol=1e-4)
    phi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    kappa = np.diff(phi) / 0.01
    assert np.max(np.abs(kappa)) <= 2.0 * 1.01


def test_case_space_is_validated():
    with pytest.raises(ConfigError, match="headings"):
        CaseSpace(headings=("sideways",))
    with pytest.raises(ConfigError, match="speed_cap_mps"):
        CaseSpace(speed_cap_mps=(1.0, 0.5))
