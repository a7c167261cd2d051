"""Faults injected into the ``actuated`` and ``mujoco`` plants, to test a controller's
behaviour when the robot misbehaves.

Six built-in kinds, each a frozen dataclass (fields with units in
:mod:`~triswerve.sim.faults.types`), from a run config's ``[faults]`` table or the
track CLI's ``--fault NAME[:FIELD=VALUE,...]``:

===================  ======================================================================
``low_friction``     a rectangle of floor where wheels lose grip.  ``mujoco``: the wheels
                     whose centres are on it get friction ``friction``; ``actuated`` (no
                     forces): their ground speed is ``actuated_slip_scale`` x wheel speed.
``slow_steering``    steering motors that turn only ``rate_scale`` x ``max_steer_rate``
                     from ``start`` on (all modules, or one).
``stuck_module``     one module's steering freezes from ``start`` at ``angle`` (default: the
                     angle it has then); its wheel keeps driving as commanded.
``pose_dropout``     pose updates lost with ``probability`` in ``[start, start + duration)``
                     (the runner dead-reckons from encoders and gyro).
``noise_burst``      extra white noise on the measured pose (and gyro) in a time window.
``payload``          extra mass on the chassis.  ``mujoco``: a rigid body of ``mass`` at
                     (``x``, ``y``, ``z``) in {B}; ``actuated`` (no masses): the wheels'
                     acceleration limit scales by M / (M + mass) and the drive lag by
                     (M + mass) / M, M the robot's mass (the same motor torque moves more).
===================  ======================================================================

``[faults.safety]`` (:class:`~triswerve.sim.safety.SafetyStop`) sets the watchdogs
that stop the robot when a fault shows.  A fault of your own implements
:class:`PlantFault` and goes into :class:`FaultConfig` as an instance;
:func:`register_fault` makes its kind nameable in TOML and on the command line.

Modules: :mod:`~triswerve.sim.faults.types` (what a fault is, the built-in kinds),
:mod:`~triswerve.sim.faults.parsing` (the kind registry, field parsing),
:mod:`~triswerve.sim.faults.config` (:class:`FaultConfig`),
:mod:`~triswerve.sim.faults.plant` (:class:`FaultyPlant`, :func:`make_faulty_plant`).
"""

from triswerve.sim.faults.config import FaultConfig
from triswerve.sim.faults.parsing import FAULT_TYPES, make_fault, register_fault
from triswerve.sim.faults.plant import FAULTY_PLANTS, FaultyPlant, make_faulty_plant, robot_mass
from triswerve.sim.faults.types import (
    Fault,
    LowFriction,
    NoiseBurst,
    Payload,
    PlantFault,
    PoseDropout,
    SlowSteering,
    StuckModule,
)
from triswerve.sim.safety import SafetyStop, SafetyWatchdog

__all__ = [
    "FAULTY_PLANTS",
    "FAULT_TYPES",
    "Fault",
    "FaultConfig",
    "FaultyPlant",
    "LowFriction",
    "NoiseBurst",
    "Payload",
    "PlantFault",
    "PoseDropout",
    "SafetyStop",
    "SafetyWatchdog",
    "SlowSteering",
    "StuckModule",
    "make_fault",
    "make_faulty_plant",
    "register_fault",
    "robot_mass",
]
