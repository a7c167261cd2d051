"""Kinematics identities for the paper's robot and random N-module layouts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve import (
    BodyTwist,
    ModuleStates,
    RobotParams,
    forward_kinematics,
    forward_kinematics_with_residual,
    inverse_kinematics,
)
from triswerve.robot.kinematics import (
    compatibility_matrix,
    forward_kinematics_many,
    inverse_kinematics_many,
    module_jacobian,
    twist_jacobians,
)

finite = st.floats(-5.0, 5.0, allow_nan=False)
twists = st.tuples(finite, finite, finite)


@st.composite
def layouts(draw: st.DrawFn) -> RobotParams:
    """Random robots with 2..6 modules at distinct positions."""
    n = draw(st.integers(2, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    while True:
        pos = rng.uniform(-0.5, 0.5, size=(n, 2))
        d = np.linalg.norm(pos[:, None] - pos[None], axis=-1) + np.eye(n)
        if d.min() > 0.02:
            break
    return RobotParams(
        name="random",
        module_positions=pos,
        wheel_radius=0.05,
        footprint=[[0.6, 0.6], [-0.6, 0.6], [-0.6, -0.6], [0.6, -0.6]],
    )


@settings(max_examples=200, deadline=None)
@given(params=layouts(), u=twists)
def test_forward_of_inverse_is_identity(params: RobotParams, u: tuple[float, float, float]) -> None:
    modules = inverse_kinematics(params, BodyTwist(*u))
    res = forward_kinematics_with_residual(params, modules)
    np.testing.assert_allclose(res.twist.as_array(), u, atol=1e-9)
    assert res.residual < 1e-9


@settings(max_examples=100, deadline=None)
@given(u=twists)
def test_paper_robot_matches_eq13(u: tuple[float, float, float]) -> None:
    """The least-squares inverse equals the paper's Eq. (13) for the symmetric robot."""
    p = RobotParams.paper()
    L = 0.15
    m = inverse_kinematics(p, BodyTwist(*u))
    v, d = m.speeds, m.angles
    s = np.array([np.sin(d[0]) / L, -np.sin(d[1] + np.pi / 3) / L, np.cos(d[2] + np.pi / 6) / L])
    eq13 = np.array([np.mean(v * np.cos(d)), np.mean(v * np.sin(d)), np.mean(s * v)])
    np.testing.assert_allclose(eq13, u, atol=1e-9)


def test_residual_measures_fighting_wheels() -> None:
    p = RobotParams.paper()
    # All wheels pointing at the centre cannot be explained by any rigid twist.
    angles = np.arctan2(-p.module_positions[:, 1], -p.module_positions[:, 0])
    res = forward_kinematics_with_residual(p, ModuleStates(np.ones(3), angles))
    assert res.residual > 0.5
    np.testing.assert_allclose(res.twist.as_array(), 0.0, atol=1e-12)


def test_vectorised_matches_scalar() -> None:
    p = RobotParams.swerve4()
    rng = np.random.default_rng(1)
    u = rng.normal(size=(50, 3))
    speeds, angles = inverse_kinematics_many(p, u)
    assert speeds.shape == (50, 4)
    back, resid = forward_kinematics_many(p, speeds, angles)
    np.testing.assert_allclose(back, u, atol=1e-12)
    assert np.all(resid < 1e-12)
    one = inverse_kinematics(p, BodyTwist(*u[7]))
    np.testing.assert_allclose(one.speeds, speeds[7])
    np.testing.assert_allclose(forward_kinematics(p, one).as_array(), u[7], atol=1e-12)


def test_module_jacobian_by_finite_differences() -> None:
    p = RobotParams.paper()
    rng = np.random.default_rng(2)
    v, d = rng.normal(size=3), rng.uniform(-3, 3, size=3)
    x0 = np.concatenate([v, d])
    jac = module_jacobian(p, v, d)

    def f(x: np.ndarray) -> np.ndarray:
        return forward_kinematics_many(p, x[:3], x[3:])[0]

    h = 1e-6
    num = np.stack([(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(6)], axis=1)
    np.testing.assert_allclose(jac, num, atol=1e-8)
    # The paper's speed columns: (1/3)[cos d_i, sin d_i, S_i].
    L = 0.15
    s = np.array([np.sin(d[0]) / L, -np.sin(d[1] + np.pi / 3) / L, np.cos(d[2] + np.pi / 6) / L])
    np.testing.assert_allclose(jac[:, :3], np.stack([np.cos(d), np.sin(d), s]) / 3, atol=1e-12)


def test_compatibility_matrix_annihilates_rigid_motion() -> None:
    p = RobotParams.paper()
    c = compatibility_matrix(p)
    rigid = p.module_matrix @ np.array([0.3, -0.1, 2.0])
    np.testing.assert_allclose(c @ rigid, 0.0, atol=1e-12)
    fighting = np.array([1.0, 0.0, 1.0, 0.0, -1.0, 0.0])
    assert np.linalg.norm(c @ fighting) > 0.1


def test_twist_jacobians_by_finite_differences() -> None:
    th, u = 0.7, np.array([1.2, -0.4, 0.9])

    def f(x: np.ndarray, uu: np.ndarray) -> np.ndarray:
        c, s = np.cos(x[2]), np.sin(x[2])
        return np.array([c * uu[0] - s * uu[1], s * uu[0] + c * uu[1], uu[2]])

    a, b = twist_jacobians([th], u[None])
    x0 = np.array([0.0, 0.0, th])
    h = 1e-6
    num_a = np.stack([(f(x0 + h * e, u) - f(x0 - h * e, u)) / (2 * h) for e in np.eye(3)], 1)
    num_b = np.stack([(f(x0, u + h * e) - f(x0, u - h * e)) / (2 * h) for e in np.eye(3)], 1)
    np.testing.assert_allclose(a[0], num_a, atol=1e-8)
    np.testing.assert_allclose(b[0], num_b, atol=1e-8)


def test_wrong_module_count_is_an_error() -> None:
    with pytest.raises(ValueError, match="3 modules"):
        forward_kinematics(RobotParams.swerve4(), ModuleStates(np.ones(3), np.zeros(3)))
