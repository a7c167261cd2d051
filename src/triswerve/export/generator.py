"""``export_c``: write the C99 float32 library of the body model's tracker step.

The C step (``templates/tsw_step.c``) mirrors :meth:`triswerve.control.mpc.LtvMpc.compute`
for the body model along the reference; what varies between robots and configs is a
header of constants, ``tsw_config.h``, written here.  The horizon law is tabulated as
the curvatures at which Np steps up (found by bisection on :meth:`HorizonLaw.horizon`
itself, in double), so the firmware compares instead of evaluating exponentials and
rounds exactly where Python does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from triswerve.control.config import TrackerConfig
from triswerve.control.constraints import ROW_STEPS, polygon_normals
from triswerve.control.dmpc import horizon_law
from triswerve.control.horizon import HorizonLaw
from triswerve.control.mpc import HEADING_GAIN, HEADING_RECOVERY_RAD
from triswerve.errors import ConfigError
from triswerve.io import atomic_open
from triswerve.robot.modules import ModuleCommandConfig
from triswerve.robot.params import RobotParams
from triswerve.types import DEFAULT_DT

TEMPLATE_FILES = ("tsw_step.c", "tsw_step.h", "tsw_arena.c", "tsw_arena.h",
                  "tsw_daqp_float.h", "Makefile")
"""Files copied as they are from the package's templates."""
DAQP_SOURCES = ("api.c", "auxiliary.c", "avi.c", "bnb.c", "daqp.c", "daqp_prox.c",
                "eq_elim.c", "factorization.c", "hierarchical.c", "presolve.c", "utils.c")
"""DAQP 0.11.0's C sources (MIT, vendored with their licence in ``export/daqp``)."""
DAQP_VERSION = "0.11.0"


@dataclass(frozen=True)
class ExportSpec:
    """What one export fixes: the robot, the tracker settings, the horizon and T."""

    params: RobotParams
    config: TrackerConfig
    controller: str = "dmpc"
    """``"dmpc"`` (curvature law) or ``"mpc"`` (fixed ``config.prediction_horizon``)."""
    dt: float = DEFAULT_DT
    """Control period [s]."""

    def __post_init__(self) -> None:
        cfg = self.config
        if self.controller not in ("dmpc", "mpc"):
            raise ConfigError(f"controller: expected 'dmpc' or 'mpc', got {self.controller!r}")
        if cfg.model != "body":
            raise ConfigError(f"tracker.model: export-c supports the body model only, "
                              f"got {cfg.model!r}")
        if cfg.linearisation != "reference":
            raise ConfigError("tracker.linearisation: export-c supports 'reference' only, "
                              f"got {cfg.linearisation!r}")
        if cfg.increments != "total":
            raise ConfigError("tracker.increments: export-c supports 'total' only, "
                              f"got {cfg.increments!r}")
        if cfg.solver != "daqp":
            raise ConfigError(f"tracker.solver: export-c uses DAQP, got {cfg.solver!r}")
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ConfigError(f"dt: expected a number > 0, got {self.dt!r}")
        if self.controller == "dmpc" and cfg.dmpc.lookahead_steps > cfg.dmpc.np_max:
            raise ConfigError(
                f"tracker.dmpc.lookahead: export-c streams Np_max samples, so the "
                f"look-ahead must be <= np_max ({cfg.dmpc.np_max}), got "
                f"{cfg.dmpc.lookahead_steps}")

    @property
    def np_range(self) -> tuple[int, int]:
        """(Np_min, Np_max) [steps]."""
        if self.controller == "dmpc":
            return self.config.dmpc.np_min, self.config.dmpc.np_max
        n = self.config.prediction_horizon
        return n, n

    @property
    def nc_cap(self) -> int:
        """Nc = min(this, Np); 0 means Nc = Np."""
        nc = (self.config.dmpc.control_horizon if self.controller == "dmpc"
              else self.config.control_horizon)
        return 0 if nc is None else int(nc)

    @property
    def nc_max(self) -> int:
        """Largest Nc [steps]."""
        cap, np_max = self.nc_cap, self.np_range[1]
        return np_max if cap == 0 else min(cap, np_max)

    @property
    def lookahead(self) -> int:
        """Curvature samples scanned for the horizon [steps]."""
        return self.config.dmpc.lookahead_steps if self.controller == "dmpc" else 1


