"""A handful of targeted mutants of triswerve's core maths and checks, each run against
the tests that should kill it.

Each mutant is one textual change of one source line (a sign, a bound, a rounding, a
norm).  The script copies ``src`` and ``tests`` into a temporary folder, applies one
mutant there (the working tree is never touched), runs the named tests with that copy
first on ``sys.path`` and reports whether the tests failed (*killed*) or passed
(*survived*); a mutant whose line no longer exists is reported *stale* (update this
list).  Exit status 1 when any mutant survived or is stale.

Usage::

    python scripts/mutants.py [--only NAME ...]

The last result is recorded in docs/mutants.md.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutant:
    name: str
    path: str
    """Source file, relative to the repository root."""
    old: str
    new: str
    tests: tuple[str, ...]
    why: str


MUTANTS = (
    Mutant("walls-2cm-deep", "src/triswerve/planning/collision.py",
           "hit = wall_clearance(self.map, x) < margin",
           "hit = wall_clearance(self.map, x) < margin - 0.02",
           ("tests/planning/test_walls.py", "tests/planning/test_collision.py"),
           "collides() lets the footprint 2 cm into a wall"),
    Mutant("horizon-rounds-down", "src/triswerve/control/horizon.py",
           "r = np.floor(v + 0.5)", "r = np.floor(v)",
           ("tests/control/test_horizon_rounding.py", "tests/control/test_dmpc.py"),
           "the curvature law rounds down instead of to nearest"),
    Mutant("yaw-accel-cap-40pc-looser", "src/triswerve/reference/speed_profile.py",
           "np.full(2, lim.max_yaw_accel)", "np.full(2, 1.4 * lim.max_yaw_accel)",
           ("tests/reference/test_profile_headroom.py", "tests/reference/test_speed_profile.py"),
           "the speed profile's yaw-acceleration cap 40 % looser than designed"),
    Mutant("fk-residual-mean-abs", "src/triswerve/robot/kinematics.py",
           "return u, np.sqrt(np.mean(misfit**2, axis=-1))",
           "return u, np.mean(np.abs(misfit), axis=-1)",
           ("tests/robot",), "the FK residual as mean absolute instead of RMS"),
    Mutant("wrap-angle-half-open-below", "src/triswerve/geometry.py",
           "return np.where(w == -np.pi, np.pi, w)", "return w",
           ("tests/test_wrap_angle.py",), "wrap_angle returns [-pi, pi) instead of (-pi, pi]"),
    Mutant("speed-polygon-circumscribed", "src/triswerve/control/constraints.py",
           "return normals, math.cos(math.pi / sides)", "return normals, 1.0",
           ("tests/control/test_guard_and_recovery.py", "tests/control/test_mpc_limits.py"),
           "the body-speed polygon circumscribes the circle (commands above the limit)"),
    Mutant("guard-not-counted", "src/triswerve/control/mpc.py",
           "guard = 1.0 if np.max(np.abs(u - u_qp)) > GUARD_TOL else 0.0", "guard = 0.0",
           ("tests/control/test_guard_and_recovery.py", "tests/control/test_fallback.py"),
           "the final guard's activations are not counted"),
    Mutant("error-cap-ignored", "src/triswerve/control/mpc.py",
           "if e_xy > self.error_cap:", "if False:",
           ("tests/control/test_guard_and_recovery.py", "tests/control/test_mpc_tracking.py"),
           "the QP is shown the full position error (no recovery cap)"),
)


def run_mutant(m: Mutant, work: Path) -> tuple[str, float]:
    """Apply ``m`` in the copy ``work``, run its tests, restore; (verdict, seconds)."""
    target = work / m.path
    text = target.read_text()
    if text.count(m.old) != 1:
        return "stale", 0.0
    target.write_text(text.replace(m.old, m.new))
    env = dict(os.environ, PYTHONPATH=str(work / "src"), MPLBACKEND="Agg",
               PYTHONDONTWRITEBYTECODE="1")
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                               *m.tests], cwd=work, env=env, capture_output=True, text=True)
    finally:
        target.write_text(text)
    return ("killed" if proc.returncode != 0 else "survived"), time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", help="run only these mutants (by name)")
    args = ap.parse_args(argv)
    chosen = [m for m in MUTANTS if not args.only or m.name in args.only]
    bad = 0
    with tempfile.TemporaryDirectory(prefix="triswerve-mutants-") as tmp:
        work = Path(tmp)
        for part in ("src", "tests", "pyproject.toml"):
            src = ROOT / part
            if src.is_dir():
                shutil.copytree(src, work / part, ignore=shutil.ignore_patterns("__pycache__"))
            else:
                shutil.copy2(src, work / part)
        for m in chosen:
            verdict, secs = run_mutant(m, work)
            bad += verdict != "killed"
            print(f"{verdict:8s} {m.name:28s} {secs:6.1f} s  {m.why}", flush=True)
    print(f"{len(chosen) - bad} of {len(chosen)} mutants killed")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
