"""Control models of the LTV-MPC: what the control vector u is, its limits, and the
linearisation of X_dot = f(X, u) along a reference (SPEC §4).

Both models share the state X = [x, y, theta] in {W} and a Jacobian A whose only
non-zero entries are the first two rows of its theta column (f does not depend on x, y,
and theta_dot does not depend on theta).  That is what makes the time-varying
condensing in :mod:`triswerve.control.condensing` a matter of cumulative sums.

``body``    u = [vx, vy, omega] in {B}; B = R(theta_r).  Limits: |vx|, |vy| <= max body
            speed, |omega| <= max yaw rate; increments max_body_accel*T, max_yaw_accel*T.
``module``  u = [v_1..v_N, delta_1..delta_N] (signed wheel speeds, continuous steering
            angles); B = R(theta_r) · d(twist)/d(v, delta) of the least-squares forward
            kinematics (the paper's Eq. 20, generalised to N modules).  Limits:
            |v_i| <= max wheel speed; increments max_wheel_accel*T, max_steer_rate*T.
            The rigid-body compatibility condition enters the cost as a stiff penalty
            (weights W_k below).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from triswerve.control.condensing import global_sums
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.kinematics import (
    compatibility_matrix,
    forward_kinematics_many,
    inverse_kinematics_many,
    twist_jacobians,
)
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray


@dataclass(frozen=True)
class LinearisedReference:
    """A trajectory's reference, in one model's control coordinates, with the
    discretised Jacobians at every sample.  Arrays are padded at the end (last sample
    repeated, reference increments zero) so that any horizon window fits."""

    states: FloatArray
    """Reference poses [x, y, theta] in {W}, theta continuous, shape (K + pad, 3)."""
    controls: FloatArray
    """Reference controls u_r in the model's coordinates, shape (K + pad, m)."""
    increments: FloatArray
    """u_r(k) - u_r(k - 1), zero at k = 0 and in the padding, shape (K + pad, m)."""
    a_theta: FloatArray
    """T · (first two rows of A's theta column) [m/rad], shape (K + pad, 2)."""
    b: FloatArray
    """B~ = T · B [state units per control unit], shape (K + pad, 3, m)."""
    compat: FloatArray | None
    """Module model only: W_k = M_kᵀ M_k with M_k = C · dw/du, the linearised
    compatibility residual's quadratic form, shape (K + pad, m, m)."""
    length: int
    """Number of real (unpadded) samples K."""
    c: FloatArray
    """Global prefix sums of ``a_theta`` (see :func:`condensing.global_sums`), (K + pad + 1, 2)."""
    e: FloatArray
    """B~ less its c ⊗ theta-row part (see :func:`condensing.global_sums`), (K + pad, 3, m)."""


class BodyModel:
    """u = body twist [vx, vy, omega]."""

    name = "body"

    def __init__(self, params: RobotParams) -> None:
        lim = params.limits
        self.params = params
        self.m = 3
        self.lower = np.array([-lim.max_body_speed, -lim.max_body_speed, -lim.max_yaw_rate])
        self.upper = -self.lower
        self.rate = np.array([lim.max_body_accel, lim.max_body_accel, lim.max_yaw_accel])
        """Increment limit per second, times T gives the per-period bound."""

    def reference_controls(self, traj: Trajectory,
                           initial_angles: FloatArray | None = None) -> FloatArray:
        """u_r: the trajectory's body twists (K, 3) (``initial_angles`` is unused)."""
        return np.array(traj.controls, dtype=float)

    def jacobian_b(self, states: FloatArray, controls: FloatArray) -> FloatArray:
        """Continuous-time B at each sample, shape (K, 3, 3)."""
        return twist_jacobians(states[:, 2], controls)[1]

    def twists(self, controls: FloatArray) -> FloatArray:
        """Body twists realised by controls (..., m)."""
        return controls

    def compat_weights(self, controls: FloatArray) -> FloatArray | None:
        return None


