"""The control model as an extension point: a user's object plugs into the MPC, and the
built-in models satisfy the protocol."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import builtin, run_loop

from triswerve.control.config import TrackerConfig
from triswerve.control.model_base import ControlModel, ModelWeights, PeriodRows
from triswerve.control.models import BodyModel, ModuleModel, linearise, make_model
from triswerve.control.mpc import LtvMpc
from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.types import Pose

PAPER = RobotParams.paper()


class BoxOnlyBody:
    """A user's model: body twists with only the speed and yaw-rate box as QP rows (no
    wheel rows), linearised online at the operating point, in the body frame.  Written
    without subclassing: it delegates the maths it does not change to a BodyModel."""

    name = "box-body"
    prebuilt = False
    heading_frame = False

    def __init__(self, params: RobotParams) -> None:
        self._inner = BodyModel(params)
        self.m, self.lower, self.upper = 3, self._inner.lower, self._inner.upper
        self.rate = self._inner.rate
        self.rows_built = 0

    def __getattr__(self, name: str):  # everything not overridden: the body model's
        return getattr(self._inner, name)

    def weights(self, config: TrackerConfig) -> ModelWeights:
        return self._inner.weights(config)

    def limit_rows(self, period: PeriodRows):
        self.rows_built += 1
        nc = period.nc
        lo = np.tile(self.lower, nc) - period.base.reshape(-1)
        hi = np.tile(self.upper, nc) - period.base.reshape(-1)
        # Rows on ΔU: u(j) = base(j) + Σ_{i<=j} Δu(i).
        a = np.kron(np.tri(nc), np.eye(3))
        return a, lo, hi


def test_builtin_models_satisfy_the_protocol() -> None:
    for model in (BodyModel(PAPER), ModuleModel(PAPER)):
        assert isinstance(model, ControlModel)
        assert make_model(model, PAPER) is model


def test_make_model_rejects_what_is_not_a_model() -> None:
    with pytest.raises(ConfigError, match=r"^model: expected a name"):
        make_model(object(), PAPER)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^model: expected one of"):
        make_model("wheels", PAPER)


def test_a_users_model_plugs_into_the_mpc_and_tracks() -> None:
    model = BoxOnlyBody(PAPER)
    assert isinstance(model, ControlModel)
    mpc = LtvMpc(PAPER, TrackerConfig(), model=model)
    traj = builtin("circle", speed=1.0)
    poses, twists, infos = run_loop(mpc, traj, Pose.from_array(traj.states[0]))
    err = np.hypot(*(poses[:, :2] - traj.states[: len(poses), :2]).T)
    assert model.rows_built == len(infos)  # its rows were the QP's
    assert all(i.status == "optimal" for i in infos)
    assert err.max() < 5e-3
    # Its own box held the commands (the QP rows, not only the guard).
    assert np.all(np.abs(twists) <= model.upper + 1e-9)


def test_body_window_at_the_reference_is_the_reference_linearisation() -> None:
    model = BodyModel(PAPER)
    traj = builtin("figure-eight")
    ref = linearise(model, traj, 1)
    k = slice(100, 110)
    a, b, aff, m, r0 = model.window(ref.states[k], ref.controls[k], ref.controls[k],
                                    traj.dt)
    assert np.abs(a - ref.a_theta[k]).max() <= 1e-12
    assert np.abs(b - ref.b[k]).max() <= 1e-12
    assert not aff.any() and m.shape == (10, 0, 3) and r0.shape == (10, 0)


def test_make_tracker_takes_a_model_object_for_both_controllers() -> None:
    from triswerve.control.factory import make_tracker

    for controller in ("mpc", "dmpc"):
        model = BoxOnlyBody(PAPER)
        tracker = make_tracker(PAPER, TrackerConfig(), controller, model=model)
        assert tracker.model is model  # type: ignore[attr-defined]
