"""The MuJoCo plant: generated model, open-loop accuracy, contract, determinism, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from triswerve.robot.modules import ModuleCommandConfig, ModuleCommander
from triswerve.robot.params import RobotParams
from triswerve.sim.check import check_plant
from triswerve.sim.config import PlantConfig, SensorConfig
from triswerve.sim.mujoco_model import (
    ModelOptions,
    build_mjcf,
    compile_model,
    import_mujoco,
    polygon_inertia,
)
from triswerve.sim.mujoco_plant import MujocoPlant
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose

mujoco = import_mujoco()  # sets a headless GL default before MuJoCo loads
ROBOTS = {"paper": RobotParams.paper, "swerve4": RobotParams.swerve4}
IDEAL = PlantConfig(sensors=SensorConfig.ideal())


def drive_open_loop(plant: MujocoPlant, goal: np.ndarray, rates: np.ndarray, steps: int,
                    start: Pose | None = None) -> np.ndarray:
    """Ramp the body twist to ``goal`` at ``rates`` per second, module commands by inverse
    kinematics (module logic); return the true body twists, shape (steps, 3)."""
    commander = ModuleCommander(plant.params, dt=plant.dt)
    plant.reset(seed=0, initial_state=start)
    u = np.zeros(3)
    out = []
    for _ in range(steps):
        u = u + np.clip(goal - u, -rates * plant.dt, rates * plant.dt)
        out.append(plant.step(commander.command(u)).true_twist.as_array())
    return np.array(out)


def test_polygon_inertia_of_a_square() -> None:
    sq = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]) + np.array([3.0, -2.0])
    area, cen, mom = polygon_inertia(sq)
    assert area == pytest.approx(4.0)
    np.testing.assert_allclose(cen, [3.0, -2.0], atol=1e-12)
    # ∫y^2 dA over a 2 x 2 square about its centre is b h^3 / 12 = 16/12.
    np.testing.assert_allclose(mom, [16 / 12, 16 / 12, 0.0], atol=1e-12)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_model_compiles_with_one_steer_and_drive_per_module(name: str) -> None:
    p = ROBOTS[name]()
    rm = compile_model(p)
    m = rm.model
    n = p.n_modules
    assert m.nu == 2 * n and m.na == 2 * n
    assert m.nq == 7 + 2 * n and m.nv == 6 + 2 * n
    total = p.physical.body_mass + n * p.physical.module_mass
    assert float(np.sum(m.body_mass)) == pytest.approx(total, rel=1e-9)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.impratio == pytest.approx(10.0)
    np.testing.assert_array_equal(m.geom_type[rm.wheel_geoms], mujoco.mjtGeom.mjGEOM_SPHERE)
    np.testing.assert_allclose(m.geom_size[rm.wheel_geoms, 0], p.wheel_radius)
    np.testing.assert_array_equal(m.geom_condim[rm.wheel_geoms], 3)
    # Steering hinges are unlimited.
    assert not np.any(m.jnt_limited[m.actuator_trnid[rm.steer_act, 0]])


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_only_wheels_touch_the_floor(name: str) -> None:
    p = ROBOTS[name]()
    plant = MujocoPlant(p, IDEAL)
    plant.reset(seed=0)
    d, rb = plant.data, plant.robot
    assert d.ncon == p.n_modules
    pairs = {tuple(sorted((int(c.geom1), int(c.geom2)))) for c in d.contact[: d.ncon]}
    expected = {tuple(sorted((rb.floor_geom, int(g)))) for g in rb.wheel_geoms}
    assert pairs == expected


@pytest.mark.parametrize("name", sorted(ROBOTS))
@pytest.mark.parametrize(
    ("goal", "rates"),
    [((1.0, 0.0, 0.0), (2.0, 2.0, 10.0)), ((0.0, 0.0, 3.0), (2.0, 2.0, 10.0))],
    ids=["straight-1mps", "spin-3radps"],
)
def test_open_loop_reaches_the_commanded_twist_within_one_percent(
    name: str, goal: tuple[float, ...], rates: tuple[float, ...]
) -> None:
    p = ROBOTS[name]()
    g = np.array(goal)
    tw = drive_open_loop(MujocoPlant(p, IDEAL), g, np.array(rates), steps=250)
    settled = tw[150:]  # ramps end by 0.5 s; lags settle within ~0.1 s
    err = np.max(np.abs(settled - g)) / np.linalg.norm(g)
    assert err < 0.01, f"{name}: settled twist {settled.mean(0)} vs {g}"


def test_body_twist_does_not_depend_on_the_heading() -> None:
    """Free-joint velocities are mixed-frame (linear in {W}, angular in the body frame):
    the reported body twist must be the same whichever way the robot starts."""
    p = RobotParams.paper()
    g, rates = np.array([0.6, -0.3, 1.5]), np.array([2.0, 2.0, 10.0])
    a = drive_open_loop(MujocoPlant(p, IDEAL), g, rates, 120, Pose(0.0, 0.0, 0.0))
    b = drive_open_loop(MujocoPlant(p, IDEAL), g, rates, 120, Pose(3.0, -1.0, 2.5))
    np.testing.assert_allclose(a, b, atol=2e-4)
    np.testing.assert_allclose(a[-1], g, rtol=0, atol=0.01 * np.linalg.norm(g))


def test_pose_integrates_the_twist_and_heading_is_continuous() -> None:
    p = RobotParams.paper()
    plant = MujocoPlant(p, IDEAL)
    commander = ModuleCommander(p)
    plant.reset(seed=0, initial_state=Pose(0.0, 0.0, 3.0))
    u = np.zeros(3)
    poses = []
    for _ in range(200):
        u = u + np.clip(np.array([0.0, 0.0, 3.0]) - u, -0.1, 0.1)
        poses.append(plant.step(commander.command(u)).true_pose.as_array())
    xy, th = np.array(poses)[:, :2], np.array(poses)[:, 2]
    assert np.all(np.abs(np.diff(th)) < 0.05)  # no 2 pi jumps
    assert th[-1] > 3.0 + math.pi  # it turned past the wrap point
    # Once the modules have turned (while the spin ramps up, the centre drifts about
    # 1 cm), spinning in place leaves the centre where it is.
    assert np.max(np.hypot(*(xy[100:] - xy[100]).T)) < 1e-3


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_conformance(name: str) -> None:
    check_plant(MujocoPlant(ROBOTS[name]()))


def test_same_seed_same_run_and_noise_only_in_the_observation() -> None:
    p = RobotParams.paper()
    cmds = [ModuleCommander(p).command(np.array([0.5, 0.2, 0.8])) for _ in range(40)]

    def run(seed: int) -> tuple[np.ndarray, np.ndarray]:
        plant = MujocoPlant(p)  # default sensors are noisy
        plant.reset(seed=seed)
        truth, seen = [], []
        for c in cmds:
            ps = plant.step(c)
            truth.append(ps.true_pose.as_array())
            seen.append(ps.observation.pose.as_array())  # type: ignore[union-attr]
        return np.array(truth), np.array(seen)

    t1, o1 = run(7)
    t2, o2 = run(7)
    t3, o3 = run(8)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(t1, t3)  # the physics has no randomness
    assert not np.array_equal(o1, o3)
    # The pose noise is SensorConfig's default 0.5 mm / 1 mrad, not more.
    assert np.max(np.abs(o1 - t1)[:, :2]) < 5 * 0.0005


def test_steering_follows_the_rate_limit_and_lag() -> None:
    p = RobotParams.paper()
    plant = MujocoPlant(p, IDEAL)
    plant.reset(seed=0)
    n = p.n_modules
    target = np.full(n, math.pi / 2)
    cmd = ControlCommand(BodyTwist(0.0, 0.0, 0.0), ModuleStates(np.zeros(n), target))
    angles = np.array([plant.step(cmd).true_modules.angles for _ in range(60)])
    rate = np.abs(np.diff(angles, axis=0)) / plant.dt
    limit = p.limits.max_steer_rate
    assert np.max(rate) <= limit * 1.01
    # A 90-degree turn at 10 rad/s takes 0.157 s, plus one period of latency and the lag.
    t_reach = (np.argmax(np.all(np.abs(angles - target) < 0.01, axis=1)) + 1) * plant.dt
    assert 0.157 < t_reach < 0.157 + 0.01 + 5 * p.physical.steer_time_constant
    np.testing.assert_allclose(angles[-1], target, atol=1e-3)


def test_steering_takes_the_short_way_for_wrapped_set_points() -> None:
    p = RobotParams.paper()
    plant = MujocoPlant(p, PlantConfig(sensors=SensorConfig.ideal(), latency_steps=0))
    plant.reset(seed=0)
    n = p.n_modules
    # 179 deg then -179 deg: the servo must cross pi, not spin back through 0.
    for a in (math.radians(179.0), math.radians(-179.0)):
        cmd = ControlCommand(BodyTwist(0.0, 0.0, 0.0), ModuleStates(np.zeros(n), np.full(n, a)))
        for _ in range(60):
            ps = plant.step(cmd)
    np.testing.assert_allclose(ps.true_modules.angles, math.radians(181.0), atol=2e-3)


def test_no_friction_no_motion() -> None:
    p = RobotParams.paper()
    plant = MujocoPlant(p, IDEAL)
    plant.reset(seed=0)
    plant.set_wheel_friction(0.0)
    # A step command held (no rate limits: the plant's own servos take the step).
    cmd = ModuleCommander(p, ModuleCommandConfig(rate_limit=False)).command(
        np.array([1.0, 0.0, 0.0]))
    for _ in range(50):
        ps = plant.step(cmd)
    assert abs(ps.true_pose.x) < 1e-3  # the wheels spin, the robot stays
    assert ps.true_modules.speeds.min() > 0.9
    assert ps.info["slip_max"] > 0.9


def test_payload_adds_mass_and_timestep_must_divide_the_period() -> None:
    p = RobotParams.paper()
    rm = compile_model(p, ModelOptions(payload_mass=2.0, payload_offset=(0.05, 0.0, 0.0)))
    total = p.physical.body_mass + p.n_modules * p.physical.module_mass + 2.0
    assert float(np.sum(rm.model.body_mass)) == pytest.approx(total)
    with pytest.raises(ValueError, match="timestep"):
        MujocoPlant(p, dt=0.01, options=ModelOptions(timestep=0.003))
    assert "<freejoint" in build_mjcf(p)


def test_physics_runs_when_the_gl_backend_is_broken(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``MUJOCO_GL`` naming a backend whose library is missing breaks ``import mujoco``
    itself; the plant must still run and rendering must say why it cannot."""
    import ctypes.util
    import os
    import subprocess
    import sys

    if ctypes.util.find_library("OSMesa") is not None:
        pytest.skip("libOSMesa is installed here, so MUJOCO_GL=osmesa is not broken")
    code = (
        "import numpy as np\n"
        "from triswerve.robot.params import RobotParams\n"
        "from triswerve.robot.modules import ModuleCommandConfig, ModuleCommander\n"
        "from triswerve.sim.mujoco_plant import MujocoPlant\n"
        "from triswerve.analysis.video import rendering_available\n"
        "p = RobotParams.paper(); pl = MujocoPlant(p); pl.reset(seed=0)\n"
        "c = ModuleCommander(p, ModuleCommandConfig(rate_limit=False)).command(\n"
        "    np.array([0.5, 0.0, 0.0]))\n"
        "for _ in range(50): ps = pl.step(c)\n"
        "print(round(ps.true_pose.x, 2)); print(rendering_available()[1])\n"
    )
    env = {**os.environ, "MUJOCO_GL": "osmesa"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=120, check=True).stdout.splitlines()
    assert float(out[0]) > 0.1  # it moved
    assert "libOSMesa is not installed" in out[1]


