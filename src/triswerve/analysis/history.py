"""What the metrics and figures read from a run: one protocol for every log type.

Three records of a run exist — a simulated run's every step
(:class:`~triswerve.sim.runlog.RunLog`), a recorded pose log put on a reference's clock
(:class:`~triswerve.analysis.evaluate.EvaluatedLog`) and the reproduction's trimmed
per-run trace (:class:`~triswerve.experiments.tasks.RunTrace`).  Each holds sample times
and the robot's true pose, and says which prediction horizon it used, if any: that is
:class:`PoseHistory`, and the consumers (:func:`~triswerve.analysis.metrics.metrics_from_log`,
:func:`~triswerve.analysis.plots.plot_tracking`) take it, plus the few extra fields they
read, named by the narrower protocols below.  A user's own log type plugs in by having
the same attributes; no base class is needed.

The members are read-only properties, so frozen dataclasses satisfy the protocols.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from triswerve.types import FloatArray, IntArray


@runtime_checkable
class PoseHistory(Protocol):
    """Sample times and true poses of a run, and the horizon its tracker used."""

    @property
    def t(self) -> FloatArray:
        """Sample times [s], increasing, shape (K,)."""
        ...

    @property
    def true_pose(self) -> FloatArray:
        """Ground-truth (or logged) pose [x, y, theta] in {W} [m, m, rad], shape (K, 3)."""
        ...

    @property
    def horizon(self) -> FloatArray | IntArray | None:
        """Prediction horizon Np per sample [steps], shape (K,); None where the source
        ran no MPC (a recorded pose log)."""
        ...


@runtime_checkable
class CurvatureHistory(PoseHistory, Protocol):
    """A :class:`PoseHistory` with the reference's curvature at each sample (the
    tracking figure plots it)."""

    @property
    def kappa_ref(self) -> FloatArray:
        """Reference curvature at each sample [1/m], shape (K,)."""
        ...


@runtime_checkable
class SolverHistory(PoseHistory, Protocol):
    """A :class:`PoseHistory` of a simulated run, with its controller's compute time and
    solver status per step (the metrics summarise them)."""

    @property
    def compute_us(self) -> FloatArray:
        """The tracker's own compute time per step [µs], shape (K,)."""
        ...

    @property
    def status(self) -> tuple[str, ...]:
        """Solver status per step (``optimal`` or the fallback applied)."""
        ...
