"""Reading ROS 2 bags written by rosbags directly (Humble types, MCAP and sqlite3):
``evaluate`` on a bag equals ``evaluate`` on the CSV of the same poses."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from ros_bags import (
    EPOCH_NS,
    odometry,
    path_msg,
    pose_cov,
    pose_stamped,
    tf,
    write_bag,
)

from triswerve.analysis.pose_log import load_pose_log
from triswerve.cli import main
from triswerve.errors import LogError
from triswerve.reference import load_trajectory
from triswerve.robot.params import load_robot
from triswerve.ros import bag_topics, load_bag_poses

METRICS = ("steps", "lateral_error_max_m", "lateral_error_rmse_m", "heading_error_max_deg",
           "heading_error_rmse_deg", "along_track_error_max_m", "along_track_error_rmse_m",
           "final_position_error_m")
DT_NS = 20_000_000  # 50 Hz


@pytest.fixture(scope="module")
def poses() -> np.ndarray:
    """The circle reference every 20 ms with a few mm of made-up tracking error."""
    ref = load_trajectory("circle", load_robot("paper"))
    idx = np.arange(0, len(ref), 2)
    rng = np.random.default_rng(3)
    p = ref.states[idx] + rng.normal(0.0, [0.003, 0.003, 0.01], (len(idx), 3))
    return np.column_stack([np.arange(len(idx)) * DT_NS * 1e-9, p])


def _csv(path: Path, data: np.ndarray) -> Path:
    path.write_text("t,x,y,theta\n" + "".join(",".join(repr(float(v)) for v in r) + "\n"
                                             for r in data))
    return path


def _stamps(n: int) -> list[int]:
    return [EPOCH_NS + k * DT_NS for k in range(n)]


def _evaluate(out: Path, *args: str) -> dict:
    assert main(["evaluate", *args, "--reference", "circle", "--out", str(out)]) == 0
    return json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_odometry_bag_equals_csv(tmp_path: Path, poses: np.ndarray, storage: str) -> None:
    ns = _stamps(len(poses))
    # Receive times lag the stamps by a varying 1-3 ms, so the two time sources differ.
    msgs = [("/odom", "nav_msgs/msg/Odometry", s + 1_000_000 * (1 + k % 3), odometry(s, *p))
            for k, (s, p) in enumerate(zip(ns, poses[:, 1:], strict=True))]
    bag = write_bag(tmp_path / "bag", msgs, storage)
    got = _evaluate(tmp_path / "b", "--log", str(bag), "--topic", "/odom")
    want = _evaluate(tmp_path / "c", "--log", str(_csv(tmp_path / "p.csv", poses)))
    for k in METRICS:
        assert got[k] == pytest.approx(want[k], abs=1e-9, rel=0), k
    log = load_bag_poses(bag, "/odom")
    assert np.max(np.abs(log.t - poses[:, 0])) < 1e-12
    assert np.max(np.abs(log.poses[:, :2] - poses[:, 1:3])) == 0.0
    recv = load_bag_poses(bag, "/odom", time="receive")
    assert np.max(np.abs(np.diff(recv.t) - np.diff(log.t))) == pytest.approx(0.002, abs=1e-12)
    # The bare storage file reads as well as the folder.
    bare = next(bag.glob("*.mcap" if storage == "mcap" else "*.db3"))
    assert np.array_equal(load_bag_poses(bare, "/odom").poses, log.poses)


def test_pose_types_tf_chain_and_path_reference(tmp_path: Path, poses: np.ndarray) -> None:
    ns = _stamps(len(poses))
    odom_offset = np.array([0.4, -0.2, 0.3])  # map -> odom, static
    c, s = np.cos(-odom_offset[2]), np.sin(-odom_offset[2])
    msgs = [("/tf_static", "tf2_msgs/msg/TFMessage", EPOCH_NS,
             tf(EPOCH_NS, "map", "odom", *odom_offset))]
    for stamp, p in zip(ns, poses[:, 1:], strict=True):
        d = p[:2] - odom_offset[:2]  # the pose in the odom frame
        local = (c * d[0] - s * d[1], s * d[0] + c * d[1], p[2] - odom_offset[2])
        msgs += [("/tf", "tf2_msgs/msg/TFMessage", stamp, tf(stamp, "odom", "base_link", *local)),
                 ("/pose", "geometry_msgs/msg/PoseStamped", stamp, pose_stamped(stamp, *p)),
                 ("/amcl_pose", "geometry_msgs/msg/PoseWithCovarianceStamped", stamp,
                  pose_cov(stamp, *p))]
    ref = load_trajectory("circle", load_robot("paper"))
    msgs.append(("/plan", "nav_msgs/msg/Path", EPOCH_NS, path_msg(EPOCH_NS, ref.states[::10])))
    bag = write_bag(tmp_path / "bag", msgs)
    want = load_pose_log(_csv(tmp_path / "p.csv", poses))
    for topic, frames in (("/pose", None), ("/amcl_pose", None), ("/tf", ("map", "base_link"))):
        got = load_bag_poses(bag, topic, frames=frames)
        assert np.max(np.abs(got.poses - want.poses)) < 1e-12, topic
        assert np.max(np.abs(got.t - want.t)) < 1e-12, topic
    out = tmp_path / "out"
    assert main(["evaluate", "--log", str(bag), "--topic", "/tf", "--frames", "map,base_link",
                 "--reference", "/plan", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    # The Path is the circle (every 10th pose): the poses' few-mm errors stay a few mm.
    assert summary["lateral_error_rmse_m"] < 0.01
    assert summary["reference"].endswith("/plan")


@pytest.mark.parametrize(("args", "message"), [
    (["--topic", "/scan"], "no topic '/scan'; the bag has /odom (nav_msgs/msg/Odometry), "
                           "/plan (nav_msgs/msg/Path)"),
    (["--topic", "/plan"], "topic '/plan' is nav_msgs/msg/Path; expected"),
    (["--topic", "/odom", "--frames", "map,base_link"],
     "no samples with frames map -> base_link; it has odom -> base_link"),
    ([], "is a bag: give the pose topic with --topic (it has /odom, /plan)"),
])
def test_bag_errors_are_one_line(tmp_path: Path, poses: np.ndarray, args: list[str],
                                 message: str, capsys: pytest.CaptureFixture[str]) -> None:
    ns = _stamps(3)
    msgs = [("/odom", "nav_msgs/msg/Odometry", s, odometry(s, *p))
            for s, p in zip(ns, poses[:3, 1:], strict=True)]
    msgs.append(("/plan", "nav_msgs/msg/Path", ns[0], path_msg(ns[0], poses[:3, 1:])))
    bag = write_bag(tmp_path / "bag", msgs)
    rc = main(["evaluate", "--log", str(bag), *args, "--reference", "circle",
               "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert "\n" not in err and message in err, err
    assert bag_topics(bag) == {"/odom": "nav_msgs/msg/Odometry", "/plan": "nav_msgs/msg/Path"}


def test_empty_topic_and_mixed_frames(tmp_path: Path) -> None:
    s = EPOCH_NS
    bag = write_bag(tmp_path / "bag", [
        ("/odom", "nav_msgs/msg/Odometry", s, odometry(s, 0.0, 0.0, 0.0, "odom")),
        ("/odom", "nav_msgs/msg/Odometry", s + DT_NS, odometry(s + DT_NS, 0.1, 0, 0, "map")),
        ("/tf", "tf2_msgs/msg/TFMessage", s, tf(s, "a", "b", 0, 0, 0)),
        ("/tf", "tf2_msgs/msg/TFMessage", s, tf(s, "b", "c", 0, 0, 0)),
    ])
    with pytest.raises(LogError, match=r"mixes frames .*map -> base_link, odom -> base_link"):
        load_bag_poses(bag, "/odom")
    with pytest.raises(LogError, match=r"holds transforms a -> b, b -> c; choose"):
        load_bag_poses(bag, "/tf")
    with pytest.raises(LogError, match=r"no chain of transforms c -> a"):
        load_bag_poses(bag, "/tf", frames=("c", "a"))
    with pytest.raises(LogError, match="at least 2 distinct samples, got 1"):
        load_bag_poses(bag, "/odom", frames=("map", "base_link"))
    with pytest.raises(LogError, match="no such bag"):
        load_bag_poses(tmp_path / "nothing.mcap", "/odom")


def test_reference_file_by_absolute_path_and_topic_typo(tmp_path: Path, poses: np.ndarray,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    from triswerve.reference import write_trajectory_csv

    ref = tmp_path / "ref.csv"
    write_trajectory_csv(ref, load_trajectory("circle", load_robot("paper")))
    ns = _stamps(len(poses))
    bag = write_bag(tmp_path / "bag", [("/odom", "nav_msgs/msg/Odometry", s, odometry(s, *p))
                                       for s, p in zip(ns, poses[:, 1:], strict=True)])
    base = ["evaluate", "--log", str(bag), "--topic", "/odom", "--out", str(tmp_path / "o")]
    assert main([*base, "--reference", str(ref.resolve())]) == 0
    assert main([*base, "--reference", "/plann"]) == 2
    err = capsys.readouterr().err
    assert "no topic '/plann'; the bag has /odom (nav_msgs/msg/Odometry)" in err


def test_topic_without_messages(tmp_path: Path) -> None:
    from ros_bags import STORE
    from rosbags.rosbag2 import Writer

    with Writer(tmp_path / "bag", version=8) as w:  # sqlite3, the Humble default
        w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=STORE)
    with pytest.raises(LogError, match=r"topic '/odom' holds no nav_msgs/msg/Odometry messages"):
        load_bag_poses(tmp_path / "bag", "/odom")
