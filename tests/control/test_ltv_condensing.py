"""Condensing identity: Ψξ + ΘΔU equals rolling the Δu-augmented system forward."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import builtin

from triswerve.control.condensing import HorizonShape, predict, predict_window
from triswerve.control.models import linearise, make_model
from triswerve.robot.kinematics import module_jacobian, twist_jacobians
from triswerve.robot.params import RobotParams


def rollout(a_list: list[np.ndarray], b_list: list[np.ndarray], xe0: np.ndarray,
            ue_prev: np.ndarray, du: np.ndarray) -> np.ndarray:
    """Step the augmented system ξ(j+1) = [[A~, B~], [0, I]] ξ + [[B~], [I]] Δu."""
    m = ue_prev.shape[0]
    xi = np.concatenate([xe0, ue_prev])
    out = []
    for j, (at, bt) in enumerate(zip(a_list, b_list, strict=True)):
        ak = np.block([[at, bt], [np.zeros((m, 3)), np.eye(m)]])
        bk = np.vstack([bt, np.eye(m)])
        d = du[j] if j < du.shape[0] else np.zeros(m)
        xi = ak @ xi + bk @ d
        out.append(xi[:3])
    return np.concatenate(out)


def explicit_matrices(model: str, params: RobotParams, states: np.ndarray,
                      controls: np.ndarray, dt: float) -> tuple[list, list]:
    """A~, B~ built directly from the kinematics module (not from the cached arrays)."""
    a_list, b_list = [], []
    for x, u in zip(states, controls, strict=True):
        if model == "body":
            a, b = twist_jacobians(x[2:3], u[None])
            a, b = a[0], b[0]
        else:
            n = params.n_modules
            jac = module_jacobian(params, u[:n], u[n:])
            twist = np.linalg.pinv(params.module_matrix) @ np.ravel(
                np.column_stack([u[:n] * np.cos(u[n:]), u[:n] * np.sin(u[n:])]))
            a, rot = twist_jacobians(x[2:3], twist[None])
            a, b = a[0], rot[0] @ jac
        a_list.append(np.eye(3) + dt * a)
        b_list.append(dt * b)
    return a_list, b_list


@pytest.mark.parametrize("robot", ["paper", "swerve4"])
@pytest.mark.parametrize("model", ["body", "module"])
@pytest.mark.parametrize("np_,nc", [(5, 5), (12, 4), (15, 15), (7, 1)])
def test_condensing_matches_step_by_step(robot: str, model: str, np_: int, nc: int) -> None:
    params = RobotParams.paper() if robot == "paper" else RobotParams.swerve4()
    traj = builtin("figure-eight")
    mdl = make_model(model, params)
    ref = linearise(mdl, traj, pad=16)
    shape = HorizonShape(np_, nc, mdl.m)
    rng = np.random.default_rng(np_ * 100 + nc)
    for k in (0, 137, 290, len(traj) - 3):  # includes a window running into the padding
        xe0 = rng.normal(0, [0.05, 0.05, 0.2])
        ue = rng.normal(0, 0.3, mdl.m)
        du = rng.normal(0, 0.05, (nc, mdl.m))
        # Reference linearisation: A_j, B_j at every reference point of the window.
        a_l, b_l = explicit_matrices(model, params, ref.states[k:k + np_],
                                     ref.controls[k:k + np_], traj.dt)
        expect = rollout(a_l, b_l, xe0, ue, du)
        p = predict(ref.a_theta[k:k + np_], ref.b[k:k + np_], xe0, ue, shape)
        np.testing.assert_allclose(p.free + p.theta @ du.ravel(), expect, atol=1e-10, rtol=0)
        aug = predict_window(ref.e[k:k + np_], ref.c[k + 1:k + 1 + np_], ref.c[k], xe0, ue,
                             shape)
        np.testing.assert_allclose(aug, p.augmented, atol=1e-10, rtol=0)
        # Frozen linearisation (the paper's): A, B of sample k over the whole horizon.
        expect_f = rollout([a_l[0]] * np_, [b_l[0]] * np_, xe0, ue, du)
        pf = predict(np.broadcast_to(ref.a_theta[k], (np_, 2)),
                     np.broadcast_to(ref.b[k], (np_, 3, mdl.m)), xe0, ue, shape)
        np.testing.assert_allclose(pf.free + pf.theta @ du.ravel(), expect_f, atol=1e-10,
                                   rtol=0)


def test_module_reference_controls_are_continuous_and_exact() -> None:
    params = RobotParams.paper()
    traj = builtin("figure-eight")
    mdl = make_model("module", params)
    u = mdl.reference_controls(traj)
    n = params.n_modules
    # No steering jump (a flip would be ~pi) and the twist is reproduced exactly.
    assert np.max(np.abs(np.diff(u[:, n:], axis=0))) < 0.2
    np.testing.assert_allclose(mdl.twists(u), traj.controls, atol=1e-9)