class ModuleModel:
    """u = [v_1..v_N, delta_1..delta_N]: signed wheel speeds [m/s], steering angles [rad]."""

    name = "module"

    def __init__(self, params: RobotParams) -> None:
        lim = params.limits
        n = params.n_modules
        self.params = params
        self.n = n
        self.m = 2 * n
        # Steering angles are continuous (unwrapped): no total bound on them.
        self.lower = np.concatenate([np.full(n, -lim.max_wheel_speed), np.full(n, -np.inf)])
        self.upper = -self.lower
        self.rate = np.concatenate([np.full(n, lim.max_wheel_accel),
                                    np.full(n, lim.max_steer_rate)])
        self._C = compatibility_matrix(params)
        p = params.module_pinv
        self._px, self._py = p[:, 0::2], p[:, 1::2]

    def reference_controls(self, traj: Trajectory, initial_angles: FloatArray | None = None,
                           rest_speed: float = 1e-6) -> FloatArray:
        """Module speeds and continuous angles that realise the reference twists.

        Angles never jump: each sample takes delta or delta + pi (speed negated),
        whichever is nearer the previous angle; a module at rest holds the angle it
        has next (or last) while moving.  The first angle is the representative
        nearest ``initial_angles`` (default 0: modules parked straight), so no module
        turns more than 90 degrees to reach the reference.
        """
        speeds, raw = inverse_kinematics_many(self.params, traj.controls)
        moving = speeds > rest_speed
        k = np.arange(raw.shape[0])[:, None]
        # Index of the last moving sample at or before k (forward fill), then backfill
        # the leading rest period with the first moving sample.
        last = np.maximum.accumulate(np.where(moving, k, -1), axis=0)
        first = np.argmax(moving, axis=0)
        idx = np.where(last >= 0, last, first[None, :])
        filled = np.take_along_axis(raw, idx, axis=0)
        # Continuity modulo pi (a module may drive backwards), starting near 0.
        init = np.zeros(self.n) if initial_angles is None else np.asarray(initial_angles, float)
        start = filled[0] - np.pi * np.round((filled[0] - init) / np.pi)
        cont = np.unwrap(np.vstack([start, filled]), period=np.pi, axis=0)[1:]
        sign = np.where(np.cos(cont - raw) >= 0, 1.0, -1.0)
        return np.concatenate([sign * speeds, cont], axis=1)

    def module_jacobian_many(self, controls: FloatArray) -> FloatArray:
        """d(twist)/d(v, delta) of the forward kinematics at each sample, (K, 3, 2N)."""
        v, d = controls[:, : self.n], controls[:, self.n :]
        c, s = np.cos(d)[:, None, :], np.sin(d)[:, None, :]
        px, py = self._px[None], self._py[None]
        return np.concatenate([px * c + py * s, (-px * s + py * c) * v[:, None, :]], axis=2)

    def jacobian_b(self, states: FloatArray, controls: FloatArray) -> FloatArray:
        """Continuous-time B = R(theta_r) · J(v_r, delta_r), shape (K, 3, 2N)."""
        rot = twist_jacobians(states[:, 2], np.zeros((states.shape[0], 3)))[1]
        return rot @ self.module_jacobian_many(controls)

    def twists(self, controls: FloatArray) -> FloatArray:
        """Least-squares body twists of module controls (..., 2N)."""
        return forward_kinematics_many(self.params, controls[..., : self.n],
                                       controls[..., self.n :])[0]

    def compat_weights(self, controls: FloatArray) -> FloatArray:
        """W_k = (C Jw_k)ᵀ (C Jw_k) with Jw_k = d(stacked module velocities)/d(v, delta)."""
        n = self.n
        v, d = controls[:, :n], controls[:, n:]
        c, s = np.cos(d), np.sin(d)
        kk = controls.shape[0]
        jw = np.zeros((kk, 2 * n, 2 * n))
        i = np.arange(n)
        jw[:, 2 * i, i], jw[:, 2 * i + 1, i] = c, s
        jw[:, 2 * i, n + i], jw[:, 2 * i + 1, n + i] = -v * s, v * c
        mk = self._C[None] @ jw
        return np.transpose(mk, (0, 2, 1)) @ mk


ControlModel = BodyModel | ModuleModel


def make_model(name: str, params: RobotParams) -> ControlModel:
    """The control model called ``name`` (``"body"`` or ``"module"``)."""
    from triswerve.errors import ConfigError

    if name == "body":
        return BodyModel(params)
    if name == "module":
        return ModuleModel(params)
    raise ConfigError(f"tracker.model: expected one of ['body', 'module'], got {name!r}")


def linearise(model: ControlModel, traj: Trajectory, pad: int,
              initial_angles: FloatArray | None = None) -> LinearisedReference:
    """Discretised Jacobians (Euler: A~ = I + T A, B~ = T B) at every reference sample.

    Done once per trajectory (vectorised), so a control step only slices; ``pad`` extra
    samples repeat the last one for horizon windows that run past the end.
    """
    dt = float(traj.dt)
    states = np.array(traj.states, dtype=float)
    controls = model.reference_controls(traj, initial_angles)
    if pad > 0:
        states = np.vstack([states, np.repeat(states[-1:], pad, axis=0)])
        controls = np.vstack([controls, np.repeat(controls[-1:], pad, axis=0)])
    twists = model.twists(controls)
    a, _ = twist_jacobians(states[:, 2], twists)
    b = model.jacobian_b(states, controls) * dt
    inc = np.zeros_like(controls)
    inc[1:] = np.diff(controls, axis=0)
    compat = model.compat_weights(controls)
    a_theta = a[:, :2, 2] * dt
    c, e = global_sums(a_theta, b)
    return LinearisedReference(
        states=states, controls=controls, increments=inc, a_theta=a_theta,
        b=np.ascontiguousarray(b), compat=compat, length=len(traj), c=c, e=e,
    )
