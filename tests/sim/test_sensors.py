"""Sensor noise, bias, rate and dropout statistics."""

from __future__ import annotations

import numpy as np
import pytest

from triswerve.sim.config import SensorConfig
from triswerve.sim.sensors import SensorSuite
from triswerve.types import BodyTwist, ModuleStates, Pose

POSE = Pose(1.0, 2.0, 0.5)
TWIST = BodyTwist(0.1, 0.0, 0.2)
MODS = ModuleStates(np.array([0.1, 0.2, 0.3]), np.array([0.0, 1.0, 2.0]))


def sample(cfg: SensorConfig, n: int = 4000, seed: int = 0):
    s = SensorSuite(cfg, 3)
    s.reset(np.random.default_rng(seed))
    return [s.measure(k * 0.01, POSE, TWIST, MODS) for k in range(n)]


def test_noise_std_and_bias():
    cfg = SensorConfig(pose_noise_std=(0.01, 0.02, 0.03), pose_bias=(0.1, -0.1, 0.05),
                       yaw_rate_noise_std=0.05, yaw_rate_bias=0.01)
    obs = sample(cfg)
    p = np.array([o.pose.as_array() for o in obs]) - POSE.as_array()
    # 4000 samples: the sample mean is within 4 sigma/sqrt(n), the std within 5 %.
    np.testing.assert_allclose(p.mean(0), [0.1, -0.1, 0.05], atol=4 * 0.03 / np.sqrt(4000))
    np.testing.assert_allclose(p.std(0), [0.01, 0.02, 0.03], rtol=0.05)
    g = np.array([o.yaw_rate for o in obs]) - TWIST.omega
    assert g.mean() == pytest.approx(0.01, abs=4 * 0.05 / np.sqrt(4000))
    assert g.std() == pytest.approx(0.05, rel=0.05)


def test_ideal_is_exact():
    o = sample(SensorConfig.ideal(), n=3)[2]
    assert o.pose == POSE and o.yaw_rate == TWIST.omega
    np.testing.assert_array_equal(o.modules.speeds, MODS.speeds)


def test_slower_pose_rate_and_dropout():
    obs = sample(SensorConfig(pose_rate_hz=25.0), n=400)
    have = [o.pose is not None for o in obs]
    assert have[:8] == [True, False, False, False, True, False, False, False]
    assert sum(have) == 100
    obs = sample(SensorConfig(pose_dropout_prob=0.3), n=4000)
    lost = np.mean([o.pose is None for o in obs])
    assert lost == pytest.approx(0.3, abs=4 * np.sqrt(0.3 * 0.7 / 4000))


@pytest.mark.parametrize("cfg", [SensorConfig(), SensorConfig(pose_rate_hz=30.0,
                                                               pose_dropout_prob=0.2)])
def test_batched_draws_give_the_same_observations(cfg):
    # The plants own their generators: 64 periods of noise at a time, the same calls in
    # the same order,
    # so the same numbers; a reset that keeps the generator rewinds it to where drawing
    # period by period would have left it, so the next run continues the same way too.
    def runs(own_rng: bool) -> tuple[list, dict]:
        s = SensorSuite(cfg, 3, own_rng=own_rng)
        rng = np.random.default_rng(7)
        out = []
        for length in (100, 37, 130):  # ends inside a batch, twice
            s.reset(rng)
            for k in range(length):
                o = s.measure(k * 0.01, POSE, TWIST, MODS)
                out.append((o.pose, o.yaw_rate, *o.modules.speeds, *o.modules.angles))
        s.reset(rng)
        return out, rng.bit_generator.state

    one, state_one = runs(False)
    many, state_many = runs(True)
    assert many == one and state_many == state_one


def test_biased_ideal_sensors_draw_nothing_and_add_the_bias():
    cfg = SensorConfig(pose_noise_std=(0.0, 0.0, 0.0), pose_bias=(0.1, -0.2, 0.05),
                       yaw_rate_noise_std=0.0, yaw_rate_bias=0.01,
                       encoder_speed_noise_std=0.0, encoder_angle_noise_std=0.0)
    s = SensorSuite(cfg, 3, own_rng=True)
    rng = np.random.default_rng(3)
    before = rng.bit_generator.state
    s.reset(rng)
    o = s.measure(0.0, POSE, TWIST, MODS)
    assert o.pose == Pose(POSE.x + 0.1, POSE.y - 0.2, POSE.theta + 0.05)
    assert o.yaw_rate == TWIST.omega + 0.01
    np.testing.assert_array_equal(o.modules.angles, MODS.angles)
    assert rng.bit_generator.state == before

    # A shared generator is drawn from as ever: others may count on its sequence.
    shared = SensorSuite(cfg, 3)
    shared.reset(rng)
    shared.measure(0.0, POSE, TWIST, MODS)
    assert rng.bit_generator.state != before