@settings(max_examples=8, deadline=None)
@given(n=st.integers(3, 6), radius=st.floats(0.1, 0.35), jitter=st.floats(0.0, 0.4),
       seed=st.integers(0, 10_000))
def test_any_robot_that_can_stand_drives_at_the_commanded_speed(
        n: int, radius: float, jitter: float, seed: int) -> None:
    """N modules on a circle, angles jittered: the model compiles, stands on all N wheels
    and drives 0.8 m/s within 1 %.  Only layouts that can stand count: the centre must lie
    inside the wheels' polygon with a margin (its distance to every edge, r cos(gap / 2),
    at least 0.35 r); a 3-module robot with two wheels 170 degrees apart tips over."""
    rng = np.random.default_rng(seed)
    ang = 2 * np.pi * (np.arange(n) + rng.uniform(-jitter, jitter, n)) / n
    gaps = np.diff(np.concatenate([np.sort(ang % (2 * np.pi)), [np.sort(ang % (2 * np.pi))[0]
                                                               + 2 * np.pi]]))
    assume(np.cos(gaps.max() / 2) >= 0.35)
    pos = radius * np.column_stack([np.cos(ang), np.sin(ang)])
    half = radius + 0.05
    p = RobotParams(name="random", module_positions=pos, wheel_radius=0.04,
                    footprint=np.array([[half, half], [-half, half], [-half, -half],
                                        [half, -half]]))
    plant = MujocoPlant(p, IDEAL)
    plant.reset(seed=0)
    assert plant.data.ncon == n
    g = np.array([0.8, 0.0, 0.0])
    tw = drive_open_loop(plant, g, np.array([2.0, 2.0, 10.0]), steps=120)
    np.testing.assert_allclose(tw[80:], np.tile(g, (40, 1)), atol=0.01 * 0.8)
