"""Horizon policies as an extension point: the protocol, a user's policy in the trackers,
and the preview-demand policy (its demand terms, the heading manoeuvre it reads by
default, and the per-sample Np* its law is fitted to)."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import run_loop, straight, trajectory_from_poses

from triswerve.control import (
    CurvatureHorizon,
    FixedHorizon,
    HorizonLaw,
    HorizonPolicy,
    PreviewHorizon,
    TrackerConfig,
    make_tracker,
    preview_demand,
    preview_law,
)
from triswerve.errors import ConfigError
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import Pose

PAPER = RobotParams.paper()


def spin_on_straight(speed: float = 0.5, yaw_rate: float = 1.0) -> Trajectory:
    """A straight path (kappa = 0) whose heading turns at ``yaw_rate`` for 0.5 s mid-way."""
    n = 300
    t = np.arange(n) * 0.01
    th = np.cumsum(np.where((t > 1.0) & (t <= 1.5), yaw_rate * 0.01, 0.0))
    states = np.stack([speed * t, np.zeros(n), th], axis=1)
    return trajectory_from_poses(states, np.zeros(n), "spin")


def steady_arc(kappa: float, speed: float = 0.6, n: int = 200) -> Trajectory:
    """A steady arc of curvature ``kappa`` with a tangent heading."""
    phi = speed * kappa * np.arange(n) * 0.01
    states = np.stack([np.sin(phi) / kappa, (1 - np.cos(phi)) / kappa, phi], axis=1)
    return trajectory_from_poses(states, np.full(n, kappa), "arc")


class EveryOther:
    """A user's policy: Np alternates 4 / 8 every 10 samples, Nc = 3."""

    np_max = 8

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        k = np.arange(len(traj))
        return np.where((k // 10) % 2 == 0, 4, 8), np.full(len(traj), 3)


def test_builtin_and_user_policies_satisfy_the_protocol() -> None:
    for pol in (FixedHorizon(10, 5), CurvatureHorizon(HorizonLaw(1.0, 0.4), 15, 5),
                PreviewHorizon(preview_law()), EveryOther()):
        assert isinstance(pol, HorizonPolicy)
    assert not isinstance(object(), HorizonPolicy)


def test_a_user_policy_drives_the_tracker() -> None:
    traj = straight(length=1.0, speed=0.5)
    for kind in ("mpc", "dmpc"):
        tracker = make_tracker(PAPER, TrackerConfig(), kind, policy=EveryOther())
        _, _, infos = run_loop(tracker, traj, Pose.from_array(traj.states[0]), steps=40)
        h = [i.horizon for i in infos]
        assert h[:10] == [4] * 10 and h[10:20] == [8] * 10
        assert {i.control_horizon for i in infos} == {3}
    with pytest.raises(ConfigError, match="policy"):
        make_tracker(PAPER, TrackerConfig(), "dmpc", policy=object())  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="not both"):
        make_tracker(PAPER, TrackerConfig(), "mpc", horizon=10, policy=EveryOther())


class TooLong(EveryOther):
    """Asks for Np 8 while declaring np_max 6."""

    np_max = 6


def test_a_users_bad_tables_are_one_clear_error() -> None:
    traj = straight(length=1.0, speed=0.5)
    tracker = make_tracker(PAPER, TrackerConfig(), "dmpc", policy=TooLong())
    with pytest.raises(ConfigError, match=r"TooLong: sample 10 has Np=8, Nc=3.*np_max \(6\)"):
        tracker.reset(traj, Pose.from_array(traj.states[0]))


def test_demand_is_curvature_on_a_steady_arc_and_sees_heading_manoeuvres() -> None:
    # Steady arc with a tangent heading: omega / v = kappa, no control changes.
    kap = 2.0
    arc = steady_arc(kap)
    d = preview_demand(arc)
    assert np.allclose(d[5:-5], kap, rtol=1e-3)
    # A heading turn on a straight: kappa is 0, the demand is omega / v = 2 1/m there.
    spin = spin_on_straight(speed=0.5, yaw_rate=1.0)
    d = preview_demand(spin, tau=0.0)
    inside = (spin.t > 1.05) & (spin.t < 1.45)
    assert np.allclose(d[inside], 2.0, rtol=1e-4) and np.all(spin.kappa == 0)
    assert np.all(d[spin.t < 0.95] < 1e-9)
    # The rate-change term: tau · |d omega / dt| / v at the turn's start.
    d_tau = preview_demand(spin, tau=0.1)
    assert d_tau.max() == pytest.approx(0.1 * 1.0 / 0.01 / 0.5, rel=1e-4)


def test_preview_horizon_grows_before_a_heading_turn_that_curvature_misses() -> None:
    spin = spin_on_straight()
    law = preview_law()
    np_, nc = PreviewHorizon(law, control_horizon=5).tables(spin)
    first = int(np.argmax(spin.t > 1.0))  # first sample of the turn
    assert np.all(np_[:first - law.np_max - 1] == law.np_min)
    assert np.all(np_[first - law.np_max + 1 : first] > law.np_min)  # ahead of the turn
    assert np_.max() <= law.np_max and np.array_equal(nc, np.minimum(np_, 5))
    # The paper's curvature law sees nothing here.
    cnp, _ = CurvatureHorizon(HorizonLaw(1.0064, 0.4265), 15, 5).tables(spin)
    assert np.all(cnp == 5)
    with pytest.raises(ConfigError, match="lookahead"):
        PreviewHorizon(law, lookahead=0)
    with pytest.raises(ConfigError, match="tau"):
        PreviewHorizon(law, tau=-1.0)


def test_heading_demand_is_the_turn_beyond_the_paths_and_the_default_reads_it() -> None:
    from triswerve.control.horizon import demand_terms

    # A steady arc with a tangent heading: no heading manoeuvre, the default stays at
    # Np_min, while curvature (and the old all-terms demand) sees 2 1/m.
    kap = 2.0
    arc = steady_arc(kap)
    terms = demand_terms(arc)
    assert np.all(terms["heading"][5:-5] < 1e-3 * kap)
    assert np.allclose(terms["curvature"][5:-5], kap)
    law = preview_law()
    np_, _ = PreviewHorizon(law).tables(arc)
    assert np.all(np_[5:-law.np_max] == law.np_min)
    old, _ = PreviewHorizon(law, terms=("curvature", "yaw_rate", "yaw_rate_change",
                                        "speed_change")).tables(arc)
    assert np.all(old[5:-5] == law.np_max)
    # On a straight whose heading turns, the heading demand is |omega| / v.
    spin = spin_on_straight(speed=0.5, yaw_rate=1.0)
    inside = (spin.t > 1.05) & (spin.t < 1.45)
    assert np.allclose(demand_terms(spin)["heading"][inside], 2.0, rtol=1e-4)
    assert np.array_equal(preview_demand(spin, terms=("heading",)),
                          demand_terms(spin)["heading"])
    with pytest.raises(ConfigError, match="terms"):
        PreviewHorizon(law, terms=("curvature", "nonsense"))
    with pytest.raises(ConfigError, match="terms"):
        preview_demand(spin, terms=())


def test_local_best_horizons_pick_the_run_with_least_error_ahead() -> None:
    from triswerve.control.horizon_fit import local_best_horizons

    k = 400
    runs = {5: np.where(np.arange(k) < 200, 3e-3, 1e-3),   # good late
            20: np.where(np.arange(k) < 200, 1e-3, 2e-3),  # good early
            10: np.full(k + 7, 2.5e-3)}                    # never best; longer, cut
    best = local_best_horizons(runs, window=50)
    assert best.shape == (k,) and best.dtype.kind == "i"
    assert np.all(best[:150] == 20) and np.all(best[200:] == 5)
    # The window looks ahead: m samples before the switch, Np 5's squared error ahead is
    # (9 m + (50 - m)) 1e-6 against Np 20's (m + 4 (50 - m)) 1e-6: Np 5 wins for m < 13.6.
    assert best[190] == 5 and best[180] == 20
    with pytest.raises(ConfigError, match="window"):
        local_best_horizons(runs, window=0)
