"""Offscreen MuJoCo video of a run, and the frame writer shared with the animation.

The video is a *replay*: each frame places the generated robot model
(:mod:`triswerve.sim.mujoco_model`) at the logged pose with the logged steering angles
and wheel rotation (integrated from the logged wheel speeds), so a log from any plant
(kinematic, actuated, mujoco, or a real robot with module columns) can be rendered.
The reference path (blue) and the robot's own trail (orange) are drawn as extra line
geoms in the scene (``mjv_connector``).

The OpenGL backend is MuJoCo's ``MUJOCO_GL``, fixed when ``mujoco`` is first imported:
:func:`triswerve.sim.mujoco_model.import_mujoco` defaults it to ``egl`` on a Linux
machine without a display.  EGL needs ``libegl1`` (Debian/Ubuntu), OSMesa needs
``libosmesa6`` and ``MUJOCO_GL=osmesa``.  When no backend works, :func:`render_video`
raises :class:`VideoUnavailable` with one line saying so.

Formats: ``.gif`` through Pillow (frames held in memory, hence the frame cap), ``.mp4``
(H.264) through imageio-ffmpeg when it is installed.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from triswerve.analysis.robot_track import RobotTrack, frame_times
from triswerve.errors import VideoUnavailable
from triswerve.io import ProgressFn, atomic_path, no_progress
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray

if TYPE_CHECKING:
    from mujoco import MjModel, Renderer

VIDEO_SUFFIXES = (".gif", ".mp4")


def check_video_suffix(out: str | Path) -> None:
    """Raise :class:`VideoUnavailable` unless ``out`` ends in a supported suffix and, for
    ``.mp4``, imageio-ffmpeg is installed (checked before any rendering starts)."""
    suffix = Path(out).suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise VideoUnavailable(f"{out}: unsupported video format '{suffix}'; expected "
                               f"{' or '.join(VIDEO_SUFFIXES)}")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise VideoUnavailable(
                f"{out}: writing MP4 needs the 'imageio-ffmpeg' package "
                "(pip install imageio-ffmpeg); write a .gif instead"
            ) from None


def write_frames(frames: Iterable[np.ndarray], out: str | Path, *, fps: float) -> Path:
    """Encode RGB frames (uint8, (H, W, 3), all the same size) to ``out``, atomically.

    ``.gif``: Pillow, each frame quantised to an adaptive 256-colour palette.
    ``.mp4``: H.264 / yuv420p through imageio-ffmpeg (frame sides must be even).
    """
    out = Path(out)
    check_video_suffix(out)
    with atomic_path(out, suffix=out.suffix) as tmp:
        if out.suffix.lower() == ".gif":
            _write_gif(frames, tmp, fps)
        else:
            _write_mp4(frames, tmp, fps)
    return out


def _write_gif(frames: Iterable[np.ndarray], path: Path, fps: float) -> None:
    from PIL import Image

    images = [Image.fromarray(np.ascontiguousarray(f)).quantize(
        colors=256, method=Image.Quantize.MEDIANCUT) for f in frames]
    if not images:
        raise VideoUnavailable(f"{path}: no frames to write")
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000.0 / fps), loop=0, optimize=False)


def _write_mp4(frames: Iterable[np.ndarray], path: Path, fps: float) -> None:
    import imageio_ffmpeg

    writer: Any = None
    try:
        for f in frames:
            if writer is None:
                h, w = f.shape[:2]
                writer = imageio_ffmpeg.write_frames(
                    str(path), (w, h), fps=fps, codec="libx264", pix_fmt_in="rgb24",
                    pix_fmt_out="yuv420p", macro_block_size=2, output_params=["-f", "mp4"],
                    ffmpeg_log_level="error")
                writer.send(None)  # start the encoder
            writer.send(np.ascontiguousarray(f, dtype=np.uint8))
    finally:
        if writer is not None:
            writer.close()
    if writer is None:
        raise VideoUnavailable(f"{path}: no frames to write")


def gl_backend() -> str:
    """The ``MUJOCO_GL`` backend in use (``egl``, ``osmesa``, ``glfw``, ...)."""
    from triswerve.sim.mujoco_model import import_mujoco

    import_mujoco()
    return os.environ.get("MUJOCO_GL", "glfw") or "glfw"


def make_renderer(model: MjModel, width: int, height: int) -> Renderer:
    """A ``mujoco.Renderer``, or :class:`VideoUnavailable` naming the backend and the fix."""
    from triswerve.sim import mujoco_model

    mujoco = mujoco_model.import_mujoco()
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as e:  # the GL stacks raise anything from ImportError to FatalError
        backend = os.environ.get("MUJOCO_GL", "") or "glfw (default)"
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        if mujoco_model.GL_PROBLEM is not None:
            backend, first = "disable", mujoco_model.GL_PROBLEM
        raise VideoUnavailable(
            f"offscreen rendering unavailable (MUJOCO_GL={backend}: {first}); install "
            "libegl1 and set MUJOCO_GL=egl, or libosmesa6 and MUJOCO_GL=osmesa"
        ) from None


def rendering_available(width: int = 64, height: int = 64) -> tuple[bool, str]:
    """Whether offscreen rendering works in this process, and why not if it does not."""
    from triswerve.sim.mujoco_model import import_mujoco

    mujoco = import_mujoco()
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="sphere" size="0.1"/></worldbody></mujoco>')
    try:
        r = make_renderer(model, width, height)
    except VideoUnavailable as e:
        return False, str(e)
    r.close()
    return True, gl_backend()


def _polyline(points: FloatArray, max_points: int) -> FloatArray:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) > max_points:
        p = p[np.linspace(0, len(p) - 1, max_points).round().astype(int)]
    return p


def _add_polyline(mujoco: Any, scene: Any, pts: FloatArray, width: float,
                  rgba: FloatArray, z: float) -> None:
    """Append line segments joining ``pts`` to the scene (as far as it has room).

    Lines (``width`` in pixels) rather than capsules: a software GL renders a few
    hundred tessellated capsules ten times slower than the whole robot.
    """
    line = mujoco.mjtGeom.mjGEOM_LINE
    ident = np.eye(3).ravel()
    zero = np.zeros(3)
    for a, b in itertools.pairwise(pts):
        if scene.ngeom >= scene.maxgeom:
            return
        if a[0] == b[0] and a[1] == b[1]:
            continue
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, line, zero, zero, ident, rgba.astype(np.float32))
        mujoco.mjv_connector(g, line, width, np.array([a[0], a[1], z]), np.array([b[0], b[1], z]))
        scene.ngeom += 1


def render_video_frames(track: RobotTrack, params: RobotParams, *,
                        reference: FloatArray | None = None, width: int = 640,
                        height: int = 480, fps: float = 25.0, speed: float = 1.0,
                        camera: str = "follow", max_frames: int = 600,
                        progress: ProgressFn = no_progress) -> Iterator[NDArray[np.uint8]]:
    """Yield RGB frames (uint8, (height, width, 3)) of the replayed run.

    Parameters
    ----------
    track : RobotTrack
        The run (poses; module angles / speeds when present, else modules at 0, still).
    params : RobotParams
        The robot to draw (its module count must match the log's).
    reference : array (M, 2), optional
        Path drawn on the floor (blue); default ``track.reference``.  The robot's own
        trail is drawn in orange.
    width, height : int
        Frame size [pixels] (at most 1920 x 1080, the model's offscreen buffer).
    fps, speed, max_frames
        See :func:`triswerve.analysis.robot_track.frame_times`.
    camera : str
        ``"follow"`` (oblique, centred on the robot) or ``"overview"`` (top-down, the
        whole run in view).

    Raises
    ------
    VideoUnavailable
        When no OpenGL backend works here.
    """
    from triswerve.sim.mujoco_model import compile_model, import_mujoco

    _check_video_request(track, params, camera, width, height)
    mujoco = import_mujoco()
    rm = compile_model(params)
    model = rm.model
    data = mujoco.MjData(model)
    renderer = make_renderer(model, width, height)
    try:
        times, _ = frame_times(track.t, fps, speed, max_frames)
        idx = np.clip(np.searchsorted(track.t, times + 1e-9, side="right") - 1, 0, len(track) - 1)
        spin = _wheel_spin(track, params)
        ref = track.reference if reference is None else np.asarray(reference, dtype=float)
        ref_pts = None if ref is None else _polyline(ref, 400)
        trail_all = track.poses[:, :2]
        cam = _camera(mujoco, model, camera, trail_all, ref, params.circumradius,
                      width, height)
        opt = mujoco.MjvOption()
        width_line = max(2.0, height / 160.0)  # [pixels]
        total = len(times)
        for i, k in enumerate(idx):
            x, y, th = track.poses[k]
            data.qpos[0:3] = x, y, rm.ride_height
            data.qpos[3:7] = math.cos(th / 2), 0.0, 0.0, math.sin(th / 2)
            if track.module_angles is not None:
                data.qpos[rm.steer_qpos] = track.module_angles[k]
            data.qpos[model.jnt_qposadr[model.actuator_trnid[rm.drive_act, 0]]] = spin[k]
            mujoco.mj_kinematics(model, data)
            if camera == "follow":
                cam.lookat[:] = x, y, 0.0
            renderer.update_scene(data, camera=cam, scene_option=opt)
            _decorate(mujoco, renderer.scene, _polyline(trail_all[: k + 1], 300), ref_pts,
                      width_line)
            yield renderer.render().copy()
            progress(i + 1, total, "frames")
    finally:
        renderer.close()


def _check_video_request(track: RobotTrack, params: RobotParams, camera: str, width: int,
                         height: int) -> None:
    from triswerve.errors import LogError

    if camera not in ("follow", "overview"):
        raise VideoUnavailable(f"camera: expected 'follow' or 'overview', got {camera!r}")
    if not (16 <= width <= 1920 and 16 <= height <= 1080):
        raise VideoUnavailable(f"video size {width}x{height}: expected 16..1920 x 16..1080")
    n = params.n_modules
    if track.n_modules is not None and track.n_modules != n:
        raise LogError(f"the log has {track.n_modules} modules; robot '{params.name}' has {n} "
                       "(pass the run's robot with --robot)")


def _wheel_spin(track: RobotTrack, params: RobotParams) -> FloatArray:
    """Wheel rotation angle of each module at each log sample [rad], (K, N): the logged
    wheel speeds integrated (rectangle rule on the log); 0 without them."""
    n = params.n_modules
    if track.module_speeds is None:
        return np.zeros((len(track), n))
    dt = np.diff(track.t, append=track.t[-1])
    spin = np.cumsum(track.module_speeds * dt[:, None], axis=0) / params.wheel_radius
    return np.vstack([np.zeros(n), spin[:-1]])


def _camera(mujoco: Any, model: Any, camera: str, trail: FloatArray,
            ref: FloatArray | None, r: float, width: int, height: int) -> Any:
    """A free ``MjvCamera``: top-down over the whole run and reference (``overview``), or
    oblique at a distance that frames a robot of circumradius ``r`` (``follow``: the
    caller moves its look-at point with the robot)."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    if camera == "overview":
        pts = trail if ref is None else np.vstack([trail, ref])
        lo, hi = pts.min(axis=0) - 2 * r, pts.max(axis=0) + 2 * r
        fovy = math.radians(float(model.vis.global_.fovy))
        extent = max(float(hi[0] - lo[0]) * height / width, float(hi[1] - lo[1]))
        cam.lookat[:] = [*(0.5 * (lo + hi)), 0.0]
        cam.distance = 0.55 * extent / math.tan(fovy / 2)
        cam.elevation, cam.azimuth = -89.9, 90.0
    else:
        cam.distance = max(1.0, 8.0 * r)
        cam.elevation, cam.azimuth = -50.0, -90.0
    return cam


def _decorate(mujoco: Any, scene: Any, trail: FloatArray, ref_pts: FloatArray | None,
              width_line: float) -> None:
    """Switch off what slows a software renderer and draw the trail and the reference."""
    # Shadows and reflections double the frame time of a software renderer.
    scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    # The trail wide and first, the reference thin on top: where the robot is on
    # the path the trail shows as an orange rim around the blue line.
    _add_polyline(mujoco, scene, trail, 2.5 * width_line, np.array([1.0, 0.5, 0.05, 1.0]),
                  0.002)
    if ref_pts is not None:
        _add_polyline(mujoco, scene, ref_pts, width_line, np.array([0.1, 0.4, 1.0, 1.0]),
                      0.003)


def render_video(track: RobotTrack, params: RobotParams, out: str | Path, *,
                 reference: FloatArray | None = None, width: int | None = None,
                 height: int | None = None, fps: float = 25.0, speed: float = 1.0,
                 camera: str = "follow", max_frames: int | None = None,
                 progress: ProgressFn = no_progress) -> Path:
    """Render the replayed run offscreen with MuJoCo and write ``out`` (.gif / .mp4).

    See :func:`render_video_frames` for the parameters.  Defaults: 640 x 480 and at
    most 600 frames for MP4; 480 x 360 and 300 frames for GIF, whose frames are held
    in memory until written (about 50 MB then).

    Raises
    ------
    VideoUnavailable
        No OpenGL backend, no MP4 encoder, or an unsupported suffix: one line, raised
        before anything is written.
    """
    out = Path(out)
    check_video_suffix(out)
    gif = out.suffix.lower() == ".gif"
    width = width or (480 if gif else 640)
    height = height or (360 if gif else 480)
    max_frames = max_frames or (300 if gif else 600)
    frames = render_video_frames(track, params, reference=reference, width=width,
                                 height=height, fps=fps, speed=speed, camera=camera,
                                 max_frames=max_frames, progress=progress)
    # Pull the first frame before opening the output, so a missing GL backend leaves
    # no file behind.
    first = next(frames)

    def chain() -> Iterable[np.ndarray]:
        yield first
        yield from frames

    return write_frames(chain(), out, fps=fps)
