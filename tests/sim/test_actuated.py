"""Physics of the actuated plant: lags, rate / acceleration limits, latency, slip, FK residual."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.errors import ConfigError
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.robot.params import load_robot
from triswerve.sim.actuated import ActuatedPlant
from triswerve.sim.check import check_plant
from triswerve.sim.config import PlantConfig, SensorConfig
from triswerve.sim.kinematic import KinematicPlant
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose

IDEAL = SensorConfig.ideal()


def modules_cmd(speeds, angles, twist=(0.0, 0.0, 0.0)) -> ControlCommand:
    return ControlCommand(BodyTwist.from_array(twist), ModuleStates(np.asarray(speeds, float),
                                                                  np.asarray(angles, float)))


def twist_cmd(params, u) -> ControlCommand:
    sp, an = inverse_kinematics_many(params, np.asarray(u, float))
    return modules_cmd(sp, an, u)


def test_check_plant_passes_paper_and_swerve4():
    for name in ("paper", "swerve4"):
        params = load_robot(name)
        check_plant(ActuatedPlant(params, PlantConfig()))
        check_plant(ActuatedPlant(params, PlantConfig(latency_steps=0, sensors=IDEAL)))


def test_steering_step_respects_rate_limit_then_converges_with_lag(paper):
    tau, rate = 0.02, 10.0
    cfg = PlantConfig(steer_time_constant=tau, max_steer_rate=rate, sensors=IDEAL)
    plant = ActuatedPlant(paper, cfg)
    plant.reset(seed=0)
    target = 1.2  # [rad], so the servo saturates at first: 1.2 / tau = 60 rad/s > 10
    cmd = modules_cmd(np.zeros(3), np.full(3, target))
    angles = [plant.step(cmd).true_modules.angles[0] for _ in range(80)]
    d = np.diff(np.concatenate([[0.0], angles]))
    assert np.all(np.abs(d) <= rate * plant.dt + 1e-12)
    assert angles[0] == 0.0  # one period of latency
    # Saturated: exactly rate * dt per period while |error| * alpha > rate * h.
    assert d[1] == pytest.approx(rate * plant.dt, abs=1e-12)
    assert abs(angles[-1] - target) < 1e-9


def test_steering_lag_is_first_order_with_stated_time_constant(paper):
    tau = 0.02
    cfg = PlantConfig(steer_time_constant=tau, max_steer_rate=math.inf, sensors=IDEAL)
    plant = ActuatedPlant(paper, cfg)
    plant.reset(seed=0)
    cmd = modules_cmd(np.zeros(3), np.full(3, 0.5))
    angles = np.array([plant.step(cmd).true_modules.angles for _ in range(10)])
    # Latency: period 1 holds; from then on the exact first-order response.
    k = np.arange(10)
    expected = np.where(k >= 1, 0.5 * (1 - np.exp(-(k) * plant.dt / tau)), 0.0)
    np.testing.assert_allclose(angles[:, 1], expected, atol=1e-12)


def test_wheel_acceleration_limit_and_drive_lag(paper):
    acc = 3.0
    cfg = PlantConfig(max_wheel_accel=acc, drive_time_constant=0.01, sensors=IDEAL)
    plant = ActuatedPlant(paper, cfg)
    plant.reset(seed=0)
    cmd = modules_cmd(np.full(3, 1.0), np.zeros(3), (1.0, 0.0, 0.0))
    v = np.array([plant.step(cmd).true_modules.speeds[0] for _ in range(100)])
    dv = np.diff(np.concatenate([[0.0], v]))
    assert np.all(np.abs(dv) <= acc * plant.dt + 1e-12)
    assert dv[2] == pytest.approx(acc * plant.dt, abs=1e-12)
    assert abs(v[-1] - 1.0) < 1e-9

    cfg = PlantConfig(max_wheel_accel=math.inf, drive_time_constant=0.01, sensors=IDEAL)
    plant = ActuatedPlant(paper, cfg)
    plant.reset(seed=0)
    v = np.array([plant.step(cmd).true_modules.speeds[0] for _ in range(6)])
    k = np.arange(6)
    np.testing.assert_allclose(v, np.where(k >= 1, 1 - np.exp(-k * 0.01 / 0.01), 0), atol=1e-12)


@pytest.mark.parametrize("latency", [0, 1, 2])
def test_latency_is_exactly_the_configured_periods(paper, latency):
    cfg = PlantConfig(latency_steps=latency, steer_time_constant=0.0, drive_time_constant=0.0,
                      max_steer_rate=math.inf, max_wheel_accel=math.inf, sensors=IDEAL)
    plant = ActuatedPlant(paper, cfg)
    plant.reset(seed=0)
    cmd = twist_cmd(paper, (0.4, 0.1, 0.3))
    speeds = [plant.step(cmd).true_modules.speeds.copy() for _ in range(4)]
    for k, sp in enumerate(speeds):
        expect = cmd.modules.speeds if k >= latency else np.zeros(3)
        np.testing.assert_allclose(sp, expect, atol=1e-15)


def test_zero_lag_latency_noise_matches_kinematic_plant(paper):
    cfg = PlantConfig(latency_steps=0, steer_time_constant=0.0, drive_time_constant=0.0,
                      max_steer_rate=math.inf, max_wheel_accel=math.inf,
                      max_wheel_speed=math.inf, sensors=IDEAL)
    act, kin = ActuatedPlant(paper, cfg), KinematicPlant(paper, cfg)
    start = Pose(0.3, -0.2, 1.0)
    act.reset(seed=1, initial_state=start)
    kin.reset(seed=1, initial_state=start)
    rng = np.random.default_rng(7)
    for _ in range(300):
        u = rng.uniform([-1.0, -1.0, -3.0], [1.0, 1.0, 3.0])
        cmd = twist_cmd(paper, u)
        a, b = act.step(cmd), kin.step(cmd)
        np.testing.assert_allclose(a.true_pose.as_array(), b.true_pose.as_array(),
                                   atol=1e-9, rtol=0)
        np.testing.assert_allclose(a.true_twist.as_array(), u, atol=1e-9)
        assert a.info["fk_residual_max"] < 1e-12


def test_fighting_wheels_show_in_fk_residual(paper):
    cfg = PlantConfig(latency_steps=0, sensors=IDEAL)
    plant = ActuatedPlant(paper, cfg)
    plant.reset(seed=0)
    # All wheels forward at 0.5 m/s except module 1, steered sideways: no rigid twist fits.
    for _ in range(30):
        ps = plant.step(modules_cmd([0.5, 0.5, 0.5], [math.pi / 2, 0.0, 0.0]))
    assert ps.info["fk_residual"] > 0.1


def test_slip_scale_shortens_travel(paper):
    cfg = PlantConfig(latency_steps=0, steer_time_constant=0.0, drive_time_constant=0.0,
                      max_steer_rate=math.inf, max_wheel_accel=math.inf, slip_scale=0.9,
                      sensors=IDEAL)
    plant = ActuatedPlant(paper, cfg)
    plant.reset(seed=0)
    for _ in range(100):
        ps = plant.step(twist_cmd(paper, (0.5, 0.0, 0.0)))
    assert ps.true_pose.x == pytest.approx(0.9 * 0.5 * 1.0, abs=1e-9)
    assert ps.true_modules.speeds[0] == pytest.approx(0.5)  # the encoder sees the wheel


def test_steering_takes_the_short_way_and_stays_continuous(paper):
    cfg = PlantConfig(latency_steps=0, steer_time_constant=0.0, max_steer_rate=math.inf,
                      sensors=IDEAL)
    plant = ActuatedPlant(paper, cfg)
    plant.reset(seed=0)
    a = plant.step(modules_cmd(np.zeros(3), np.full(3, math.pi - 0.1))).true_modules.angles[0]
    b = plant.step(modules_cmd(np.zeros(3), np.full(3, -math.pi + 0.1))).true_modules.angles[0]
    assert a == pytest.approx(math.pi - 0.1)
    assert b == pytest.approx(math.pi + 0.1)  # +0.2 rad across the wrap, not -6.08


def test_same_seed_same_run_different_seed_differs(paper):
    plant = ActuatedPlant(paper, PlantConfig())
    cmd = twist_cmd(paper, (0.5, 0.0, 0.5))

    def run(seed):
        first = plant.reset(seed=seed).observation.pose.as_array()
        return np.array([first] + [plant.step(cmd).observation.pose.as_array() for _ in range(20)])

    assert np.array_equal(run(3), run(3))
    assert not np.allclose(run(3), run(4))


def test_bad_substep_and_slip_length_raise(paper):
    with pytest.raises(ConfigError, match=r"plant\.substep"):
        ActuatedPlant(paper, PlantConfig(substep=0.003))
    with pytest.raises(ConfigError, match=r"plant\.slip_scale"):
        ActuatedPlant(paper, PlantConfig(slip_scale=(1.0, 0.9)))


@settings(max_examples=40, deadline=None)
@given(tau_s=st.floats(0.0, 0.05), tau_d=st.floats(0.0, 0.05), rate=st.floats(1.0, 20.0),
       acc=st.floats(0.5, 10.0), latency=st.integers(0, 3), seed=st.integers(0, 2**32 - 1))
def test_limits_hold_for_any_command_sequence(tau_s, tau_d, rate, acc, latency, seed):
    params = load_robot("swerve4")  # N = 4: nothing assumes three modules
    cfg = PlantConfig(steer_time_constant=tau_s, drive_time_constant=tau_d, max_steer_rate=rate,
                      max_wheel_accel=acc, latency_steps=latency)
    plant = ActuatedPlant(params, cfg)
    prev = plant.reset(seed=seed).true_modules
    rng = np.random.default_rng(seed)
    for _ in range(40):
        c = modules_cmd(rng.uniform(-2, 2, 4), rng.uniform(-4, 4, 4))
        ps = plant.step(c)
        cur = ps.true_modules
        assert np.all(np.abs(cur.angles - prev.angles) <= rate * plant.dt + 1e-9)
        assert np.all(np.abs(cur.speeds - prev.speeds) <= acc * plant.dt + 1e-9)
        assert np.all(np.isfinite(ps.true_pose.as_array()))
        prev = cur


def test_wheel_speed_saturates(paper):
    cfg = PlantConfig(latency_steps=0, drive_time_constant=0.0, max_wheel_accel=math.inf,
                      max_wheel_speed=1.0, sensors=IDEAL)
    plant = ActuatedPlant(paper, cfg)
    plant.reset(seed=0)
    ps = plant.step(modules_cmd([2.5, -3.0, 0.5], np.zeros(3)))
    np.testing.assert_array_equal(ps.true_modules.speeds, [1.0, -1.0, 0.5])
