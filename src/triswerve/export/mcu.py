"""The exported C step on an emulated Cortex-M4F (QEMU ``netduinoplus2``, an STM32F405).

A closed-loop run of the native C step (:class:`~triswerve.export.native.CTracker`) is
recorded: each period's reference window, pose and command.  A bare-metal harness
(``templates/mcu``) replays the windows and poses on the emulated MCU, timing every
``tsw_step`` with SysTick; under ``-icount shift=0`` QEMU's clock is virtual (one
instruction a nanosecond), so SysTick counts are converted to instructions by a
calibration loop of known length run first.  The MCU's commands are compared with the
native ones (different compilers and libm: equal to float round-off, not bit for bit).
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import tempfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from triswerve.errors import ConfigError
from triswerve.export.generator import ExportSpec
from triswerve.export.native import BuildError, CTracker, run_tool
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray, Pose

ARM_CC = "arm-none-eabi-gcc"
ARM_SIZE = "arm-none-eabi-size"
QEMU = "qemu-system-arm"
ARCH_FLAGS = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
CFLAGS = ["-std=c99", "-O3", "-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math",
          "-ffunction-sections", "-fdata-sections", "-fno-math-errno",
          "-fsingle-precision-constant", "-DDAQP_SINGLE_PRECISION"]
"""The exported Makefile's flags (DAQP's own Python build uses the three -f...-math)."""
CALIBRATION_INSTRUCTIONS = 200_000
"""Instructions of the harness's calibration loop (2 per turn, 100000 turns)."""
REQUIRE_ENV = "TRISWERVE_REQUIRE_MCU"
"""Set (to anything but empty or 0) to make a missing toolchain an error, not a skip."""


def tools_missing() -> list[str]:
    """The cross-compiler, size tool and emulator that are not on PATH."""
    return [t for t in (ARM_CC, ARM_SIZE, QEMU) if shutil.which(t) is None]


def mcu_required() -> bool:
    """True when :data:`REQUIRE_ENV` asks for the emulator tests to run."""
    return os.environ.get(REQUIRE_ENV, "") not in ("", "0")


@dataclass
class Segment:
    """A recorded closed-loop segment of the native C step."""

    k: list[int]
    windows: list[bytes]
    poses: FloatArray
    """(S, 3) float32 poses given to the step."""
    speeds: FloatArray
    """(S, N) native commands."""
    angles: FloatArray
    horizons: list[int]
    ref_state0: tuple[float, float, float]
    ref_control0: tuple[float, float, float]
    pose0: tuple[float, float, float]


class _Recorder:
    """A tracker wrapper that keeps what the C step saw and returned."""

    def __init__(self, inner: CTracker, steps: int) -> None:
        self.inner, self.steps = inner, steps
        self.rows: list[tuple[int, bytes, tuple[float, float, float], FloatArray,
                              FloatArray, int]] = []

    def reset(self, traj: Trajectory, pose: Pose) -> None:
        self.inner.reset(traj, pose)

    def compute(self, k: int, pose: Pose):
        cmd, info = self.inner.compute(k, pose)
        if len(self.rows) < self.steps:
            self.rows.append((self.inner.last_k, self.inner.window_bytes(),
                              (pose.x, pose.y, pose.theta), cmd.modules.speeds.copy(),
                              cmd.modules.angles.copy(), int(info.horizon or 0)))
        return cmd, info


def record_segment(ctracker: CTracker, params: RobotParams, traj: Trajectory, *,
                   plant: str = "actuated", steps: int | None = None,
                   initial_offset: tuple[float, float, float] = (0.05, -0.05, 0.1),
                   seed: int = 0) -> Segment:
    """Run the native C step in closed loop and keep its first ``steps`` periods (all by
    default).  The emulator replays them from the run's start (the controller's state
    builds up from reset)."""
    from triswerve.sim.factory import make_plant
    from triswerve.sim.runner import run_closed_loop

    n = len(traj) if steps is None else min(int(steps), len(traj))
    rec = _Recorder(ctracker, n)
    run_closed_loop(make_plant(params, plant, dt=traj.dt), rec, traj, seed=seed,
                    initial_offset=initial_offset)
    rows = rec.rows[:n]
    st, ct = np.asarray(traj.states, float), np.asarray(traj.controls, float)
    f32 = lambda v: tuple(float(x) for x in np.asarray(v, np.float32))  # noqa: E731
    return Segment(
        k=[r[0] for r in rows], windows=[r[1] for r in rows],
        poses=np.array([r[2] for r in rows], dtype=np.float32),
        speeds=np.array([r[3] for r in rows]), angles=np.array([r[4] for r in rows]),
        horizons=[r[5] for r in rows], ref_state0=f32(st[0]),  # type: ignore[arg-type]
        ref_control0=f32(ct[0]), pose0=f32(rows[0][2]))  # type: ignore[arg-type]


def _floats(values: np.ndarray | list[float] | tuple[float, ...]) -> str:
    """C hexadecimal float literals: exact for float32 values."""
    return ", ".join(f"{float(v).hex()}f" for v in np.asarray(values, np.float32).reshape(-1))


