"""Constant-curvature test arcs for the paper's Table-1 procedure (paper §4.3, SPEC §5).

Each arc is a straight lead-in followed by an arc of one curvature, tangent-aligned
heading (apex forward, as on the paper's robot), driven at one constant cruise speed
after a gentle acceleration on the lead-in.  The curvature *steps* from 0 to kappa where
the arc begins, so the reference yaw rate steps from 0 to ``speed * kappa``: no
controller can follow that step within the robot's yaw-acceleration limit, and the
lateral error of the entry transient is what a longer prediction horizon reduces (it
sees the bend coming and starts turning early).  On a perfect model in steady state
every horizon would track the arc exactly, so without this entry the procedure would
measure nothing (SPEC §5).

The reference is built analytically (not through the spline fit and speed profile of
:mod:`triswerve.reference`, which would round the curvature step off and slow down for
it): poses from the closed-form geometry, controls as the exact SE(2) twist from one
sampled pose to the next, so the discrete model reproduces it exactly.
"""

from __future__ import annotations

import math

import numpy as np

from triswerve.errors import ConfigError
from triswerve.geometry import se2_log_step
from triswerve.reference.trajectory import Trajectory
from triswerve.types import DEFAULT_DT


def arc_trajectory(kappa: float, *, speed: float = 0.6, lead_in: float = 1.0,
                   arc_length: float = 1.5, accel: float = 1.0,
                   dt: float = DEFAULT_DT) -> Trajectory:
    """A straight lead-in along +x from the origin, then an arc of curvature ``kappa``.

    Parameters
    ----------
    kappa : float
        Curvature of the arc [1/m], >= 0 (counter-clockwise); 0 gives a straight line.
    speed : float
        Cruise speed along the path [m/s], reached on the lead-in.
    lead_in : float
        Length of the straight before the arc [m]; it must hold the acceleration
        ``speed**2 / (2 accel)``.
    arc_length : float
        Length of the arc [m] (may exceed one lap: the path then retraces its circle).
    accel : float
        Constant acceleration from rest on the lead-in [m/s^2].
    dt : float
        Sample period [s].

    Returns
    -------
    Trajectory
        Named ``arc-k<kappa>``; ``kappa`` is 0 on the lead-in and ``kappa`` on the arc.
    """
    for name, v in (("speed", speed), ("lead_in", lead_in), ("arc_length", arc_length),
                    ("accel", accel), ("dt", dt)):
        if not (math.isfinite(v) and v > 0):
            raise ConfigError(f"arc {name}: expected a positive number, got {v!r}")
    if not (math.isfinite(kappa) and kappa >= 0):
        raise ConfigError(f"arc kappa: expected a finite number >= 0 [1/m], got {kappa!r}")
    t_acc = speed / accel  # [s]
    s_acc = 0.5 * accel * t_acc**2  # [m]
    if s_acc > lead_in:
        raise ConfigError(f"arc lead_in: {lead_in} m cannot hold the {s_acc:.3f} m needed to "
                          f"reach {speed} m/s at {accel} m/s^2")
    total = lead_in + arc_length
    duration = t_acc + (total - s_acc) / speed
    n = math.floor(duration / dt + 1e-9) + 1
    t = np.arange(n, dtype=float) * dt
    s = np.where(t < t_acc, 0.5 * accel * t**2, s_acc + speed * (t - t_acc))
    s = np.minimum(s, total)
    on_arc = s >= lead_in
    sa = np.where(on_arc, s - lead_in, 0.0)
    if kappa > 0:
        phi = kappa * sa
        x = np.where(on_arc, lead_in + np.sin(phi) / kappa, s)
        y = np.where(on_arc, (1.0 - np.cos(phi)) / kappa, 0.0)
    else:
        phi = np.zeros_like(s)
        x, y = s, np.zeros_like(s)
    states = np.column_stack([x, y, phi])
    controls = np.empty_like(states)
    controls[:-1] = se2_log_step(states[:-1], states[1:], dt)
    controls[-1] = controls[-2]  # the arc goes on at cruise speed
    return Trajectory(t=t, states=states, controls=controls,
                      kappa=np.where(on_arc, float(kappa), 0.0), s=s, dt=dt,
                      name=f"arc-k{kappa:g}")
