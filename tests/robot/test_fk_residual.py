"""The forward kinematics' residual is the RMS module-velocity misfit, against a
least-squares fit done independently (numpy's lstsq on the rigid-body model)."""

from __future__ import annotations

import numpy as np

from triswerve.robot.kinematics import forward_kinematics_many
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
