"""triswerve.gym: the tracking environment passes Gymnasium's checker, is deterministic
under reset(seed=...), and a DMPC tracker drives it as a baseline policy."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from triswerve.control.config import TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.gym import TrackerPolicy, TrackingEnv
from triswerve.reference import load_trajectory
from triswerve.robot.params import load_robot

PARAMS = load_robot("paper")
REF = load_trajectory("circle", PARAMS)


@pytest.mark.filterwarnings("ignore:.*Box observation space m:UserWarning")  # unbounded errors
def test_check_env() -> None:
    check_env(TrackingEnv(PARAMS, REF, plant="actuated"), skip_render_check=True)


def _episode(env: TrackingEnv, seed: int, actions: np.ndarray) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        rows.append(np.append(obs, r))
        if term or trunc:
            break
    return np.concatenate(rows)


def test_deterministic_under_seed() -> None:
    env = TrackingEnv(PARAMS, REF, plant="actuated")  # noise and latency: seeded
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (60, 3))
    a = _episode(env, 7, actions)
    b = _episode(env, 7, actions)
    c = _episode(env, 8, actions)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_tracker_baseline_beats_doing_nothing() -> None:
    env = TrackingEnv(PARAMS, REF, plant="actuated")
    policy = TrackerPolicy(make_tracker(PARAMS, TrackerConfig(), "dmpc"))
    _, info = env.reset(seed=1)
    policy.reset(env)
    total, steps, lateral = 0.0, 0, []
    while True:
        _, r, term, trunc, info = env.step(policy(env))
        total += float(r)
        steps += 1
        lateral.append(abs(info["lateral_error_m"]))
        if term or trunc:
            break
    assert not term and steps == len(REF) - 1  # ran the whole reference
    assert max(lateral[len(lateral) // 2:]) < 0.01  # converged from the random start
    # Open loop (the reference twist, no feedback) keeps the start error and drifts:
    # it scores over 100x worse than the tracker (measured: -3936 vs -23).
    env.reset(seed=1)
    open_loop = 0.0
    for _ in range(steps):
        _, r, term, trunc, _ = env.step(REF.controls[env.k] / env.scale)
        open_loop += float(r)
        if term or trunc:
            break
    assert total > 0.1 * open_loop
    assert -total / steps < 0.1  # the tracker's mean cost per step (measured: 0.04)