def kappa_thresholds(law: HorizonLaw) -> list[float]:
    """For Np = Np_min + 1 .. Np_max the smallest |kappa| at which ``law.horizon`` gives
    at least that Np (inf where it never does), by bisection in double."""
    out: list[float] = []
    hi_k = law.kappa_max
    while int(law.horizon(hi_k)) < law.np_max and hi_k < 1e6:
        hi_k *= 2.0
    for n in range(law.np_min + 1, law.np_max + 1):
        if int(law.horizon(hi_k)) < n:
            out.append(math.inf)
            continue
        lo, hi = 0.0, hi_k
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if int(law.horizon(mid)) >= n:
                hi = mid
            else:
                lo = mid
            if hi - lo <= 4e-16 * max(hi, 1e-300):
                break
        out.append(hi)
    return out


def _f(v: float) -> str:
    """A float literal (float32 after the compiler's rounding)."""
    if math.isinf(v):
        return "1e30f"
    return f"{float(v):.9g}f" if "e" in f"{float(v):.9g}" or "." in f"{float(v):.9g}" \
        else f"{float(v):.1f}f"


def _array(name: str, values: list[float] | np.ndarray) -> str:
    vals = ", ".join(_f(float(v)) for v in np.asarray(values, dtype=float).reshape(-1))
    return f"static const float {name}[] = {{{vals}}};"


