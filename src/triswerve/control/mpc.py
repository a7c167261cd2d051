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
       total controls (soft): U_min - ε <= u_r(k+j) + u_e(k-1) + Σ_{i<=j} Δu(i) <= U_max + ε,
                              j = 0..Nc-1,   ε >= 0

   The slack ε softens only the total-control (state-like) bounds, which a large
   error or an out-of-limit reference could make infeasible; the increment bounds stay
   hard: they are a box that always contains a point, so the QP is always feasible.
   Each period first solves the QP with the total-control bounds hard (no ε: a much
   cheaper QP for DAQP) and falls back to the softened one only when that is infeasible.
   Increment semantics:
   ``"total"`` (default): |u(k+j) - u(k+j-1)| <= rate·T, i.e. the box
   -rate·T - Δu_r(k+j) <= Δu_e(k+j) <= rate·T - Δu_r(k+j) (the robot's acceleration and
   steering-rate limits; Δu_r is the reference's own increment);
   ``"error"`` (paper): |Δu_e(k+j)| <= rate·T, which lets the feedforward jump freely.
4. Apply the first increment u(k) = u_r(k) + u_e(k-1) + Δu*(0), after a final guard
   that clips it into the bounds (never active in the normal case; it keeps the command
   inside the limits whatever the solver returned).  The body model's speed limit is a
   norm, |(vx, vy)| <= max_body_speed, which the QP's box on vx and vy over-approximates;
   the guard pulls a control in the box's corners back onto the circle (along its
   increment under total-increment bounds, so that bound still holds).  The module
   model bounds each wheel's speed, not the body speed.

