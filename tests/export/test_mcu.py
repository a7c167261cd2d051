"""The exported C step cross-compiled for a Cortex-M4F and run in QEMU.

Skipped only when the ARM toolchain or QEMU is missing *and* TRISWERVE_REQUIRE_MCU is
unset (CI sets it and installs the tools, so there the test always runs).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from triswerve.control.config import TrackerConfig
from triswerve.export.generator import ExportSpec
from triswerve.export.mcu import REQUIRE_ENV, emulate, mcu_required, tools_missing
from triswerve.reference.builtin import builtin_trajectory

_missing = tools_missing() + [t for t in ("gcc", "make") if shutil.which(t) is None]
if _missing and mcu_required():
    raise RuntimeError(f"{REQUIRE_ENV} is set but {', '.join(_missing)} is missing")
pytestmark = pytest.mark.skipif(bool(_missing), reason=f"missing: {', '.join(_missing)}")


def test_mcu_run_matches_native_and_fits(paper, ctracker, tmp_path: Path) -> None:
    res = emulate(ExportSpec(paper, TrackerConfig()), builtin_trajectory("figure-eight", paper),
                  tmp_path, steps=100, native=ctracker)
    run = res.run
    assert len(run.instructions) == 100
    # The calibration loop: the netduinoplus2's SysTick runs at 168 MHz of a 1 GHz
    # virtual instruction clock.
    assert run.ticks_per_instruction == pytest.approx(0.168, rel=1e-3)
    # Same commands as the native build (another compiler and libm: round-off only).
    assert res.max_speed_diff <= 1e-4
    assert res.max_angle_diff <= 1e-4
    assert run.horizons == res.segment.horizons
    assert set(run.status) == {0}
    # Every phase was timed and they add up to the step (probe overhead aside).
    total = np.sum([run.phases[k] for k in run.phases], axis=0)
    assert np.all(np.abs(total - np.array(run.instructions)) <= 200)
    assert min(run.phases["solve"]) > 0 and min(run.phases["condensing"]) > 0
    # Memory: the static workspace and arena, measured stack; the targets of the task.
    assert 0 < run.arena_peak <= run.arena
    assert 0 < run.stack < 8192
    assert res.size.ram <= 64 * 1024
    assert res.size.flash <= 128 * 1024
    assert res.size.segment > 0
