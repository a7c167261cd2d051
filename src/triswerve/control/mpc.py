"""Linear time-varying MPC on the error model around the reference (SPEC §4).

Each control period k:

1. X_e = X - X_r(k) (heading wrapped), u_e(k-1) = u(k-1) - u_r(k-1).
2. Condense the Δu-augmented model over Np steps with Nc free increments
   (:mod:`triswerve.control.condensing`); A_j, B_j come from a linearisation of the
   whole reference done once at :meth:`LtvMpc.reset`.  Along the reference the
   condensed cost of every sample is prebuilt there too
   (:class:`~triswerve.control.prebuilt.PrebuiltCosts`), so a step looks up H and two
   small matrices that turn the measured error into g; the ``"frozen"`` linearisation
   condenses each step.
3. Solve the QP over z = [ΔU; ε] (stored scaled, σ = sqrt(ρ)·ε, for conditioning)::

       min ½ zᵀ H z + gᵀ z,  H = 2 blkdiag(Θᵀ Q Θ + R (+ S, compatibility), ρ),
                             g = [2 Θᵀ Q Ψ ξ (+ S, compatibility); √ρ]
       increments (hard):   ΔU bounds, see below
       robot limits (soft): lo - ε <= C_j u(j) <= hi + ε,  j = 0..Nc-1,   ε >= 0

   The robot's limits are rows of the QP (:mod:`triswerve.control.constraints`), not
   clips after it, for the first ``ROW_STEPS`` (5) predicted steps: the body speed as an
   inscribed 16-gon, the yaw rate, the body's inertial acceleration (a 16-gon on the
   translation's change in the world frame), and every wheel's speed, acceleration and
   steering rate — for the body model linearised about each wheel's direction in the last
   command, for the module model the twist's limits linearised at the operating point.
   The slack ε softens only these rows, which a large error or an out-of-limit reference
   could make infeasible; the increment bounds stay hard (a box always contains a point).
   Each period first solves the QP with the rows hard (no ε: a much cheaper QP for DAQP)
   and falls back to the softened one only when that is infeasible.
   Increment semantics:
   ``"total"`` (default): |u(k+j) - u(k+j-1)| <= rate·T, i.e. the box
   -rate·T - Δu_r(k+j) <= Δu_e(k+j) <= rate·T - Δu_r(k+j) (the robot's acceleration and
   steering-rate limits; Δu_r is the reference's own increment).  For the body model the
   translation's change is taken in the world frame (:meth:`BodyModel.increment`), so a
   robot may spin while it translates at a constant world velocity;
   ``"error"`` (paper): |Δu_e(k+j)| <= rate·T, which lets the feedforward jump freely.
4. Apply the first increment u(k) = u_r(k) + u_e(k-1) + Δu*(0), after a final guard
   that clips it into the bounds and the module commands' limits.  It is a safety net:
   every period it changes the QP's command is counted (``SolveInfo.extra["guard"]``),
   and ``extra["active"]`` counts the limit rows active at the solution.

The body model (along the reference) writes its twists in the *reference's* frame: the
body twist sent is them turned by the heading error (tracked by a filter, see
``HEADING_GAIN``), so a large heading error does not rotate its prediction, and the
frame turns with the reference heading (the increments' rotation).  The module model is
linearised each period at its operating point, the previous period's plan shifted by
one step (SPEC §10: at u_r its predicted twist differs from the real one by metres per
second once the wheels turn away from the reference's angles), and its reference wheel
commands are re-derived each period from the reference twists, continuing from the
wheels' present angles (a wheel driving backwards or wound by a turn is not fought).
Its cost is therefore condensed each period; the body model's is prebuilt ahead of use,
one bounded task per period (:class:`~triswerve.control.prebuilt.PrebuiltCosts`).

Recovery: the QP is shown at most ``TrackerConfig.error_cap`` of position error, and a
heading error above ``HEADING_RECOVERY_RAD`` bounds the yaw-rate error by what can still
be braked (:meth:`LtvMpc._yaw_band`).

Fallback on a solver failure (or a non-finite pose): the next increment of the last
optimal plan (``"fallback_shifted"``); when the plan is used up, a controlled stop that
decelerates within the increment bounds (``"fallback_stop"``).  Neither emits NaN or
leaves the limits.  The next period tries the QP again.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from triswerve.control.condensing import predict, predict_window
from triswerve.control.config import TrackerConfig
from triswerve.control.constraints import row_steps
from triswerve.control.horizon import FixedHorizon, HorizonPolicy
from triswerve.control.model_base import ControlModel, PeriodRows
from triswerve.control.models import LinearisedReference, linearise, make_model
from triswerve.control.prebuilt import PrebuiltCosts
from triswerve.control.qp import QpSolver, make_solver
from triswerve.control.qp_shape import QpShape
from triswerve.geometry import turn_xy
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import BodyTwist, ControlCommand, FloatArray, ModuleStates, Pose, SolveInfo

_TWO_PI = 2.0 * math.pi
INF = 1e30
"""Bound magnitude meaning "no bound" (DAQP's and PIQP's own infinity)."""
GUARD_TOL = 1e-9
"""A guard that moves a control by less than this [control units] has not acted."""
HEADING_GAIN = 0.5
"""Share of the difference to the measured heading error that the body model's heading
error (the frame its twists are written in) takes each period: a first-order filter of
the measurement's noise, fast enough for a lagging plant's real heading (its yaw lags
the command by tens of milliseconds, tens of mrad in a curve)."""
HEADING_RECOVERY_RAD = 0.15
"""Heading error [rad] beyond which the body model bounds the yaw-rate error by what it
can still brake (see ``LtvMpc._yaw_band``)."""


@dataclass
class _Solution:
    """What one period's QP gave (``du0`` None: no usable solution)."""

    t_build: float
    """perf_counter() when the QP was built [s]."""
    solver_time: float = 0.0
    """Wall time of the solver calls [s]."""
    iterations: int = 0
    qp_status: str = "optimal"
    du0: FloatArray | None = None
    """The plan's first control increment."""
    slack: float = 0.0
    """The soft constraints' slack at the solution."""
    active: int = 0
    """Inequality rows active at the solution."""


