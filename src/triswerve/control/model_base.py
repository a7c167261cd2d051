"""The control-model role of the LTV-MPC: what a control vector u is, how the robot's
limits constrain it, and how it becomes a command (an extension point).

:class:`~triswerve.control.mpc.LtvMpc` owns the horizon, the cost and the QP; a
:class:`ControlModel` owns everything that depends on what u *is*: its linearisation
along a reference, its per-period increment (in which frame a change is measured), the
limit rows of the QP, the final guard's clip, a controlled stop, and the command sent to
the plant.  The built-in models are :class:`~triswerve.control.models.BodyModel`
(u = body twist) and :class:`~triswerve.control.models.ModuleModel` (u = wheel speeds and
steering angles); a user passes their own object as ``LtvMpc(..., model=obj)``.

A model may also offer ``period_bounds(...)`` (see
:meth:`~triswerve.control.models.BodyModel.period_bounds`): the whole period's bounds in
one call, which the MPC uses for its default period when the method exists and does not
return None.  It is an optimisation, not part of the protocol: without it the MPC
assembles the same bounds from :meth:`ControlModel.increment_shift` and
:meth:`ControlModel.limit_rows`.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from triswerve.types import BodyTwist, ControlCommand, FloatArray, ModuleStates

if TYPE_CHECKING:
    from triswerve.control.config import TrackerConfig
    from triswerve.control.models import LinearisedReference
    from triswerve.reference.trajectory import Trajectory


@dataclass(frozen=True)
class ModelWeights:
    """The MPC's weights in a model's coordinates."""

    q: FloatArray
    """State error weights [x, y, theta], (3,)."""
    r: FloatArray
    """Control-increment weights, (m,)."""
    s: FloatArray
    """Control-error weights, (m,)."""
    compatibility: float = 0.0
    """Weight of the rigid-body compatibility penalty (0: none)."""


@dataclass(frozen=True)
class PeriodRows:
    """What a model's limit rows of one period may depend on (see
    :meth:`ControlModel.limit_rows`)."""

    base: FloatArray
    """u(j) with ΔU = 0, j = 0..Nc-1, (Nc, m)."""
    prev: FloatArray
    """u(j-1) of the operating point, ``prev[0]`` the last applied control, (Nc, m)."""
    ubar: FloatArray
    """The operating point u_bar(0..Np-1) (the shifted previous plan), (Np, m)."""
    u_prev: FloatArray
    """The last applied control, in this period's frame of u, (m,)."""
    angles: FloatArray
    """Steering angles of the last command [rad], (N,)."""
    turns: FloatArray
    """How far the frame of u turns into each step [rad], (>= Nc,)."""
    heading_error: float
    """The frame of u is the body frame turned by this angle [rad]."""
    wheel_prev: FloatArray
    """The last command as the wheels saw it, in this period's frame of u, (m,)."""
    nc: int
    """Control horizon [steps]."""
    dt: float
    """Control period [s]."""
    yaw_band: tuple[FloatArray, FloatArray] | None = None
    """Yaw rates (lower, upper) of the first row steps that heading recovery allows
    (None: no recovery rows)."""


