"""The MuJoCo model of an N-module swerve robot, generated from :class:`RobotParams`.

One chassis body on a free joint carries, per module, a steering body on an unlimited
vertical hinge and a wheel body on a horizontal hinge.  Settings follow SPEC §6 (measured
to work with mujoco 4.0.1):

- the wheel collider is a sphere of the wheel radius centred on the steering axis, with
  ``condim=3``: its contact point lies on the steering axis, so steering in place meets
  no scrub torque (a cylinder collider scrubs and chatters; torsional friction cost 7-9 %
  of the yaw rate);
- stiff contacts (``solref="0.005 1"``, ``solimp="0.95 0.99 0.001"``), elliptic friction
  cone with ``impratio=10``, implicitfast integrator at ``timestep`` (1-2 ms);
- only the wheels collide, and only with the floor (contype / conaffinity bits);
- steering actuator: a position servo ``kp (a - q) - kv q'`` whose target ``a`` is the
  (rate-limited, see the plant) set point passed through an exact first-order filter
  (``dyntype="filterexact"``); the servo is overdamped with ``kv / kp = tau_servo``;
  filter and servo each take half of ``steer_time_constant`` (two lags in series with
  the mean delay of one lag of ``steer_time_constant``);
- drive actuator: a velocity servo on the wheel hinge whose set point passes through an
  exact first-order filter; the servo's gain makes the wheel (with its share of the
  robot's mass) follow in ``drive_time_constant / 2``, the filter takes the other half.

The free joint's angular velocity (``qvel[3:6]``) is expressed in the *body* frame, its
linear velocity (``qvel[0:3]``) in the world frame: :class:`RobotModel` converts both.
"""

from __future__ import annotations

import ctypes.util
import math
import os
import sys
from dataclasses import dataclass, field
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams
from triswerve.types import FloatArray

if TYPE_CHECKING:
    from mujoco import MjModel

CHASSIS_THICKNESS = 0.03
"""Height of the chassis prism [m]."""
CLEARANCE = 0.005
"""Gap between the wheel tops and the chassis underside [m]."""
WHEEL_MASS_FRACTION = 0.3
"""Share of ``physical.module_mass`` in the wheel; the rest is the steering housing."""
SERVO_SPEEDUP = 10.0
"""How much faster than its lag the inner servo loop settles (sets kv / inertia)."""


@dataclass(frozen=True)
class ModelOptions:
    """Choices of the generated model that are not robot parameters."""

    timestep: float = 0.002
    """Physics time step [s]; SPEC §6: 1-2 ms with implicitfast."""
    payload_mass: float = 0.0
    """Extra mass rigidly fixed to the chassis [kg] (the ``payload`` fault)."""
    payload_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Position of the payload's centre of mass in {B}, above the chassis top [m]."""
    floor_half_size: float = 60.0
    """Half side of the square floor [m]."""
    reference_path: FloatArray | None = field(default=None, compare=False)
    """Optional (K, 2) world path drawn on the floor as small visual-only sites [m]."""

    def __post_init__(self) -> None:
        ts = self.timestep
        if not (isinstance(ts, (int, float)) and math.isfinite(ts) and 1e-4 <= ts <= 0.005):
            raise ConfigError(
                f"mujoco.timestep: expected a number in [0.0001, 0.005] s, got {ts!r}"
            )
        if not (math.isfinite(self.payload_mass) and self.payload_mass >= 0.0):
            raise ConfigError(
                f"payload.mass: expected a finite number >= 0 [kg], got {self.payload_mass!r}"
            )
        if len(self.payload_offset) != 3 or not all(math.isfinite(v) for v in self.payload_offset):
            raise ConfigError(
                f"payload.offset: expected 3 finite numbers [m], got {self.payload_offset!r}"
            )


GL_PROBLEM: str | None = None
"""Why MuJoCo's OpenGL backend was switched off at import (None when it was not)."""

_GL_LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}


