"""The forward kinematics' residual is the RMS module-velocity misfit, against a
least-squares fit done independently (numpy's lstsq on the rigid-body model)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.robot.kinematics import fk_residual_scalar, forward_kinematics_many
from triswerve.robot.params import RobotParams


def test_residual_is_the_rms_misfit_of_an_independent_fit() -> None:
    rng = np.random.default_rng(4)
    for robot in (RobotParams.paper(), RobotParams.swerve4()):
        pos = np.asarray(robot.module_positions, dtype=float)
        n = pos.shape[0]
        # w_i = (vx - om y_i, vy + om x_i): the rigid-body model, written out here.
        m = np.zeros((2 * n, 3))
        m[0::2, 0] = m[1::2, 1] = 1.0
        m[0::2, 2], m[1::2, 2] = -pos[:, 1], pos[:, 0]
        for _ in range(20):
            v = rng.uniform(-1.0, 1.0, n)
            d = rng.uniform(-np.pi, np.pi, n)
            w = np.stack([v * np.cos(d), v * np.sin(d)], axis=1).reshape(-1)
            twist, *_ = np.linalg.lstsq(m, w, rcond=None)
            misfit = w - m @ twist
            u, r = forward_kinematics_many(robot, v, d)
            np.testing.assert_allclose(u, twist, atol=1e-12)
            assert abs(float(r) - float(np.sqrt(np.mean(misfit**2)))) <= 1e-12
            # Random wheels disagree: RMS and mean |misfit| differ, so this tells them apart.
            assert abs(float(np.sqrt(np.mean(misfit**2))) - float(np.mean(np.abs(misfit)))) > 1e-6


_ROBOTS = {"paper": RobotParams.paper(), "swerve4": RobotParams.swerve4()}
_speed = st.floats(-3.0, 3.0, allow_nan=False)
_angle = st.floats(-7.0, 7.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(robot=st.sampled_from(sorted(_ROBOTS)), data=st.data())
def test_scalar_residual_equals_the_vectorised_one(robot: str, data: st.DataObject) -> None:
    # The MuJoCo plant's per-period kernel against forward_kinematics_many, on rigid
    # (zero-misfit) and on random wheels alike.
    p = _ROBOTS[robot]
    n = p.n_modules
    v = np.array(data.draw(st.lists(_speed, min_size=n, max_size=n)))
    d = np.array(data.draw(st.lists(_angle, min_size=n, max_size=n)))
    w = np.stack([v * np.cos(d), v * np.sin(d)], axis=1).reshape(-1)
    _, r = forward_kinematics_many(p, v, d)
    rows = [tuple(row) for row in p.module_pinv.tolist()]
    pos = [(float(x), float(y)) for x, y in p.module_positions]
    assert abs(fk_residual_scalar(rows, pos, w.tolist()) - float(r)) <= 1e-13
