"""DMPC: the horizon follows the curvature ahead and changing it never jumps the command."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import run_loop, straight_then_arc

from triswerve.control.config import DmpcConfig, TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.control.horizon import HorizonLaw, lookahead_curvature
from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.types import Pose

PAPER = RobotParams.paper()


def test_law_is_monotone_clamped_and_normalised() -> None:
    law = HorizonLaw(b0=1.0064, b1=0.4265)
    kap = np.linspace(0.0, 8.0, 400)
    h = law.horizon(kap)
    assert h[0] == 5 and np.all(np.diff(h) >= 0) and h.max() == 15
    assert law.horizon(4.0) == 15  # Np(kappa_max) ~ Np_max
    # f(kappa_max) = b0 exactly, whatever b1 (the normalisation).
    for b1 in (-2.0, 0.0, 1e-8, 0.4, 5.0):
        assert HorizonLaw(b0=0.9, b1=b1).continuous(4.0) == pytest.approx(5 + 0.9 * 10)
    with pytest.raises(ConfigError, match="b0"):
        HorizonLaw(b0=-1.0, b1=0.4)


def test_lookahead_is_a_forward_window() -> None:
    kap = np.zeros(50)
    kap[30] = -2.0
    w = lookahead_curvature(kap, 10)
    assert np.all(w[21:31] == 2.0) and np.all(w[:21] == 0.0) and np.all(w[31:] == 0.0)


@pytest.mark.parametrize("nc", [5, None])
def test_horizon_rises_on_the_bend_and_returns_on_straights(nc: int | None) -> None:
    traj = straight_then_arc(speed=0.8, radius=0.4)  # kappa 2.5 1/m on the arc
    cfg = TrackerConfig(dmpc=DmpcConfig(control_horizon=nc))
    tracker = make_tracker(PAPER, cfg, "dmpc")
    _, _, infos = run_loop(tracker, traj, Pose.from_array(traj.states[0]))
    h = np.array([i.horizon for i in infos])
    ncs = np.array([i.control_horizon for i in infos])
    curved = np.abs(traj.kappa[: len(h)]) > 0
    expect = HorizonLaw(b0=cfg.dmpc.b0, b1=cfg.dmpc.b1).horizon(2.5)
    assert expect > 5
    assert np.all(h[curved] == expect)
    first = int(np.argmax(curved))
    last = len(curved) - 1 - int(np.argmax(curved[::-1]))
    # The horizon grows when the bend enters the look-ahead window (samples k .. k + 14,
    # Np_max = 15 by default) ...
    assert np.all(h[first - 14 : first] == expect) and h[first - 15] == 5
    # ... and is back to Np_min on the straights either side.
    assert np.all(h[: first - 14] == 5) and np.all(h[last + 1 :] == 5)
    assert np.all(ncs == (h if nc is None else np.minimum(h, nc)))


@pytest.mark.parametrize("model", ["body", "module"])
@pytest.mark.parametrize("nc", [5, None])
def test_horizon_change_does_not_jump_the_command(model: str, nc: int | None) -> None:
    traj = straight_then_arc(speed=0.8, radius=0.4)
    cfg = TrackerConfig(model=model, dmpc=DmpcConfig(control_horizon=nc))
    tracker = make_tracker(PAPER, cfg, "dmpc")
    bound = None
    controls = []
    incs = []

    class Probe:
        """Records the applied control after every step."""

        def reset(self, trajectory, initial_pose):
            tracker.reset(trajectory, initial_pose)

        def compute(self, k, pose):
            prev = tracker.last_control  # type: ignore[attr-defined]
            out = tracker.compute(k, pose)
            controls.append(tracker.last_control)  # type: ignore[attr-defined]
            incs.append(tracker.applied_increment(controls[-1], prev))  # type: ignore
            return out

    # Noise and lag keep the error non-zero, so the QP works at every horizon change.
    _, _, infos = run_loop(Probe(), traj, Pose.from_array(traj.states[0] + [0.02, -0.02, 0.05]),
                           noise=0.001, lag=0.03, seed=4)
    bound = tracker.increment_bounds()  # type: ignore[attr-defined]
    h = np.array([i.horizon for i in infos])
    changes = np.nonzero(np.diff(h))[0] + 1
    assert len(changes) >= 2
    jumps = np.abs(np.array(incs)[changes])
    assert np.all(jumps <= bound + 1e-9)
    assert all(i.status == "optimal" for i in infos)