def import_mujoco() -> ModuleType:
    """Import ``mujoco`` so that physics always works, whatever the OpenGL situation.

    MuJoCo fixes its OpenGL backend when it is first imported (from ``MUJOCO_GL``;
    unset means GLFW, which needs a display).  Physics never needs OpenGL; offscreen
    video does, and EGL is the headless backend that works on servers and CI, so an
    unset ``MUJOCO_GL`` on a Linux machine without a display becomes ``egl``.  A
    backend whose library is missing (``egl`` without libEGL, ``osmesa`` without
    libOSMesa) makes ``import mujoco`` itself fail; then the backend is switched off
    (``MUJOCO_GL=disable``) and the reason kept in :data:`GL_PROBLEM`, so the physics
    still runs and rendering reports why it cannot.
    """
    global GL_PROBLEM
    if "mujoco" in sys.modules and hasattr(sys.modules["mujoco"], "MjModel"):
        return sys.modules["mujoco"]
    env = os.environ
    if "MUJOCO_GL" not in env and sys.platform.startswith("linux") and not env.get("DISPLAY"):
        env["MUJOCO_GL"] = "egl"
    gl = env.get("MUJOCO_GL", "").strip().lower()
    lib = _GL_LIBRARIES.get(gl)
    if lib is not None and ctypes.util.find_library(lib) is None:
        GL_PROBLEM = f"MUJOCO_GL={gl} but lib{lib} is not installed"
        env["MUJOCO_GL"] = "disable"
    try:
        import mujoco
    except Exception as e:  # a broken GL stack fails inside mujoco's own import
        for name in [k for k in sys.modules if k == "mujoco" or k.startswith("mujoco.")]:
            del sys.modules[name]
        text = str(e).strip().splitlines()
        GL_PROBLEM = f"MUJOCO_GL={gl}: {text[0] if text else type(e).__name__}"
        env["MUJOCO_GL"] = "disable"
        import mujoco
    return mujoco


def _fmt(values: FloatArray | list[float] | tuple[float, ...]) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.asarray(values, dtype=float).ravel())


def polygon_inertia(poly: FloatArray) -> tuple[float, FloatArray, FloatArray]:
    """Area, centroid and second moments of a simple polygon (counter-clockwise).

    Returns
    -------
    area : float
        [m^2].
    centroid : array (2,)
        [m].
    moments : array (3,)
        ``[Ixx, Iyy, Ixy] = [∫y^2, ∫x^2, ∫xy] dA`` about the centroid [m^4].
    """
    p = np.asarray(poly, dtype=float)
    x0, y0 = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    cr = x0 * y1 - x1 * y0
    area = 0.5 * float(np.sum(cr))
    cx = float(np.sum((x0 + x1) * cr)) / (6.0 * area)
    cy = float(np.sum((y0 + y1) * cr)) / (6.0 * area)
    iyy = float(np.sum(cr * (x0**2 + x0 * x1 + x1**2))) / 12.0  # ∫x^2 about the origin
    ixx = float(np.sum(cr * (y0**2 + y0 * y1 + y1**2))) / 12.0  # ∫y^2
    ixy = float(np.sum(cr * (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0))) / 24.0
    # Parallel-axis theorem: move the moments to the centroid.
    moments = np.array([ixx - area * cy**2, iyy - area * cx**2, ixy - area * cx * cy])
    return area, np.array([cx, cy]), moments


@dataclass(frozen=True)
class ServoGains:
    """Gains and filters of one module's servos, derived from the inertias they move."""

    steer_kp: float
    """Steering stiffness [N m / rad]."""
    steer_kv: float
    """Steering damping [N m s / rad]."""
    steer_filter: float
    """Time constant of the filter on the steering target [s]."""
    drive_kv: float
    """Wheel velocity gain [N m s / rad]."""
    drive_filter: float
    """Time constant of the filter on the wheel-speed set point [s]."""


def servo_gains(params: RobotParams, timestep: float = 0.002) -> ServoGains:
    """Servo gains that realise the lags of ``params.physical`` (see module docstring).

    The implicit integrator treats the servo damping implicitly and the stiffness
    explicitly, which is stable while ``timestep < 2 kv / kp``; ``kv / kp >= timestep``
    keeps it free of numerical ringing.
    """
    ph = params.physical
    r = params.wheel_radius
    m_w = WHEEL_MASS_FRACTION * ph.module_mass
    m_h = ph.module_mass - m_w
    housing_r = 1.2 * r
    steer_inertia = 0.5 * m_h * housing_r**2 + m_w * (3 * r**2 + ph.wheel_width**2) / 12.0
    total = ph.body_mass + params.n_modules * ph.module_mass
    # A wheel on the ground drags its share of the whole robot.
    drive_inertia = total / params.n_modules * r**2 + 0.5 * m_w * r**2
    # Each lag is split evenly between the set-point filter and the servo: two equal
    # first-order lags in series have the same mean delay as one of their sum, and
    # unlike a stiff servo behind the filter they turn the per-period steps of the
    # rate-limited set points into smooth torques (a 1 ms drive servo made the wheels
    # hop off the floor at 3 m/s^2).
    tau_s = ph.steer_time_constant
    steer_servo = max(0.5 * tau_s, timestep)
    # Overdamped: the hinge's inertia settles SERVO_SPEEDUP times faster than the servo.
    steer_kv = SERVO_SPEEDUP * steer_inertia / steer_servo
    tau_d = ph.drive_time_constant
    drive_servo = 0.5 * tau_d
    return ServoGains(
        steer_kp=steer_kv / steer_servo,
        steer_kv=steer_kv,
        steer_filter=max(tau_s - steer_servo, 0.5 * timestep),
        drive_kv=drive_inertia / drive_servo,
        drive_filter=tau_d - drive_servo,
    )


