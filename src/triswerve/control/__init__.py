"""Trackers: LTV-MPC, dynamic-horizon MPC, QP backends and the horizon law.

Public API::

    make_tracker(params, config, "mpc" | "dmpc", horizon=..., model=..., solver=...,
                 policy=...)
    TrackerConfig.from_dict(table)          # the [tracker] table of a run TOML
    LtvMpc, Dmpc                            # the trackers (control.base.Tracker)
    BodyModel, ModuleModel                  # control models (control.model_base.ControlModel)
    DaqpSolver, PiqpSolver, FailingSolver   # QP backends (control.qp.QpSolver)
    HorizonPolicy, FixedHorizon, CurvatureHorizon, PreviewHorizon  # horizon policies
    HorizonLaw, fit_gradient_descent, fit_least_squares, load_samples
"""

from triswerve.control.config import BodyWeights, DmpcConfig, ModuleWeights, TrackerConfig
from triswerve.control.dmpc import Dmpc
from triswerve.control.factory import make_tracker
from triswerve.control.horizon import (
    CheckedPolicy,
    CurvatureHorizon,
    FixedHorizon,
    HorizonLaw,
    HorizonPolicy,
    PreviewHorizon,
    preview_demand,
    preview_law,
)
from triswerve.control.horizon_fit import (
    FitResult,
    fit_gradient_descent,
    fit_least_squares,
    load_samples,
)
from triswerve.control.model_base import ControlModel, ModelWeights, PeriodRows
from triswerve.control.models import BodyModel, ModuleModel
from triswerve.control.mpc import LtvMpc
from triswerve.control.qp import DaqpSolver, FailingSolver, PiqpSolver, QpResult, QpSolver

__all__ = [
    "BodyModel",
    "BodyWeights",
    "CheckedPolicy",
    "ControlModel",
    "CurvatureHorizon",
    "DaqpSolver",
    "Dmpc",
    "DmpcConfig",
    "FailingSolver",
    "FitResult",
    "FixedHorizon",
    "HorizonLaw",
    "HorizonPolicy",
    "LtvMpc",
    "ModelWeights",
    "ModuleModel",
    "ModuleWeights",
    "PeriodRows",
    "PiqpSolver",
    "PreviewHorizon",
    "QpResult",
    "QpSolver",
    "TrackerConfig",
    "fit_gradient_descent",
    "fit_least_squares",
    "load_samples",
    "make_tracker",
    "preview_demand",
    "preview_law",
]