@runtime_checkable
class ControlModel(Protocol):
    """A control model of :class:`~triswerve.control.mpc.LtvMpc` (see the module doc).

    Every array is in the model's control coordinates, shape (m,) or (steps, m).
    """

    name: str
    m: int
    """Number of controls."""
    lower: FloatArray
    """Total lower bound of u (-inf where none), (m,)."""
    upper: FloatArray
    """Total upper bound of u, (m,)."""
    rate: FloatArray
    """Bound of the per-period change of u, per second (times T: the increment box)."""
    prebuilt: bool
    """True when the cost does not depend on the operating point (f linear in u along
    the reference): the MPC prebuilds it; False: :meth:`window` is linearised each
    period at the operating point."""
    heading_frame: bool
    """True when u may be written in the reference's frame (the MPC then turns it by
    the tracked heading error into the command; see ``LtvMpc``)."""

    def set_period(self, dt: float) -> None:
        """The control period T [s]."""
        ...

    def weights(self, config: TrackerConfig) -> ModelWeights:
        """The MPC weights of this model from the tracker's config."""
        ...

    def prepare(self, control_horizons: Collection[int], dt: float) -> None:
        """Build what the limit rows of these control horizons need, before the run (a
        period should not pay for a one-off construction)."""
        ...

    def reference_controls(self, traj: Trajectory,
                           initial_angles: FloatArray | None = None) -> FloatArray:
        """u_r along the reference, (K, m)."""
        ...

    def jacobian_b(self, states: FloatArray, controls: FloatArray) -> FloatArray:
        """Continuous-time B = d(X_dot)/du at each sample, (K, 3, m)."""
        ...

    def twists(self, controls: FloatArray) -> FloatArray:
        """Body twists [vx, vy, omega] realised by controls (..., m) -> (..., 3)."""
        ...

    def compat_weights(self, controls: FloatArray) -> FloatArray | None:
        """Quadratic form of a compatibility residual per sample, (K, m, m), or None."""
        ...

    def window(self, states: FloatArray, ur: FloatArray, ubar: FloatArray, dt: float,
               twists_r: FloatArray | None = None, heading_error: float = 0.0
               ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """The error model of one window linearised at ``ubar`` and at the heading the
        operating plan predicts from the measured ``heading_error`` [rad] (models with
        ``prebuilt = False``): a_theta (Np, 2), B (Np, 3, m), affine (Np, 3),
        compatibility M (Np, r, m) and residual r0 (Np, r)."""
        ...

    def initial_control(self, twist: BodyTwist | None, modules: ModuleStates | None
                        ) -> FloatArray:
        """u(-1) of a run that starts with this twist and these module states."""
        ...

    def reset_commands(self, dt: float, angles: FloatArray | None,
                       speeds: FloatArray | None) -> None:
        """Start the command side of a run (module states as given, default rest at 0)."""
        ...

    def reference_window(self, ref: LinearisedReference, k: int, length: int,
                         ur_prev: FloatArray, u_prev: FloatArray, heading_error: float = 0.0
                         ) -> tuple[FloatArray, FloatArray]:
        """u_r(k-1) and u_r(k .. k+length-1) as this period's QP sees them
        (``heading_error``: the measured one [rad], for models whose controls live in the
        body frame)."""
        ...

    def increment(self, u: FloatArray, u_prev: FloatArray, turn: float | None = None
                  ) -> FloatArray:
        """The change of u that the increment bounds limit (``turn``: how far the frame
        of u turned since ``u_prev`` [rad])."""
        ...

    def increment_shift(self, prev: FloatArray, turns: FloatArray) -> FloatArray:
        """What the frame's turn adds to the plain increment u(j) - u(j-1), (Nc, m)."""
        ...

    def limit_rows(self, period: PeriodRows) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The robot's limits as QP rows on ΔU: (A (rows, m Nc), lower, upper)."""
        ...

    def clip_increment(self, inc: FloatArray, bound: FloatArray) -> FloatArray:
        """The guard's clip of an increment into the bounds (a fresh array)."""
        ...

    def limit_twist(self, u: FloatArray, u_prev: FloatArray) -> FloatArray:
        """The guard's last step on the control (may change ``u`` in place)."""
        ...

    def stop(self, u_prev: FloatArray, bound: FloatArray, turn: float | None) -> FloatArray:
        """One period of a controlled stop from ``u_prev`` within ``bound``."""
        ...

    def command(self, u: FloatArray) -> tuple[ControlCommand, dict[str, float]]:
        """The plant command of controls ``u`` (in the body frame) and diagnostics;
        ``extra["limited"] = 1.0`` when the command side changed it."""
        ...