STAND_MARGIN = 0.005
"""How far inside the wheels' support polygon the centre of mass must lie [m]."""


def check_stands(params: RobotParams) -> None:
    """Raise a ConfigError unless the robot can stand on its wheels: its centre of mass
    (chassis at the footprint's centroid, modules at their positions) at least
    :data:`STAND_MARGIN` inside the convex hull of the modules.  Colinear modules (or
    two) give no area to stand on, and the physics plant tips over."""
    ph = params.physical
    pos = params.module_positions
    _, cen, _ = polygon_inertia(params.footprint)
    com = (ph.body_mass * cen + ph.module_mass * pos.sum(axis=0)) / (
        ph.body_mass + ph.module_mass * len(pos))
    depth = -np.inf
    if len(pos) >= 3:
        try:
            hull = ConvexHull(pos)
            # Qhull's equations: n . p + c <= 0 inside, n unit.
            depth = float(-np.max(hull.equations[:, :2] @ com + hull.equations[:, 2]))
        except QhullError:  # colinear modules: a hull without area
            pass
    if depth < STAND_MARGIN:
        raise ConfigError(
            f"robot '{params.name}': its centre of mass ({com[0]:.3f}, {com[1]:.3f}) m is not "
            f"inside the modules' support polygon (by {STAND_MARGIN * 1e3:g} mm); the physics "
            "plant would tip over (colinear modules?); use the kinematic or actuated plant"
        )


_CONTACT = 'condim="3" solref="0.005 1" solimp="0.95 0.99 0.001"'
"""Contact settings of the wheels and the floor (SPEC §6: stiff, condim 3)."""


def build_mjcf(params: RobotParams, options: ModelOptions | None = None) -> str:
    """The MJCF text of the robot on a flat floor.

    Names: body ``chassis`` (free joint ``root``), per module i bodies ``steer{i}`` /
    ``wheel{i}``, joints ``steer{i}`` / ``drive{i}``, actuators ``steer{i}`` / ``drive{i}``,
    wheel collider geom ``wheel{i}``, floor geom ``floor``.
    """
    check_stands(params)
    opt = options or ModelOptions()
    ph = params.physical
    hs = opt.floor_half_size
    modules = "".join(_module_xml(params, i, rx, ry)
                      for i, (rx, ry) in enumerate(params.module_positions))
    return f"""<mujoco model="triswerve-{params.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{opt.timestep:.9g}" integrator="implicitfast" cone="elliptic"
          impratio="10" gravity="0 0 -9.81"/>
  <visual>
    <global offwidth="1920" offheight="1080"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.92 0.92 0.9" rgb2="0.82 0.82 0.8"/>
    <material name="grid" texture="grid" texrepeat="2 2" texuniform="true" reflectance="0"/>
    <mesh name="footprint" vertex="{_fmt(_footprint_prism(params))}"/>
  </asset>
  <worldbody>
    <light pos="0 0 8" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7"/>
    <geom name="floor" type="plane" size="{hs:.9g} {hs:.9g} 0.1" material="grid"
          friction="{ph.friction:.9g} 0 0" priority="0" {_CONTACT}
          contype="0" conaffinity="1"/>
{_path_sites_xml(opt)}
{_chassis_xml(params)}{_payload_xml(opt)}
{modules}
    </body>
  </worldbody>
  <actuator>
{_actuators_xml(params, opt)}
  </actuator>
</mujoco>
"""


def _footprint_prism(params: RobotParams) -> FloatArray:
    """Vertices of the chassis mesh: the footprint at z = 0 and at the chassis top."""
    fp = params.footprint
    return np.concatenate(
        [np.column_stack([fp, np.zeros(len(fp))]),
         np.column_stack([fp, np.full(len(fp), CHASSIS_THICKNESS)])]
    )