def segment_header(seg: Segment) -> str:
    """``segment.h`` for the harness."""
    win = np.frombuffer(b"".join(seg.windows), dtype=np.float32)
    return "\n".join([
        "/* Generated: a recorded closed-loop segment (triswerve.export.mcu). */",
        "#include <stdint.h>",
        f"#define SEG_STEPS {len(seg.k)}u",
        f"static const float seg_ref_state0[3] = {{{_floats(seg.ref_state0)}}};",
        f"static const float seg_ref_control0[3] = {{{_floats(seg.ref_control0)}}};",
        f"static const float seg_pose0[3] = {{{_floats(seg.pose0)}}};",
        "static const int32_t seg_k[] = {" + ", ".join(str(k) for k in seg.k) + "};",
        "__attribute__((section(\".segment\"))) static const float seg_poses[] = {"
        + _floats(seg.poses) + "};",
        "__attribute__((section(\".segment\"))) static const float seg_windows[] = {"
        + _floats(win) + "};", ""])


def _template(name: str) -> str:
    return resources.files("triswerve.export").joinpath("templates", "mcu", name).read_text()


@dataclass(frozen=True)
class FirmwareSize:
    """Bytes of the linked firmware (arm-none-eabi-size), the recorded segment apart."""

    flash: int
    """Code and constants in flash: .isr_vector + .text + .ARM.exidx + .data's image
    (controller, DAQP, harness, start-up, libm/libc parts linked)."""
    ram: int
    """.data + .bss + the stack's high-water mark measured in the run."""
    ram_static: int
    """.data + .bss (the harness's window, output and line buffers included, < 1 KB)."""
    stack: int
    """Most stack the run used [bytes] (painted and checked by the harness)."""
    segment: int
    """The recorded segment's bytes in flash (test data, not counted in ``flash``)."""
    workspace: int
    """sizeof(tsw_workspace) [bytes] (in .bss)."""
    arena: int
    """DAQP's static arena [bytes] (in .bss)."""


def build_firmware(export_dir: Path, seg: Segment, build_dir: Path, *,
                   warm_up: bool = True) -> Path:
    """Cross-compile the exported library with the harness and the segment; the ELF.
    ``warm_up``: the harness calls ``tsw_warm_up`` after ``tsw_reset``."""
    missing = tools_missing()
    if missing:
        raise BuildError(f"not found: {', '.join(missing)} (apt-get install "
                         "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)")
    build_dir.mkdir(parents=True, exist_ok=True)
    for name in ("startup.c", "link.ld", "harness.c"):
        (build_dir / name).write_text(_template(name))
    (build_dir / "segment.h").write_text(segment_header(seg))
    inc = ["-I", str(export_dir), "-I", str(export_dir / "daqp" / "include"), "-I",
           str(build_dir)]
    objs: list[str] = []
    daqp_srcs = sorted((export_dir / "daqp" / "src").glob("*.c"))
    jobs: list[tuple[list[str], str]] = []
    for src in daqp_srcs:
        jobs.append((["-include", "tsw_daqp_float.h", "-w", str(src)], f"daqp_{src.stem}.o"))
    jobs.append((["-Wall", "-DTSW_PROFILE", str(export_dir / "tsw_step.c")], "tsw_step.o"))
    for src in (export_dir / "tsw_arena.c", build_dir / "startup.c"):
        jobs.append((["-Wall", str(src)], f"{src.stem}.o"))
    jobs.append((["-Wall", *(["-DTSW_WARM_UP"] if warm_up else []),
                  str(build_dir / "harness.c")], "harness.o"))
    procs = []
    for extra, obj in jobs:
        cmd = [ARM_CC, *ARCH_FLAGS, *CFLAGS, *inc, "-c", *extra, "-o", str(build_dir / obj)]
        procs.append((cmd, subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                            stderr=subprocess.PIPE, text=True)))
        objs.append(str(build_dir / obj))
        if len(procs) >= 2:
            _wait(procs.pop(0))
    for p in procs:
        _wait(p)
    elf = build_dir / "harness.elf"
    run_tool([ARM_CC, *ARCH_FLAGS, "-nostartfiles", "--specs=nosys.specs", "-Wl,--gc-sections",
          "-T", str(build_dir / "link.ld"), *objs, "-lm", "-o", str(elf)], build_dir)
    return elf


def _wait(item: tuple[list[str], subprocess.Popen[str]]) -> None:
    cmd, proc = item
    _, err = proc.communicate()
    if proc.returncode != 0:
        tail = err.strip().splitlines()[-1:] or ["?"]
        raise BuildError(f"{cmd[0]} {cmd[-1]} failed: {tail[0]}")


def firmware_size(elf: Path, workspace: int, arena: int, stack: int) -> FirmwareSize:
    """Section sizes of the ELF (``arm-none-eabi-size -A``)."""
    res = subprocess.run([ARM_SIZE, "-A", str(elf)], capture_output=True, text=True,
                         check=True)
    sec: dict[str, int] = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sec[parts[0]] = int(parts[1])
    flash = sum(sec.get(s, 0) for s in (".isr_vector", ".text", ".ARM.exidx", ".data"))
    ram_static = sum(sec.get(s, 0) for s in (".data", ".bss"))
    return FirmwareSize(flash=flash, ram=ram_static + stack, ram_static=ram_static,
                        stack=stack, segment=sec.get(".segment", 0), workspace=workspace,
                        arena=arena)


