"""Build a tracker by name (what the ``track`` command and the experiments call)."""

from __future__ import annotations

from triswerve.control.base import Tracker
from triswerve.control.config import TrackerConfig
from triswerve.control.dmpc import Dmpc
from triswerve.control.horizon import FixedHorizon, HorizonPolicy, checked
from triswerve.control.model_base import ControlModel
from triswerve.control.mpc import LtvMpc
from triswerve.control.qp import QpSolver, make_solver
from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams

CONTROLLERS = ("mpc", "dmpc")


def make_tracker(params: RobotParams, config: TrackerConfig | None = None,
                 controller: str = "dmpc", *, horizon: int | None = None,
                 model: str | ControlModel | None = None,
                 solver: QpSolver | str | None = None,
                 policy: HorizonPolicy | None = None) -> Tracker:
    """A configured tracker.

    Parameters
    ----------
    params : RobotParams
        The robot.
    config : TrackerConfig, optional
        Tracker settings (default: all defaults).
    controller : {"mpc", "dmpc"}
        Fixed-horizon LTV-MPC or dynamic-horizon DMPC.
    horizon : int, optional
        Np of the fixed-horizon MPC (overrides ``config.prediction_horizon``; Nc is
        ``config.control_horizon`` capped at Np).  Not allowed with ``"dmpc"``.
    model : {"body", "module"} or ControlModel, optional
        Overrides ``config.model``; your own model object is used as it is.
    solver : QpSolver or str, optional
        A backend instance (e.g. a fault-injecting wrapper) or a name; overrides
        ``config.solver``.
    policy : HorizonPolicy, optional
        Your own horizon policy (e.g. :class:`~triswerve.control.horizon.PreviewHorizon`)
        in place of the controller's (the curvature law of ``"dmpc"``, the fixed horizon
        of ``"mpc"``); not allowed together with ``horizon``.
    """
    cfg = config or TrackerConfig()
    qp = make_solver(solver) if isinstance(solver, str) else solver
    if policy is not None and not isinstance(policy, HorizonPolicy):
        raise ConfigError(f"policy: expected a HorizonPolicy (np_max and tables()), got "
                          f"{type(policy).__name__}")
    if policy is not None and horizon is not None:
        raise ConfigError("horizon: give a fixed horizon or a policy, not both")
    if policy is not None:
        policy = checked(policy)  # a user's tables are checked at every reset
    if controller == "dmpc":
        if horizon is not None:
            raise ConfigError("horizon: a fixed horizon applies to 'mpc' only, not 'dmpc'")
        return Dmpc(params, cfg, model=model, solver=qp, policy=policy)
    if controller == "mpc":
        np_ = cfg.prediction_horizon if horizon is None else horizon
        if not isinstance(np_, int) or isinstance(np_, bool) or np_ < 1:
            raise ConfigError(f"horizon: expected an integer >= 1, got {np_!r}")
        if policy is None:
            policy = FixedHorizon(np_, cfg.resolved_nc(np_))
        return LtvMpc(params, cfg, policy=policy, model=model, solver=qp)
    raise ConfigError(f"controller: expected one of {list(CONTROLLERS)}, got {controller!r}")
