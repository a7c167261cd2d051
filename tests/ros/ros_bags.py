"""Bags written in the tests by rosbags directly (not by triswerve), ROS 2 Humble types."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types
EPOCH_NS = 1_734_000_000_123_456_789
"""A robot's clock: stamps are Unix time in ns, far from 0."""


def _header(ns: int, frame: str):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id=frame)


def _pose(x: float, y: float, yaw: float):
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=np.sin(yaw / 2),
                                                      w=np.cos(yaw / 2)))


def odometry(ns: int, x: float, y: float, yaw: float, frame: str = "odom",
             child: str = "base_link"):
    zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return T["nav_msgs/msg/Odometry"](
        header=_header(ns, frame), child_frame_id=child,
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(x, y, yaw),
                                                       covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero),
            covariance=np.zeros(36)))


def pose_stamped(ns: int, x: float, y: float, yaw: float, frame: str = "map"):
    return T["geometry_msgs/msg/PoseStamped"](header=_header(ns, frame), pose=_pose(x, y, yaw))


def pose_cov(ns: int, x: float, y: float, yaw: float, frame: str = "map"):
    return T["geometry_msgs/msg/PoseWithCovarianceStamped"](
        header=_header(ns, frame),
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(x, y, yaw),
                                                       covariance=np.zeros(36)))


def tf(ns: int, parent: str, child: str, x: float, y: float, yaw: float):
    p = _pose(x, y, yaw)
    tr = T["geometry_msgs/msg/TransformStamped"](
        header=_header(ns, parent), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
            rotation=p.orientation))
    return T["tf2_msgs/msg/TFMessage"](transforms=[tr])


def path_msg(ns: int, poses: np.ndarray):
    return T["nav_msgs/msg/Path"](header=_header(ns, "map"),
                                  poses=[pose_stamped(ns, *p) for p in poses])


def write_bag(path: Path, messages: list[tuple[str, str, int, object]],
              storage: str = "mcap") -> Path:
    """Write (topic, msgtype, receive ns, message) into a rosbag2 folder ``path``."""
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=8, storage_plugin=plugin) as w:
        conns: dict[str, object] = {}
        for topic, msgtype, ns, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=STORE)
            w.write(conns[topic], ns, STORE.serialize_cdr(msg, msgtype))
    return path