class LtvMpc:
    """LTV-MPC tracker (fixed horizon by default; DMPC passes a curvature policy).

    Parameters
    ----------
    params : RobotParams
        The robot (limits become QP rows and bounds).
    config : TrackerConfig
        Weights, semantics, linearisation, solver.
    policy : HorizonPolicy, optional
        (Np, Nc) per step; default ``FixedHorizon(config.prediction_horizon, Nc)``.
    model : str or ControlModel, optional
        ``"body"``, ``"module"`` or your own :class:`~triswerve.control.model_base.ControlModel`;
        default ``config.model``.
    solver : QpSolver, optional
        QP backend; default the one named by ``config.solver``.

    Notes
    -----
    ``SolveInfo.extra`` of every step holds ``slack`` (ε, in control units),
    ``build_time_s`` (cost lookup or condensing + constraint rows) and ``solve_time_s``
    (the backend calls) [s], ``guard`` (1.0 when the final guard or the module commands
    changed the QP's command), ``active`` (limit rows active at the solution),
    ``qp_failed`` = 1.0 when the QP failed (the status then names the fallback) and, for
    the body model, ``desaturation`` (the factor the module commander scaled the twist
    by, 1.0 when the wheels were within limits).  The body model's module setpoints come
    from :class:`triswerve.robot.modules.ModuleCommander` (flip, hold at rest, steering
    rate and wheel acceleration limits, desaturation); the controller's own state is the
    twist it chose.
    """

    def __init__(self, params: RobotParams, config: TrackerConfig | None = None, *,
                 policy: HorizonPolicy | None = None, model: str | ControlModel | None = None,
                 solver: QpSolver | None = None) -> None:
        self.params = params
        self.config = cfg = config or TrackerConfig()
        self.model = make_model(model or cfg.model, params)
        # A model may offer its whole period's bounds in one call (optional; see
        # BodyModel.period_bounds): used for the default period when it answers.
        self._period_bounds = getattr(self.model, "period_bounds", None)
        np_ = cfg.prediction_horizon
        self.policy = policy or FixedHorizon(np_, cfg.resolved_nc(np_))
        self.solver = solver if solver is not None else make_solver(cfg.solver)
        weights = self.model.weights(cfg)
        self._q, self._r, self._s = weights.q, weights.r, weights.s
        self._wc = float(weights.compatibility)
        self._rho = float(cfg.slack_weight)
        self._frozen = cfg.linearisation == "frozen"
        self._online = self._frozen or not self.model.prebuilt
        self._total = cfg.increments == "total"
        self._shapes: dict[tuple[int, int], QpShape] = {}
        self._prebuilt: PrebuiltCosts | None = None
        self._ref: LinearisedReference | None = None
        self.dt = 0.01
        self._bound = self.model.rate * self.dt
        self._u_prev = np.zeros(self.model.m)
        self._ur_prev = np.zeros(self.model.m)
        self._plan: FloatArray | None = None
        """Controls u(0..Np-1) of the last optimal plan, (Np, m)."""
        self._plan_du: FloatArray | None = None
        self._plan_k = -1
        self.np_table = np.zeros(0, dtype=int)
        """Np used at each reference sample of the current run [steps]."""
        self.nc_table = np.zeros(0, dtype=int)
        """Nc used at each reference sample of the current run [steps]."""
        self._horizons: list[tuple[int, int]] = []
        self._states: list[list[float]] = []
        self.error_cap = float(cfg.error_cap)
        """Position error shown to the QP at most [m] (``TrackerConfig.error_cap``)."""
        self._virtual = self.model.heading_frame and not self._frozen
        """Body model along the reference: twists written in the reference's frame, turned
        by the tracked heading error into the body twist.  (For the module model the
        same idea — linearised about the reference heading plus that error, its reference
        turned to match — made a 90-degree start turn the wheels' reference while they
        stood: the robot rotated in place for half a second while the reference drove
        off, 0.57 m.)"""
        self._he = 0.0
        self._started = False
        self._eth = 0.0
        self._turns = np.zeros(1)
        self._thr_prev = 0.0
        self._u_body = np.zeros(self.model.m)
        self.guard_count = 0
        """Periods of the current run whose command the final guard changed."""

    # -- state ------------------------------------------------------------------
    @property
    def name(self) -> str:
        """Short controller label."""
        return "mpc"

    @property
    def last_control(self) -> FloatArray:
        """The control applied last period, in the model's coordinates (m,)."""
        return self._u_prev.copy()

    @property
    def reference(self) -> LinearisedReference:
        """The linearised reference of the current run."""
        if self._ref is None:
            raise RuntimeError("reset() must be called before the reference exists")
        return self._ref

    def applied_increment(self, u: FloatArray, u_prev: FloatArray) -> FloatArray:
        """The change from ``u_prev`` (the period before the last computed one) to ``u``
        (the last computed one), as the total increment bounds measure it
        (``model.increment``: for the body model in the world frame)."""
        return self.model.increment(np.asarray(u, dtype=float), np.asarray(u_prev, float),
                                    self._turn0())

    def increment_bounds(self) -> FloatArray:
        """Per-period bound on the control's change (total semantics, as
        ``model.increment(u, u_prev)`` measures it) or on |Δu_e| (error), shape (m,)."""
        return self._bound.copy()

    def shape(self, np_: int, nc: int) -> QpShape:
        """The cached constants for (Np, Nc) (built on first use)."""
        key = (np_, nc)
        sh = self._shapes.get(key)
        if sh is None:
            sh = QpShape(np_, nc, self.model.m, self._q, self._r, self._s, self._bound,
                         self._rho)
            self._shapes[key] = sh
        return sh

    def reset(self, trajectory: Trajectory, initial_pose: Pose, *,
              initial_twist: BodyTwist | None = None,
              initial_modules: ModuleStates | None = None) -> None:
        """Start tracking ``trajectory``.

        The robot is assumed at rest with its modules at angle 0 (as the plants start)
        unless ``initial_twist`` / ``initial_modules`` say otherwise.
        """
        if float(trajectory.dt) != self.dt:
            self._shapes.clear()  # increment bounds scale with T
        self.dt = float(trajectory.dt)
        self.model.set_period(self.dt)
        self._bound = self.model.rate * self.dt
        self.np_table, self.nc_table = self.policy.tables(trajectory)
        angles = None if initial_modules is None else np.asarray(initial_modules.angles, float)
        self._ref = linearise(self.model, trajectory, self.policy.np_max + 1, angles)
        n = self.params.n_modules
        self._angles = np.zeros(n) if angles is None else angles.copy()
        u0 = self.model.initial_control(initial_twist, initial_modules)
        self.model.reset_commands(self.dt, angles, None if initial_modules is None
                                  else np.asarray(initial_modules.speeds, dtype=float))
        self._u_prev = np.asarray(u0, dtype=float).copy()
        self._u_body = self._u_prev.copy()
        self._thr_prev = float(self._ref.states[0, 2])
        self._turns = np.zeros(self.policy.np_max + 1)
        # The reference heading's turn into each sample (into sample 0: none).
        self._ref_turns = np.diff(self._ref.states[:, 2], prepend=self._thr_prev)
        self._he = 0.0
        if self._virtual:
            self._he = math.remainder(initial_pose.theta - self._thr_prev, _TWO_PI) \
                if math.isfinite(initial_pose.theta) else 0.0
            self._u_prev = turn_xy(self._u_body, self._he)
        # u_r(-1) := u_r(0): the reference is taken to have held its first value before
        # the start, so u_e(-1) = u(-1) - u_r(0) is the real control error at the start
        # (e.g. at rest while the reference already moves).
        self._ur_prev = self._ref.controls[0].copy()
        self._plan, self._plan_du, self._plan_k = None, None, -1
        self._started = False
        self.guard_count = 0
        # Python-side copies for the per-step lookups (cheaper than numpy scalar access).
        self._horizons = list(zip(self.np_table.tolist(), self.nc_table.tolist(), strict=True))
        self._states = self._ref.states.tolist()
        self.solver.reset()
        for np_, nc in set(self._horizons):
            self.shape(np_, nc)  # build every shape this run needs up front
        self.model.prepare({nc for _, nc in self._horizons}, self.dt)
        self._prebuilt = None if self._online else PrebuiltCosts(
            self._ref, self._horizons[: self._ref.length], self.shape, self._wc,
            couple_heading=not self._virtual)

    # -- one control period -----------------------------------------------------
    def compute(self, k: int, pose: Pose) -> tuple[ControlCommand, SolveInfo]:
        """The command for period k from the measured ``pose``."""
        t0 = time.perf_counter()
        ref = self._ref
        if ref is None:
            raise RuntimeError("reset() must be called before compute()")
        kk = min(max(int(k), 0), ref.length - 1)
        np_, nc = self._horizons[kk]
        sh = self._shapes.get((np_, nc)) or self.shape(np_, nc)
        xr, yr, thr = self._states[kk]
        ex, ey = pose.x - xr, pose.y - yr
        eth = math.remainder(pose.theta - thr, _TWO_PI) if math.isfinite(pose.theta) else math.nan
        self._eth = eth if math.isfinite(eth) else 0.0
        if self._virtual:
            self._advance_heading_error(kk, sh, eth)
        ur_prev, urw = self._reference_window(kk, np_)
        ue_prev = self._u_prev - ur_prev
        if math.isfinite(ex) and math.isfinite(ey) and math.isfinite(eth):
            sol = self._solve(kk, sh, (ex, ey, eth), ue_prev, urw, ur_prev)
        else:
            sol = _Solution(t_build=time.perf_counter(), qp_status="bad_pose")
        du0, status = sol.du0, "optimal"
        if du0 is None:
            du0, status = self._fallback(kk)
        t_end = time.perf_counter()
        if du0 is None:
            u, guard = self._stop(), 0.0
        else:
            u_qp = urw[0] + ue_prev + du0
            u = self._guard(u_qp.copy(), du0)
            guard = 1.0 if np.max(np.abs(u - u_qp)) > GUARD_TOL else 0.0
        self._u_prev, self._ur_prev = u, ref.controls[kk].copy()
        self._thr_prev = float(ref.states[kk, 2])
        cmd, extra = self._command(u)
        if extra.pop("limited", 0.0):
            guard = 1.0
        self.guard_count += int(guard)
        extra.update(slack=sol.slack, build_time_s=sol.t_build - t0,
                     solve_time_s=sol.solver_time, guard=guard, active=float(sol.active))
        if sol.qp_status != "optimal":
            extra["qp_failed"] = 1.0
        info = SolveInfo(status=status, horizon=np_, control_horizon=nc,
                         compute_time_s=t_end - t0, solver=self.solver.name,
                         iterations=sol.iterations, extra=extra)
        return cmd, info

    def _advance_heading_error(self, kk: int, sh: QpShape, eth: float) -> None:
        """The heading error and the frame turns of the body model's controls this period.

        The body model's controls are twists written in the reference's frame: the body
        twist is them turned by the heading error (held over the horizon), and their
        frame turns with the reference heading, so a large heading error does not rotate
        the prediction.  The heading error is the last one advanced by the commanded yaw
        rate against the reference's turn, corrected toward the measurement by
        HEADING_GAIN of the difference: the measured error's noise (1 mrad) turned the
        body command by as much every period.
        """
        ref = self.reference
        self._turns = self._ref_turns[kk : kk + sh.nc].copy()
        self._turns[0] = float(ref.states[kk, 2]) - self._thr_prev
        if self._started:
            pred = self._he + float(self._u_body[2]) * self.dt - float(self._turns[0])
            corr = HEADING_GAIN * (eth - pred) if math.isfinite(eth) else 0.0
            self._he = pred + corr
            # The correction turns the command too: it is part of this period's turn
            # of the controls' frame against the commanded heading.
            self._turns[0] -= corr
        elif math.isfinite(eth):
            self._he = eth
        self._started = True

    def _solve(self, kk: int, sh: QpShape, error: tuple[float, float, float],
               ue_prev: FloatArray, urw: FloatArray, ur_prev: FloatArray) -> _Solution:
        """Build and solve this period's QP from the (finite) pose error; on success,
        keep its plan and return its first increment."""
        ex, ey, eth = error
        e_xy = math.hypot(ex, ey)
        if e_xy > self.error_cap:
            # A large position error is shown to the QP shortened to the cap (see
            # TrackerConfig.error_cap).
            f = self.error_cap / e_xy
            ex, ey = ex * f, ey * f
        xe0 = np.array((ex, ey, eth))
        np_ = sh.np
        ubar = self._operating_point(kk, np_, urw, ue_prev)
        if self._prebuilt is not None:
            H, gx, gu = self._prebuilt.at(kk)
            g = gx @ xe0 + gu @ ue_prev
        else:
            H, g = self._cost(kk, sh, xe0, ue_prev, ubar, urw)
        lower, upper, A = self._bounds(kk, sh, ue_prev, ubar, urw, ur_prev)
        t_build = time.perf_counter()
        nu = sh.nu
        res = self.solver.solve(H, g, A, lower, upper)
        # Interior-point backends may report an infeasible QP as out of iterations.
        if res.status in ("infeasible", "max_iterations"):
            res = self.solver.solve(*self._soft_qp(sh, H, g, A, lower, upper))
        sol = _Solution(t_build=t_build, solver_time=time.perf_counter() - t_build,
                        iterations=res.iterations, qp_status=res.status)
        if res.success and res.x is not None:
            dU = res.x[:nu]
            sol.slack = float(res.x[nu]) * sh.slack_scale if res.x.shape[0] > nu else 0.0
            plan = dU.reshape(sh.nc, self.model.m)
            self._store_plan(plan, ue_prev, urw, kk)
            sol.du0 = plan[0]
            ax = A @ dU
            tol = 1e-7 * (1.0 + np.abs(ax))
            sol.active = int(np.count_nonzero((ax <= lower[nu:] + tol)
                                              | (ax >= upper[nu:] - tol)))
        return sol

    def _fallback(self, kk: int) -> tuple[FloatArray | None, str]:
        """Without a solution: the last plan's next increment while it lasts, else
        None (stop)."""
        s = kk - self._plan_k
        if self._plan_du is not None and 1 <= s < self._plan_du.shape[0]:
            return self._plan_du[s], "fallback_shifted"
        return None, "fallback_stop"

    def _operating_point(self, kk: int, np_: int, urw: FloatArray, ue_prev: FloatArray
                         ) -> FloatArray:
        """u_bar(0..Np-1): the last plan's controls shifted to this period (its last
        control held after its end), or u_e(k-1) held when there is no plan."""
        plan = self._plan
        s = kk - self._plan_k
        if plan is None or s < 1 or s >= plan.shape[0]:
            return urw + ue_prev
        ub = plan[s : s + np_]
        if ub.shape[0] < np_:  # past the plan's end: its last control held
            ub = np.concatenate((ub, np.repeat(ub[-1:], np_ - ub.shape[0], axis=0)))
        return ub

    def _store_plan(self, plan: FloatArray, ue_prev: FloatArray, urw: FloatArray,
                    kk: int) -> None:
        """Keep the plan's increments and its controls over the whole horizon and one
        sample past it (its last control held), so that the next period's operating
        point is a plain slice."""
        np_, nc = urw.shape[0], plan.shape[0]
        out = np.empty((np_ + 1, plan.shape[1]))
        ue = out[:nc]
        np.cumsum(plan, axis=0, out=ue)
        ue += ue_prev
        out[nc:np_] = ue[nc - 1]
        out[:np_] += urw
        out[np_] = out[np_ - 1]
        self._plan, self._plan_du, self._plan_k = out, plan, kk

    # -- the reference in the controls' coordinates -----------------------------------
    def _reference_window(self, kk: int, length: int) -> tuple[FloatArray, FloatArray]:
        """u_r(k-1) and u_r(k .. k+length-1) as this period's QP sees them (the model's
        :meth:`~triswerve.control.model_base.ControlModel.reference_window`)."""
        return self.model.reference_window(self.reference, kk, length, self._ur_prev,
                                           self._u_prev, heading_error=self._eth)

    def _cost(self, kk: int, sh: QpShape, xe0: FloatArray, ue_prev: FloatArray,
              ubar: FloatArray | None = None, urw: FloatArray | None = None
              ) -> tuple[FloatArray, FloatArray]:
        """H and g of this period's QP, condensed now.

        The path of the frozen linearisation and of models linearised at the operating
        point ``ubar`` (``model.prebuilt`` False: the module model).  For the body model
        along the reference, :meth:`compute` looks the cost up in :class:`PrebuiltCosts`
        instead; this online build (``ubar=None``: at the reference) is the definition
        that lookup is tested against.
        """
        ref = self.reference
        nu, nc, m = sh.nu, sh.nc, sh.m
        compat_m: FloatArray | None = None
        r0: FloatArray | None = None
        if self._frozen:
            a = np.broadcast_to(ref.a_theta[kk], (sh.np, 2))
            b = np.broadcast_to(ref.b[kk], (sh.np, 3, m))
            aug = predict(a, b, xe0, ue_prev, sh.cond).augmented
        elif ubar is not None and not self.model.prebuilt:
            if urw is None:
                urw = self._reference_window(kk, sh.np)[1]
            a, b, aff, compat_m, r0 = self.model.window(
                ref.states[kk : kk + sh.np], urw, ubar, self.dt, ref.twists[kk : kk + sh.np],
                heading_error=float(xe0[2]))
            aug = predict(a, b, xe0, ue_prev, sh.cond).augmented
            aug[:, nu] += predict(a, aff[:, :, None], np.zeros(3), np.ones(1),
                                  sh.affine).free
        else:
            # In the reference frame the twists' world velocity does not turn with the
            # present heading error: only its change over the horizon couples into x, y.
            xc = xe0.copy()
            if self._virtual:
                xc[2] = 0.0
            aug = predict_window(ref.e[kk : kk + sh.np], ref.c[kk + 1 : kk + 1 + sh.np],
                                 ref.c[kk], xc, ue_prev, sh.cond)
            if self._virtual:
                aug[2::3, nu] += xe0[2]
        # One product of [Θ | Ψξ]ᵀ 2Q [Θ | Ψξ] gives 2ΘᵀQΘ and g = 2ΘᵀQΨξ together.
        full = aug.T @ (sh.q2 * aug)
        H = full[:nu, :nu] + sh.h_const  # a new, contiguous array
        g = full[:nu, nu].copy()
        if sh.has_s:
            g += sh.s_gmat @ ue_prev
        if self._wc > 0.0 and ref.compat is not None:
            if compat_m is not None and r0 is not None:
                w = np.transpose(compat_m, (0, 2, 1)) @ compat_m
                lin = np.einsum("jab,ja->jb", compat_m, r0)  # M_jᵀ r0_j
            else:
                w = ref.compat[kk : kk + sh.np] if not self._frozen else \
                    np.broadcast_to(ref.compat[kk], (sh.np, m, m))
                lin = None
            wc = w[:nc].copy()
            wc[nc - 1] = w[nc - 1 :].sum(axis=0)  # Δu = 0 after Nc: the tail shares u_e
            sw = np.cumsum(wc[::-1], axis=0)[::-1]
            H += (2.0 * self._wc) * sw[sh.max_idx].transpose(0, 2, 1, 3).reshape(nu, nu)
            g += (2.0 * self._wc) * (sw @ ue_prev).reshape(-1)
            if lin is not None:
                lc = lin[:nc].copy()
                lc[nc - 1] = lin[nc - 1 :].sum(axis=0)
                g += (2.0 * self._wc) * np.cumsum(lc[::-1], axis=0)[::-1].reshape(-1)
        return H, g

    def _bounds(self, kk: int, sh: QpShape, ue_prev: FloatArray, ubar: FloatArray,
                urw: FloatArray, ur_prev: FloatArray
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Bounds and rows of this period's QP with hard limit rows (DAQP layout: the ΔU
        box, then the rows of the returned matrix)."""
        nc = sh.nc
        recovering = abs(self._eth) > HEADING_RECOVERY_RAD
        fused = self._period_bounds
        if fused is not None and self._total and self._virtual and not recovering:
            # The model's one-call form of everything below (BodyModel with numba).
            out = fused(sh.box_lo, sh.box_hi, urw, ur_prev, ue_prev, self._u_prev, ubar,
                        self._turns, self._he, self._angles, self._wheel_prev(), nc, self.dt)
            if out is not None:
                return out
        base = urw[:nc] + ue_prev
        op_prev = np.concatenate((self._u_prev[None], ubar[: nc - 1]))
        turns = self._turns[:nc] if self._virtual else op_prev[:, 2] * self.dt
        if self._total:
            shift = urw[:nc] - np.concatenate((ur_prev[None], urw[: nc - 1]))
            prev = np.concatenate((self._u_prev[None], base[:-1]))
            shift += self.model.increment_shift(prev, turns)
            box_lo = sh.box_lo - shift.reshape(-1)
            box_hi = sh.box_hi - shift.reshape(-1)
        else:
            box_lo, box_hi = sh.box_lo, sh.box_hi
        band = None
        if recovering:
            nr = row_steps(nc)
            band = self._yaw_band(nr, self.reference.twists[kk : kk + nr, 2])
        A, lo, hi = self.model.limit_rows(PeriodRows(
            base=base, prev=op_prev, ubar=ubar, u_prev=self._u_prev, angles=self._angles,
            turns=turns, heading_error=self._he, wheel_prev=self._wheel_prev(), nc=nc,
            dt=self.dt, yaw_band=band))
        return np.concatenate([box_lo, lo]), np.concatenate([box_hi, hi]), A

    def _yaw_band(self, nc: int, omega_r: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The yaw rates (lower, upper) of steps 0..Nc-1 that keep a large heading error
        from overshooting.

        A horizon of a tenth of a second cannot see that a yaw rate of a few rad/s takes
        longer than that to brake within the yaw-acceleration limit, so from a heading
        error of 90 degrees the controller spun through the reference and on to 180.
        The band bounds the yaw-rate error by the rate it can still brake from before
        the error is gone, |omega - omega_r| <= sqrt(2 a |theta_e|) + a T (j + 1), with
        a the yaw acceleration the reference leaves free, (1 - f) max_yaw_accel (at
        least a fifth of it, for references at the full limit).
        """
        lim = self.params.limits
        acc = max(1.0 - lim.reference_fraction, 0.2) * lim.max_yaw_accel
        w = math.sqrt(2.0 * acc * abs(self._eth)) + acc * self.dt * np.arange(1, nc + 1)
        return omega_r - w, omega_r + w

    @staticmethod
    def _soft_qp(sh: QpShape, H: FloatArray, g: FloatArray, A: FloatArray,
                 lower: FloatArray, upper: FloatArray
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """The softened QP over z = [ΔU; σ] from the hard one: every limit row becomes
        ``row - ε <= hi`` and ``row + ε >= lo``."""
        nu, nt = sh.nu, A.shape[0]
        hs = np.zeros((nu + 1, nu + 1))
        hs[:nu, :nu] = H
        hs[nu, nu] = sh.rho2
        # A linear term on σ makes σ = 0 a strictly complementary optimum: without it the
        # bound σ >= 0 is degenerate and interior-point solvers stop at σ ~ 1e-5.
        gs = np.append(g, 1.0)
        a = np.zeros((2 * nt, nu + 1))
        a[:nt, :nu] = A
        a[:nt, nu] = -sh.slack_scale
        a[nt:, :nu] = A
        a[nt:, nu] = sh.slack_scale
        free = np.full(nt, INF)
        ls = np.concatenate([lower[:nu], [0.0], -free, lower[nu:]])
        us = np.concatenate([upper[:nu], [INF], upper[nu:], free])
        return hs, gs, a, ls, us

    def _guard(self, u: FloatArray, du_e: FloatArray) -> FloatArray:
        """Clip into the increment box, then into the total bounds, then the model's
        last step (``limit_twist``) and the total bounds again (see module doc).

        ``u`` is a fresh array and is clipped in place.
        """
        if self._total:
            inc = self.model.increment(u, self._u_prev, self._turn0())
            u += self.model.clip_increment(inc, self._bound) - inc
        else:
            u = u - du_e + np.clip(du_e, -self._bound, self._bound)
        np.maximum(u, self.model.lower, out=u)
        np.minimum(u, self.model.upper, out=u)
        if not math.isfinite(float(u.sum())):  # a NaN or inf anywhere makes the sum one
            return self._stop()
        u = self.model.limit_twist(u, self._u_prev)
        # The total bounds once more: limit_twist moves back toward the last command
        # (the module model's acceleration bisection), which may itself lie beyond them
        # (a run started above a limit); the actuator's bounds win over the acceleration.
        np.maximum(u, self.model.lower, out=u)
        np.minimum(u, self.model.upper, out=u)
        return u

    # -- the body model's frame -------------------------------------------------------
    def _turn0(self) -> float | None:
        """How far the controls' frame turned since the last period [rad]; None: by the
        last yaw rate (body-frame twists)."""
        return float(self._turns[0]) if self._virtual else None

    def _to_body(self, u: FloatArray) -> FloatArray:
        """The body twist of controls ``u`` (written in the reference frame when the
        heading-error frame is used)."""
        if not self._virtual or self._he == 0.0:
            return u
        return turn_xy(u, -self._he)

    def _wheel_prev(self) -> FloatArray:
        """The last body command written in this period's controls' frame."""
        if not self._virtual:
            return self._u_prev
        return turn_xy(self._u_body, self._he)

    def _stop(self) -> FloatArray:
        """One period of a controlled stop from the last control, within the bounds."""
        return self.model.stop(self._u_prev.copy(), self._bound, self._turn0())

    def _command(self, u: FloatArray) -> tuple[ControlCommand, dict[str, float]]:
        """The model's command of ``u`` (turned into the body frame first)."""
        u_body = self._to_body(u)
        self._u_body = u_body
        cmd, extra = self.model.command(u_body)
        self._angles = cmd.modules.angles
        return cmd, extra
