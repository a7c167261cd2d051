"""Applied controls and their increments never leave their bounds, whatever the
disturbance (random initial errors, pose noise, pose jumps)."""

from __future__ import annotations

import numpy as np
from ctl_helpers import builtin
from hypothesis import given, settings
from hypothesis import strategies as st

from triswerve.control.config import TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.geometry import se2_exp_step
from triswerve.robot.params import RobotParams
from triswerve.types import BodyTwist, Pose

PAPER = RobotParams.paper()
TRAJ = {name: builtin(name) for name in ("figure-eight", "circle")}
TOL = 1e-9


@settings(max_examples=24, deadline=None)
@given(
    name=st.sampled_from(sorted(TRAJ)),
    model=st.sampled_from(["body", "module"]),
    controller=st.sampled_from(["mpc", "dmpc"]),
    increments=st.sampled_from(["total", "error"]),
    offset=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-3.0, 3.0)),
    noise=st.floats(0.0, 0.02),
    kick=st.floats(0.0, 0.3),
    seed=st.integers(0, 2**16),
)
def test_controls_and_increments_stay_in_bounds(name: str, model: str, controller: str,
                                                increments: str, offset: tuple, noise: float,
                                                kick: float, seed: int) -> None:
    traj = TRAJ[name]
    cfg = TrackerConfig(model=model, increments=increments)
    tracker = make_tracker(PAPER, cfg, controller)
    rng = np.random.default_rng(seed)
    x = traj.states[0] + np.array(offset)
    tracker.reset(traj, Pose.from_array(x))
    lo, hi = tracker.model.lower, tracker.model.upper  # type: ignore[attr-defined]
    bound = tracker.increment_bounds()  # type: ignore[attr-defined]
    u_prev = tracker.last_control  # type: ignore[attr-defined]
    lim = PAPER.limits
    for k in range(160):
        if k == 80:  # a sudden pose jump (e.g. a localisation reset)
            x = x + rng.uniform(-kick, kick, 3)
        meas = x + noise * rng.standard_normal(3)
        cmd, info = tracker.compute(k, Pose.from_array(meas))
        u = tracker.last_control  # type: ignore[attr-defined]
        assert np.all(np.isfinite(u)) and info.status == "optimal"
        assert np.all(u >= lo - TOL) and np.all(u <= hi + TOL)
        if increments == "total":
            # The physical bound: the applied control changes by at most limit * T.
            inc = tracker.applied_increment(u, u_prev)  # type: ignore[attr-defined]
            assert np.all(np.abs(inc) <= bound + TOL)
        tw = cmd.twist.as_array()
        assert np.all(np.isfinite(tw)) and np.all(np.isfinite(cmd.modules.speeds))
        assert np.max(np.abs(cmd.modules.speeds)) <= lim.max_wheel_speed + 1e-9
        if model == "body":  # the body speed is a norm limit, not a box on vx and vy
            assert np.hypot(tw[0], tw[1]) <= lim.max_body_speed + 1e-9
        u_prev = u
        x = se2_exp_step(x, tw, traj.dt)


def test_out_of_limit_reference_uses_the_softened_qp() -> None:
    """Under the paper's error-increment bounds the feedforward passes freely, so a
    reference that jumps from 1.4 to 2.0 m/s (limit 1.5 m/s) leaves no control error
    small enough to keep the next controls within the limit: the hard total-control
    bounds are infeasible.  The controller then solves the softened QP (slack > 0) and
    never fails; the final guard keeps the applied speed within the limit."""
    from triswerve.geometry import se2_log_step
    from triswerve.reference.trajectory import Trajectory

    dt, n = 0.01, 200
    t = dt * np.arange(n)
    speed = np.where(t < 0.5, 1.4, 2.0)
    x_ref = np.concatenate([[0.0], np.cumsum(speed[:-1] * dt)])
    states = np.column_stack([x_ref, np.zeros(n), np.zeros(n)])
    controls = np.zeros((n, 3))
    controls[:-1] = se2_log_step(states[:-1], states[1:], dt)
    controls[-1] = controls[-2]
    traj = Trajectory(t=t, states=states, controls=controls, kappa=np.zeros(n),
                      s=x_ref, dt=dt, name="too-fast")
    tracker = make_tracker(PAPER, TrackerConfig(increments="error"), "mpc")
    tracker.reset(traj, Pose.from_array(states[0]),  # type: ignore[call-arg]
                  initial_twist=BodyTwist(1.4, 0.0, 0.0))
    x = states[0].copy()
    slacks = []
    for k in range(100):
        cmd, info = tracker.compute(k, Pose.from_array(x))
        u = tracker.last_control  # type: ignore[attr-defined]
        assert info.status == "optimal" and np.all(np.isfinite(u))
        assert np.hypot(u[0], u[1]) <= PAPER.limits.max_body_speed + TOL
        slacks.append(info.extra["slack"])
        x = se2_exp_step(x, cmd.twist.as_array(), dt)
    assert max(slacks[:45]) == 0.0  # the hard QP serves while the reference is in range
    assert max(slacks[45:]) > 0.0
