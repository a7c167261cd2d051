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

import math
from collections.abc import Collection
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from triswerve.control import jit
from triswerve.control.condensing import global_sums
from triswerve.control.constraints import (
    BodyLimitRows,
    StepRows,
    assemble_stacked,
    module_rows_matrix,
    polygon_normals,
    row_steps,
)
from triswerve.control.model_base import ControlModel, ModelWeights, PeriodRows
from triswerve.geometry import turn_xy, world_to_body
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.kinematics import (
    compatibility_matrix,
    inverse_kinematics_many,
    twist_jacobians,
)
from triswerve.robot.modules import ModuleCommander
from triswerve.robot.params import RobotParams
from triswerve.types import DEFAULT_DT, BodyTwist, ControlCommand, FloatArray, ModuleStates

if TYPE_CHECKING:
    from triswerve.control.config import TrackerConfig


_HALF_PI = 0.5 * math.pi


def unwrap_pi(seq: FloatArray) -> FloatArray:
    """``np.unwrap(seq, period=pi, axis=0)[1:]``, the same operations without the
    wrapper's generality (it was a tenth of the module model's period): each step's
    change is taken modulo pi into [-pi/2, pi/2] (+pi/2 for an ambiguous positive half
    turn), changes under pi/2 kept as they are."""
    dd = seq[1:] - seq[:-1]
    ddmod = np.mod(dd + _HALF_PI, math.pi) - _HALF_PI
    np.copyto(ddmod, _HALF_PI, where=(ddmod == -_HALF_PI) & (dd > 0))
    corr = ddmod - dd
    np.copyto(corr, 0.0, where=np.abs(dd) < _HALF_PI)
    return seq[1:] + corr.cumsum(axis=0)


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
    twists: FloatArray
    """The reference's body twists [vx, vy, omega] in {B}, shape (K + pad, 3)."""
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
        self._fast: dict[tuple[int, float], BodyLimitRows] = {}
        self._yaw_rows: dict[int, FloatArray] = {}  # per Nc
        self._commander: ModuleCommander | None = None
        self._shift_kernel = jit.body_increment_shift()
        self._bounds_kernel = jit.body_bounds()

    heading_frame = True
    """Twists may be written in the reference's frame (see ``LtvMpc``)."""

    def weights(self, config: TrackerConfig) -> ModelWeights:
        """``config.body``'s weights."""
        w = config.body
        return ModelWeights(np.asarray(w.q, dtype=float), np.asarray(w.r, dtype=float),
                            np.asarray(w.s, dtype=float))

    def initial_control(self, twist: BodyTwist | None, modules: ModuleStates | None
                        ) -> FloatArray:
        """The start twist (default at rest)."""
        return np.zeros(3) if twist is None else np.asarray(twist.as_array(), dtype=float)

    def reset_commands(self, dt: float, angles: FloatArray | None,
                       speeds: FloatArray | None) -> None:
        """A fresh module commander (flip, hold, rate limits) at these module states."""
        self._commander = ModuleCommander(self.params, dt=dt)
        self._commander.reset(angles, speeds)

    def prepare(self, control_horizons: Collection[int], dt: float) -> None:
        """The preallocated limit rows of every control horizon of the run."""
        for nc in control_horizons:
            self._rows_for(nc, dt)

    def _rows_for(self, nc: int, dt: float) -> BodyLimitRows:
        """The preallocated limit rows of one control horizon (built on first use)."""
        fast = self._fast.get((nc, dt))
        if fast is None:
            fast = self._fast[(nc, dt)] = self.fast_rows(nc, dt)
        return fast

    def reference_window(self, ref: LinearisedReference, k: int, length: int,
                         ur_prev: FloatArray, u_prev: FloatArray, heading_error: float = 0.0
                         ) -> tuple[FloatArray, FloatArray]:
        """The reference twists as they are (written in the reference's frame, so the
        heading error does not enter)."""
        return ur_prev, ref.controls[k : k + length]

    def command(self, u: FloatArray) -> tuple[ControlCommand, dict[str, float]]:
        """The module commander's set points of body twist ``u``."""
        if self._commander is None:
            raise RuntimeError("reset_commands() must be called before command()")
        cmd = self._commander.command(u)
        return cmd, {"desaturation": self._commander.last_scale,
                     "limited": 1.0 if self._commander.limited else 0.0}

    def limit_rows(self, period: PeriodRows) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`rows` through the preallocated :class:`BodyLimitRows` of this Nc, and
        the heading recovery's yaw-rate rows (omega is a control)."""
        p = period
        A, lo, hi = self._rows_for(p.nc, p.dt).build(
            p.base, p.prev, p.angles, p.turns[: p.nc], p.heading_error, p.wheel_prev)
        if p.yaw_band is None:
            return A, lo, hi
        nr = row_steps(p.nc)
        rows = self._yaw_rows.get(p.nc)
        if rows is None:
            e = np.zeros((1, self.m))
            e[0, 2] = 1.0
            rows = self._yaw_rows[p.nc] = np.kron(np.tri(nr, p.nc), e).astype(float)
        off = p.base[:nr, 2]
        return (np.vstack([A, rows]), np.concatenate([lo, p.yaw_band[0] - off]),
                np.concatenate([hi, p.yaw_band[1] - off]))

    def clip_increment(self, inc: FloatArray, bound: FloatArray) -> FloatArray:
        """Clip into the box, then the translation's change onto the acceleration circle
        (the QP's 16-gon is inside it)."""
        clipped = np.minimum(np.maximum(inc, -bound), bound)  # np.clip's wrapper costs µs
        a = math.hypot(float(clipped[0]), float(clipped[1]))
        if a > bound[0]:
            clipped[:2] *= bound[0] / a
        return clipped

    def stop(self, u_prev: FloatArray, bound: FloatArray, turn: float | None) -> FloatArray:
        """The last translation as seen in this period's increment frame (see
        :meth:`increment`), shrunk along its direction (the twist keeps its heading and
        the change stays within the bound), and the yaw rate braked."""
        u = turn_xy(u_prev, -(float(u_prev[2]) * self._dt if turn is None else turn))
        speed = float(np.hypot(u[0], u[1]))
        if speed > 0.0:
            u[:2] *= max(0.0, 1.0 - bound[0] / speed)
        u[2] -= np.clip(u[2], -bound[2], bound[2])
        return np.clip(u, self.lower, self.upper)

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
        """None: a body twist is always rigid."""
        return None

    def window(self, states: FloatArray, ur: FloatArray, ubar: FloatArray, dt: float,
               twists_r: FloatArray | None = None, heading_error: float = 0.0
               ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """The error model of one window linearised at ``ubar`` (see
        :meth:`ModuleModel.window`): f is linear in the twist, so B = T R(theta_r) and
        the affine term is zero; A's theta column is taken at ``ubar``.  No
        compatibility residual (shapes (Np, 0, 3) and (Np, 0))."""
        a, rot = twist_jacobians(states[:, 2], ubar)
        count = ubar.shape[0]
        return (a[:, :2, 2] * dt, dt * rot, np.zeros((count, 3)), np.zeros((count, 0, 3)),
                np.zeros((count, 0)))

    prebuilt = True
    """The cost does not depend on the operating point (f is linear in u): prebuild it."""

    def increment(self, u: FloatArray, u_prev: FloatArray, turn: float | None = None
                  ) -> FloatArray:
        """The change the increment bounds limit: the translation's change in the world
        frame, seen in the current frame of u, u - Rot(-turn) u_prev for (vx, vy) (the
        body's inertial acceleration times T), and omega's plain change.

        ``turn`` [rad] is how far the frame the controls are written in turned since
        u_prev: omega_prev T for body-frame twists (the default), the reference
        heading's change for twists in the reference frame (what the MPC uses, see
        :class:`~triswerve.control.mpc.LtvMpc`).  A robot that spins while it translates
        at a constant world velocity has a body velocity that rotates; bounding its
        body-frame change would call that motion an acceleration and make the reference
        infeasible.  The centripetal acceleration of a curve is a real acceleration and
        counts.
        """
        phi = float(u_prev[2]) * self._dt if turn is None else float(turn)
        return np.asarray(u, dtype=float) - turn_xy(u_prev, -phi)

    def set_period(self, dt: float) -> None:
        """The control period T [s] the rotation of :meth:`increment` uses."""
        self._dt = float(dt)

    _dt = DEFAULT_DT

    @staticmethod
    def rotations(turns: FloatArray) -> FloatArray:
        """Rot(-turn_j), which writes a vector of the previous frame in the current one,
        for frame turns (Nc,) [rad]: (Nc, 2, 2)."""
        c, s_ = np.cos(turns), np.sin(turns)
        rot = np.empty((np.shape(turns)[0], 2, 2))
        rot[:, 0, 0], rot[:, 0, 1] = c, s_
        rot[:, 1, 0], rot[:, 1, 1] = -s_, c
        return rot

    def increment_shift(self, prev: FloatArray, turns: FloatArray) -> FloatArray:
        """What the frame's rotation adds to the plain increment u(j) - u(j-1) for the
        previous controls ``prev`` (Nc, 3) and frame turns (Nc,) (see :meth:`increment`):
        (I - Rot_j) u(j-1) (compiled where numba is installed, :mod:`.kernels`)."""
        if self._shift_kernel is not None:
            return self._shift_kernel(prev, np.ascontiguousarray(turns, dtype=float))
        return self.increment_shift_numpy(prev, turns)

    def increment_shift_numpy(self, prev: FloatArray, turns: FloatArray) -> FloatArray:
        """:meth:`increment_shift` in numpy (without numba; the kernel's reference)."""
        c, s_ = np.cos(turns), np.sin(turns)
        x, y = prev[:, 0], prev[:, 1]
        out = np.zeros_like(prev)
        out[:, 0] = x - (c * x + s_ * y)
        out[:, 1] = y - (c * y - s_ * x)
        return out

    def rows(self, ubar: FloatArray, u_prev: FloatArray, angles: FloatArray, nc: int,
             dt: float, turns: FloatArray | None = None, heading_error: float = 0.0,
             wheel_prev: FloatArray | None = None) -> list[StepRows]:
        """The limits of u(0..Nc-1) as QP rows (see :mod:`triswerve.control.constraints`;
        :class:`~triswerve.control.constraints.BodyLimitRows` builds the same rows
        faster, and is what the MPC uses).

        Parameters
        ----------
        ubar : array (>= Nc, 3)
            The operating point (the shifted previous plan).
        u_prev : array (3,)
            The last applied control, in the frame of u.
        angles : array (N,)
            The last command's steering angles [rad].
        nc, dt
            Control horizon and period.
        turns : array (Nc,), optional
            How far the frame of u turns into each step [rad] (default omega(j-1) T of
            the operating point: body-frame twists).
        heading_error : float
            The controls' frame is the body frame turned by this angle [rad]: the body
            twist is Rot(-heading_error) u (0: u is the body twist).
        wheel_prev : array (3,), optional
            The last command as the wheels saw it, in the frame of u (default u_prev).
        """
        lim = self.params.limits
        n = self.params.n_modules
        normals, face = polygon_normals()
        pcoef = np.zeros((nc, normals.shape[0], 3))
        pcoef[:, :, :2] = normals
        vcap = lim.max_body_speed * face
        one = np.ones((nc, normals.shape[0]))
        rows = [StepRows("body_speed", pcoef, -vcap * one, vcap * one)]
        ycoef = np.zeros((nc, 1, 3))
        ycoef[:, 0, 2] = 1.0
        yone = np.ones((nc, 1))
        rows.append(StepRows("yaw_rate", ycoef, -lim.max_yaw_rate * yone,
                             lim.max_yaw_rate * yone))
        prev = np.vstack([u_prev[None], ubar[: nc - 1]])
        w_prev = u_prev if wheel_prev is None else wheel_prev
        if turns is None:
            turns = prev[:, 2] * dt
        d = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (N, 2)
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1)
        a_b = np.einsum("na,nab->nb", d, self._wmat)  # d_i·w_i(body twist)
        b_b = np.einsum("na,nab->nb", nrm, self._wmat)
        to_body = self.rotations(np.array([heading_error]))[0]  # body xy = to_body @ u xy
        a_b[:, :2], b_b[:, :2] = a_b[:, :2] @ to_body, b_b[:, :2] @ to_body
        a = np.broadcast_to(a_b, (nc, n, 3))
        b = np.broadcast_to(b_b, (nc, n, 3))
        steps = np.arange(1, nc + 1, dtype=float)[:, None]
        srt = lim.max_steer_rate * dt
        awt = lim.max_wheel_accel * dt
        vw = np.full((nc, n), lim.max_wheel_speed)
        vw[0] *= math.cos(srt)
        wprev = prev.copy()
        wprev[0] = w_prev
        v_prev = np.abs(np.einsum("jnb,jb->jn", a, wprev))
        steer = (v_prev + steps * awt) * np.sin(steps * srt)
        acc = np.full((nc, n), awt)
        rows += [StepRows("wheel_speed", a, -vw, vw),
                 StepRows("steer_rate", b, -steer, steer),
                 StepRows("wheel_accel", a, -acc, acc, increment=True, prev0=w_prev)]
        # The body's inertial acceleration, a 16-gon on v(j) - Rot_j v(j-1) (see
        # increment()).
        pr = np.zeros_like(pcoef)
        pr[:, :, :2] = np.einsum("ra,jab->jrb", normals, self.rotations(turns))
        acap = lim.max_body_accel * dt * face * one
        rows.append(StepRows("body_accel", pcoef, -acap, acap, prev_coef=pr))
        return rows

    def period_bounds(self, box_lo: FloatArray, box_hi: FloatArray, urw: FloatArray,
                      ur_prev: FloatArray, ue_prev: FloatArray, u_prev: FloatArray,
                      ubar: FloatArray, turns: FloatArray, heading_error: float,
                      angles: FloatArray, wheel_prev: FloatArray, nc: int, dt: float
                      ) -> tuple[FloatArray, FloatArray, FloatArray] | None:
        """The whole bounds of one period's QP (increment box, then :meth:`limit_rows`)
        in one compiled call, or None where numba is missing: the MPC then assembles
        them step by step (its generic path; tested equal).  Total increments in the
        reference's frame, no heading-recovery rows (the MPC's default period): the
        dozen numpy calls of the generic path were a third of the body model's step."""
        if self._bounds_kernel is None:
            return None
        fast = self._rows_for(nc, dt)
        lower, upper = self._bounds_kernel(
            fast._a, box_lo, box_hi, urw, ur_prev, ue_prev, u_prev, ubar,
            np.ascontiguousarray(turns[:nc], dtype=float), float(heading_error), angles,
            wheel_prev, fast._px, fast._py, fast._p2c, fast._caps, fast._sin1, fast._reach1)
        return lower, upper, fast._a

    def fast_rows(self, nc: int, dt: float) -> BodyLimitRows:
        """The preallocated builder of :meth:`rows` for one Nc."""
        return BodyLimitRows(np.asarray(self.params.module_positions, dtype=float),
                             self.params.limits, nc, dt)

    @cached_property
    def _wmat(self) -> FloatArray:
        """W (N, 2, 3): module velocity w_i = W_i @ twist (see ``module_rows_matrix``)."""
        return module_rows_matrix(np.asarray(self.params.module_positions, dtype=float))

    def limit_twist(self, u: FloatArray, u_prev: FloatArray) -> FloatArray:
        """The guard's last step: scale the translation radially onto the speed circle if
        the QP's answer left it (the 16-gon rows keep it inside; round-off or the softened
        QP may not)."""
        vmax = self.params.limits.max_body_speed
        ux, uy = float(u[0]), float(u[1])
        if ux * ux + uy * uy <= vmax * vmax:
            return u
        scale = vmax / math.hypot(ux, uy)
        u[0], u[1] = ux * scale, uy * scale
        return u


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
        pos = np.asarray(params.module_positions, dtype=float)
        self._px_pos, self._py_pos = pos[None, :, 0], pos[None, :, 1]
        self._x_flat, self._y_flat = pos[:, 0].copy(), pos[:, 1].copy()
        self._controls_kernel = jit.module_controls()

    heading_frame = False
    """Linearised about the reference heading (see ``LtvMpc._virtual``)."""

    def weights(self, config: TrackerConfig) -> ModelWeights:
        """``config.module``'s weights, per wheel speed and per steering angle."""
        w = config.module
        n = self.n
        return ModelWeights(np.asarray(w.q, dtype=float),
                            np.concatenate([np.full(n, w.r[0]), np.full(n, w.r[1])]),
                            np.concatenate([np.full(n, w.s[0]), np.full(n, w.s[1])]),
                            float(w.compatibility))

    def initial_control(self, twist: BodyTwist | None, modules: ModuleStates | None
                        ) -> FloatArray:
        """The start module states (default at rest, straight)."""
        if modules is None:
            return np.zeros(self.m)
        return np.concatenate([modules.speeds, modules.angles]).astype(float)

    def reset_commands(self, dt: float, angles: FloatArray | None,
                       speeds: FloatArray | None) -> None:
        """Nothing to start: the controls are the module set points."""

    def prepare(self, control_horizons: Collection[int], dt: float) -> None:
        """Nothing to build: the rows are assembled from the operating point each period."""

    def reference_window(self, ref: LinearisedReference, k: int, length: int,
                         ur_prev: FloatArray, u_prev: FloatArray, heading_error: float = 0.0
                         ) -> tuple[FloatArray, FloatArray]:
        """The wheel commands of the reference's motion as the robot can make it now,
        re-derived continuing from the wheels' present angles.

        The reference's translation is written in the robot's body frame, turned by
        -``heading_error``: a robot 90 degrees off the reference heading moves along the
        reference by driving its wheels 90 degrees from the reference's wheel angles, and
        a cost on the wheels' deviation from the reference's own angles fought that
        motion (the position error grew while the heading recovered).  Continuing from
        the present angles, a wheel that turned the other way round (delta + pi, driving
        backwards) or wound a full turn is not fought for describing the same motion
        differently either.
        """
        tw = ref.twists[max(k - 1, 0) : k + length]
        if k == 0:  # u_r(-1) := u_r(0), as at reset
            tw = np.vstack([tw[:1], tw])
        if heading_error != 0.0:
            tw = world_to_body(heading_error, tw)
        u = self.controls_for_twists(tw, u_prev[self.n :])
        return u[0], u[1:]

    def command(self, u: FloatArray) -> tuple[ControlCommand, dict[str, float]]:
        """The controls are the set points; the twist is their least-squares one."""
        n = self.n
        tw = self.twists(u)
        return ControlCommand(BodyTwist.from_array(tw),
                              ModuleStates(u[:n].copy(), u[n:].copy())), {}

    def limit_rows(self, period: PeriodRows) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`rows` in the QP's layout."""
        p = period
        rows = self.rows(p.ubar, p.u_prev, p.angles, row_steps(p.nc), p.dt, p.yaw_band)
        return assemble_stacked(rows, p.base, p.u_prev, p.nc)

    def clip_increment(self, inc: FloatArray, bound: FloatArray) -> FloatArray:
        """Each wheel speed's and steering angle's change into its bound."""
        return np.minimum(np.maximum(inc, -bound), bound)

    def stop(self, u_prev: FloatArray, bound: FloatArray, turn: float | None) -> FloatArray:
        """Wheel speeds braked within the bound, angles held."""
        n = self.n
        u = u_prev.copy()
        u[:n] -= np.clip(u[:n], -bound[:n], bound[:n])
        return np.clip(u, self.lower, self.upper)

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

    def controls_for_twists(self, twists: FloatArray, angles0: FloatArray,
                            rest_speed: float = 1e-6) -> FloatArray:
        """Module controls (L, 2N) realising body twists (L, 3), continuing from the
        steering angles ``angles0`` (N,): each step takes delta or delta + pi (speed
        negated), whichever is nearer the angle before it, and a wheel at rest holds it.

        Compiled (:func:`triswerve.control.kernels.module_controls`) where numba is
        installed: these numpy calls were a tenth of the module model's step."""
        if self._controls_kernel is not None:
            return self._controls_kernel(
                np.ascontiguousarray(twists, dtype=float),
                np.ascontiguousarray(angles0, dtype=float), self._x_flat, self._y_flat,
                float(rest_speed))
        return self.controls_for_twists_numpy(twists, angles0, rest_speed)

    def controls_for_twists_numpy(self, twists: FloatArray, angles0: FloatArray,
                                  rest_speed: float = 1e-6) -> FloatArray:
        """:meth:`controls_for_twists` in numpy (without numba; the kernel's reference)."""
        n = self.n
        vx, vy, om = twists[:, 0:1], twists[:, 1:2], twists[:, 2:3]
        wx = vx - om * self._py_pos
        wy = vy + om * self._px_pos
        speeds = np.hypot(wx, wy)
        raw = np.arctan2(wy, wx)
        moving = speeds > rest_speed
        seq = np.concatenate((np.asarray(angles0, dtype=float)[None], raw))
        # A wheel at rest keeps the angle before it: carry the last moving one forward.
        idx = np.maximum.accumulate(np.where(np.concatenate((np.ones((1, n), bool), moving)),
                                             np.arange(seq.shape[0])[:, None], 0), axis=0)
        seq = seq[idx, np.arange(n)]
        cont = unwrap_pi(seq)
        sign = np.where(np.cos(cont - raw) >= 0.0, 1.0, -1.0)
        return np.concatenate([sign * speeds, cont], axis=1)

    def module_jacobian_many(self, controls: FloatArray) -> FloatArray:
        """d(twist)/d(v, delta) of the forward kinematics at each sample, (K, 3, 2N)."""
        d = controls[:, self.n :]
        return self._twist_jacobian(controls[:, : self.n], np.cos(d), np.sin(d))

    def _twist_jacobian(self, v: FloatArray, c: FloatArray, s: FloatArray) -> FloatArray:
        """:meth:`module_jacobian_many` from speeds and the angles' cos, sin (K, N)."""
        c, s = c[:, None, :], s[:, None, :]
        px, py = self._px[None], self._py[None]
        return np.concatenate([px * c + py * s, (-px * s + py * c) * v[:, None, :]], axis=2)

    def _velocity_jacobian(self, v: FloatArray, c: FloatArray, s: FloatArray) -> FloatArray:
        """Jw (K, 2N, 2N) = d(stacked module velocities)/d(v, delta), from speeds and the
        angles' cos, sin (K, N)."""
        n = self.n
        jw = np.zeros((v.shape[0], 2 * n, 2 * n))
        i = np.arange(n)
        jw[:, 2 * i, i], jw[:, 2 * i + 1, i] = c, s
        jw[:, 2 * i, n + i], jw[:, 2 * i + 1, n + i] = -v * s, v * c
        return jw

    def jacobian_b(self, states: FloatArray, controls: FloatArray) -> FloatArray:
        """Continuous-time B = R(theta_r) · J(v_r, delta_r), shape (K, 3, 2N)."""
        rot = twist_jacobians(states[:, 2], np.zeros((states.shape[0], 3)))[1]
        return rot @ self.module_jacobian_many(controls)

    def twists(self, controls: FloatArray) -> FloatArray:
        """Least-squares body twists of module controls (..., 2N)."""
        v, d = controls[..., : self.n], controls[..., self.n :]
        return (v * np.cos(d)) @ self._px.T + (v * np.sin(d)) @ self._py.T

    def compat_weights(self, controls: FloatArray) -> FloatArray:
        """W_k = (C Jw_k)ᵀ (C Jw_k) with Jw_k = d(stacked module velocities)/d(v, delta)."""
        n = self.n
        d = controls[:, n:]
        mk = self._C[None] @ self._velocity_jacobian(controls[:, :n], np.cos(d), np.sin(d))
        return np.transpose(mk, (0, 2, 1)) @ mk

    prebuilt = False
    """The cost is linearised at the operating point each period: condensed online."""

    def set_period(self, dt: float) -> None:
        """The control period T [s] (the guard's acceleration bound)."""
        self._dt = float(dt)

    def increment(self, u: FloatArray, u_prev: FloatArray, turn: float | None = None
                  ) -> FloatArray:
        """The change the increment bounds limit: each wheel speed and steering angle."""
        return np.asarray(u, dtype=float) - u_prev

    def increment_shift(self, prev: FloatArray, turns: FloatArray) -> FloatArray:
        """Zero: the module controls' increments are plain differences."""
        return np.zeros_like(prev)

    def window(self, states: FloatArray, ur: FloatArray, ubar: FloatArray, dt: float,
               twists_r: FloatArray | None = None, heading_error: float = 0.0
               ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """The error model of one horizon window linearised at the operating point.

        With X_dot = R(theta) tw(u) expanded about the operating trajectory
        (theta_bar, u_bar) instead of (theta_r, u_r)::

            X_e(j+1) = X_e(j) + a_j theta_e(j) + B_j u_e(j) + c_j
            a_j = T R'(theta_bar_j) tw(u_bar_j),   B_j = T R(theta_bar_j) J(u_bar_j),
            c_j = T [R(theta_bar_j) (tw(u_bar_j) - J(u_bar_j)(u_bar_j - u_r,j))
                     - R(theta_r,j) tw_r,j] - a_j theta_bar_e(j)

        with theta_bar = theta_r + theta_bar_e, theta_bar_e(0) = ``heading_error`` (the
        measured one) advanced by T (omega(u_bar) - omega_r), and tw_r the reference's
        own twist (``twists_r``; u_r is the reference's motion in the robot's heading,
        :meth:`reference_window`).  SPEC §10: linearised at u_r the model's twist differs
        from the real one by metres per second once the wheels turn far from the
        reference's angles.  Linearised at theta_r instead of theta_bar, a heading error
        of 90 degrees turns the wheels' predicted world motion by about 57 degrees instead
        of 90 and stretches it 1.9 times (first order in the heading error); with the
        reference in the robot's heading that error no longer mattered much on the
        stress cases measured (cases 262 / 914 of seed 1 ended 6.1 / 0.2 mm off either
        way), but the expansion is only consistent at theta_bar.  The compatibility
        residual C w(u) is linearised at u_bar: M_j u_e(j) + r0_j.  ``twists_r``
        defaults to tw(u_r).

        Returns
        -------
        a_theta (Np, 2), b (Np, 3, m), affine (Np, 3), M (Np, 2N, m), r0 (Np, 2N)
        """
        n = self.n
        v, d = ubar[:, :n], ubar[:, n:]
        c, s_ = np.cos(d), np.sin(d)  # once for the Jacobians, the twist and the residual
        vc, vs = v * c, v * s_
        jac = self._twist_jacobian(v, c, s_)  # (Np, 3, m)
        tw_bar = vc @ self._px.T + vs @ self._py.T
        tw_r = self.twists(ur) if twists_r is None else twists_r
        th_r = states[:, 2]
        he = np.empty(th_r.shape[0])
        he[0] = heading_error
        np.cumsum(dt * (tw_bar[:-1, 2] - tw_r[:-1, 2]), out=he[1:])
        he[1:] += heading_error
        a, rot = twist_jacobians(th_r + he, tw_bar)
        b = dt * (rot @ jac)
        lin = tw_bar - (jac @ (ubar - ur)[:, :, None])[:, :, 0]
        a_theta = a[:, :2, 2] * dt
        c_r, s_r = np.cos(th_r), np.sin(th_r)
        affine = dt * (rot @ lin[:, :, None])[:, :, 0]
        affine[:, 0] -= dt * (c_r * tw_r[:, 0] - s_r * tw_r[:, 1])
        affine[:, 1] -= dt * (s_r * tw_r[:, 0] + c_r * tw_r[:, 1])
        affine[:, 2] -= dt * tw_r[:, 2]
        affine[:, :2] -= a_theta * he[:, None]
        mk = self._C[None] @ self._velocity_jacobian(v, c, s_)
        w = np.empty((ubar.shape[0], 2 * n))
        w[:, 0::2], w[:, 1::2] = vc, vs
        r0 = w @ self._C.T + (mk @ (ur - ubar)[:, :, None])[:, :, 0]
        self._last_window = (ubar, jac, tw_bar)
        return a_theta, b, affine, mk, r0

    def limit_twist(self, u: FloatArray, u_prev: FloatArray) -> FloatArray:
        """The guard's last step: if the wheels' exact twist breaks the body-speed or
        yaw-rate limit (the QP saw it linearised), scale every wheel speed by one factor
        (at fixed angles the twist is linear in the speeds), then keep each wheel's speed
        change within the acceleration bound."""
        lim = self.params.limits
        n = self.n
        tw = self.twists(u)
        sp, wz = math.hypot(float(tw[0]), float(tw[1])), abs(float(tw[2]))
        f = 1.0
        if sp > lim.max_body_speed:
            f = lim.max_body_speed / sp
        if wz > lim.max_yaw_rate:
            f = min(f, lim.max_yaw_rate / wz)
        if f < 1.0:
            u[:n] *= f
            dv = self.rate[:n] * self._dt
            np.clip(u[:n], u_prev[:n] - dv, u_prev[:n] + dv, out=u[:n])
        return self._limit_accel(u, u_prev)

    def _accel_ratio(self, u: FloatArray, tw_prev: FloatArray) -> float:
        """The exact twist's body and yaw acceleration from ``tw_prev``, as a share of the
        limits (the larger of the two; world frame, turned by the last yaw rate)."""
        lim = self.params.limits
        tw = self.twists(u)
        phi = float(tw_prev[2]) * self._dt
        c, s_ = math.cos(phi), math.sin(phi)
        ax = float(tw[0]) - (c * float(tw_prev[0]) + s_ * float(tw_prev[1]))
        ay = float(tw[1]) - (-s_ * float(tw_prev[0]) + c * float(tw_prev[1]))
        return max(math.hypot(ax, ay) / (lim.max_body_accel * self._dt),
                   abs(float(tw[2]) - float(tw_prev[2])) / (lim.max_yaw_accel * self._dt))

    def _limit_accel(self, u: FloatArray, u_prev: FloatArray) -> FloatArray:
        """The guard's acceleration step: the QP bounds the body and yaw acceleration of
        the twist linearised at the operating point; where the exact twist exceeds them,
        move back along the segment from the last command (or, in a turn where repeating
        it is itself too much, from the wheels that hold the world velocity) to the
        farthest point within the limits (bisection), then keep the wheels' rate
        limits."""
        tw_prev = self.twists(u_prev)
        if self._accel_ratio(u, tw_prev) <= 1.0:
            return u
        anchor = u_prev
        if self._accel_ratio(anchor, tw_prev) > 1.0:
            # Turning, the last command's repeat is itself an acceleration (its velocity
            # turns with the body): anchor on the wheels that hold the world velocity.
            phi = float(tw_prev[2]) * self._dt
            c, s_ = math.cos(phi), math.sin(phi)
            hold = np.array([c * tw_prev[0] + s_ * tw_prev[1],
                             -s_ * tw_prev[0] + c * tw_prev[1], tw_prev[2]])
            anchor = self.controls_for_twists(hold[None], u_prev[self.n :])[0]
            if self._accel_ratio(anchor, tw_prev) > 1.0:
                return u  # no better point: the run's checks will see it
        lo, hi = 0.0, 1.0
        for _ in range(10):
            mid = 0.5 * (lo + hi)
            if self._accel_ratio(anchor + mid * (u - anchor), tw_prev) <= 1.0:
                lo = mid
            else:
                hi = mid
        out = anchor + lo * (u - anchor)
        # Keep the wheels' own rate limits, which the anchor need not meet exactly.
        bound = self.rate * self._dt
        return np.clip(out, u_prev - bound, u_prev + bound)

    _dt = DEFAULT_DT

    def rows(self, ubar: FloatArray, u_prev: FloatArray, angles: FloatArray, nc: int,
             dt: float, yaw_band: tuple[FloatArray, FloatArray] | None = None
             ) -> list[StepRows]:
        """Wheel speeds (exact); the body speed polygon, yaw rate, body acceleration
        polygon (world frame) and yaw acceleration of the twist linearised at the
        operating point ``ubar`` (>= Nc, m) — at ``u_prev`` itself for step -1, where the
        linearisation is exact.  ``yaw_band`` (lower, upper), each (Nc,), adds rows that
        keep the yaw rate inside it (the MPC's heading recovery)."""
        lim = self.params.limits
        n, m = self.n, self.m
        wcoef = np.zeros((nc, n, m))
        wcoef[:, np.arange(n), np.arange(n)] = 1.0
        vw = lim.max_wheel_speed * np.ones((nc, n))
        ub = ubar[:nc]
        last = getattr(self, "_last_window", None)
        if last is not None and last[0] is ubar:  # this period's window: reuse its terms
            jac, tw = last[1][:nc], last[2][:nc]
        else:
            jac, tw = self.module_jacobian_many(ub), self.twists(ub)  # (Nc, 3, m), (Nc, 3)
        off = tw - (jac @ ub[:, :, None])[:, :, 0]  # tw ≈ off + J u
        normals, face = polygon_normals()
        pcoef = np.einsum("ra,jam->jrm", normals, jac[:, :2])
        poff = np.einsum("ra,ja->jr", normals, off[:, :2])
        vcap = lim.max_body_speed * face
        ycoef = jac[:, 2:3]
        yoff = off[:, 2:3]
        wr = lim.max_yaw_rate
        # Step j-1's twist terms (step -1: the last command, linearised at itself).
        up = u_prev[None]
        jac_p = np.concatenate([self.module_jacobian_many(up), jac[:-1]])
        tw_p = np.concatenate([self.twists(up), tw[:-1]])
        off_p = tw_p - (jac_p @ np.concatenate([up, ub[:-1]])[:, :, None])[:, :, 0]
        th = tw_p[:, 2] * dt  # the body turns by omega(j-1) T into step j
        c, s_ = np.cos(th), np.sin(th)
        rot = np.empty((nc, 2, 2))
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1] = c, s_, -s_, c
        prot = normals[None] @ rot  # (Nc, r, 2): P Rot_j
        acoef = pcoef
        aprev = prot @ jac_p[:, :2]
        aoff = poff - (prot @ off_p[:, :2, None])[:, :, 0]
        # The twist is linear in the controls only to first order (see ACCEL_ROW_MARGIN).
        acap = ACCEL_ROW_MARGIN * lim.max_body_accel * dt * face
        alpha = ACCEL_ROW_MARGIN * lim.max_yaw_accel * dt
        yacc_off = yoff - off_p[:, 2:3]
        return [StepRows("wheel_speed", wcoef, -vw, vw),
                StepRows("body_speed", pcoef, -vcap - poff, vcap - poff),
                StepRows("yaw_rate", ycoef, -wr - yoff, wr - yoff),
                StepRows("body_accel", acoef, -acap - aoff, acap - aoff, prev_coef=aprev),
                StepRows("yaw_accel", ycoef, -alpha - yacc_off, alpha - yacc_off,
                         prev_coef=jac_p[:, 2:3])] + ([] if yaw_band is None else [
                StepRows("heading_recovery", ycoef, yaw_band[0][:, None] - yoff,
                         yaw_band[1][:, None] - yoff)])


ACCEL_ROW_MARGIN = 1.0
"""Share of the body and yaw acceleration limits the module model's linearised rows use.
The full limits: a margin for the linearisation's second-order rest (up to 9 % measured)
cost recovery from large heading errors (0.85: a 1.5 rad start on the circle grew the
deviation by 0.80 m instead of 0.30); the guard takes the rest (``_limit_accel``)."""


MODELS = ("body", "module")
"""Names of the built-in control models."""


def make_model(name: str | ControlModel, params: RobotParams) -> ControlModel:
    """The control model called ``name`` (``"body"`` or ``"module"``), or ``name``
    itself when it is a :class:`ControlModel` object (your own)."""
    from triswerve.errors import ConfigError

    if not isinstance(name, str):
        if isinstance(name, ControlModel):
            return name
        raise ConfigError(f"model: expected a name or a ControlModel, got {name!r}")
    if name == "body":
        return BodyModel(params)
    if name == "module":
        return ModuleModel(params)
    raise ConfigError(f"model: expected one of {list(MODELS)}, got {name!r}")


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
        b=np.ascontiguousarray(b), compat=compat, length=len(traj), c=c, e=e, twists=twists,

    )
