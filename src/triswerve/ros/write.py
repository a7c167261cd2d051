"""A simulated run as a ROS 2 bag in one MCAP file, for Foxglove and ``ros2 bag play``.

Frames follow REP-103/105: ``map`` is triswerve's world frame {W}; ``odom`` coincides
with it (a static identity ``map -> odom`` on ``/tf_static``); ``base_link`` is the
body frame {B}, placed at the robot's *true* pose by ``odom -> base_link`` on ``/tf``
(a simulation knows it; the pose the tracker was given is on ``/odom``).  Stamps are
the run's time from 0 (the bag starts at the epoch).  Topics (:data:`RUN_TOPICS`):

=============================  ==============================  ===========================
``/reference/path``            nav_msgs/Path (once)            reference poses, ``map``
``/reference/pose``            geometry_msgs/PoseStamped       reference pose each step
``/ground_truth/odom``         nav_msgs/Odometry               true pose; true body twist
``/odom``                      nav_msgs/Odometry               measured pose (twist zero)
``/cmd_vel``                   geometry_msgs/Twist             commanded body twist
``/joint_states``              sensor_msgs/JointState          actual module states
``/joint_states/setpoint``     sensor_msgs/JointState          module set points
``/controller/horizon``        std_msgs/Int32                  prediction horizon Np
``/controller/solve_time_us``  std_msgs/Float64                tracker compute time [µs]
``/controller/diagnostics``    diagnostic_msgs/DiagnosticArray horizon, times, status
``/footprint``                 visualization_msgs/MarkerArray  outline in ``base_link``
``/map/obstacles``             visualization_msgs/MarkerArray  walls, obstacles (navigate)
``/tf``, ``/tf_static``        tf2_msgs/TFMessage              see above
=============================  ==============================  ===========================

Joints ``module_i_steering`` (position: steering angle [rad], velocity: its rate) and
``module_i_wheel`` (position: wheel rotation [rad] integrated from the speed, velocity:
wheel speed / wheel radius [rad/s]).  The controller's status is level OK when the
solver reported ``optimal``, WARN otherwise.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from triswerve.errors import ConfigError
from triswerve.geometry import quaternion_from_yaw
from triswerve.ros.deps import require_rosbags, typestore
from triswerve.types import FloatArray

if TYPE_CHECKING:
    from triswerve.planning.maps import Map
    from triswerve.reference.trajectory import Trajectory
    from triswerve.robot.params import RobotParams
    from triswerve.sim.runlog import RunLog

RUN_TOPICS = {
    "/reference/path": "nav_msgs/msg/Path",
    "/reference/pose": "geometry_msgs/msg/PoseStamped",
    "/ground_truth/odom": "nav_msgs/msg/Odometry",
    "/odom": "nav_msgs/msg/Odometry",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/joint_states/setpoint": "sensor_msgs/msg/JointState",
    "/controller/horizon": "std_msgs/msg/Int32",
    "/controller/solve_time_us": "std_msgs/msg/Float64",
    "/controller/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/footprint": "visualization_msgs/msg/MarkerArray",
    "/map/obstacles": "visualization_msgs/msg/MarkerArray",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
}
"""Topic -> message type of a run bag (``/map/obstacles`` only with a map)."""

MAX_PATH_POSES = 5000
"""The reference path is decimated to at most this many poses (a 10-minute reference at
100 Hz would otherwise make one 4 MB message)."""


def check_mcap_target(path: str | Path) -> None:
    """Raise a ConfigError now (before a run) if ``path`` cannot take a run bag."""
    require_rosbags()
    p = Path(path)
    if p.suffix.lower() != ".mcap":
        raise ConfigError(f"--mcap {p}: expected a file name ending in .mcap")
    if p.is_dir():
        raise ConfigError(f"--mcap {p}: is a folder; expected a file name ending in .mcap")


class _Messages:
    """Builders of the few message types a run bag holds (rosbags' message classes)."""

    def __init__(self) -> None:
        self.store = typestore()
        self.T = self.store.types

    def time(self, ns: int):
        return self.T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000,
                                                     nanosec=ns % 1_000_000_000)

    def header(self, ns: int, frame: str):
        return self.T["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame)

    def vec(self, x: float = 0.0, y: float = 0.0, z: float = 0.0):
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def point(self, x: float, y: float, z: float = 0.0):
        return self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z))

    def quat(self, q: FloatArray):
        return self.T["geometry_msgs/msg/Quaternion"](x=float(q[0]), y=float(q[1]),
                                                      z=float(q[2]), w=float(q[3]))

    def pose(self, x: float, y: float, q: FloatArray):
        return self.T["geometry_msgs/msg/Pose"](position=self.point(x, y), orientation=self.quat(q))

    def twist(self, u: FloatArray):
        return self.T["geometry_msgs/msg/Twist"](linear=self.vec(u[0], u[1]),
                                                 angular=self.vec(0.0, 0.0, u[2]))

    def odometry(self, ns: int, frame: str, pose: FloatArray, q: FloatArray, twist: FloatArray):
        cov = np.zeros(36)
        return self.T["nav_msgs/msg/Odometry"](
            header=self.header(ns, frame), child_frame_id="base_link",
            pose=self.T["geometry_msgs/msg/PoseWithCovariance"](
                pose=self.pose(pose[0], pose[1], q), covariance=cov),
            twist=self.T["geometry_msgs/msg/TwistWithCovariance"](
                twist=self.twist(twist), covariance=cov))

    def pose_stamped(self, ns: int, frame: str, pose: FloatArray, q: FloatArray):
        return self.T["geometry_msgs/msg/PoseStamped"](header=self.header(ns, frame),
                                                       pose=self.pose(pose[0], pose[1], q))

    def transform(self, ns: int, parent: str, child: str, pose: FloatArray, q: FloatArray):
        return self.T["geometry_msgs/msg/TransformStamped"](
            header=self.header(ns, parent), child_frame_id=child,
            transform=self.T["geometry_msgs/msg/Transform"](
                translation=self.vec(pose[0], pose[1]), rotation=self.quat(q)))

    def color(self, r: float, g: float, b: float, a: float = 1.0):
        return self.T["std_msgs/msg/ColorRGBA"](r=r, g=g, b=b, a=a)

    def outline(self, ns: int, frame: str, name: str, ident: int, xy: FloatArray,
                color: tuple[float, float, float]):
        """A closed LINE_STRIP marker through ``xy`` (frame-locked: it follows ``frame``)."""
        M = self.T["visualization_msgs/msg/Marker"]
        pts = [self.point(x, y) for x, y in np.vstack([xy, xy[:1]])]
        return M(header=self.header(ns, frame), ns=name, id=ident, type=M.LINE_STRIP,
                 action=M.ADD, pose=self.pose(0.0, 0.0, np.array([0.0, 0.0, 0.0, 1.0])),
                 scale=self.vec(0.01), color=self.color(*color),
                 lifetime=self.T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
                 frame_locked=True, points=pts, colors=[], texture_resource="",
                 texture=self.T["sensor_msgs/msg/CompressedImage"](
                     header=self.header(ns, frame), format="", data=np.zeros(0, np.uint8)),
                 uv_coordinates=[], text="", mesh_resource="",
                 mesh_file=self.T["visualization_msgs/msg/MeshFile"](
                     filename="", data=np.zeros(0, np.uint8)),
                 mesh_use_embedded_materials=False)

    def joint_state(self, ns: int, names: list[str], position: FloatArray,
                    velocity: FloatArray):
        return self.T["sensor_msgs/msg/JointState"](
            header=self.header(ns, "base_link"), name=names,
            position=np.asarray(position, dtype=np.float64),
            velocity=np.asarray(velocity, dtype=np.float64), effort=np.zeros(0))

    def diagnostics(self, ns: int, level: int, message: str, values: dict[str, str]):
        D = self.T["diagnostic_msgs/msg/DiagnosticStatus"]
        kv = [self.T["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in values.items()]
        status = D(level=bytes([level]) if isinstance(D.OK, bytes) else level,
                   name="triswerve/controller", message=message, hardware_id="triswerve",
                   values=kv)
        return self.T["diagnostic_msgs/msg/DiagnosticArray"](header=self.header(ns, ""),
                                                             status=[status])


def _joints(n: int) -> list[str]:
    return ([f"module_{i + 1}_steering" for i in range(n)]
            + [f"module_{i + 1}_wheel" for i in range(n)])


def _joint_arrays(t: FloatArray, angle: FloatArray, speed: FloatArray, radius: float
                  ) -> tuple[FloatArray, FloatArray]:
    """Per-step positions and velocities of the steering and wheel joints, (K, 2N)."""
    k = len(t)
    steer_rate = np.gradient(angle, t, axis=0) if k > 1 else np.zeros_like(angle)
    wheel_rate = speed / radius
    dt = np.diff(t, prepend=t[0])[:, None]
    wheel_angle = np.cumsum(wheel_rate * dt, axis=0)
    return np.hstack([angle, wheel_angle]), np.hstack([steer_rate, wheel_rate])


def write_run_mcap(path: str | Path, log: RunLog, reference: Trajectory, params: RobotParams,
                   *, world_map: Map | None = None) -> None:
    """Write a run as one MCAP file of ROS 2 messages (see the module docstring).

    Written to a temporary folder beside ``path`` and moved into place when complete, so
    a failure leaves no half-written file and an existing ``path`` as it was.

    Raises
    ------
    ConfigError
        ``path`` does not end in ``.mcap``, or the ``[ros]`` extra is missing.
    """
    check_mcap_target(path)
    from rosbags.rosbag2 import StoragePlugin, Writer

    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        bag = tmp / target.stem
        with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            _write_messages(writer, log, reference, params, world_map)
        os.replace(bag / f"{bag.name}.mcap", target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _write_messages(writer, log: RunLog, reference: Trajectory, params: RobotParams,
                    world_map: Map | None) -> None:
    m = _Messages()
    store = m.store
    topics = dict(RUN_TOPICS)
    if world_map is None:
        del topics["/map/obstacles"]
    conns = {name: writer.add_connection(name, msgtype, typestore=store)
             for name, msgtype in topics.items()}

    def put(topic: str, ns: int, msg: object) -> None:
        writer.write(conns[topic], ns, store.serialize_cdr(msg, topics[topic]))

    t = np.asarray(log.t, dtype=float)
    stamps = np.round(t * 1e9).astype(np.int64)
    t0 = int(stamps[0])
    ident = np.array([0.0, 0.0, 0.0, 1.0])
    zero = np.zeros(3)
    put("/tf_static", t0, m.T["tf2_msgs/msg/TFMessage"](
        transforms=[m.transform(t0, "map", "odom", zero, ident)]))
    step = max(1, -(-len(reference) // MAX_PATH_POSES))
    states = reference.states[::step]
    rq = quaternion_from_yaw(states[:, 2])
    put("/reference/path", t0, m.T["nav_msgs/msg/Path"](
        header=m.header(t0, "map"),
        poses=[m.pose_stamped(t0, "map", s, q) for s, q in zip(states, rq, strict=True)]))
    put("/footprint", t0, m.T["visualization_msgs/msg/MarkerArray"](
        markers=[m.outline(t0, "base_link", "footprint", 0, params.footprint, (0.1, 0.4, 0.9))]))
    if world_map is not None:
        from triswerve.planning.maps import PolygonObstacle

        x0, x1, y0, y1 = world_map.bounds
        walls = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        shapes = [walls] + [o.vertices if isinstance(o, PolygonObstacle) else o.boundary()
                            for o in world_map.obstacles]
        put("/map/obstacles", t0, m.T["visualization_msgs/msg/MarkerArray"](
            markers=[m.outline(t0, "map", "walls" if i == 0 else "obstacles", i, xy,
                               (0.2, 0.2, 0.2) if i == 0 else (0.8, 0.1, 0.1))
                     for i, xy in enumerate(shapes)]))
    names = _joints(log.n_modules)
    act_pos, act_vel = _joint_arrays(t, log.act_angle, log.act_speed, params.wheel_radius)
    set_pos, set_vel = _joint_arrays(t, log.set_angle, log.set_speed, params.wheel_radius)
    q_true = quaternion_from_yaw(log.true_pose[:, 2])
    q_meas = quaternion_from_yaw(log.meas_pose[:, 2])
    q_ref = quaternion_from_yaw(log.ref_pose[:, 2])
    TF = m.T["tf2_msgs/msg/TFMessage"]
    Int32, Float64 = m.T["std_msgs/msg/Int32"], m.T["std_msgs/msg/Float64"]
    for k in range(len(log)):
        ns = int(stamps[k])
        true, meas = log.true_pose[k], log.meas_pose[k]
        put("/tf", ns, TF(transforms=[m.transform(ns, "odom", "base_link", true, q_true[k])]))
        put("/ground_truth/odom", ns, m.odometry(ns, "map", true, q_true[k], log.true_twist[k]))
        put("/odom", ns, m.odometry(ns, "odom", meas, q_meas[k], zero))
        put("/reference/pose", ns, m.pose_stamped(ns, "map", log.ref_pose[k], q_ref[k]))
        put("/cmd_vel", ns, m.twist(log.cmd_twist[k]))
        put("/joint_states", ns, m.joint_state(ns, names, act_pos[k], act_vel[k]))
        put("/joint_states/setpoint", ns, m.joint_state(ns, names, set_pos[k], set_vel[k]))
        put("/controller/horizon", ns, Int32(data=int(log.horizon[k])))
        put("/controller/solve_time_us", ns, Float64(data=float(log.compute_us[k])))
        status = log.status[k]
        put("/controller/diagnostics", ns, m.diagnostics(
            ns, 0 if status == "optimal" else 1, status,
            {"horizon": str(int(log.horizon[k])),
             "control_horizon": str(int(log.control_horizon[k])),
             "compute_us": f"{float(log.compute_us[k]):.3f}",
             "call_us": f"{float(log.call_us[k]):.3f}",
             "guard": str(int(np.asarray(log.guard)[k])),
             "active_constraints": str(int(np.asarray(log.active)[k])),
             "pose_valid": str(int(log.pose_valid[k]))}))
