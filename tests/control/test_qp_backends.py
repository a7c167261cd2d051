"""DAQP and PIQP against an exact reference (quadprog) on QPs of the MPC's real shapes."""

from __future__ import annotations

import numpy as np
import pytest
import quadprog
from ctl_helpers import builtin

from triswerve.control.config import TrackerConfig
from triswerve.control.mpc import LtvMpc
from triswerve.control.qp import DaqpSolver, FailingSolver, PiqpSolver
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.robot.params import RobotParams
from triswerve.types import Pose


def quadprog_solve(H, g, A, lower, upper) -> np.ndarray:
    """Exact dual active-set reference: min ½xᵀHx + gᵀx, C x >= b."""
    n = H.shape[0]
    nb = lower.shape[0] - A.shape[0]
    rows = np.vstack([np.eye(n)[:nb], A])
    cons, rhs = [], []
    for row, lo, hi in zip(rows, lower, upper, strict=True):
        if hi < 1e29:
            cons.append(-row)
            rhs.append(-hi)
        if lo > -1e29:
            cons.append(row)
            rhs.append(lo)
    return quadprog.solve_qp(0.5 * (H + H.T), -g, np.array(cons).T, np.array(rhs))[0]


def random_problems(model: str, increments: str, count: int, seed: int):
    """QPs exactly as the controller builds them, from random errors and last controls
    (large enough that increment, total-control and slack constraints become active)."""
    params = RobotParams.paper()
    traj = builtin("figure-eight")
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        np_ = int(rng.integers(5, 16))
        nc = int(rng.integers(1, np_ + 1))
        cfg = TrackerConfig(model=model, prediction_horizon=np_, control_horizon=nc,
                            increments=increments)
        mpc = LtvMpc(params, cfg, solver=DaqpSolver())
        mpc.reset(traj, Pose(0.0, 0.0, 0.0))
        ref = mpc.reference
        k = int(rng.integers(0, len(traj) - 1))
        sh = mpc.shape(np_, nc)
        scale = 10.0 ** rng.uniform(-3, 0)
        xe0 = rng.normal(0, scale, 3) * [1, 1, 3]
        lo, hi = mpc.model.lower, mpc.model.upper
        u_prev = np.clip(ref.controls[k] + rng.normal(0, 0.5, mpc.model.m), lo, hi)
        if i % 3 == 0:  # ride a total bound so the slack matters
            u_prev[0] = hi[0]
        mpc._u_prev, mpc._ur_prev = u_prev, ref.controls[max(k - 1, 0)].copy()
        if model == "body":  # the wheels point where the last command drove them
            mpc._u_body = u_prev.copy()
            mpc._angles = inverse_kinematics_many(params, u_prev[None])[1][0]
        ur_prev, urw = mpc._reference_window(k, np_)
        ue = u_prev - ur_prev
        ubar = mpc._operating_point(k, np_, urw, ue)
        H, g = mpc._cost(k, sh, xe0, ue, ubar, urw)
        lower, upper, A = mpc._bounds(k, sh, ue, ubar, urw, ur_prev)
        A = A.copy()  # the body model's rows live in a buffer reused every period
        out.append(("hard", H, g, A, lower, upper))  # what the controller solves first
        out.append(("soft", *mpc._soft_qp(sh, H, g, A, lower, upper)))  # its fallback
    return out


@pytest.mark.parametrize("model", ["body", "module"])
@pytest.mark.parametrize("increments", ["total", "error"])
def test_backends_match_quadprog(model: str, increments: str) -> None:
    daqp_cold, daqp_warm, piqp_s = DaqpSolver(warm_start=False), DaqpSolver(), PiqpSolver()
    active = 0
    hard_infeasible = 0
    for form, H, g, A, lower, upper in random_problems(model, increments, 25,
                                                       seed=len(model)):
        try:
            x_ref = quadprog_solve(H, g, A, lower, upper)
        except ValueError:  # quadprog: "constraints are inconsistent"
            # Only the hard form can be infeasible, and DAQP must say so (the controller
            # then solves the soft form).
            assert form == "hard"
            assert daqp_cold.solve(H, g, A, lower, upper).status == "infeasible"
            hard_infeasible += 1
            continue
        scale = max(1.0, float(np.max(np.abs(x_ref))))
        nb = lower.shape[0] - A.shape[0]
        f_ref = 0.5 * x_ref @ H @ x_ref + g @ x_ref
        for solver in (daqp_cold, daqp_warm, piqp_s):
            res = solver.solve(H, g, A, lower, upper)
            assert res.status == "optimal", solver.name
            assert res.x is not None
            # Feasible, and at least as good as the exact reference (on the module
            # model's ill-conditioned H, cond ~2e6, quadprog itself once stopped 0.16
            # above the optimum that DAQP and PIQP both found).
            ax = np.concatenate([res.x[:nb], A @ res.x])
            assert np.all(ax >= lower - 1e-8) and np.all(ax <= upper + 1e-8), solver.name
            f = 0.5 * res.x @ H @ res.x + g @ res.x
            assert f <= f_ref + 1e-7 * (1.0 + abs(f_ref)), solver.name
            if model == "body":
                # A well-conditioned H: the minimiser is unique to round-off.  PIQP's
                # interior point stops 1.4e-5 short of an active bound on one softened
                # QP with a large slack (qp.py: a cross-check backend).
                tol = 2e-4 if solver is piqp_s else 1e-8
                np.testing.assert_allclose(res.x, x_ref, atol=tol * scale, rtol=0,
                                           err_msg=solver.name)
        nb = lower.shape[0] - A.shape[0]
        ax = np.concatenate([x_ref[:nb], A @ x_ref])
        active += int(np.any(np.isclose(ax, lower, atol=1e-9) | np.isclose(ax, upper, atol=1e-9)))
    assert active >= 20  # the comparison exercised active constraints (measured: 50 of 50)
    assert hard_infeasible < 25  # most hard problems were compared, not skipped


def test_failing_solver_fails_on_chosen_calls() -> None:
    _, H, g, A, lower, upper = random_problems("body", "total", 1, seed=3)[1]  # soft form
    s = FailingSolver(DaqpSolver(), {1, 2})
    st = [s.solve(H, g, A, lower, upper).status for _ in range(4)]
    assert st == ["optimal", "failed", "failed", "optimal"]
