"""Dense QP backends behind one small interface.

Every backend solves

    minimise    ½ xᵀ H x + gᵀ x
    subject to  lower[:nb]  <=   x[:nb]  <= upper[:nb]      (simple bounds)
                lower[nb:]  <=   A x     <= upper[nb:]      (general rows)

with ``nb = len(lower) - A.shape[0]`` (DAQP's own convention: the first entries of the
bound vectors are simple bounds on the first variables).  Infinite bounds are written
as ``±inf``.  A failure is a :class:`QpResult` status, never an exception.

Backends
--------
``daqp``  DAQP, dual active set (MIT), warm-started from the previous multipliers of a
          problem of the same shape; a failed warm solve is retried cold.
``piqp``  PIQP dense interior point (BSD), a backend of a different kind for
          cross-checks; not the default anywhere.  Tolerances 1e-12 (its preconditioner
          off), at most 500 iterations: measured against quadprog on the MPC's QPs with
          the limit rows, it converges on all of them and agrees to 4e-12 (body model)
          and 8e-5 relative (module model, whose compatibility penalty makes H
          ill-conditioned, cond ~1e7; DAQP too is 8e-5 from quadprog there, at an
          equal optimal value), and to 1.4e-5 on a softened QP with a large slack; at
          1e-14 it ran out of iterations on 70 % of the body model's QPs.  It is
          several times slower than DAQP.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from triswerve.errors import ConfigError
from triswerve.registry import register
from triswerve.types import FloatArray


@dataclass(frozen=True)
class QpResult:
    """The answer of one QP solve."""

    x: FloatArray | None
    """Primal solution, shape (n,); None unless ``status == "optimal"``."""
    status: str
    """``"optimal"``, ``"infeasible"``, ``"max_iterations"``, ``"numerical"`` or
    ``"failed"`` (anything else the backend reported)."""
    iterations: int = 0
    """Active-set changes (DAQP) or interior-point steps (PIQP)."""
    solve_time_s: float = 0.0
    """Wall time of the backend call [s]."""
    objective: float = math.nan
    """½ xᵀ H x + gᵀ x at the solution."""
    extra: dict[str, float] = field(default_factory=dict)
    """Backend-specific numbers (e.g. ``warm_start`` 1/0, ``exitflag``)."""

    @property
    def success(self) -> bool:
        """True when ``x`` is an optimal solution."""
        return self.status == "optimal"


class QpSolver(Protocol):
    """A dense QP backend (see the module docstring for the problem form)."""

    name: str
    """Short backend name (``"daqp"``, ``"piqp"``, ...)."""

    def solve(
        self, H: FloatArray, g: FloatArray, A: FloatArray, lower: FloatArray, upper: FloatArray
    ) -> QpResult:
        """Solve one QP; never raises for solver trouble."""
        ...

    def reset(self) -> None:
        """Forget warm-start information (a new trajectory starts)."""
        ...


_DAQP_STATUS = {-1: "infeasible", -2: "failed", -3: "failed", -4: "max_iterations",
                -5: "failed", -6: "numerical"}


class DaqpSolver:
    """DAQP, warm-started from the previous solve's active set.

    Measured here (condensed MPC QPs, 16–46 variables): re-using a ``daqp.Model``
    workspace (``update`` + ``solve``) costs more than a fresh ``daqp.solve`` beyond
    ~20 variables, because ``update`` refactors everything anyway.  So each solve is a
    fresh ``daqp.solve`` seeded with the previous solution's multipliers
    (``dual_start``) when the problem shape is unchanged; that skips most active-set
    iterations.  A failed warm solve is retried cold before it is reported.

    Parameters
    ----------
    warm_start : bool
        Seed each solve with the previous multipliers of the same shape (default True).
    """

    name = "daqp"

    def __init__(self, warm_start: bool = True) -> None:
        import daqp

        self._daqp = daqp
        self.warm_start = warm_start
        self._duals: dict[tuple[int, int], FloatArray] = {}

    def reset(self) -> None:
        self._duals.clear()

    def solve(
        self, H: FloatArray, g: FloatArray, A: FloatArray, lower: FloatArray, upper: FloatArray
    ) -> QpResult:
        # DAQP reads +-inf (and magnitudes >= 1e30) as "no bound": no conversion needed.
        # Its wrapper rejects non-contiguous views (e.g. a slice of a larger H).
        t0 = time.perf_counter()
        H, g, A = np.ascontiguousarray(H), np.ascontiguousarray(g), np.ascontiguousarray(A)
        key = (H.shape[0], upper.shape[0])
        lam = self._duals.get(key) if self.warm_start else None
        x: FloatArray | None = None
        flag, iters, fval, info = -2, 0, math.nan, None
        try:
            if lam is not None:
                x, fval, flag, info = self._daqp.solve(H, g, A, upper, lower, dual_start=lam)
            if flag < 0:
                x, fval, flag, info = self._daqp.solve(H, g, A, upper, lower)
                lam = None
        except (ValueError, TypeError, RuntimeError, MemoryError):
            flag = -2
        dt = time.perf_counter() - t0
        if info is not None:
            iters = int(info["iterations"])
        extra = {"exitflag": float(flag), "warm_start": 0.0 if lam is None else 1.0}
        # A NaN anywhere in x makes the objective NaN: one scalar check covers both.
        if flag < 0 or x is None or info is None or not math.isfinite(fval):
            self._duals.pop(key, None)
            return QpResult(None, _DAQP_STATUS.get(int(flag), "failed"), iters, dt, extra=extra)
        if self.warm_start:
            self._duals[key] = info["lam"]
        return QpResult(x, "optimal", iters, dt, float(fval), extra)


class PiqpSolver:
    """PIQP's dense interior-point solver (no warm start across shapes)."""

    name = "piqp"

    def __init__(self, eps: float = 1e-12, max_iter: int = 500) -> None:
        import piqp

        self._piqp = piqp
        self.eps = eps
        self.max_iter = max_iter

    def reset(self) -> None:
        """Nothing to forget: every solve sets the problem up afresh."""

    def solve(
        self, H: FloatArray, g: FloatArray, A: FloatArray, lower: FloatArray, upper: FloatArray
    ) -> QpResult:
        piqp = self._piqp
        t0 = time.perf_counter()
        n, nrow = H.shape[0], A.shape[0]
        nb = lower.shape[0] - nrow
        xl = np.full(n, -np.inf)
        xu = np.full(n, np.inf)
        xl[:nb], xu[:nb] = lower[:nb], upper[:nb]
        try:
            s = piqp.DenseSolver()
            s.settings.eps_abs = self.eps
            s.settings.eps_rel = self.eps
            s.settings.eps_duality_gap_abs = self.eps
            s.settings.eps_duality_gap_rel = self.eps
            s.settings.max_iter = self.max_iter
            # Measured on the module model's QPs (cond(H) ~ 1e7): Ruiz preconditioning
            # cost accuracy (1.7e-8 vs 5e-9 against quadprog at eps 1e-14, before the
            # limit rows existed).
            s.settings.preconditioner_iter = 0
            s.setup(np.asfortranarray(H), g, None, None, np.asfortranarray(A),
                    lower[nb:], upper[nb:], xl, xu)
            status = s.solve()
        except (ValueError, TypeError, RuntimeError, MemoryError):
            return QpResult(None, "failed", 0, time.perf_counter() - t0)
        dt = time.perf_counter() - t0
        iters = int(s.result.info.iter)
        if status != piqp.PIQP_SOLVED:
            named = {piqp.PIQP_PRIMAL_INFEASIBLE: "infeasible",
                     piqp.PIQP_MAX_ITER_REACHED: "max_iterations",
                     piqp.PIQP_NUMERICS: "numerical"}
            return QpResult(None, named.get(status, "failed"), iters, dt)
        x = np.array(s.result.x, dtype=float)
        if not np.all(np.isfinite(x)):
            return QpResult(None, "numerical", iters, dt)
        return QpResult(x, "optimal", iters, dt, float(0.5 * x @ H @ x + g @ x))


