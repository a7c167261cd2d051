"""CSV trajectories and paths: loading, resampling, round trip, and clear errors."""

import numpy as np
import pytest

from triswerve.errors import TrajectoryError
from triswerve.geometry import se2_exp_step
from triswerve.reference import (
    TRAJECTORY_COLUMNS,
    builtin_trajectory,
    load_trajectory,
    write_trajectory_csv,
)
from triswerve.robot.params import RobotParams

PAPER = RobotParams.paper()

# (file text, substrings the error must contain); "{f}" is the file's path.
BAD_CSV = {
    "nan": ("x,y\n0,0\nnan,1\n", ["{f}:3", "column 'x'", "finite number", "nan"]),
    "text": ("x,y\n0,0\n1,abc\n", ["{f}:3", "column 'y'", "expected a number", "abc"]),
    "time": ("t,x,y,theta\n0,0,0,0\n0.1,1,0,0\n0.1,2,0,0\n",
             ["{f}:4", "column 't'", "increasing time", "line 3"]),
    "one_point": ("x,y\n1,1\n1,1\n", ["{f}", "at least 2 distinct points"]),
    "columns": ("a,b\n1,2\n3,4\n", ["{f}", "missing columns x,y", "t,x,y,theta"]),
    "empty": ("", ["{f}", "empty file", "x,y[,theta]"]),
    "ragged": ("x,y\n0,0\n1\n", ["{f}:3", "expected 2 values"]),
    "header_only": ("# comment\nx,y\n", ["{f}", "no data rows", "line 2"]),
}


@pytest.mark.parametrize("case", sorted(BAD_CSV))
def test_bad_csv_names_file_line_and_expectation(tmp_path, case):
    text, parts = BAD_CSV[case]
    f = tmp_path / f"{case}.csv"
    f.write_text(text)
    with pytest.raises(TrajectoryError) as e:
        load_trajectory(str(f), PAPER)
    msg = str(e.value)
    assert "\n" not in msg
    for p in parts:
        assert p.format(f=f) in msg, (p, msg)


def test_missing_file_and_speed_on_timed_file(tmp_path):
    with pytest.raises(TrajectoryError, match="no such file"):
        load_trajectory(str(tmp_path / "nope.csv"), PAPER)
    f = tmp_path / "timed.csv"
    f.write_text("t,x,y,theta\n0,0,0,0\n1,1,0,0\n")
    with pytest.raises(TrajectoryError, match="applies only to paths"):
        load_trajectory(str(f), PAPER, speed=0.5)


def test_round_trip_of_a_written_trajectory(tmp_path):
    """trajectory.csv loads back as a time-stamped trajectory: same states (1e-9),
    controls re-derived from them (1e-7, from the 12 written digits / dt)."""
    traj = builtin_trajectory("figure-eight", PAPER)
    f = tmp_path / "trajectory.csv"
    write_trajectory_csv(f, traj)
    assert f.read_text().splitlines()[0] == ",".join(TRAJECTORY_COLUMNS)
    back = load_trajectory(str(f), PAPER)
    assert len(back) == len(traj)
    np.testing.assert_allclose(back.states, traj.states, atol=1e-9)
    np.testing.assert_allclose(back.controls[:-1], traj.controls[:-1], atol=1e-7)
    np.testing.assert_allclose(back.kappa[2:-2], traj.kappa[2:-2], atol=1e-3)


def test_timed_csv_is_resampled_with_unwrapped_headings(tmp_path):
    """A 20 Hz log of a circle with wrapped headings -> 100 Hz, continuous theta."""
    t = np.arange(0, 4.0001, 0.05)
    a = 1.5 * t
    x, y, th = np.sin(a), 1 - np.cos(a), np.angle(np.exp(1j * a))
    f = tmp_path / "log.csv"
    rows = "\n".join(f"{ti:.6f},{xi:.12f},{yi:.12f},{ti2:.12f}"
                     for ti, xi, yi, ti2 in zip(t, x, y, th, strict=True))
    f.write_text("# recorded\nt,x,y,theta\n" + rows + "\n")
    # 1.5 m/s on a 1 m circle is 2.25 m/s^2 of lateral (and body) acceleration: past the
    # paper robot's 2, which a time-stamped file must respect (the bad-input catalogue).
    traj = load_trajectory(str(f), PAPER.with_limits(max_lateral_accel=2.5,
                                                     max_body_accel=2.5))
    assert traj.dt == 0.01 and traj.duration == pytest.approx(4.0)
    assert np.max(np.abs(np.diff(traj.states[:, 2]))) < 0.02
    assert traj.states[-1, 2] == pytest.approx(6.0, abs=1e-6)
    # Cubic interpolation of a 20 Hz circle: within 1e-4 m of it.
    r = np.hypot(traj.states[:, 0], traj.states[:, 1] - 1.0)
    np.testing.assert_allclose(r, 1.0, atol=1e-4)
    replay = se2_exp_step(traj.states[:-1], traj.controls[:-1], traj.dt)
    np.testing.assert_allclose(replay, traj.states[1:], atol=1e-12)
    # kappa is that of the resampled path (cubic in time through 20 Hz samples): 0.1 %
    # inside, 0.4 % at the not-a-knot ends.
    np.testing.assert_allclose(traj.kappa[5:-5], 1.0, rtol=1e-3)
    np.testing.assert_allclose(traj.kappa, 1.0, rtol=5e-3)


def test_path_csv_with_theta_keeps_headings(tmp_path):
    u = np.linspace(0, 2, 81)
    f = tmp_path / "path.csv"
    f.write_text("x,y,theta\n" + "\n".join(f"{v},{0.2 * v * v},{0.3 * v}" for v in u) + "\n")
    traj = load_trajectory(str(f), PAPER, speed=0.8)
    assert np.max(traj.speed) <= 0.8 * (1 + 1e-9)
    assert traj.states[0, 2] == pytest.approx(0.0, abs=1e-12)
    assert traj.states[-1, 2] == pytest.approx(0.6, abs=1e-12)
    np.testing.assert_allclose(traj.states[-1, :2], [2.0, 0.8], atol=1e-9)
