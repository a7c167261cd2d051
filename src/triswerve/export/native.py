"""The exported C step built for this machine and called through ctypes.

:class:`CTracker` is a :class:`~triswerve.control.base.Tracker`: it streams the reference
window to the C library each period as firmware would, so it runs in the simulator's
closed loop beside (or instead of) the Python tracker.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

from triswerve.errors import BuildError, ConfigError
from triswerve.export.generator import ExportSpec, export_c
from triswerve.reference.trajectory import Trajectory
from triswerve.types import BodyTwist, ControlCommand, FloatArray, ModuleStates, Pose, SolveInfo

STATUS_NAMES = ("optimal", "soft", "fallback_shifted", "fallback_stop", "bad_pose")
"""``tsw_output.status`` codes in order."""


def run_tool(cmd: list[str], cwd: Path) -> None:
    """Run a build tool; a BuildError with its last line of output if it fails."""
    try:
        res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    except FileNotFoundError:
        raise BuildError(f"{cmd[0]}: not found (install it to build the C library)") from None
    if res.returncode != 0:
        tail = (res.stderr or res.stdout).strip().splitlines()[-1:] or ["?"]
        raise BuildError(f"{' '.join(cmd[:2])} in {cwd} failed: {tail[0]}")


def build_shared(folder: Path, jobs: int = 2) -> Path:
    """``make shared`` in an exported folder with the host compiler; the library path."""
    if shutil.which("make") is None or (shutil.which("cc") is None and shutil.which("gcc") is None):
        raise BuildError("make and a C compiler (gcc) are needed to build the C library")
    run_tool(["make", f"-j{jobs}", "shared"], folder)
    return folder / "libtsw.so"


def window_struct(np_max: int) -> type[ctypes.Structure]:
    """``tsw_window`` for a given Np_max."""
    return type("TswWindow", (ctypes.Structure,), {"_fields_": [
        ("states", ctypes.c_float * 3 * np_max),
        ("controls", ctypes.c_float * 3 * np_max),
        ("kappa", ctypes.c_float * np_max)]})


def output_struct(n_modules: int) -> type[ctypes.Structure]:
    """``tsw_output`` for a given number of modules."""
    return type("TswOutput", (ctypes.Structure,), {"_fields_": [
        ("speeds", ctypes.c_float * n_modules), ("angles", ctypes.c_float * n_modules),
        ("twist", ctypes.c_float * 3), ("slack", ctypes.c_float),
        ("status", ctypes.c_int32), ("np", ctypes.c_int32), ("nc", ctypes.c_int32),
        ("iterations", ctypes.c_int32), ("guard", ctypes.c_int32),
        ("exitflag", ctypes.c_int32), ("solves", ctypes.c_int32)]})


def padded_reference(traj: Trajectory, np_max: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """States, controls and curvature of ``traj`` with ``np_max`` samples appended that
    repeat the last one (what :func:`triswerve.control.models.linearise` and
    :func:`~triswerve.control.horizon.lookahead_curvature` pad with)."""
    def pad(a: FloatArray) -> FloatArray:
        a = np.asarray(a, dtype=float)
        return np.concatenate([a, np.repeat(a[-1:], np_max, axis=0)])
    return pad(traj.states), pad(traj.controls), pad(traj.kappa)


class CTracker:
    """The exported C step as a tracker (the firmware's calls, from Python).

    Parameters
    ----------
    spec : ExportSpec
        What to export.
    build_dir : Path
        Folder to export into and build in.
    warm_up : bool
        Call ``tsw_warm_up`` at reset (what the generated README recommends): the first
        period's QP is solved once before the loop, so that period starts warm.
    """

    def __init__(self, spec: ExportSpec, build_dir: Path, *, warm_up: bool = True) -> None:
        self.spec = spec
        self.warm_up = warm_up
        build_dir = Path(build_dir)
        self.folder = build_dir
        """The exported library's folder."""
        export_c(spec, build_dir)
        self.lib_path = build_shared(build_dir)
        lib = ctypes.CDLL(str(self.lib_path))
        self._lib = lib
        lib.tsw_workspace_bytes.restype = ctypes.c_uint32
        lib.tsw_arena_bytes.restype = ctypes.c_uint32
        lib.tsw_step.restype = ctypes.c_int32
        lib.tsw_arena_peak_bytes.restype = ctypes.c_uint32
        self.workspace_bytes = int(lib.tsw_workspace_bytes())
        self.arena_bytes = int(lib.tsw_arena_bytes())
        self._ws = ctypes.create_string_buffer(self.workspace_bytes)
        self.np_max = spec.np_range[1]
        self.n = spec.params.n_modules
        self._win = window_struct(self.np_max)()
        self._out = output_struct(self.n)()
        self._ref: tuple[FloatArray, FloatArray, FloatArray] | None = None
        self._length = 0
        self.last_k = 0
        """The reference index of the last step (clamped to the trajectory)."""
        self.last_step_s = 0.0
        """Wall time of the last ``tsw_step`` call alone [s] (without the window copy and
        the conversions around it)."""

    @property
    def name(self) -> str:
        return f"{self.spec.controller}-c"

    @property
    def arena_peak(self) -> int:
        """Most bytes DAQP took from its arena in one solve since reset."""
        return int(self._lib.tsw_arena_peak_bytes(self._ws))

    def reset(self, trajectory: Trajectory, initial_pose: Pose) -> None:
        """Start a run (robot at rest, modules at angle 0, as the plants start)."""
        if abs(float(trajectory.dt) - self.spec.dt) > 1e-12:
            raise ConfigError(f"trajectory dt {trajectory.dt:g} s differs from the "
                              f"exported control period {self.spec.dt:g} s")
        self._ref = padded_reference(trajectory, self.np_max)
        self._length = len(trajectory)
        st, ct, _ = self._ref
        f3 = ctypes.c_float * 3
        pose = f3(initial_pose.x, initial_pose.y, initial_pose.theta)
        self._lib.tsw_reset(self._ws, f3(*st[0]), f3(*ct[0]), pose, None, None, None)
        if self.warm_up:
            self.fill_window(0)
            self._lib.tsw_warm_up(self._ws, ctypes.c_int32(0), ctypes.byref(self._win), pose)

    def fill_window(self, kk: int) -> None:
        """Write samples kk .. kk + Np_max - 1 into the window struct."""
        if self._ref is None:
            raise RuntimeError("reset() must be called before compute()")
        st, ct, kap = self._ref
        w, n = self._win, self.np_max
        ctypes.memmove(w.states, np.ascontiguousarray(st[kk : kk + n], np.float32).ctypes.data,
                       12 * n)
        ctypes.memmove(w.controls,
                       np.ascontiguousarray(ct[kk : kk + n], np.float32).ctypes.data, 12 * n)
        ctypes.memmove(w.kappa, np.ascontiguousarray(kap[kk : kk + n], np.float32).ctypes.data,
                       4 * n)

    def window_bytes(self) -> bytes:
        """The window struct of the last step, as the firmware passes it."""
        return bytes(self._win)

    def compute(self, k: int, pose: Pose) -> tuple[ControlCommand, SolveInfo]:
        """One period: the window at k, the measured pose, the C step."""
        t0 = time.perf_counter()
        kk = min(max(int(k), 0), self._length - 1)
        self.last_k = kk
        self.fill_window(kk)
        f3 = ctypes.c_float * 3
        out = self._out
        args = (self._ws, ctypes.c_int32(kk), ctypes.byref(self._win),
                f3(pose.x, pose.y, pose.theta), ctypes.byref(out))
        t1 = time.perf_counter()
        self._lib.tsw_step(*args)
        self.last_step_s = time.perf_counter() - t1
        speeds = np.array(out.speeds[:], dtype=float)
        angles = np.array(out.angles[:], dtype=float)
        tw = [float(v) for v in out.twist]
        status = STATUS_NAMES[out.status] if 0 <= out.status < len(STATUS_NAMES) else "failed"
        info = SolveInfo(status=status, horizon=int(out.np), control_horizon=int(out.nc),
                         compute_time_s=time.perf_counter() - t0, solver="daqp-c",
                         iterations=int(out.iterations),
                         extra={"slack": float(out.slack), "guard": float(out.guard),
                                "exitflag": float(out.exitflag),
                                "solves": float(out.solves)})
        cmd = ControlCommand(twist=BodyTwist(*tw), modules=ModuleStates(speeds, angles))
        return cmd, info