Fallback on a solver failure (or a non-finite pose): the next increment of the last
optimal plan (``"fallback_shifted"``); when the plan is used up, a controlled stop that
decelerates within the increment bounds (``"fallback_stop"``).  Neither emits NaN or
leaves the limits.  The next period tries the QP again.
"""

from __future__ import annotations

import math
import time

import numpy as np

from triswerve.control.condensing import HorizonShape, predict, predict_window
from triswerve.control.config import TrackerConfig
from triswerve.control.horizon import FixedHorizon, HorizonPolicy
from triswerve.control.models import (
    LinearisedReference,
    ModuleModel,
    linearise,
    make_model,
)
from triswerve.control.prebuilt import PrebuiltCosts
from triswerve.control.qp import QpSolver, make_solver
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.modules import ModuleCommander
from triswerve.robot.params import RobotParams
from triswerve.types import BodyTwist, ControlCommand, FloatArray, ModuleStates, Pose, SolveInfo

_TWO_PI = 2.0 * math.pi
INF = 1e30
"""Bound magnitude meaning "no bound" (DAQP's and PIQP's own infinity)."""


class _QpShape:
    """Constants of the QP that depend only on (Np, Nc), the model, the config and T."""

    def __init__(self, np_: int, nc: int, m: int, q: FloatArray, r: FloatArray,
                 s: FloatArray, lower: FloatArray, upper: FloatArray, bound: FloatArray,
                 rho: float) -> None:
        self.cond = HorizonShape(np_, nc, m)
        self.np, self.nc, self.m = np_, nc, m
        self.nu = nu = m * nc
        self.nz = nu + 1
        self.q2 = np.tile(2.0 * np.asarray(q, dtype=float), np_)[:, None]
        self.rd2 = 2.0 * np.tile(r, nc)
        # The QP's last variable is σ = sqrt(rho)·ε: cost σ² instead of rho·ε², so H has
        # no 1e6 entry (PIQP then agrees with exact solvers to 1e-8 on ε as well).
        self.slack_scale = 1.0 / math.sqrt(rho)  # ε = slack_scale·σ; cost σ² + σ
        self.rho2 = 2.0
        self.diag = np.diag_indices(nu)
        finite = (lower > -INF) & (upper < INF)
        self.sel = np.tile(finite, nc)
        self.all_finite = bool(np.all(finite))
        lower_tri = np.kron(np.tril(np.ones((nc, nc))), np.eye(m))[self.sel]
        self.ntot = nt = lower_tri.shape[0]
        a = np.zeros((2 * nt, self.nz))
        a[:nt, :nu] = lower_tri
        a[:nt, nu] = -self.slack_scale  # u - ε <= U_max
        a[nt:, :nu] = lower_tri
        a[nt:, nu] = self.slack_scale  # u + ε >= U_min
        self.A = a
        # The same total-control bounds as hard two-sided rows, without the slack: DAQP
        # solves that form 4-5x faster (measured at Np = Nc = 15: 15 us against 72 us),
        # and it is feasible whenever the previous control is within the bounds.
        self.A_hard = np.ascontiguousarray(lower_tri)
        self.max_idx = np.maximum.outer(np.arange(nc), np.arange(nc))
        # Σ_{j<Np} u_e(j)ᵀ S u_e(j) with u_e(j) = u_e(-1) + Σ_{i<=min(j, Nc-1)} Δu(i): Δu(a)
        # and Δu(b) share the Np - max(a, b) steps from max(a, b) on.
        share = (np_ - self.max_idx).astype(float)
        # Constant Hessian part: 2R on the diagonal plus the S term.
        self.h_const = np.diag(self.rd2) + 2.0 * np.kron(share, np.diag(s))
        # Its gradient: g_a += 2 (Np - a) S u_e(-1), as one (nu, m) matrix.
        self.s_gmat = 2.0 * np.kron((np_ - np.arange(nc, dtype=float))[:, None], np.diag(s))
        self.has_s = bool(np.any(s > 0))
        self.u_lo = np.tile(lower, nc)[self.sel]
        self.u_hi = np.tile(upper, nc)[self.sel]
        # The ΔU box (before the total-increment shift).
        self.box_hi = np.tile(bound, nc)
        self.box_lo = -self.box_hi


class LtvMpc:
    """LTV-MPC tracker (fixed horizon by default; DMPC passes a curvature policy).

    Parameters
    ----------
    params : RobotParams
        The robot (limits become QP bounds).
    config : TrackerConfig
        Weights, semantics, linearisation, solver.
    policy : HorizonPolicy, optional
        (Np, Nc) per step; default ``FixedHorizon(config.prediction_horizon, Nc)``.
    model : str, optional
        ``"body"`` or ``"module"``; default ``config.model``.
    solver : QpSolver, optional
        QP backend; default the one named by ``config.solver``.

    Notes
    -----
    ``SolveInfo.extra`` of every step holds ``slack`` (ε, in control units),
    ``build_time_s`` (cost lookup, or condensing for the frozen linearisation, + QP
    assembly) and
    ``solve_time_s`` (the backend call) [s], ``qp_failed`` = 1.0 when the QP failed (the
    status then names the fallback) and, for the body model, ``desaturation`` (the factor
    the module commander scaled the twist by, 1.0 when the wheels were within limits).
    The body model's module setpoints come from
    :class:`triswerve.robot.modules.ModuleCommander` (flip, hold at rest, steering rate
    limit, desaturation); the controller's own state is the twist it chose.
    """

    def __init__(self, params: RobotParams, config: TrackerConfig | None = None, *,
                 policy: HorizonPolicy | None = None, model: str | None = None,
                 solver: QpSolver | None = None) -> None:
        self.params = params
        self.config = cfg = config or TrackerConfig()
        self.model = make_model(model or cfg.model, params)
        np_ = cfg.prediction_horizon
        self.policy = policy or FixedHorizon(np_, cfg.resolved_nc(np_))
        self.solver = solver if solver is not None else make_solver(cfg.solver)
        if isinstance(self.model, ModuleModel):
            w = cfg.module
            n = self.model.n
            self._q = np.asarray(w.q, dtype=float)
            self._r = np.concatenate([np.full(n, w.r[0]), np.full(n, w.r[1])])
            self._s = np.concatenate([np.full(n, w.s[0]), np.full(n, w.s[1])])
            self._wc = float(w.compatibility)
        else:
            self._q = np.asarray(cfg.body.q, dtype=float)
            self._r = np.asarray(cfg.body.r, dtype=float)
            self._s = np.asarray(cfg.body.s, dtype=float)
            self._wc = 0.0
        self._rho = float(cfg.slack_weight)
        self._frozen = cfg.linearisation == "frozen"
        self._is_module = isinstance(self.model, ModuleModel)
        self._total = cfg.increments == "total"
        self._lower = np.maximum(self.model.lower, -INF)
        self._upper = np.minimum(self.model.upper, INF)
        self._shapes: dict[tuple[int, int], _QpShape] = {}
        self._prebuilt: PrebuiltCosts | None = None
        self._ref: LinearisedReference | None = None
        self._commander: ModuleCommander | None = None
        self.dt = 0.01
        self._bound = self.model.rate * self.dt
        self._u_prev = np.zeros(self.model.m)
        self._ur_prev = np.zeros(self.model.m)
        self._plan: FloatArray | None = None
        self._plan_k = -1
        self.np_table = np.zeros(0, dtype=int)
        """Np used at each reference sample of the current run [steps]."""
        self.nc_table = np.zeros(0, dtype=int)
        """Nc used at each reference sample of the current run [steps]."""
        self._horizons: list[tuple[int, int]] = []
        self._states: list[list[float]] = []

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

    def increment_bounds(self) -> FloatArray:
        """Per-period bound on |u(k) - u(k-1)| (total) or |Δu_e| (error), shape (m,)."""
        return self._bound.copy()

    def shape(self, np_: int, nc: int) -> _QpShape:
        """The cached constants for (Np, Nc) (built on first use)."""
        key = (np_, nc)
        sh = self._shapes.get(key)
        if sh is None:
            sh = _QpShape(np_, nc, self.model.m, self._q, self._r, self._s, self._lower,
                          self._upper, self._bound, self._rho)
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
        self._bound = self.model.rate * self.dt
        self.np_table, self.nc_table = self.policy.tables(trajectory)
        angles = None if initial_modules is None else np.asarray(initial_modules.angles, float)
        self._ref = linearise(self.model, trajectory, self.policy.np_max + 1, angles)
        if isinstance(self.model, ModuleModel):
            if initial_modules is not None:
                u0 = np.concatenate([initial_modules.speeds, initial_modules.angles])
            else:
                u0 = np.zeros(self.model.m)
        else:
            u0 = np.zeros(3) if initial_twist is None else initial_twist.as_array()
            self._commander = ModuleCommander(self.params, dt=self.dt)
            self._commander.reset(angles)
        self._u_prev = np.asarray(u0, dtype=float).copy()
        # u_r(-1) := u_r(0): the reference is taken to have held its first value before
        # the start, so u_e(-1) = u(-1) - u_r(0) is the real control error at the start
        # (e.g. at rest while the reference already moves).
        self._ur_prev = self._ref.controls[0].copy()
        self._plan, self._plan_k = None, -1
        # Python-side copies for the per-step lookups (cheaper than numpy scalar access).
        self._horizons = list(zip(self.np_table.tolist(), self.nc_table.tolist(), strict=True))
        self._states = self._ref.states.tolist()
        self.solver.reset()
        for np_, nc in set(self._horizons):
            self.shape(np_, nc)  # build every shape this run needs up front
        self._prebuilt = None if self._frozen else PrebuiltCosts(
            self._ref, self._horizons[: self._ref.length], self.shape, self._wc)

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
        m = self.model.m
        ur = ref.controls
        ue_prev = self._u_prev - self._ur_prev
        xr, yr, thr = self._states[kk]
        ex, ey = pose.x - xr, pose.y - yr
        eth = math.remainder(pose.theta - thr, _TWO_PI) if math.isfinite(pose.theta) else math.nan
        status, iters, slack, solver_time, qp_status = "optimal", 0, 0.0, 0.0, "optimal"
        du0: FloatArray | None = None
        if math.isfinite(ex) and math.isfinite(ey) and math.isfinite(eth):
            xe0 = np.array((ex, ey, eth))
            if self._prebuilt is not None:
                H, gx, gu = self._prebuilt.at(kk)
                g = gx @ xe0 + gu @ ue_prev
            else:
                H, g = self._cost(kk, sh, xe0, ue_prev)
            lower, upper = self._bounds(kk, sh, ue_prev)
            t_build = time.perf_counter()
            # Hard total-control bounds first; only when they cannot all hold (a large
            # error, an out-of-limit reference) is the softened QP solved.
            nu = sh.nu
            res = self.solver.solve(H, g, sh.A_hard, lower, upper)
            # Interior-point backends may report an infeasible QP as out of iterations.
            if res.status in ("infeasible", "max_iterations"):
                res = self.solver.solve(*self._soft_qp(sh, H, g, lower, upper))
            solver_time = time.perf_counter() - t_build
            iters, qp_status = res.iterations, res.status
            if res.success and res.x is not None:
                plan = res.x[:nu].reshape(nc, m)
                slack = float(res.x[nu]) * sh.slack_scale if res.x.shape[0] > nu else 0.0
                self._plan, self._plan_k = plan, kk
                du0 = plan[0]
        else:
            t_build = time.perf_counter()
            qp_status = "bad_pose"
        if du0 is None:
            s = kk - self._plan_k
            if self._plan is not None and 1 <= s < self._plan.shape[0]:
                du0, status = self._plan[s], "fallback_shifted"
            else:
                status = "fallback_stop"
        t_end = time.perf_counter()
        u = self._stop() if du0 is None else self._guard(ur[kk] + ue_prev + du0, du0)
        self._u_prev, self._ur_prev = u, ur[kk].copy()
        cmd, extra = self._command(u)
        extra.update(slack=slack, build_time_s=t_build - t0, solve_time_s=solver_time)
        if qp_status != "optimal":
            extra["qp_failed"] = 1.0
        info = SolveInfo(status=status, horizon=np_, control_horizon=nc,
                         compute_time_s=t_end - t0, solver=self.solver.name,
                         iterations=iters, extra=extra)
        return cmd, info

    def _cost(self, kk: int, sh: _QpShape, xe0: FloatArray, ue_prev: FloatArray
              ) -> tuple[FloatArray, FloatArray]:
        """H and g of this period's QP, condensed now.

        The frozen linearisation's path.  Along the reference, :meth:`compute` looks the
        cost up in :class:`PrebuiltCosts` instead; this online build is the definition
        that lookup is tested against.
        """
        ref = self.reference
        nu, nc, m = sh.nu, sh.nc, sh.m
        if self._frozen:
            a = np.broadcast_to(ref.a_theta[kk], (sh.np, 2))
            b = np.broadcast_to(ref.b[kk], (sh.np, 3, m))
            aug = predict(a, b, xe0, ue_prev, sh.cond).augmented
        else:
            aug = predict_window(ref.e[kk : kk + sh.np], ref.c[kk + 1 : kk + 1 + sh.np],
                                 ref.c[kk], xe0, ue_prev, sh.cond)
        # One product of [Θ | Ψξ]ᵀ 2Q [Θ | Ψξ] gives 2ΘᵀQΘ and g = 2ΘᵀQΨξ together.
        full = aug.T @ (sh.q2 * aug)
        H = full[:nu, :nu] + sh.h_const  # a new, contiguous array
        g = full[:nu, nu].copy()
        if sh.has_s:
            g += sh.s_gmat @ ue_prev
        if self._wc > 0.0 and ref.compat is not None:
            w = ref.compat[kk : kk + sh.np] if not self._frozen else \
                np.broadcast_to(ref.compat[kk], (sh.np, m, m))
            wc = w[:nc].copy()
            wc[nc - 1] = w[nc - 1 :].sum(axis=0)  # Δu = 0 after Nc: the tail shares u_e
            sw = np.cumsum(wc[::-1], axis=0)[::-1]
            H += (2.0 * self._wc) * sw[sh.max_idx].transpose(0, 2, 1, 3).reshape(nu, nu)
            g += (2.0 * self._wc) * (sw @ ue_prev).reshape(-1)
        return H, g

    def _bounds(self, kk: int, sh: _QpShape, ue_prev: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
        """The bound vectors of this period's QP with hard total-control bounds (DAQP
        layout: the ΔU box, then the total-control rows of ``sh.A_hard``)."""
        ref = self.reference
        nu, nc, m = sh.nu, sh.nc, sh.m
        nt = sh.ntot
        lower = np.empty(nu + nt)
        upper = np.empty(nu + nt)
        if self._total:
            shift = ref.increments[kk : kk + nc].reshape(-1).copy()
            shift[:m] = ref.controls[kk] - self._ur_prev
            np.subtract(sh.box_lo, shift, out=lower[:nu])
            np.subtract(sh.box_hi, shift, out=upper[:nu])
        else:
            lower[:nu], upper[:nu] = sh.box_lo, sh.box_hi
        base = (ref.controls[kk : kk + nc] + ue_prev).reshape(-1)
        if not sh.all_finite:
            base = base[sh.sel]
        np.subtract(sh.u_lo, base, out=lower[nu:])
        np.subtract(sh.u_hi, base, out=upper[nu:])
        return lower, upper

    @staticmethod
    def _soft_qp(sh: _QpShape, H: FloatArray, g: FloatArray, lower: FloatArray,
                 upper: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                                             FloatArray]:
        """The softened QP over z = [ΔU; σ] from the hard one (rows of ``sh.A``: upper
        bounds u - ε <= U_max, then lower bounds u + ε >= U_min)."""
        nu, nt = sh.nu, sh.ntot
        hs = np.zeros((nu + 1, nu + 1))
        hs[:nu, :nu] = H
        hs[nu, nu] = sh.rho2
        # A linear term on σ makes σ = 0 a strictly complementary optimum: without it the
        # bound σ >= 0 is degenerate and interior-point solvers stop at σ ~ 1e-5.
        gs = np.append(g, 1.0)
        free = np.full(nt, INF)
        ls = np.concatenate([lower[:nu], [0.0], -free, lower[nu:]])
        us = np.concatenate([upper[:nu], [INF], upper[nu:], free])
        return hs, gs, sh.A, ls, us

    def _guard(self, u: FloatArray, du_e: FloatArray) -> FloatArray:
        """Clip into the increment box, then into the total bounds (see module doc).

        ``u`` is a fresh array and is clipped in place (np.clip's wrapper costs more
        than the two ufuncs it calls; this runs every period).
        """
        if self._total:
            prev = self._u_prev
            np.maximum(u, prev - self._bound, out=u)
            np.minimum(u, prev + self._bound, out=u)
        else:
            u = u - du_e + np.clip(du_e, -self._bound, self._bound)
        np.maximum(u, self.model.lower, out=u)
        np.minimum(u, self.model.upper, out=u)
        if not math.isfinite(float(u.sum())):  # a NaN or inf anywhere makes the sum one
            return self._stop()
        return u if self._is_module else self._limit_speed(u)

    def _limit_speed(self, u: FloatArray) -> FloatArray:
        """Keep the body model's speed |(vx, vy)| <= max_body_speed.

        The QP bounds vx and vy as a box, whose corners reach sqrt(2) times the limit.
        Under total-increment bounds an over-fast control is pulled back along its
        increment from the previous control, so the increment bound still holds (the
        segment from a point inside the circle to one outside crosses it once);
        otherwise, or if the previous control was itself too fast, the translation is
        scaled down radially.  The module model bounds wheel speeds (the paper's
        constraint) and is left as the QP returned it: there the twist is not linear
        along the increment, and a pull-back can stall the controller at top speed.
        """
        vmax = self.params.limits.max_body_speed
        ux, uy = float(u[0]), float(u[1])
        if ux * ux + uy * uy <= vmax * vmax:
            return u
        out = u.copy()
        px, py = float(self._u_prev[0]), float(self._u_prev[1])
        c = px * px + py * py - vmax * vmax
        # The previous control normally lies on or inside the circle; 1e-9 absorbs the
        # round-off of one that was itself put on the circle by this guard.
        if self._total and c <= 1e-9:
            dx, dy = ux - px, uy - py
            a, b = dx * dx + dy * dy, px * dx + py * dy
            t = min(max((-b + math.sqrt(max(b * b - a * c, 0.0))) / a, 0.0), 1.0)
            out[0], out[1] = px + t * dx, py + t * dy
        else:
            scale = vmax / math.hypot(ux, uy)
            out[0], out[1] = ux * scale, uy * scale
        return out

    def _stop(self) -> FloatArray:
        """One period of a controlled stop from the last control, within the bounds."""
        u = self._u_prev.copy()
        if isinstance(self.model, ModuleModel):
            n = self.model.n
            u[:n] -= np.clip(u[:n], -self._bound[:n], self._bound[:n])  # angles held
        else:
            # Shrink the translation along its direction so the twist keeps its heading.
            speed = float(np.hypot(u[0], u[1]))
            if speed > 0.0:
                u[:2] *= max(0.0, 1.0 - self._bound[0] / speed)
            u[2] -= np.clip(u[2], -self._bound[2], self._bound[2])
        return np.clip(u, self.model.lower, self.model.upper)

    def _command(self, u: FloatArray) -> tuple[ControlCommand, dict[str, float]]:
        if isinstance(self.model, ModuleModel):
            n = self.model.n
            tw = self.model.twists(u)
            modules = ModuleStates(u[:n].copy(), u[n:].copy())
            return ControlCommand(BodyTwist.from_array(tw), modules), {}
        if self._commander is None:
            raise RuntimeError("reset() must be called before compute()")
        cmd = self._commander.command(u)
        return cmd, {"desaturation": self._commander.last_scale}
