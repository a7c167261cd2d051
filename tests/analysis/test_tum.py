"""TUM files (t x y z qx qy qz qw): yaw from the quaternion, written and read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from triswerve.analysis.animate import load_track
from triswerve.analysis.pose_log import load_pose_log
from triswerve.analysis.tum import write_tum
from triswerve.errors import LogError
from triswerve.geometry import quaternion_from_yaw, wrap_angle, yaw_from_quaternion


def test_yaw_of_tilted_and_unnormalised_quaternions() -> None:
    yaw = np.linspace(-3.1, 3.1, 13)
    q = quaternion_from_yaw(yaw)
    assert np.allclose(yaw_from_quaternion(*(2.5 * q).T), yaw, atol=1e-12)
    # A 0.1 rad roll after the yaw (q = q_yaw * q_roll) keeps the yaw (z-y-x Euler).
    r = np.array([np.sin(0.05), 0.0, 0.0, np.cos(0.05)])
    x1, y1, z1, w1 = q.T
    x2, y2, z2, w2 = r
    qr = np.column_stack([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                          w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                          w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                          w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])
    assert np.allclose(yaw_from_quaternion(*qr.T), yaw, atol=1e-12)


def test_tum_round_trip_and_animate(tmp_path: Path) -> None:
    t = 1.7e3 + np.arange(50) * 0.05
    poses = np.column_stack([np.cos(t), np.sin(t), np.unwrap(np.mod(t + 1.5, 2 * np.pi))])
    path = tmp_path / "run.tum"
    write_tum(path, t, poses)
    log = load_pose_log(path)
    assert np.allclose(log.t, t, atol=1e-9)
    assert np.allclose(log.poses[:, :2], poses[:, :2], atol=1e-8)
    # The yaw comes back continuous, up to a whole turn (the quaternion has no turn count).
    assert np.allclose(wrap_angle(log.poses[:, 2] - poses[:, 2]), 0.0, atol=1e-8)
    assert np.all(np.abs(np.diff(log.poses[:, 2]) - 0.05) < 1e-8)
    track = load_track(path)
    assert np.allclose(track.poses, log.poses, atol=0) and track.module_angles is None


@pytest.mark.parametrize(("text", "message"), [
    ("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0\n", r"run.tum:2: expected 8 fields"),
    ("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 0\n", r"run.tum:2: the quaternion qx qy qz qw is zero"),
    ("0 0 0 0 0 0 0 1\n1 0 nan 0 0 0 0 1\n", r"run.tum:2: field y: expected a finite"),
    ("# c\n1 0 0 0 0 0 0 1\n0 1 0 0 0 0 0 1\n", r"run.tum:3: time 0 s goes backwards"),
])
def test_bad_tum_names_the_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "run.tum"
    path.write_text(text)
    with pytest.raises(LogError, match=message):
        load_pose_log(path)