@dataclass
class EmulatorRun:
    """Per-step results of one emulator run."""

    instructions: list[int]
    status: list[int]
    horizons: list[int]
    iterations: list[int]
    speeds: FloatArray
    angles: FloatArray
    ticks_per_instruction: float
    workspace: int
    arena: int
    arena_peak: int
    stack: int
    phases: dict[str, list[int]] = field(default_factory=dict)
    """Instructions of each phase per step: ``setup`` (horizon, heading filter),
    ``condensing``, ``rows`` (box and limit rows), ``solve`` (DAQP, both QPs when the
    hard one is infeasible), ``modules`` (guard, frame, module logic)."""


def run_qemu(elf: Path, timeout_s: float = 120.0) -> EmulatorRun:
    """Run the harness in QEMU (``-icount shift=0``, semihosting to a file); parse it."""
    with tempfile.TemporaryDirectory(prefix="tsw-qemu-") as tmp:
        out = Path(tmp) / "semihosting.txt"
        cmd = [QEMU, "-M", "netduinoplus2", "-nographic", "-monitor", "none",
               "-serial", "none", "-icount", "shift=0",
               "-semihosting-config", "enable=on,target=native,chardev=sh0",
               "-chardev", f"file,id=sh0,path={out}", "-kernel", str(elf)]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s,
                                 check=False)
        except subprocess.TimeoutExpired:
            raise BuildError(f"{QEMU}: no exit within {timeout_s:.0f} s") from None
        text = out.read_text() if out.exists() else ""
        if res.returncode != 0:
            raise BuildError(f"{QEMU} exited {res.returncode}: "
                             f"{(res.stderr.strip().splitlines() or ['?'])[-1]}")
    lines = [ln.split() for ln in text.splitlines() if ln.strip()]
    if len(lines) < 2:
        raise BuildError(f"{QEMU}: the harness wrote {len(lines)} lines")
    cal, ws, arena = (int(v, 16) for v in lines[0][:3])
    tpi = cal / CALIBRATION_INSTRUCTIONS
    steps = lines[1:-1]

    def fl(h: str) -> float:
        return float(struct.unpack("<f", int(h, 16).to_bytes(4, "little"))[0])

    n = (len(steps[0]) - 10) // 2
    phase_names = ("setup", "condensing", "rows", "solve", "modules")
    return EmulatorRun(
        instructions=[round(int(s[1], 16) / tpi) for s in steps],
        status=[int(s[7], 16) for s in steps], horizons=[int(s[8], 16) for s in steps],
        iterations=[int(s[9], 16) for s in steps],
        speeds=np.array([[fl(h) for h in s[10 : 10 + n]] for s in steps]),
        angles=np.array([[fl(h) for h in s[10 + n : 10 + 2 * n]] for s in steps]),
        ticks_per_instruction=tpi, workspace=ws, arena=arena,
        arena_peak=int(lines[-1][0], 16), stack=int(lines[-1][1], 16),
        phases={name: [round(int(s[2 + i], 16) / tpi) for s in steps]
                for i, name in enumerate(phase_names)})


@dataclass
class McuResult:
    """One horizon setting measured on the emulated MCU."""

    run: EmulatorRun
    size: FirmwareSize
    segment: Segment
    max_speed_diff: float
    """Largest |MCU - native| wheel speed over the segment [m/s]."""
    max_angle_diff: float
    """Largest |MCU - native| steering angle [rad]."""


def emulate(spec: ExportSpec, traj: Trajectory, work_dir: Path, *, steps: int | None = None,
            plant: str = "actuated", warm_up: bool = True,
            native: CTracker | None = None) -> McuResult:
    """Export, record a native closed-loop segment, cross-build, run in QEMU, compare
    (``warm_up``: both builds call ``tsw_warm_up`` at the start).  ``native``: an
    already built host library of ``spec`` to record with (its folder is cross-built)."""
    if native is not None and (native.spec != spec or native.warm_up != warm_up):
        raise ConfigError("native: built for another spec or warm-up setting")
    ctr = native if native is not None else CTracker(spec, work_dir / "export",
                                                     warm_up=warm_up)
    export_dir = ctr.folder
    seg = record_segment(ctr, spec.params, traj, plant=plant, steps=steps)
    elf = build_firmware(export_dir, seg, work_dir / "mcu", warm_up=warm_up)
    run = run_qemu(elf)
    if len(run.instructions) != len(seg.k):
        raise BuildError(f"the emulator ran {len(run.instructions)} of {len(seg.k)} steps")
    size = firmware_size(elf, run.workspace, run.arena, run.stack)
    return McuResult(run=run, size=size, segment=seg,
                     max_speed_diff=float(np.max(np.abs(run.speeds - seg.speeds))),
                     max_angle_diff=float(np.max(np.abs(run.angles - seg.angles))))