def arena_bytes(nz: int, nrows: int) -> int:
    """Bytes of DAQP's arena for the largest QP (nz variables, all simple-bounded, and
    nrows general rows): the allocations of ``allocate_daqp_workspace`` and
    ``allocate_daqp_ldp`` (DAQP 0.11.0, no soft weights, no equalities), each rounded
    to 8 bytes, plus 10 % and 512 bytes.  The tests check the measured peak against it;
    were it ever short, the solve fails and the step's fallback runs."""
    n, m = nz, nz + nrows
    work = [n + 1] * 6 + [(n + 1) * (n + 2) // 2, n, n, n]
    ldp = [m, n * (m - n), m - n, m, m, m, (n + 1) * n // 2, n]
    need = sum((4 * c + 7) // 8 * 8 for c in work + ldp)
    return (int(1.1 * need) + 512 + 7) // 8 * 8


def config_header(spec: ExportSpec) -> str:
    """The text of ``tsw_config.h``."""
    p, cfg = spec.params, spec.config
    lim = p.limits
    dt = spec.dt
    n = p.n_modules
    np_min, np_max = spec.np_range
    nc_max = spec.nc_max
    nr = min(nc_max, ROW_STEPS)
    normals, face = polygon_normals()
    npoly = normals.shape[0]
    rows_per_step = 2 * npoly + 1 + 3 * n
    nrows_max = nr * (rows_per_step + 1)  # + the heading-recovery row
    nu_max = 3 * nc_max
    if spec.controller == "dmpc":
        thresh = kappa_thresholds(horizon_law(cfg.dmpc))
    else:
        thresh = []
    acc = max(1.0 - lim.reference_fraction, 0.2) * lim.max_yaw_accel
    srt = lim.max_steer_rate * dt
    pos = np.asarray(p.module_positions, dtype=float)
    rest = ModuleCommandConfig().rest_speed
    arena = arena_bytes(nu_max + 1, 2 * nrows_max)
    lines = [
        "/* Generated by triswerve export-c: constants of one robot and tracker config. */",
        "#ifndef TSW_CONFIG_H", "#define TSW_CONFIG_H", "",
        f"/* robot {p.name!r}, controller {spec.controller}, T = {dt} s */",
        f"#define TSW_N_MODULES {n}",
        f"#define TSW_NP_MIN {np_min}",
        f"#define TSW_NP_MAX {np_max}",
        f"#define TSW_NC_MAX {nc_max}",
        f"#define TSW_NC_CAP {spec.nc_cap}",
        f"#define TSW_LOOKAHEAD {spec.lookahead}",
        f"#define TSW_NU_MAX {nu_max}",
        f"#define TSW_NZ_MAX {nu_max + 1}",
        f"#define TSW_ROW_STEPS {ROW_STEPS}",
        f"#define TSW_NPOLY {npoly}",
        f"#define TSW_NROWS_MAX {nrows_max}",
        f"#define TSW_NROWS_SOFT {2 * nrows_max}",
        f"#define TSW_ARENA_BYTES {arena}",
        f"#define TSW_DT {_f(dt)}",
        f"#define TSW_BODY_SPEED {_f(lim.max_body_speed)}",
        f"#define TSW_YAW_RATE {_f(lim.max_yaw_rate)}",
        f"#define TSW_VCAP {_f(lim.max_body_speed * face)}",
        f"#define TSW_ACAP {_f(lim.max_body_accel * dt * face)}",
        f"#define TSW_WHEEL_SPEED {_f(lim.max_wheel_speed)}",
        f"#define TSW_COS_SRT {_f(math.cos(srt))}",
        f"#define TSW_AWT {_f(lim.max_wheel_accel * dt)}",
        f"#define TSW_STEER_STEP {_f(srt)}",
        f"#define TSW_WHEEL_DV {_f(lim.max_wheel_accel * dt)}",
        f"#define TSW_REST_SPEED {_f(rest)}",
        f"#define TSW_HEADING_GAIN {_f(HEADING_GAIN)}",
        f"#define TSW_RECOVERY_RAD {_f(HEADING_RECOVERY_RAD)}",
        f"#define TSW_RECOVERY_ACC {_f(acc)}",
        f"#define TSW_ERROR_CAP {_f(cfg.error_cap)}",
        f"#define TSW_SLACK_SCALE {_f(1.0 / math.sqrt(cfg.slack_weight))}",
        "",
        _array("tsw_q", list(cfg.body.q)),
        _array("tsw_r", list(cfg.body.r)),
        _array("tsw_s", list(cfg.body.s)),
        _array("tsw_bound", [lim.max_body_accel * dt, lim.max_body_accel * dt,
                             lim.max_yaw_accel * dt]),
        _array("tsw_px", pos[:, 0]),
        _array("tsw_py", pos[:, 1]),
        _array("tsw_sin_steps", [math.sin((j + 1) * srt) for j in range(nr)]),
        f"static const float tsw_poly[{npoly}][2] = {{"
        + ", ".join(f"{{{_f(a)}, {_f(b)}}}" for a, b in normals) + "};",
        "/* |kappa| at which Np steps up to NP_MIN + 1, ... (DMPC's law, exact in double) */",
        f"static const float tsw_kappa_thresh[{max(np_max - np_min, 1)}] = {{"
        + ", ".join(_f(t) for t in (thresh or [math.inf])) + "};",
        "", "#endif /* TSW_CONFIG_H */", "",
    ]
    return "\n".join(lines)


def _template(name: str) -> str:
    return resources.files("triswerve.export").joinpath("templates", name).read_text()


def readme_text(spec: ExportSpec) -> str:
    """The exported README (what the step reproduces, how to build and call it)."""
    text = _template("README.md.in")
    np_min, np_max = spec.np_range
    return (text.replace("@ROBOT@", spec.params.name)
            .replace("@CONTROLLER@", spec.controller)
            .replace("@NP@", f"{np_min}..{np_max}" if np_min != np_max else str(np_max))
            .replace("@NC@", str(spec.nc_max) if spec.nc_cap else "Np")
            .replace("@NP_MAX@", str(np_max))
            .replace("@DT@", str(spec.dt))
            .replace("@DAQP@", DAQP_VERSION))


def export_c(spec: ExportSpec, out: str | Path) -> list[Path]:
    """Write the library into ``out`` (created; files replaced one by one, each written
    under a temporary name first).  Returns the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def put(rel: str, text: str) -> None:
        target = out / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        with atomic_open(target) as f:
            f.write(text)
        written.append(target)

    put("tsw_config.h", config_header(spec))
    for name in TEMPLATE_FILES:
        put(name, _template(name))
    put("README.md", readme_text(spec))
    daqp = resources.files("triswerve.export").joinpath("daqp")
    put("daqp/LICENSE", daqp.joinpath("LICENSE").read_text())
    for name in DAQP_SOURCES:
        put(f"daqp/src/{name}", daqp.joinpath("src", name).read_text())
    for entry in daqp.joinpath("include").iterdir():
        if entry.name.endswith(".h"):
            put(f"daqp/include/{entry.name}", entry.read_text())
    return written
