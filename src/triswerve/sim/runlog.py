"""The per-step record of a closed-loop run, and its CSV form.

CSV columns (one row per control step k, everything at time t_k; module columns are
numbered 1..N):

=====================  =====================================================================
``t``                  time [s]
``x, y, theta``        true pose in {W} [m, m, rad] (theta continuous)
``x_meas, ...``        ``x_meas, y_meas, theta_meas``: the pose the tracker was given [m, m, rad]
``pose_valid``         1 if that pose is a fresh measurement, 0 if dead-reckoned (dropout)
``x_ref, ...``         ``x_ref, y_ref, theta_ref``: reference pose [m, m, rad]
``vx_ref, ...``        ``vx_ref, vy_ref, omega_ref``: reference body twist [m/s, m/s, rad/s]
``kappa_ref``          reference path curvature [1/m]
``vx_cmd, ...``        ``vx_cmd, vy_cmd, omega_cmd``: commanded body twist [m/s, m/s, rad/s]
``vx_true, ...``       ``vx_true, vy_true, omega_true``: true body twist [m/s, m/s, rad/s]
``v_set_i``            wheel-speed setpoint of module i [m/s]
``delta_set_i``        steering setpoint of module i [rad]
``v_act_i``            actual wheel speed of module i [m/s]
``delta_act_i``        actual steering angle of module i [rad] (continuous)
``fk_residual``        RMS forward-kinematics misfit of the wheels in the last period [m/s]
``np, nc``             prediction / control horizon used [steps]
``compute_us``         the tracker's own compute time (SolveInfo.compute_time_s) [µs]
``call_us``            wall time of the whole ``tracker.compute`` call [µs]
``guard``              1 if the final guard (or the module commander's rate limit, clip or
                       desaturation) changed the QP's command this step, else 0
``active``             number of inequality constraints active at the QP's solution
``call_cpu_us``        CPU time of the thread in the ``tracker.compute`` call [µs]: the
                       library's own work, without the time the OS gave to other
                       processes (on a loaded machine the wall time is set by preemption)
``status``             solver status (``optimal`` or the fallback applied)
=====================  =====================================================================

Logs written before the ``guard`` and ``active`` columns existed still read (both 0), and
those before ``call_cpu_us`` (NaN: not measured).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from triswerve.errors import LogError
from triswerve.io import atomic_open
from triswerve.types import FloatArray, IntArray


@dataclass(frozen=True)
class RunLog:
    """Every control step of one closed-loop run (arrays of K rows, see module doc)."""

    t: FloatArray
    """Time of each step [s], shape (K,)."""
    true_pose: FloatArray
    """Ground-truth pose [x, y, theta] in {W} [m, m, rad], shape (K, 3)."""
    meas_pose: FloatArray
    """Pose the tracker was given [m, m, rad], shape (K, 3)."""
    pose_valid: FloatArray
    """1.0 where ``meas_pose`` is a fresh measurement, 0.0 where dead-reckoned, (K,)."""
    ref_pose: FloatArray
    """Reference pose [m, m, rad], shape (K, 3)."""
    ref_twist: FloatArray
    """Reference body twist [m/s, m/s, rad/s], shape (K, 3)."""
    kappa_ref: FloatArray
    """Reference curvature [1/m], shape (K,)."""
    cmd_twist: FloatArray
    """Commanded body twist [m/s, m/s, rad/s], shape (K, 3)."""
    true_twist: FloatArray
    """Ground-truth body twist [m/s, m/s, rad/s], shape (K, 3)."""
    set_speed: FloatArray
    """Wheel-speed setpoints [m/s], shape (K, N)."""
    set_angle: FloatArray
    """Steering setpoints [rad], shape (K, N)."""
    act_speed: FloatArray
    """Actual wheel speeds [m/s], shape (K, N)."""
    act_angle: FloatArray
    """Actual steering angles [rad], shape (K, N)."""
    fk_residual: FloatArray
    """Forward-kinematics residual of the last period [m/s], shape (K,)."""
    horizon: IntArray
    """Prediction horizon Np [steps], int, shape (K,)."""
    control_horizon: IntArray
    """Control horizon Nc [steps], int, shape (K,)."""
    compute_us: FloatArray
    """Tracker-reported compute time [µs], shape (K,)."""
    call_us: FloatArray
    """Wall time of ``tracker.compute`` [µs], shape (K,)."""
    status: tuple[str, ...]
    """Solver status per step."""
    guard: FloatArray | None = None
    """1.0 where a post-solve guard changed the command, else 0.0, (K,); zeros if absent."""
    active: FloatArray | None = None
    """Inequality constraints active at the QP's solution per step, (K,); zeros if absent."""
    call_cpu_us: FloatArray | None = None
    """CPU time of the thread in ``tracker.compute`` [µs], (K,); NaN if not measured."""

    def __post_init__(self) -> None:
        k = self.t.shape[0]
        for name in ("guard", "active"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.zeros(k))
        if self.call_cpu_us is None:
            object.__setattr__(self, "call_cpu_us", np.full(k, np.nan))
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "status":
                object.__setattr__(self, f.name, tuple(str(s) for s in v))
                if len(self.status) != k:
                    raise LogError(f"RunLog.status: expected {k} entries, got {len(self.status)}")
                continue
            dtype = int if f.name in ("horizon", "control_horizon") else float
            a = np.array(v, dtype=dtype)
            if a.shape[0] != k:
                raise LogError(f"RunLog.{f.name}: expected {k} rows, got shape {a.shape}")
            a.setflags(write=False)
            object.__setattr__(self, f.name, a)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_modules(self) -> int:
        """Number of modules N."""
        return int(self.set_speed.shape[1])

    @property
    def solver_failures(self) -> int:
        """Steps whose status is not ``optimal``."""
        return sum(1 for s in self.status if s != "optimal")

    # -- CSV ---------------------------------------------------------------------
    def columns(self) -> list[str]:
        """CSV column names (see the module docstring)."""
        n = self.n_modules
        return _columns(n)

    def to_csv(self, path: str | Path) -> None:
        """Write one row per step; floats as shortest round-trip reprs (exact)."""
        blocks = [self.t[:, None], self.true_pose, self.meas_pose, self.pose_valid[:, None],
                  self.ref_pose, self.ref_twist, self.kappa_ref[:, None], self.cmd_twist,
                  self.true_twist, self.set_speed, self.set_angle, self.act_speed,
                  self.act_angle, self.fk_residual[:, None]]
        floats = np.hstack(blocks)
        valid_col = self.columns().index("pose_valid")  # the float blocks lead the columns
        guard, active = np.asarray(self.guard), np.asarray(self.active)
        cpu = np.asarray(self.call_cpu_us)
        with atomic_open(path, newline="") as f:
            w = csv.writer(f)
            w.writerow(self.columns())
            for i in range(len(self)):
                row = [repr(float(v)) for v in floats[i]]
                row[valid_col] = str(int(floats[i, valid_col]))
                row += [str(int(self.horizon[i])), str(int(self.control_horizon[i])),
                        repr(float(self.compute_us[i])), repr(float(self.call_us[i])),
                        str(int(guard[i])), str(int(active[i])), repr(float(cpu[i])),
                        self.status[i]]
                w.writerow(row)

    @classmethod
    def from_csv(cls, path: str | Path) -> RunLog:
        """Read a log written by :meth:`to_csv`.

        Raises
        ------
        LogError
            If the file is missing columns or holds a non-numeric value.
        """
        path = Path(path)
        try:
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
        except OSError as e:
            raise LogError(f"{path}: cannot read: {e}") from None
        if not rows:
            raise LogError(f"{path}: empty file; expected a header row")
        header = rows[0]
        n = sum(1 for h in header if h.startswith("v_set_"))
        expected = _columns(n)
        # Older layouts: without call_cpu_us, and before that without guard and active.
        layouts = [expected, [c for c in expected if c != "call_cpu_us"],
                   [c for c in expected if c not in ("guard", "active", "call_cpu_us")]]
        if header not in layouts:
            missing = [c for c in expected if c not in header]
            raise LogError(f"{path}: unexpected columns; missing {missing[:5]} "
                           f"(expected the RunLog layout with {n} modules)")
        has_health = header != layouts[2]
        has_cpu = header == expected
        body = rows[1:]
        nf = len(header) - 1
        try:
            num = np.array([[float(v) for v in r[:nf]] for r in body], dtype=float).reshape(-1, nf)
        except ValueError as e:
            raise LogError(f"{path}: non-numeric value: {e}") from None
        status = tuple(r[nf] if len(r) > nf else "" for r in body)
        c = 0

        def take(width: int) -> np.ndarray:
            nonlocal c
            out = num[:, c:c + width]
            c += width
            return out[:, 0] if width == 1 else out

        return cls(t=take(1), true_pose=take(3), meas_pose=take(3), pose_valid=take(1),
                   ref_pose=take(3), ref_twist=take(3), kappa_ref=take(1), cmd_twist=take(3),
                   true_twist=take(3), set_speed=take(n), set_angle=take(n), act_speed=take(n),
                   act_angle=take(n), fk_residual=take(1), horizon=take(1).astype(int),
                   control_horizon=take(1).astype(int), compute_us=take(1), call_us=take(1),
                   guard=take(1) if has_health else None,
                   active=take(1) if has_health else None,
                   call_cpu_us=take(1) if has_cpu else None, status=status)


def _columns(n: int) -> list[str]:
    def mod(prefix: str) -> list[str]:
        return [f"{prefix}_{i + 1}" for i in range(n)]

    return ["t", "x", "y", "theta", "x_meas", "y_meas", "theta_meas", "pose_valid",
            "x_ref", "y_ref", "theta_ref", "vx_ref", "vy_ref", "omega_ref", "kappa_ref",
            "vx_cmd", "vy_cmd", "omega_cmd", "vx_true", "vy_true", "omega_true",
            *mod("v_set"), *mod("delta_set"), *mod("v_act"), *mod("delta_act"),
            "fk_residual", "np", "nc", "compute_us", "call_us", "guard", "active", "call_cpu_us",
            "status"]
