"""The module model linearised at the operating point, and the body model's fast limit
rows, against their definitions."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import builtin

from triswerve.control.config import TrackerConfig
from triswerve.control.constraints import assemble
from triswerve.control.mpc import LtvMpc
from triswerve.robot.params import RobotParams, load_robot
from triswerve.types import Pose


def _module_mpc(robot: str = "paper") -> tuple[LtvMpc, object]:
    mpc = LtvMpc(load_robot(robot), TrackerConfig(model="module"))
    traj = builtin("figure-eight")
    mpc.reset(traj, Pose(*traj.states[0]))
    return mpc, traj


def test_operating_point_at_the_reference_gives_the_reference_linearisation() -> None:
    # With u_bar = u_r the affine term and the compatibility residual vanish and B is the
    # reference's: the online cost equals the reference-linearised condensing to 1e-9.
    mpc, traj = _module_mpc()
    rng = np.random.default_rng(3)
    for k in [0, len(traj) - 1, *rng.integers(0, len(traj), 10).tolist()]:
        sh = mpc.shape(*mpc._horizons[k])
        xe0 = rng.normal(0.0, 0.05, 3)
        xe0[2] = 0.0  # a heading error moves the linearisation's heading off theta_r
        ue = rng.normal(0.0, 0.3, mpc.model.m)
        ubar = mpc.reference.controls[k : k + sh.np]
        H1, g1 = mpc._cost(k, sh, xe0, ue, ubar)
        H0, g0 = mpc._cost(k, sh, xe0, ue, None)
        scale = np.abs(H0).max()
        assert np.abs(H1 - H0).max() <= 1e-9 * scale
        assert np.abs(g1 - g0).max() <= 1e-9 * max(np.abs(g0).max(), 1e-6 * scale)


@pytest.mark.parametrize("robot", ["paper", "swerve4"])
def test_window_model_is_the_first_order_expansion_of_the_kinematics(robot: str) -> None:
    # Roll the exact Euler kinematics X+ = X + T R(theta) tw(u) out over the horizon with
    # u = u_bar + eps * w and compare with the linear window model: the error is second
    # order in the distance from the linearisation point (halving eps quarters it).  That
    # point is (theta_bar, u_bar): the heading the operating plan predicts from the
    # measured heading error, theta_r + he0 + T sum(omega(u_bar) - omega_r).
    mpc, _ = _module_mpc(robot)
    model = mpc.model
    ref = mpc.reference
    dt, k, npz = mpc.dt, 120, 10
    rng = np.random.default_rng(5)
    ur = ref.controls[k : k + npz]
    # The reference rolled out with the same Euler step as the model (the built-in's own
    # poses follow the exact SE(2) exponential, which differs by O(T^2)).
    states = np.empty((npz, 3))
    states[0] = ref.states[k]
    for j in range(npz - 1):
        tw, th = model.twists(ur[j]), states[j, 2]
        states[j + 1] = states[j] + dt * np.array([np.cos(th) * tw[0] - np.sin(th) * tw[1],
                                                   np.sin(th) * tw[0] + np.cos(th) * tw[1],
                                                   tw[2]])
    ubar = ur + rng.normal(0.0, 0.3, ur.shape)  # far from the reference, as after a kick
    he0 = 0.6  # a large measured heading error
    a, b, aff, _, _ = model.window(states, ur, ubar, dt,  # type: ignore[attr-defined]
                                   heading_error=he0)
    dirs = rng.normal(0.0, 1.0, ur.shape)
    x0e = rng.normal(0.0, 1.0, 3)
    omega_gap = model.twists(ubar)[:, 2] - model.twists(ur)[:, 2]
    he = he0 + dt * np.concatenate(([0.0], np.cumsum(omega_gap[:-1])))

    def errors(eps: float) -> float:
        worst = 0.0
        for j in range(npz - 1):
            xe = eps * x0e + np.array([0.0, 0.0, he[j]])
            x = states[j] + xe
            u = ubar[j] + eps * dirs[j]
            tw = model.twists(u)
            c, s = np.cos(x[2]), np.sin(x[2])
            x_next = x + dt * np.array([c * tw[0] - s * tw[1], s * tw[0] + c * tw[1], tw[2]])
            # the window model: X_e+ = X_e + a theta_e + B u_e + c
            lin = xe + np.array([a[j, 0] * xe[2], a[j, 1] * xe[2], 0.0]) \
                + b[j] @ (u - ur[j]) + aff[j]
            worst = max(worst, float(np.max(np.abs(x_next - states[j + 1] - lin))))
        return worst

    # Exact at the linearisation point (theta_bar, u_bar) although both are far from the
    # reference's, and
    # second order around it: halving the distance quarters the error.
    assert errors(0.0) <= 1e-15
    e1, e2 = errors(1e-2), errors(5e-3)
    assert 0.0 < e1 < 1e-5
    assert e2 <= 0.26 * e1


def test_fast_body_rows_equal_their_definition() -> None:
    params = RobotParams.paper()
    mpc = LtvMpc(params, TrackerConfig())
    traj = builtin("figure-eight")
    mpc.reset(traj, Pose(*traj.states[0]))
    rng = np.random.default_rng(11)
    for nc in (1, 3, 5, 8):  # past ROW_STEPS (5) only the first steps get rows
        nr = min(nc, 5)
        fast = mpc.model.fast_rows(nc, mpc.dt)  # type: ignore[attr-defined]
        for _ in range(5):
            base = rng.normal(0.0, 0.5, (nc, 3))
            ubar = rng.normal(0.0, 0.5, (nc, 3))
            u_prev = rng.normal(0.0, 0.5, 3)
            angles = rng.uniform(-4.0, 4.0, params.n_modules)
            turns = rng.normal(0.0, 0.05, nc)
            he = float(rng.uniform(-2.0, 2.0))
            wheel_prev = rng.normal(0.0, 0.5, 3)
            rows = mpc.model.rows(ubar, u_prev, angles, nr, mpc.dt, turns=turns[:nr],
                                  heading_error=he, wheel_prev=wheel_prev)
            a0, lo0, hi0 = assemble(rows, base, u_prev, nc)
            prev = np.vstack([u_prev[None], ubar[: nc - 1]])
            a1, lo1, hi1 = fast.build(base, prev, angles, turns, he, wheel_prev)
            np.testing.assert_allclose(a1, a0, atol=1e-12)
            np.testing.assert_allclose(lo1, lo0, atol=1e-12)
            np.testing.assert_allclose(hi1, hi0, atol=1e-12)


@pytest.mark.parametrize("robot", ["paper", "swerve4"])
def test_stacked_module_rows_equal_their_definition(robot: str) -> None:
    # The module model assembles its row blocks stacked (assemble_stacked); the result is
    # assemble's, row for row, with and without the heading-recovery rows.
    from triswerve.control.constraints import assemble_stacked, row_steps

    mpc, _ = _module_mpc(robot)
    model = mpc.model
    rng = np.random.default_rng(13)
    m = model.m
    for nc in (1, 3, 5, 8):
        nr = row_steps(nc)
        for band in (None, (rng.normal(-1.0, 0.1, nr), rng.normal(1.0, 0.1, nr))):
            ubar = rng.normal(0.0, 0.6, (nc + 2, m))
            u_prev = rng.normal(0.0, 0.6, m)
            base = rng.normal(0.0, 0.6, (nc, m))
            rows = model.rows(ubar, u_prev, np.zeros(model.n), nr, mpc.dt,  # type: ignore[attr-defined]
                              band)
            a0, lo0, hi0 = assemble(rows, base, u_prev, nc)
            a1, lo1, hi1 = assemble_stacked(rows, base, u_prev, nc)
            assert a1.shape == a0.shape
            np.testing.assert_allclose(a1, a0, rtol=0, atol=1e-13)
            np.testing.assert_allclose(lo1, lo0, rtol=0, atol=1e-13)
            np.testing.assert_allclose(hi1, hi0, rtol=0, atol=1e-13)


@pytest.mark.parametrize("robot", ["paper", "swerve4"])
def test_compiled_body_rows_equal_the_numpy_rows(robot: str) -> None:
    # The row loops (kernels.body_rows) against BodyLimitRows.build_numpy: run as plain
    # Python (always) and compiled (where numba is installed, as in [dev]).
    from triswerve.control import jit, kernels
    from triswerve.control.constraints import BodyLimitRows

    params = load_robot(robot)
    candidates = [kernels.body_rows]
    compiled = jit.kernel("body_rows")
    if compiled is not None:
        candidates.append(compiled)
    rng = np.random.default_rng(17)
    for nc in (1, 3, 5, 8):
        ref = BodyLimitRows(params.module_positions, params.limits, nc, 0.01)
        for fn in candidates:
            rows = BodyLimitRows(params.module_positions, params.limits, nc, 0.01)
            rows._kernel = fn  # type: ignore[assignment]
            for _ in range(5):
                args = (rng.normal(0.0, 0.5, (nc, 3)), rng.normal(0.0, 0.5, (nc, 3)),
                        rng.uniform(-4.0, 4.0, params.n_modules), rng.normal(0.0, 0.05, nc),
                        float(rng.uniform(-2.0, 2.0)), rng.normal(0.0, 0.5, 3))
                a1, lo1, hi1 = rows.build(*args)
                a0, lo0, hi0 = ref.build_numpy(*args)
                np.testing.assert_allclose(a1, a0, rtol=0, atol=1e-14)
                np.testing.assert_allclose(lo1, lo0, rtol=0, atol=1e-14)
                np.testing.assert_allclose(hi1, hi0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("robot", ["paper", "swerve4"])
def test_compiled_module_controls_equal_the_numpy_ones(robot: str) -> None:
    # kernels.module_controls against ModuleModel.controls_for_twists_numpy on twists
    # that stop (wheels at rest hold), reverse (delta + pi) and spin (angles wind past
    # pi), from wound-up start angles.
    from triswerve.control import jit, kernels
    from triswerve.control.models import ModuleModel

    model = ModuleModel(load_robot(robot))
    candidates = [kernels.module_controls]
    compiled = jit.kernel("module_controls")
    if compiled is not None:
        candidates.append(compiled)
    rng = np.random.default_rng(19)
    for _ in range(20):
        tw = rng.normal(0.0, 1.0, (12, 3))
        tw[rng.random(12) < 0.3] = 0.0  # at rest
        tw[6:] *= -1.0
        angles0 = rng.uniform(-9.0, 9.0, model.n)
        ref = model.controls_for_twists_numpy(tw, angles0)
        for fn in candidates:
            got = fn(tw, angles0, model._x_flat, model._y_flat, 1e-6)
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_compiled_increment_shift_equals_the_numpy_one() -> None:
    from triswerve.control import jit, kernels
    from triswerve.control.models import BodyModel

    model = BodyModel(load_robot("paper"))
    candidates = [kernels.body_increment_shift]
    compiled = jit.body_increment_shift()
    if compiled is not None:
        candidates.append(compiled)
    rng = np.random.default_rng(23)
    for nc in (1, 5, 8):
        prev, turns = rng.normal(0.0, 1.0, (nc, 3)), rng.normal(0.0, 0.3, nc)
        ref = model.increment_shift_numpy(prev, turns)
        for fn in candidates:
            np.testing.assert_allclose(fn(prev, turns), ref, rtol=0, atol=1e-15)


def test_the_numpy_paths_are_used_when_the_jit_is_switched_off(monkeypatch) -> None:
    from triswerve.control import jit
    from triswerve.control.models import ModuleModel

    monkeypatch.setenv(jit.JIT_ENV, "0")
    jit.clear()
    try:
        assert not jit.enabled()
        assert jit.kernel("body_rows") is None
        assert ModuleModel(load_robot("paper"))._controls_kernel is None
    finally:
        monkeypatch.delenv(jit.JIT_ENV)
        jit.clear()
    with pytest.raises(ValueError, match="kernel"):
        jit.kernel("nope")


def test_the_body_models_one_call_bounds_equal_the_generic_path() -> None:
    # BodyModel.period_bounds (one compiled call) against LtvMpc's step-by-step
    # assembly: the same closed loop, from a start offset that enters heading recovery
    # (where the generic path runs in both), gives the same commands.
    from ctl_helpers import run_loop

    from triswerve.control.factory import make_tracker
    from triswerve.control.models import BodyModel

    traj = builtin("figure-eight")
    start = Pose.from_array(traj.states[0] + np.array([0.1, -0.05, 0.6]))
    fused = make_tracker(RobotParams.paper(), TrackerConfig(), "dmpc")
    generic = make_tracker(RobotParams.paper(), TrackerConfig(), "dmpc")
    generic._period_bounds = None  # type: ignore[attr-defined]
    _, tw1, _ = run_loop(fused, traj, start, steps=300, noise=5e-4)
    _, tw0, _ = run_loop(generic, traj, start, steps=300, noise=5e-4)
    np.testing.assert_allclose(tw1, tw0, rtol=0, atol=1e-12)
    if BodyModel(RobotParams.paper())._bounds_kernel is None:
        pytest.skip("numba not installed: the one-call form is off (the loop above ran "
                    "the generic path twice)")


def test_the_bounds_kernel_as_plain_python_equals_the_compiled_one() -> None:
    from triswerve.control import jit, kernels
    from triswerve.control.constraints import BodyLimitRows

    compiled = jit.body_bounds()
    if compiled is None:
        pytest.skip("numba not installed")
    params = RobotParams.paper()
    rng = np.random.default_rng(29)
    for nc in (1, 5, 8):
        rows = BodyLimitRows(params.module_positions, params.limits, nc, 0.01)
        args = (rng.normal(0.0, 0.1, 3 * nc) - 1.0, rng.normal(0.0, 0.1, 3 * nc) + 1.0,
                rng.normal(0.0, 0.5, (nc + 3, 3)), rng.normal(0.0, 0.5, 3),
                rng.normal(0.0, 0.5, 3), rng.normal(0.0, 0.5, 3),
                rng.normal(0.0, 0.5, (nc + 3, 3)), rng.normal(0.0, 0.05, nc),
                float(rng.uniform(-2.0, 2.0)), rng.uniform(-4.0, 4.0, params.n_modules),
                rng.normal(0.0, 0.5, 3), rows._px, rows._py, rows._p2c, rows._caps,
                rows._sin1, rows._reach1)
        a0, a1 = rows._a.copy(), rows._a.copy()
        lo0, hi0 = kernels.body_bounds(a0, *args)
        lo1, hi1 = compiled(a1, *args)
        np.testing.assert_allclose(a1, a0, rtol=0, atol=1e-14)
        np.testing.assert_allclose(lo1, lo0, rtol=0, atol=1e-14)
        np.testing.assert_allclose(hi1, hi0, rtol=0, atol=1e-14)
