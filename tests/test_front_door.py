"""``import triswerve`` is the front door: every advertised name resolves, and the heavy
modules (plants, plotting) load only when used."""

from __future__ import annotations

import subprocess
import sys

import pytest

import triswerve


def test_every_advertised_name_resolves() -> None:
    for name in triswerve.__all__:
        assert getattr(triswerve, name) is not None, name
    assert set(triswerve.__all__) <= set(dir(triswerve))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        triswerve.nope  # noqa: B018


def test_the_import_stays_light() -> None:
    code = ("import sys, triswerve; "
            "print(sorted(m for m in ('mujoco', 'matplotlib', 'rosbags', 'daqp') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