def _chassis_xml(params: RobotParams) -> str:
    """The chassis body's opening: free joint, prism inertia, mesh and heading mark.

    Its frame origin is the robot centre at the chassis underside, above the wheels; the
    body is closed by :func:`build_mjcf` after the payload and the modules.
    """
    z0 = 2 * params.wheel_radius + CLEARANCE
    area, cen, mom = polygon_inertia(params.footprint)
    mass = params.physical.body_mass
    t = CHASSIS_THICKNESS
    ixx = mass * mom[0] / area + mass * t**2 / 12.0
    iyy = mass * mom[1] / area + mass * t**2 / 12.0
    izz = mass * (mom[0] + mom[1]) / area
    ixy = -mass * mom[2] / area
    return f"""    <body name="chassis" pos="0 0 {z0:.9g}">
      <freejoint name="root"/>
      <inertial pos="{_fmt([cen[0], cen[1], t / 2])}" mass="{mass:.9g}"
                fullinertia="{_fmt([ixx, iyy, izz, ixy, 0.0, 0.0])}"/>
      <geom type="mesh" mesh="footprint" contype="0" conaffinity="0" group="1"
            rgba="0.2 0.45 0.8 0.85"/>
      <geom type="box" size="{_fmt([0.35 * params.circumradius, 0.01, 0.002])}"
            pos="{_fmt([0.35 * params.circumradius, 0, t + 0.002])}"
            contype="0" conaffinity="0" group="1" rgba="0.95 0.95 0.95 1"/>"""


def _module_xml(params: RobotParams, i: int, rx: float, ry: float) -> str:
    """Module i at (rx, ry) in {B}: steering body (housing) and wheel body (collider)."""
    ph = params.physical
    r = params.wheel_radius
    w = ph.wheel_width
    m_w = WHEEL_MASS_FRACTION * ph.module_mass
    m_h = ph.module_mass - m_w
    housing_r = 1.2 * r
    hub_len = CLEARANCE + r * 0.5
    i_hz = 0.5 * m_h * housing_r**2
    i_hx = m_h * (3 * housing_r**2 + hub_len**2) / 12.0
    i_wa = 0.5 * m_w * r**2
    i_wd = m_w * (3 * r**2 + w**2) / 12.0
    return f"""
      <body name="steer{i}" pos="{_fmt([rx, ry, -(r + CLEARANCE)])}">
        <joint name="steer{i}" type="hinge" axis="0 0 1" limited="false" damping="0"/>
        <inertial pos="0 0 {r + CLEARANCE - hub_len / 2:.9g}" mass="{m_h:.9g}"
                  diaginertia="{_fmt([i_hx, i_hx, i_hz])}"/>
        <geom type="box" size="{_fmt([0.6 * r, 0.15 * r, hub_len / 2])}"
              pos="0 {w / 2 + 0.2 * r:.9g} {r + CLEARANCE - hub_len / 2:.9g}"
              contype="0" conaffinity="0" group="1" rgba="0.3 0.3 0.35 1"/>
        <body name="wheel{i}">
          <joint name="drive{i}" type="hinge" axis="0 1 0" limited="false" damping="0"/>
          <inertial pos="0 0 0" mass="{m_w:.9g}" diaginertia="{_fmt([i_wd, i_wa, i_wd])}"/>
          <geom name="wheel{i}" type="sphere" size="{r:.9g}" {_CONTACT}
                friction="{ph.friction:.9g} 0 0" priority="1"
                contype="1" conaffinity="0" group="3" rgba="0.1 0.1 0.1 0.3"/>
          <geom type="cylinder" size="{_fmt([r, w / 2])}" zaxis="0 1 0"
                contype="0" conaffinity="0" group="1" rgba="0.08 0.08 0.08 1"/>
          <geom type="box" size="{_fmt([0.7 * r, w / 2 + 0.001, 0.12 * r])}"
                contype="0" conaffinity="0" group="1" rgba="0.9 0.6 0.1 1"/>
        </body>
      </body>"""


def _payload_xml(opt: ModelOptions) -> str:
    """The payload body fixed to the chassis top, or nothing without a payload mass."""
    if not opt.payload_mass > 0:
        return ""
    px, py, pz = opt.payload_offset
    pzz = CHASSIS_THICKNESS + max(pz, 0.0) + 0.02
    return f"""
      <body name="payload" pos="{_fmt([px, py, pzz])}">
        <inertial pos="0 0 0" mass="{opt.payload_mass:.9g}"
                  diaginertia="{_fmt([opt.payload_mass * 1e-3] * 3)}"/>
        <geom type="box" size="0.04 0.04 0.02" contype="0" conaffinity="0" group="1"
              rgba="0.6 0.2 0.8 1"/>
      </body>"""


