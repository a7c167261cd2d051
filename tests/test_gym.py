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


@pytest.mark.parametrize("action", ["twist", "modules"])
def test_deterministic_under_seed(action: str) -> None:
    env = TrackingEnv(PARAMS, REF, plant="actuated", action=action)  # type: ignore[arg-type]
    # noise and latency: seeded
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (60, env.action_space.shape[0]))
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


# -- action="modules": the module set points, sent to the plant directly --------------

@pytest.mark.filterwarnings("ignore:.*Box observation space m:UserWarning")  # unbounded errors
def test_check_env_with_module_actions() -> None:
    env = TrackingEnv(PARAMS, REF, plant="actuated", action="modules")
    assert env.action_space.shape == (2 * PARAMS.n_modules,)
    check_env(env, skip_render_check=True)


def test_module_actions_reach_the_plant_unchanged() -> None:
    env = TrackingEnv(PARAMS, REF, plant="kinematic", action="modules")
    env.reset(seed=0)
    n = PARAMS.n_modules
    a = np.array([0.5, -0.25, 0.1, 0.2, -0.9, 1.0])[: 2 * n]
    env.step(a)
    assert env._step is not None
    true = env._step.true_modules  # the kinematic plant takes set points instantly
    np.testing.assert_allclose(true.speeds, a[:n] * PARAMS.limits.max_wheel_speed, atol=1e-15)
    np.testing.assert_allclose(true.angles, a[n:] * np.pi, atol=1e-15)
    # Its body twist is the least-squares fit of the modules' ground velocities.
    from triswerve.robot.kinematics import forward_kinematics_many

    u, _ = forward_kinematics_many(PARAMS, true.speeds, true.angles)
    np.testing.assert_allclose(env._step.true_twist.as_array(), u, atol=1e-15)
    with pytest.raises(ValueError, match="action: expected 'twist' or 'modules'"):
        TrackingEnv(PARAMS, REF, action="wheels")  # type: ignore[arg-type]


def test_tracker_baseline_drives_module_actions() -> None:
    """The DMPC's module set points as actions track as well as through the twist."""
    env = TrackingEnv(PARAMS, REF, plant="actuated", action="modules")
    policy = TrackerPolicy(make_tracker(PARAMS, TrackerConfig(), "dmpc"))
    env.reset(seed=1)
    policy.reset(env)
    lateral = []
    while True:
        _, _, term, trunc, info = env.step(policy(env))
        lateral.append(abs(info["lateral_error_m"]))
        if term or trunc:
            break
    assert not term and len(lateral) == len(REF) - 1
    assert max(lateral[len(lateral) // 2:]) < 0.01
