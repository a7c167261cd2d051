"""ROS 2 bags (rosbag2: MCAP or sqlite3 storage) in and out, without a ROS installation.

Reading (:func:`load_bag_poses`, :func:`load_bag_path`, :func:`bag_topics`) and writing
(:func:`write_run_mcap`) use the pure-Python ``rosbags`` package, the ``[ros]`` extra:
``pip install 'triswerve[ros]'``.  Without it every entry point raises one
:class:`~triswerve.errors.ConfigError` line naming the extra.
"""

from triswerve.ros.deps import require_rosbags
from triswerve.ros.read import (
    POSE_TYPES,
    bag_topics,
    is_bag,
    load_bag_path,
    load_bag_poses,
    load_bag_reference,
)
from triswerve.ros.write import RUN_TOPICS, check_mcap_target, write_run_mcap

__all__ = [
    "POSE_TYPES",
    "RUN_TOPICS",
    "bag_topics",
    "check_mcap_target",
    "is_bag",
    "load_bag_path",
    "load_bag_poses",
    "load_bag_reference",
    "require_rosbags",
    "write_run_mcap",
]
