"""Dynamic-horizon MPC (DMPC, SPEC §5): the LTV-MPC with Np chosen from the curvature of
the reference ahead.

Per period k the horizon is Np = law(max |kappa| over samples k .. k + lookahead - 1)
(:class:`triswerve.control.horizon.CurvatureHorizon`), tabulated once at reset.  A horizon
change costs nothing extra: the QP constants of every (Np, Nc) are cached and the
controller state (last control, reference control, shifted plan) does not depend on
the horizon; with a fixed Nc the QP keeps its shape, so the solver's warm start carries
over, and with Nc = Np each shape keeps its own.  Under total-increment bounds the applied
command can never jump by more than the bound at a horizon change (the bound is a hard
constraint of every QP).
"""

from __future__ import annotations

from triswerve.control.config import DmpcConfig, TrackerConfig
from triswerve.control.horizon import CurvatureHorizon, HorizonLaw, HorizonPolicy, checked
from triswerve.control.model_base import ControlModel
from triswerve.control.mpc import LtvMpc
from triswerve.control.qp import QpSolver
from triswerve.robot.params import RobotParams


def horizon_law(cfg: DmpcConfig) -> HorizonLaw:
    """The law of a ``[tracker.dmpc]`` table."""
    return HorizonLaw(b0=cfg.b0, b1=cfg.b1, np_min=cfg.np_min, np_max=cfg.np_max,
                      kappa_max=cfg.kappa_max)


class Dmpc(LtvMpc):
    """LTV-MPC whose horizon follows the reference curvature (see module docstring), or
    the reference as your ``policy`` reads it (any
    :class:`~triswerve.control.horizon.HorizonPolicy`)."""

    def __init__(self, params: RobotParams, config: TrackerConfig | None = None, *,
                 model: str | ControlModel | None = None,
                 solver: QpSolver | None = None, policy: HorizonPolicy | None = None
                 ) -> None:
        cfg = config or TrackerConfig()
        d = cfg.dmpc
        if policy is None:
            policy = CurvatureHorizon(horizon_law(d), d.lookahead_steps, d.control_horizon)
        else:
            policy = checked(policy)
        super().__init__(params, cfg, policy=policy, model=model, solver=solver)

    @property
    def name(self) -> str:
        return "dmpc"