def _path_sites_xml(opt: ModelOptions) -> str:
    """Visual-only floor sites along ``opt.reference_path``, one line each."""
    if opt.reference_path is None:
        return ""
    pts = np.asarray(opt.reference_path, dtype=float).reshape(-1, 2)
    return "\n".join(
        f'    <site pos="{_fmt([px, py, 0.001])}" size="0.01" rgba="0.1 0.5 1 0.8" group="0"/>'
        for px, py in pts
    )


def _actuators_xml(params: RobotParams, opt: ModelOptions) -> str:
    """Per module, the steering then the drive servo (filtered set point, affine bias)."""
    gains = servo_gains(params, opt.timestep)
    acts = []
    for i in range(params.n_modules):
        acts.append(
            f'    <general name="steer{i}" joint="steer{i}" dyntype="filterexact" '
            f'dynprm="{gains.steer_filter:.9g}" '
            f'gaintype="fixed" gainprm="{gains.steer_kp:.9g}" biastype="affine" '
            f'biasprm="0 {-gains.steer_kp:.9g} {-gains.steer_kv:.9g}" ctrllimited="false"/>'
        )
        acts.append(
            f'    <general name="drive{i}" joint="drive{i}" dyntype="filterexact" '
            f'dynprm="{gains.drive_filter:.9g}" gaintype="fixed" '
            f'gainprm="{gains.drive_kv:.9g}" biastype="affine" '
            f'biasprm="0 0 {-gains.drive_kv:.9g}" ctrllimited="false"/>'
        )
    return "\n".join(acts)


@dataclass(frozen=True)
class RobotModel:
    """A compiled robot model and the addresses the plant reads and writes."""

    model: MjModel
    """The compiled model."""
    params: RobotParams
    """The robot it was generated from."""
    steer_qpos: np.ndarray
    """qpos addresses of the steering hinges, shape (N,)."""
    steer_qvel: np.ndarray
    """qvel addresses of the steering hinges, shape (N,)."""
    drive_qvel: np.ndarray
    """qvel addresses of the wheel hinges, shape (N,)."""
    steer_act: np.ndarray
    """Actuator ids of the steering servos (their act is the filtered target), (N,)."""
    drive_act: np.ndarray
    """Actuator ids of the drive velocity servos, shape (N,)."""
    steer_actadr: np.ndarray
    """``data.act`` addresses of the steering targets, shape (N,)."""
    drive_actadr: np.ndarray
    """``data.act`` addresses of the filtered drive set points, shape (N,)."""
    wheel_geoms: np.ndarray
    """Geom ids of the wheel colliders, shape (N,)."""
    wheel_bodies: np.ndarray
    """Body ids of the wheels, shape (N,)."""
    chassis_body: int
    """Body id of the chassis."""
    floor_geom: int
    """Geom id of the floor."""
    ride_height: float
    """Chassis origin height above the floor when the wheels just touch it [m]."""


def compile_model(params: RobotParams, options: ModelOptions | None = None) -> RobotModel:
    """Generate, compile and index the robot's MuJoCo model."""
    mujoco = import_mujoco()

    xml = build_mjcf(params, options)
    model = mujoco.MjModel.from_xml_string(xml)

    def ids(kind: Any, prefix: str) -> np.ndarray:
        return np.array(
            [mujoco.mj_name2id(model, kind, f"{prefix}{i}") for i in range(params.n_modules)],
            dtype=int,
        )

    steer_j = ids(mujoco.mjtObj.mjOBJ_JOINT, "steer")
    drive_j = ids(mujoco.mjtObj.mjOBJ_JOINT, "drive")
    steer_a = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, "steer")
    drive_a = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, "drive")
    return RobotModel(
        model=model,
        params=params,
        steer_qpos=model.jnt_qposadr[steer_j].copy(),
        steer_qvel=model.jnt_dofadr[steer_j].copy(),
        drive_qvel=model.jnt_dofadr[drive_j].copy(),
        steer_act=steer_a,
        drive_act=drive_a,
        steer_actadr=model.actuator_actadr[steer_a].copy(),
        drive_actadr=model.actuator_actadr[drive_a].copy(),
        wheel_geoms=ids(mujoco.mjtObj.mjOBJ_GEOM, "wheel"),
        wheel_bodies=ids(mujoco.mjtObj.mjOBJ_BODY, "wheel"),
        chassis_body=int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "chassis")),
        floor_geom=int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")),
        ride_height=2 * params.wheel_radius + CLEARANCE,
    )
