"""Pose-log reading: each messy-log case is handled and reported, or rejected by line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from triswerve.analysis.pose_log import load_pose_log
from triswerve.errors import LogError


def _write(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "log.txt"
    f.write_text(text)
    return f


def test_clean_log_with_comments_whitespace_and_extra_columns(tmp_path: Path) -> None:
    f = _write(tmp_path, "# robot log\nt x y theta speed\n0.0 0 0 3.1 1\n\n0.01 0.01 0 -3.1 1\n")
    log = load_pose_log(f)
    np.testing.assert_allclose(log.t, [0.0, 0.01])
    # Heading unwrapped across the +-pi seam.
    assert abs(log.poses[1, 2] - log.poses[0, 2]) < 0.1
    assert log.duplicates_dropped == 0 and not log.reordered and log.gaps == ()


def test_exact_duplicates_are_dropped_and_counted(tmp_path: Path) -> None:
    f = _write(tmp_path, "t,x,y,theta\n0,0,0,0\n0.1,1,0,0\n0.1,1,0,0\n0.2,2,0,0\n")
    log = load_pose_log(f)
    assert log.duplicates_dropped == 1
    assert len(log.t) == 3


def test_conflicting_duplicate_is_rejected_naming_both_lines(tmp_path: Path) -> None:
    f = _write(tmp_path, "t,x,y,theta\n0,0,0,0\n0.1,1,0,0\n0.1,1.5,0,0\n")
    with pytest.raises(LogError, match=r"log.txt:4: .* repeats line 3"):
        load_pose_log(f)


def test_unsorted_rejected_unless_sort(tmp_path: Path) -> None:
    f = _write(tmp_path, "t,x,y,theta\n0,0,0,0\n0.2,2,0,0\n0.1,1,0,0\n")
    with pytest.raises(LogError, match=r"log.txt:4: time 0.1 s goes backwards"):
        load_pose_log(f)
    log = load_pose_log(f, sort=True)
    assert log.reordered
    np.testing.assert_allclose(log.poses[:, 0], [0, 1, 2])


def test_gaps_are_reported(tmp_path: Path) -> None:
    rows = "".join(f"{t:.2f},{t},0,0\n" for t in [0, 0.01, 0.02, 0.03, 0.5, 0.51, 0.52])
    log = load_pose_log(_write(tmp_path, "t,x,y,theta\n" + rows))
    assert log.gaps == ((0.03, 0.5),)
    assert log.median_dt == pytest.approx(0.01)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("t,x,y\n0,0,0\n", "missing column"),
        ("t,x,y,theta\n0,0,0,0\n0.1,a,0,0\n", r":3: column x: expected a number"),
        ("t,x,y,theta\n0,0,0,0\n0.1,nan,0,0\n", r":3: column x: expected a finite"),
        ("t,x,y,theta\n0,0,0,0\n0.1,1,0\n", r":3: expected 4 fields"),
        ("t,x,y,theta\n0,0,0,0\n", "at least 2 distinct"),
    ],
)
def test_bad_logs(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(LogError, match=message):
        load_pose_log(_write(tmp_path, text))
