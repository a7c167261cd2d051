"""Poses and paths out of a rosbag2 recording (a folder with ``metadata.yaml``, or a bare
``.mcap`` / ``.db3`` file).

Pose topics: ``nav_msgs/msg/Odometry``, ``geometry_msgs/msg/PoseStamped``,
``geometry_msgs/msg/PoseWithCovarianceStamped`` and TF (``tf2_msgs/msg/TFMessage`` on
``/tf``, with ``/tf_static``), each reduced to the plane: x, y and the quaternion's yaw.

Time: the message header stamps (``time="header"``, default) or the bag's receive
times (``time="receive"``), as seconds from the first sample read (integer nanoseconds
are subtracted before the conversion, so no precision is lost to the epoch).

Frames: ``frames=(parent, child)`` keeps only the samples of that pair (an Odometry's
``header.frame_id`` / ``child_frame_id``, a pose's ``header.frame_id``); for TF it picks
the chain of transforms from parent to child (each link held at its latest value at the
times of the most frequent link).  Without ``frames``, a pose topic must use one frame
throughout, and TF must hold a single transform.

Every problem is one :class:`~triswerve.errors.LogError` line naming the bag and what is
there: the topics and their types, the frames.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from triswerve.analysis.pose_log import PoseLog, pose_log_from_samples
from triswerve.errors import LogError
from triswerve.geometry import yaw_from_quaternion
from triswerve.ros.deps import require_rosbags, typestore
from triswerve.types import DEFAULT_DT, FloatArray

if TYPE_CHECKING:
    from triswerve.reference.trajectory import Trajectory
    from triswerve.robot.params import RobotParams

ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_COV = "geometry_msgs/msg/PoseWithCovarianceStamped"
TF = "tf2_msgs/msg/TFMessage"
PATH = "nav_msgs/msg/Path"
POSE_TYPES = (ODOMETRY, POSE_STAMPED, POSE_COV, TF)
"""Message types :func:`load_bag_poses` reads."""

TimeSource = Literal["header", "receive"]


def is_bag(path: str | Path) -> bool:
    """True for a rosbag2 folder (with ``metadata.yaml``) or a ``.mcap`` / ``.db3`` file."""
    p = Path(path)
    return (p.is_dir() and (p / "metadata.yaml").is_file()) or (
        p.is_file() and p.suffix.lower() in (".mcap", ".db3"))


def _open(path: Path):  # -> rosbags.highlevel.AnyReader (an optional dependency)
    require_rosbags()
    from rosbags.highlevel import AnyReader, AnyReaderError

    if not path.exists():
        raise LogError(f"{path}: no such bag (expected a rosbag2 folder or a .mcap/.db3 file)")
    try:
        reader = AnyReader([path], default_typestore=typestore())
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as e:
        raise LogError(f"{path}: cannot read as a ROS 2 bag: {e}") from None
    return reader


def bag_topics(path: str | Path) -> dict[str, str]:
    """Topic name -> message type of every topic in the bag."""
    reader = _open(Path(path))
    try:
        return {c.topic: c.msgtype for c in reader.connections}
    finally:
        reader.close()


def _listing(topics: dict[str, str]) -> str:
    return ", ".join(f"{t} ({m})" for t, m in sorted(topics.items())) or "no topics"


def _messages(reader, path: Path, topics: list[str]) -> Iterator[tuple[str, int, object]]:
    """(topic, receive time [ns], message) of ``topics``, in bag order."""
    conns = [c for c in reader.connections if c.topic in topics]
    try:
        for conn, stamp, raw in reader.messages(connections=conns):
            yield conn.topic, int(stamp), reader.deserialize(raw, conn.msgtype)
    except Exception as e:  # rosbags raises several unrelated types on corrupt data
        raise LogError(f"{path}: cannot read messages of {', '.join(topics)}: {e}") from None


def _stamp_ns(header: object) -> int:
    stamp = header.stamp  # type: ignore[attr-defined]
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _pick_topic(path: Path, topics: dict[str, str], topic: str, allowed: tuple[str, ...]
                ) -> str:
    if topic not in topics:
        raise LogError(f"{path}: no topic '{topic}'; the bag has {_listing(topics)}")
    msgtype = topics[topic]
    if msgtype not in allowed:
        raise LogError(f"{path}: topic '{topic}' is {msgtype}; expected "
                       f"{' or '.join(allowed)} (the bag has {_listing(topics)})")
    return msgtype


def load_bag_poses(path: str | Path, topic: str, *,
                   frames: tuple[str, str] | None = None, time: TimeSource = "header",
                   sort: bool = False, gap_factor: float = 3.0) -> PoseLog:
    """A :class:`~triswerve.analysis.pose_log.PoseLog` from a pose topic of a bag.

    Parameters
    ----------
    path : path
        The bag: a rosbag2 folder or a ``.mcap`` / ``.db3`` file.
    topic : str
        A topic of one of :data:`POSE_TYPES`.
    frames : (parent, child), optional
        Keep only these frames (required for TF with more than one transform).
    time : "header" or "receive"
        Message header stamps or bag receive times.
    sort, gap_factor
        As for :func:`~triswerve.analysis.pose_log.load_pose_log`.

    Raises
    ------
    LogError
        No such topic, another message type, no samples (of the frames asked for),
        mixed frames without ``frames``; each names what the bag holds.
    """
    path = Path(path)
    if time not in ("header", "receive"):
        raise LogError(f"time source: expected 'header' or 'receive', got '{time}'")
    reader = _open(path)
    try:
        topics = {c.topic: c.msgtype for c in reader.connections}
        msgtype = _pick_topic(path, topics, topic, POSE_TYPES)
        if msgtype == TF:
            ns, rows = _tf_samples(reader, path, topics, topic, frames, time)
        else:
            ns, rows = _pose_samples(reader, path, topic, msgtype, frames, time)
    finally:
        reader.close()
    if not ns:
        what = f" with frames {frames[0]} -> {frames[1]}" if frames else ""
        raise LogError(f"{path}: topic '{topic}' holds no {msgtype} messages{what}")
    stamps = np.asarray(ns, dtype=np.int64)
    t = (stamps - stamps.min()).astype(float) * 1e-9
    data = np.asarray(rows, dtype=float).reshape(-1, 6)
    poses = np.column_stack([data[:, 0], data[:, 1],
                             yaw_from_quaternion(data[:, 2], data[:, 3], data[:, 4], data[:, 5])])
    return pose_log_from_samples(t, poses, f"{path} {topic}", unit="message", sort=sort,
                                 gap_factor=gap_factor)


def _pose_samples(reader, path: Path, topic: str, msgtype: str,
                  frames: tuple[str, str] | None, time: TimeSource
                  ) -> tuple[list[int], list[tuple[float, ...]]]:
    ns: list[int] = []
    rows: list[tuple[float, ...]] = []
    seen: set[tuple[str, str]] = set()
    for _, recv, msg in _messages(reader, path, [topic]):
        header = msg.header  # type: ignore[attr-defined]
        child = msg.child_frame_id if msgtype == ODOMETRY else ""  # type: ignore[attr-defined]
        pair = (header.frame_id, child)
        seen.add(pair)
        if frames is not None and (pair[0] != frames[0] or (child and child != frames[1])):
            continue
        pose = msg.pose if msgtype == POSE_STAMPED else msg.pose.pose  # type: ignore[attr-defined]
        p, q = pose.position, pose.orientation
        ns.append(_stamp_ns(header) if time == "header" else recv)
        rows.append((p.x, p.y, q.x, q.y, q.z, q.w))
    names = ", ".join(f"{a} -> {b}" if b else a for a, b in sorted(seen))
    if frames is None and len(seen) > 1:
        raise LogError(f"{path}: topic '{topic}' mixes frames ({names}); choose one with "
                       "--frames PARENT,CHILD")
    if frames is not None and not ns and seen:
        raise LogError(f"{path}: topic '{topic}' has no samples with frames {frames[0]} -> "
                       f"{frames[1]}; it has {names}")
    return ns, rows


def _tf_samples(reader, path: Path, topics: dict[str, str], topic: str,
                frames: tuple[str, str] | None, time: TimeSource
                ) -> tuple[list[int], list[tuple[float, ...]]]:
    """Samples of the transform chain parent -> child (see the module docstring)."""
    wanted = [topic] + [t for t, m in topics.items() if m == TF and t == "/tf_static"
                        and t != topic]
    edges: dict[tuple[str, str], tuple[list[int], list[tuple[float, ...]]]] = {}
    for _, recv, msg in _messages(reader, path, wanted):
        for tr in msg.transforms:  # type: ignore[attr-defined]
            key = (tr.header.frame_id, tr.child_frame_id)
            ns, rows = edges.setdefault(key, ([], []))
            p, q = tr.transform.translation, tr.transform.rotation
            ns.append(_stamp_ns(tr.header) if time == "header" else recv)
            rows.append((p.x, p.y, q.x, q.y, q.z, q.w))
    names = ", ".join(f"{a} -> {b}" for a, b in sorted(edges)) or "none"
    if frames is None:
        if len(edges) != 1:
            raise LogError(f"{path}: topic '{topic}' holds transforms {names}; choose the "
                           "pair with --frames PARENT,CHILD (e.g. map,base_link)")
        return next(iter(edges.values()))
    chain = _chain(list(edges), *frames)
    if chain is None:
        raise LogError(f"{path}: no chain of transforms {frames[0]} -> {frames[1]} in "
                       f"'{topic}'; it has {names}")
    if len(chain) == 1:
        return edges[chain[0]]
    return _compose_chain([edges[e] for e in chain])


def _chain(edges: Collection[tuple[str, str]], parent: str, child: str
           ) -> list[tuple[str, str]] | None:
    """The parent -> ... -> child links (breadth first; a TF tree has at most one)."""
    frontier: list[tuple[str, list[tuple[str, str]]]] = [(parent, [])]
    visited = {parent}
    while frontier:
        frame, links = frontier.pop(0)
        if frame == child:
            return links
        for a, b in edges:
            if a == frame and b not in visited:
                visited.add(b)
                frontier.append((b, [*links, (a, b)]))
    return None


def _planar(rows: list[tuple[float, ...]]) -> FloatArray:
    d = np.asarray(rows, dtype=float).reshape(-1, 6)
    return np.column_stack([d[:, 0], d[:, 1], yaw_from_quaternion(d[:, 2], d[:, 3], d[:, 4],
                                                                  d[:, 5])])


def _compose_chain(links: list[tuple[list[int], list[tuple[float, ...]]]]
                   ) -> tuple[list[int], list[tuple[float, ...]]]:
    """Compose links at the times of the most frequent one, holding each other link at
    its latest value at or before each time (times before a link's first sample are
    dropped)."""
    main = max(range(len(links)), key=lambda i: len(links[i][0]))
    times = np.asarray(links[main][0], dtype=np.int64)
    order = np.argsort(times, kind="stable")
    times = times[order]
    keep = np.ones(len(times), dtype=bool)
    x = np.zeros(len(times))
    y = np.zeros(len(times))
    th = np.zeros(len(times))
    for i, (ns, rows) in enumerate(links):
        poses = _planar(rows)
        if i == main:
            sample = poses[order]
        else:
            ts = np.asarray(ns, dtype=np.int64)
            o = np.argsort(ts, kind="stable")
            idx = np.searchsorted(ts[o], times, side="right") - 1
            keep &= idx >= 0
            sample = poses[o][np.clip(idx, 0, None)]
        c, s = np.cos(th), np.sin(th)
        x, y = x + c * sample[:, 0] - s * sample[:, 1], y + s * sample[:, 0] + c * sample[:, 1]
        th = th + sample[:, 2]
    half = 0.5 * th[keep]
    rows_out: list[tuple[float, ...]] = [(float(a), float(b), 0.0, 0.0, float(np.sin(h)),
                                           float(np.cos(h)))
                for a, b, h in zip(x[keep], y[keep], half, strict=True)]
    return [int(v) for v in times[keep]], rows_out


def load_bag_path(path: str | Path, topic: str) -> tuple[FloatArray, FloatArray | None]:
    """The last ``nav_msgs/msg/Path`` on ``topic``: points (M, 2) [m] and headings (M,)
    [rad], or None for the headings when the path carries no orientation (all
    quaternions zero, as some planners publish).

    Raises
    ------
    LogError
        No such topic, another type, or no message with at least 2 poses.
    """
    path = Path(path)
    reader = _open(path)
    try:
        topics = {c.topic: c.msgtype for c in reader.connections}
        _pick_topic(path, topics, topic, (PATH,))
        last: Any = None
        for _, _, msg in _messages(reader, path, [topic]):
            if len(msg.poses) >= 2:  # type: ignore[attr-defined]
                last = msg
    finally:
        reader.close()
    if last is None:
        raise LogError(f"{path}: topic '{topic}' holds no nav_msgs/msg/Path with at least "
                       "2 poses")
    rows = [(p.pose.position.x, p.pose.position.y, p.pose.orientation.x, p.pose.orientation.y,
             p.pose.orientation.z, p.pose.orientation.w) for p in last.poses]
    d = np.asarray(rows, dtype=float)
    xy = d[:, :2]
    if np.all(np.linalg.norm(d[:, 2:], axis=1) < 1e-12):
        return xy, None
    return xy, yaw_from_quaternion(d[:, 2], d[:, 3], d[:, 4], d[:, 5])


def load_bag_reference(path: str | Path, topic: str, params: RobotParams, *,
                       speed: float | None = None, dt: float = DEFAULT_DT) -> Trajectory:
    """The last ``nav_msgs/msg/Path`` on ``topic`` as a reference trajectory: the path
    time-parametrised within the robot's limits (``speed`` caps it), with its poses'
    headings (tangent headings when it carries none)."""
    from triswerve.reference.parametrise import trajectory_from_path
    from triswerve.reference.path import distinct_mask

    xy, heading = load_bag_path(path, topic)
    keep = distinct_mask(xy)  # planners may repeat a point; the path needs distinct ones
    h: str | FloatArray = "tangent" if heading is None else heading[keep]
    return trajectory_from_path(params, xy[keep], heading=h, speed=speed, dt=dt,
                                name=f"{path} {topic}")