class FailingSolver:
    """A wrapper that reports a failure on chosen calls: fault injection for tests and
    for checking a controller's fallback.

    Parameters
    ----------
    inner : QpSolver
        The backend that answers the calls that do not fail.
    fail_on : set of int
        0-based indices of the ``solve`` calls (counted since construction or
        :meth:`reset`) that return ``status="failed"`` without calling ``inner``.
    """

    def __init__(self, inner: QpSolver, fail_on: set[int] | frozenset[int]) -> None:
        self.inner = inner
        self.fail_on = frozenset(fail_on)
        self.name = f"failing({inner.name})"
        self.calls = 0

    def reset(self) -> None:
        self.calls = 0
        self.inner.reset()

    def solve(
        self, H: FloatArray, g: FloatArray, A: FloatArray, lower: FloatArray, upper: FloatArray
    ) -> QpResult:
        i = self.calls
        self.calls += 1
        if i in self.fail_on:
            return QpResult(None, "failed", 0, 0.0, extra={"injected": 1.0})
        return self.inner.solve(H, g, A, lower, upper)


SolverFactory = Callable[[], QpSolver]
"""Builds a fresh backend (a solver class with a no-argument constructor is one)."""

SOLVERS: dict[str, SolverFactory] = {"daqp": DaqpSolver, "piqp": PiqpSolver}
"""Backend name -> factory: the names ``tracker.solver`` and :func:`make_solver` take.
Add to it with :func:`register_solver`."""


def register_solver(name: str, factory: SolverFactory, *, replace: bool = False) -> None:
    """Make ``name`` build QP backends with ``factory``.

    Raises
    ------
    ConfigError
        ``name`` is empty, or already registered and ``replace`` is False.
    """
    register(SOLVERS, "solver", name, factory, replace=replace)


def solver_names() -> tuple[str, ...]:
    """The registered backend names, in registration order."""
    return tuple(SOLVERS)


def make_solver(solver: str | QpSolver) -> QpSolver:
    """A fresh backend by registered name (``"daqp"``, the default, ``"piqp"`` or one of
    your own), or your backend passed through.

    Raises
    ------
    ConfigError
        An unknown name.
    """
    if not isinstance(solver, str):
        return solver
    factory = SOLVERS.get(solver)
    if factory is None:
        raise ConfigError(f"solver: expected one of {list(SOLVERS)}, got {solver!r}")
    return factory()
