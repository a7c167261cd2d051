"""Run animations: log reading, frame timing, GIF / MP4 writing, the CLI, MuJoCo video."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from triswerve.analysis.animate import (
    RobotTrack,
    animate_run,
    frame_times,
    load_track,
    render_frames,
    track_from_runlog,
)
from triswerve.analysis.video import (
    VideoUnavailable,
    check_video_suffix,
    render_video,
    rendering_available,
    write_frames,
)
from triswerve.cli import main
from triswerve.errors import LogError
from triswerve.robot.kinematics import inverse_kinematics_many
from triswerve.robot.params import RobotParams
from triswerve.sim.kinematic import KinematicPlant
from triswerve.sim.runlog import RunLog
from triswerve.sim.runner import run_closed_loop
from triswerve.types import BodyTwist, ControlCommand, ModuleStates, Pose, SolveInfo

try:
    import imageio_ffmpeg  # noqa: F401

    HAVE_FFMPEG = True
except ImportError:
    HAVE_FFMPEG = False


class FeedForward:
    """Applies the reference twist (no feedback): enough to make a log."""

    def __init__(self, params: RobotParams) -> None:
        self.params = params

    def reset(self, trajectory, initial_pose: Pose) -> None:  # type: ignore[no-untyped-def]
        self.traj = trajectory

    def compute(self, k: int, pose: Pose) -> tuple[ControlCommand, SolveInfo]:
        u = self.traj.controls[k]
        sp, an = inverse_kinematics_many(self.params, u)
        return (ControlCommand(BodyTwist.from_array(u), ModuleStates(sp, an)),
                SolveInfo(status="optimal", horizon=1, control_horizon=1, compute_time_s=0.0))


def arc_log(params: RobotParams, steps: int = 120) -> RunLog:
    from triswerve.geometry import se2_exp_step
    from triswerve.reference.trajectory import Trajectory

    dt = 0.01
    u = np.array([0.8, 0.0, 1.6])
    st = [np.zeros(3)]
    for _ in range(steps - 1):
        st.append(se2_exp_step(st[-1], u, dt))
    states = np.array(st)
    controls = np.tile(u, (steps, 1))
    traj = Trajectory(t=np.arange(steps) * dt, states=states, controls=controls,
                      kappa=np.full(steps, 2.0), s=np.arange(steps) * 0.8 * dt, dt=dt)
    return run_closed_loop(KinematicPlant(params), FeedForward(params), traj)


@pytest.fixture(scope="module")
def paper() -> RobotParams:
    return RobotParams.paper()


@pytest.fixture(scope="module")
def log_csv(tmp_path_factory: pytest.TempPathFactory, paper: RobotParams) -> Path:
    path = tmp_path_factory.mktemp("logs") / "run.csv"
    arc_log(paper).to_csv(path)
    return path


def test_load_track_reads_a_runlog_csv(log_csv: Path, paper: RobotParams) -> None:
    tr = load_track(log_csv)
    log = RunLog.from_csv(log_csv)
    np.testing.assert_array_equal(tr.poses, log.true_pose)
    np.testing.assert_array_equal(tr.module_angles, log.act_angle)
    np.testing.assert_array_equal(tr.module_speeds, log.act_speed)
    np.testing.assert_array_equal(tr.reference, log.ref_pose[:, :2])
    assert tr.n_modules == paper.n_modules
    mem = track_from_runlog(log)
    np.testing.assert_array_equal(mem.poses, tr.poses)


def test_load_track_accepts_a_minimal_log_and_names_bad_lines(tmp_path: Path) -> None:
    p = tmp_path / "min.csv"
    p.write_text("t,x,y,theta\n0,0,0,0\n0.1,0.1,0,0.1\n0.2,0.2,0.01,0.2\n")
    tr = load_track(p)
    assert len(tr) == 3 and tr.module_angles is None and tr.reference is None
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,theta\n0,0,0,0\n0.1,abc,0,0\n")
    with pytest.raises(LogError, match=r"bad\.csv:3: column 'x'.*'abc'"):
        load_track(bad)
    back = tmp_path / "back.csv"
    back.write_text("t,x,y,theta\n0,0,0,0\n0.1,0,0,0\n0.05,0,0,0\n")
    with pytest.raises(LogError, match=r"back\.csv:4: time 0.05 s does not increase"):
        load_track(back)
    nocol = tmp_path / "nocol.csv"
    nocol.write_text("t,x,y\n0,0,0\n")
    with pytest.raises(LogError, match="missing column"):
        load_track(nocol)


def test_frame_times_respect_fps_and_the_cap() -> None:
    t = np.arange(1001) * 0.01  # 10 s
    times, speed = frame_times(t, fps=20.0)
    assert len(times) == 201 and speed == 1.0
    np.testing.assert_allclose(np.diff(times), 0.05)
    times, speed = frame_times(t, fps=20.0, max_frames=101)
    assert len(times) == 101 and speed == pytest.approx(2.0)
    assert times[-1] == pytest.approx(10.0)


def test_frames_draw_the_steering_angles(paper: RobotParams) -> None:
    """Two tracks that differ only in the module angles give different frames."""
    t = np.array([0.0, 0.1])
    poses = np.zeros((2, 3))
    a = RobotTrack(t, poses, module_angles=np.zeros((2, 3)))
    b = RobotTrack(t, poses, module_angles=np.full((2, 3), math.pi / 2))
    fa = next(render_frames(a, paper, size_px=200))
    fb = next(render_frames(b, paper, size_px=200))
    assert fa.shape == (200, 200, 3) and fa.dtype == np.uint8
    assert np.count_nonzero(np.any(fa != fb, axis=2)) > 20


def test_module_count_must_match_the_robot(log_csv: Path) -> None:
    with pytest.raises(LogError, match="3 modules; robot 'swerve4' has 4"):
        next(render_frames(load_track(log_csv), RobotParams.swerve4()))


def test_animate_gif(log_csv: Path, paper: RobotParams, tmp_path: Path) -> None:
    out = tmp_path / "run.gif"
    done = []
    animate_run(load_track(log_csv), paper, out, fps=10.0, size_px=160,
                progress=lambda d, n, w: done.append((d, n)))
    im = Image.open(out)
    n_expected = len(frame_times(load_track(log_csv).t, 10.0)[0])
    assert im.size == (160, 160) and im.n_frames == n_expected
    assert done[-1] == (n_expected, n_expected)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif"]  # no temp files left


def test_mp4_needs_imageio_ffmpeg(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    frames = [np.zeros((32, 48, 3), np.uint8), np.full((32, 48, 3), 200, np.uint8)]
    out = tmp_path / "x.mp4"
    if HAVE_FFMPEG:
        write_frames(iter(frames), out, fps=10.0)
        head = out.read_bytes()[:12]
        assert head[4:8] == b"ftyp"
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # as if not installed
    with pytest.raises(VideoUnavailable, match="imageio-ffmpeg"):
        check_video_suffix(tmp_path / "y.mp4")
    with pytest.raises(VideoUnavailable, match=r"unsupported video format '\.avi'"):
        check_video_suffix(tmp_path / "y.avi")


def test_cli_animate(log_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli.gif"
    assert main(["animate", str(log_csv), "--out", str(out), "--fps", "5"]) == 0
    assert Image.open(out).n_frames == len(frame_times(load_track(log_csv).t, 5.0)[0])
    assert main(["animate", str(log_csv), "--out", str(tmp_path / "a.avi")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("triswerve animate: error:") and "avi" in err[-1]
    assert main(["animate", str(log_csv), "--robot", "swerve4", "--out", str(out)]) == 2


_GL_OK, _GL_WHY = rendering_available()


@pytest.mark.skipif(not _GL_OK, reason=f"no OpenGL backend for MuJoCo: {_GL_WHY}")
def test_mujoco_video_draws_the_robot_and_the_reference(log_csv: Path, paper: RobotParams,
                                                        tmp_path: Path) -> None:
    tr = load_track(log_csv)
    out = tmp_path / "v.gif"
    # Offset the reference so that it does not hide under the (identical) trail.
    ref = tr.reference + np.array([0.0, 0.15])  # type: ignore[operator]
    render_video(tr, paper, out, reference=ref, width=160, height=120, fps=5.0,
                 camera="overview")
    im = Image.open(out)
    assert im.size == (160, 120) and im.n_frames == len(frame_times(tr.t, 5.0)[0])
    im.seek(im.n_frames - 1)
    rgb = np.asarray(im.convert("RGB")).astype(int)
    # The reference line is drawn blue, the robot's trail orange.
    blue = (rgb[..., 2] > 150) & (rgb[..., 0] < 100)
    orange = (rgb[..., 0] > 150) & (rgb[..., 0] - rgb[..., 2] > 80)
    assert blue.sum() > 10 and orange.sum() > 10


def test_no_gl_backend_is_one_named_error(monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever the GL stack raises becomes VideoUnavailable with one line."""
    from triswerve.analysis import video
    from triswerve.sim.mujoco_model import import_mujoco

    mujoco = import_mujoco()

    def broken(*a: object, **k: object) -> None:
        raise mujoco.FatalError("an OpenGL platform library has not been loaded\nmore")

    monkeypatch.setattr(mujoco, "Renderer", broken)
    ok, why = video.rendering_available()
    assert not ok and "\n" not in why and "offscreen rendering unavailable" in why
