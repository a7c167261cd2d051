"""Tracker settings: the ``[tracker]`` table of a run TOML and its sub-tables.

Layout of the TOML (every key optional; defaults below)::

    [tracker]
    model = "body"                 # "body" (vx, vy, omega) or "module" (v_i, delta_i)
    prediction_horizon = 10        # Np of the fixed-horizon MPC [steps]
    control_horizon = 5            # Nc [steps], or "np" for Nc = Np
    increments = "total"           # "total" |u(k) - u(k-1)| <= limit*T, or "error" (paper)
    linearisation = "reference"    # "reference" (along the horizon) or "frozen" (paper)
    solver = "daqp"                # "daqp" or "piqp"
    slack_weight = 1e6             # rho
    error_cap = 0.1                # longest position error shown to the QP [m]

    [tracker.body]                 # weights of the body-twist model
    q = [1000.0, 1000.0, 100.0]    # on x, y, theta errors
    r = [1.0, 1.0, 0.01]           # on increments of vx, vy, omega
    s = [10.0, 10.0, 0.1]          # on error controls u - u_r (0 = the paper's cost)

    [tracker.module]               # weights of the module-level model
    q = [1000.0, 1000.0, 100.0]
    r = [1.0, 0.01]                # on increments of each wheel speed, each steering angle
    s = [5.0, 1.5]                 # on error controls of each wheel speed, steering angle
    compatibility = 1e4            # stiff penalty on the linearised rigid-body condition

    [tracker.dmpc]                 # dynamic horizon (SPEC §5)
    b0 = ...; b1 = ...; np_min = 5; np_max = 15; kappa_max = 4.0
    lookahead = 15                 # steps of reference scanned for max |kappa|
    control_horizon = 5            # or "np"

Why the default weights: see :class:`BodyWeights`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Literal, TypeVar, get_args

from triswerve.errors import ConfigError
from triswerve.validation import integer, known_keys, number

ModelName = Literal["body", "module"]
"""The built-in control models (``TrackerConfig.model``)."""
Increments = Literal["total", "error"]
"""Increment-bound semantics (``TrackerConfig.increments``)."""
Linearisation = Literal["reference", "frozen"]
"""Where the model is linearised (``TrackerConfig.linearisation``)."""
MODELS: tuple[str, ...] = get_args(ModelName)
INCREMENTS: tuple[str, ...] = get_args(Increments)
LINEARISATIONS: tuple[str, ...] = get_args(Linearisation)


def solver_choices() -> tuple[str, ...]:
    """The QP backends a config may name: the solver registry's
    (:func:`triswerve.control.qp.register_solver` adds yours)."""
    from triswerve.control.qp import solver_names

    return solver_names()


def _number(value: Any, where: str, *, positive: bool = False) -> float:
    """A finite, non-negative (or positive) float, or a ConfigError naming ``where``."""
    return number(value, where, minimum=0.0, strict=positive)


def _vector(value: Any, n: int, where: str, *, positive: bool = False) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ConfigError(f"{where}: expected a list of {n} numbers, got {value!r}")
    return tuple(_number(v, f"{where}[{i}]", positive=positive) for i, v in enumerate(value))


def _integer(value: Any, where: str, *, minimum: int = 1) -> int:
    return integer(value, where, minimum=minimum)


def _choice(value: Any, options: tuple[str, ...], where: str) -> str:
    if not isinstance(value, str) or value not in options:
        raise ConfigError(f"{where}: expected one of {list(options)}, got {value!r}")
    return value


def _control_horizon(value: Any, where: str) -> int | None:
    """An integer >= 1, or ``"np"`` / None meaning Nc = Np."""
    if value is None or value == "np":
        return None
    if isinstance(value, str):
        raise ConfigError(f"{where}: expected an integer >= 1 or \"np\", got {value!r}")
    return _integer(value, where)


_C = TypeVar("_C")


def _built(cls: type[_C], kw: dict[str, Any], where: str, own: str) -> _C:
    """``cls(**kw)``, its errors renamed from the path its constructor names (``own``) to
    ``where``, the table the values were read from."""
    try:
        return cls(**kw)
    except ConfigError as e:
        msg = str(e)
        if where != own and msg.startswith(own + "."):
            msg = where + msg[len(own):]
        raise ConfigError(msg) from None


def _table(d: Any, cls: type, where: str) -> dict[str, Any]:
    return known_keys(d, (f.name for f in fields(cls)), where)


def _check_weights(obj: Any, where: str) -> None:
    """Validate weight tuples given in Python (from_dict validates TOML before this)."""
    for name, strict in (("q", False), ("r", True), ("s", False)):
        vals = getattr(obj, name)
        n = len(vals)
        object.__setattr__(obj, name, _vector(list(vals), n, f"{where}.{name}", positive=strict))


def _qrs_weights(d: dict[str, Any], n_control: int, where: str) -> dict[str, Any]:
    """The ``q`` (3 state errors), ``r`` and ``s`` (``n_control`` each) weights present
    in a validated table, as keyword arguments."""
    kw: dict[str, Any] = {}
    if "q" in d:
        kw["q"] = _vector(d["q"], 3, f"{where}.q")
    if "r" in d:
        kw["r"] = _vector(d["r"], n_control, f"{where}.r", positive=True)
    if "s" in d:
        kw["s"] = _vector(d["s"], n_control, f"{where}.s")
    return kw


@dataclass(frozen=True)
class BodyWeights:
    """Cost weights of the body-twist model, J = Σ eᵀ Q e + Σ Δuᵀ R Δu.

    Chosen by a sweep on the built-in trajectories (kinematic loop: 0.1 m / 0.1 m / 10°
    start offsets, a 30 ms twist lag, 0.5 mm pose noise; Np = 5, 10, 15): with
    Q = (1000, 1000, 100), R = (1, 1, 0.01) and S = (10, 10, 0.1) every horizon converges
    to < 1 mm within 1.4 s without overshoot, Np = 5 is within 10 % of Np = 15 under lag
    and better under noise, so short horizons are not handicapped.  Heavier R or S
    (x10) filters noise a little better but slows convergence past 2 s; S = 0 (the
    paper's cost) overshoots by 0.2–0.36 m.  Yaw-rate weights are 100x smaller because
    one rad/s of omega moves the robot's heading, not its position.
    """

    q: tuple[float, float, float] = (1000.0, 1000.0, 100.0)
    """Weights on the x, y [1/m^2] and theta [1/rad^2] errors, every predicted step."""
    r: tuple[float, float, float] = (1.0, 1.0, 0.01)
    """Weights on the increments of vx, vy [s^2/m^2] and omega [s^2/rad^2] per step."""
    s: tuple[float, float, float] = (10.0, 10.0, 0.1)
    """Weights on the error controls u_e = u - u_r of vx, vy [s^2/m^2] and omega
    [s^2/rad^2] at every predicted step (an extension; 0 gives the paper's cost).  They
    damp the velocity error, which the paper's cost leaves free: without them a 0.1 s
    horizon reverses at full acceleration to remove a 0.1 m lead and overshoots by
    0.2–0.36 m, because it cannot see the acceleration it needs afterwards."""

    def __post_init__(self) -> None:
        _check_weights(self, "tracker.body")

    @classmethod
    def from_dict(cls, d: object, where: str = "tracker.body") -> BodyWeights:
        """Validate a ``[tracker.body]`` table."""
        return cls(**_qrs_weights(_table(d, cls, where), 3, where))


@dataclass(frozen=True)
class ModuleWeights:
    """Cost weights of the module-level model (controls [v_1..v_N, delta_1..delta_N])."""

    q: tuple[float, float, float] = (1000.0, 1000.0, 100.0)
    """Weights on the x, y [1/m^2] and theta [1/rad^2] errors."""
    r: tuple[float, float] = (1.0, 0.01)
    """Weights on the increment of every wheel speed [s^2/m^2] and every steering
    angle [1/rad^2] per step."""
    s: tuple[float, float] = (5.0, 1.5)
    """Weights on the error controls of every wheel speed [s^2/m^2] and steering angle
    [1/rad^2] at every predicted step (0 gives the paper's cost); see BodyWeights.s.
    Chosen by a sweep once the reference's wheel commands were written in the robot's
    own heading (``ModuleModel.reference_window``): 24 stress cases of seed 1 (start
    offsets up to 0.5 m and 90 degrees, kinematic and actuated) plus cases 262 and 914;
    the actuated complex / figure-eight and the MuJoCo complex curves; and the
    full-speed figure-eight from 0.4 m / 0.2 m offsets on the ideal plant.  (5, 1.5):
    final position error worst 7.8 mm, lateral max 4.20 / 0.77 / 4.34 mm (body model
    4.3 mm; 4.15 / 0.73 / 4.30 mm), every figure-eight offset closed.  The former
    (10, 3) converged slowly (time constant near 1 s against 0.2 s for the body model,
    worst final error 15.9 mm; 60 mm on case 914 before the heading fix); (3.33, 1.0)
    was more accurate on complex (3.45 mm) but from 0.4 m off the full-speed
    figure-eight stayed 0.12 m away (chasing at the limits, as (3, 0.01) once did)."""
    compatibility: float = 1e4
    """Weight of the stiff penalty on the linearised rigid-body compatibility residual
    C·dw/d(v, delta)·u_e [1/(m/s)^2]; a penalty (not an equality) because the 2N - 3
    independent conditions are rank-deficient rows that active-set solvers dislike."""

    def __post_init__(self) -> None:
        _check_weights(self, "tracker.module")
        object.__setattr__(self, "compatibility",
                           _number(self.compatibility, "tracker.module.compatibility"))

    @classmethod
    def from_dict(cls, d: object, where: str = "tracker.module") -> ModuleWeights:
        """Validate a ``[tracker.module]`` table."""
        d = _table(d, cls, where)
        kw = _qrs_weights(d, 2, where)
        if "compatibility" in d:
            kw["compatibility"] = _number(d["compatibility"], f"{where}.compatibility")
        return cls(**kw)


@dataclass(frozen=True)
class DmpcConfig:
    """The curvature-to-horizon law of DMPC (see :mod:`triswerve.control.horizon`).

    The default b0, b1 are the least-squares fit of the law to the paper's Table 1
    (``triswerve fit-horizon``), with the paper's Np_min = 5, Np_max = 15,
    kappa_max = 4 1/m.
    """

    b0: float = 1.0064
    """Fraction of (Np_max - Np_min) reached at kappa_max (dimensionless)."""
    b1: float = 0.4265
    """Saturation rate of the exponential (dimensionless; 0 = linear law)."""
    np_min: int = 5
    """Horizon on straight reference [steps]."""
    np_max: int = 15
    """Largest horizon [steps]."""
    kappa_max: float = 4.0
    """Curvature at which the law reaches about Np_max [1/m]."""
    lookahead: int | None = None
    """Steps of reference (from the current one) scanned for max |kappa|; None means
    ``np_max``: the horizon grows as soon as the longest horizon could see the bend,
    so the controller has the whole bend in view by the time it must start turning."""
    control_horizon: int | None = 5
    """Nc = min(this, Np) [steps]; None means Nc = Np.  Default 5: beyond that extra free
    increments buy almost nothing (SPEC §5) and the QP keeps one shape, so DAQP's warm
    start survives horizon changes."""

    def __post_init__(self) -> None:
        where = "tracker.dmpc"
        object.__setattr__(self, "b0", _number(self.b0, f"{where}.b0", positive=True))
        v = self.b1
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ConfigError(f"{where}.b1: expected a finite number, got {v!r}")
        object.__setattr__(self, "b1", float(v))
        for key in ("np_min", "np_max"):
            object.__setattr__(self, key, _integer(getattr(self, key), f"{where}.{key}"))
        object.__setattr__(self, "kappa_max",
                           _number(self.kappa_max, f"{where}.kappa_max", positive=True))
        if self.lookahead is not None:
            object.__setattr__(self, "lookahead",
                               _integer(self.lookahead, f"{where}.lookahead"))
        object.__setattr__(self, "control_horizon",
                           _control_horizon(self.control_horizon, f"{where}.control_horizon"))
        if self.np_max < self.np_min:
            raise ConfigError(
                f"{where}.np_max: expected >= np_min ({self.np_min}), got {self.np_max}"
            )

    @property
    def lookahead_steps(self) -> int:
        """The resolved look-ahead window [steps]."""
        return self.np_max if self.lookahead is None else self.lookahead

    @classmethod
    def from_dict(cls, d: object, where: str = "tracker.dmpc") -> DmpcConfig:
        """A ``[tracker.dmpc]`` table as a DmpcConfig (unknown fields rejected; the
        values validated once, by the constructor, errors naming ``<where>.<field>``)."""
        kw: dict[str, Any] = dict(_table(d, cls, where))
        return _built(cls, kw, where, "tracker.dmpc")


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of the LTV-MPC / DMPC trackers (SPEC §4–§5)."""

    model: ModelName = "body"
    """Control model: ``"body"`` (u = [vx, vy, omega]) or ``"module"`` (u = [v_i, delta_i],
    the paper's Eq. 20)."""
    prediction_horizon: int = 10
    """Np of the fixed-horizon MPC [steps of T]."""
    control_horizon: int | None = 5
    """Nc <= Np [steps]; None means Nc = Np."""
    increments: Increments = "total"
    """Increment-bound semantics: ``"total"`` bounds |u(k) - u(k-1)| by the robot's
    acceleration / steering-rate limits times T (physical; default), ``"error"`` bounds
    |Δu_e| by the same numbers (the paper's; the feedforward then passes unbounded)."""
    linearisation: Linearisation = "reference"
    """``"reference"``: A_k, B_k at every reference point of the horizon (default: same
    cost, more accurate, and it is what lets a longer horizon start a turn early);
    ``"frozen"``: A, B of the current reference point over the whole horizon (paper)."""
    solver: str = "daqp"
    """QP backend: ``"daqp"`` (default) or ``"piqp"``."""
    slack_weight: float = 1e6
    """rho, weight of the squared slack that softens the limit rows."""
    error_cap: float = 0.1
    """Longest position error the QP is shown [m]; a longer one is shortened along its
    direction.  With a horizon of a tenth of a second and the acceleration limits in the
    QP, the full error of a start half a metre off a curve made the controller chase the
    reference at its acceleration limit and fall further behind (figure-eight, 0.5 m to
    the side: 1.04 m away after 3 s); capped at 0.1 m it closes the error at a pace it
    can brake from (0.5 m -> 0 with no growth, both models; errors below the cap, i.e.
    all of normal tracking, are unaffected)."""
    body: BodyWeights = field(default_factory=BodyWeights)
    """Weights of the body model."""
    module: ModuleWeights = field(default_factory=ModuleWeights)
    """Weights of the module model."""
    dmpc: DmpcConfig = field(default_factory=DmpcConfig)
    """Horizon law of DMPC."""

    def __post_init__(self) -> None:
        # Valid once constructed, not only when read from TOML: a misspelt option would
        # otherwise mean something else (the MPC compares these strings with ==).
        where = "tracker"
        _choice(self.model, MODELS, f"{where}.model")
        _choice(self.increments, INCREMENTS, f"{where}.increments")
        _choice(self.linearisation, LINEARISATIONS, f"{where}.linearisation")
        _choice(self.solver, solver_choices(), f"{where}.solver")
        object.__setattr__(self, "prediction_horizon",
                           _integer(self.prediction_horizon, f"{where}.prediction_horizon"))
        if self.control_horizon is not None:
            object.__setattr__(self, "control_horizon",
                               _integer(self.control_horizon, f"{where}.control_horizon"))
        object.__setattr__(self, "slack_weight",
                           _number(self.slack_weight, f"{where}.slack_weight", positive=True))
        object.__setattr__(self, "error_cap", _number(self.error_cap, "tracker.error_cap",
                                                      positive=True))
        nc = self.control_horizon
        if nc is not None and nc > self.prediction_horizon:
            raise ConfigError(
                f"tracker.control_horizon: expected <= prediction_horizon "
                f"({self.prediction_horizon}), got {nc}"
            )

    def resolved_nc(self, np_: int) -> int:
        """Nc for a fixed horizon ``np_``."""
        return np_ if self.control_horizon is None else min(self.control_horizon, np_)

    @classmethod
    def from_dict(cls, d: object, where: str = "tracker") -> TrackerConfig:
        """A ``[tracker]`` table as a TrackerConfig: unknown fields rejected, the TOML
        spellings coerced (``control_horizon = "np"`` is None, sub-tables become their
        types); every value is validated once, by the constructor, and its errors name
        ``<where>.<field>``, the value and what was expected."""
        kw: dict[str, Any] = dict(_table(d, cls, where))
        if "control_horizon" in kw:
            kw["control_horizon"] = _control_horizon(kw["control_horizon"],
                                                     f"{where}.control_horizon")
        for name, sub in (("body", BodyWeights), ("module", ModuleWeights),
                          ("dmpc", DmpcConfig)):
            if name in kw:
                kw[name] = sub.from_dict(kw[name], f"{where}.{name}")
        return _built(cls, kw, where, "tracker")
