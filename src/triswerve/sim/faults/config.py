"""The faults of one run: :class:`FaultConfig`, from a run config's ``[faults]`` table,
from ``--fault`` arguments, or from fault objects built in Python (yours included)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypeVar

from triswerve.errors import ConfigError
from triswerve.sim.faults.parsing import FieldValue, make_fault
from triswerve.sim.faults.types import Fault, Payload
from triswerve.sim.safety import SafetyStop

F = TypeVar("F")


@dataclass(frozen=True)
class FaultConfig:
    """The faults of one run (the ``[faults]`` table).

    ``faults`` may hold any :class:`~triswerve.sim.faults.types.Fault`: the built-in
    kinds, :class:`~triswerve.sim.safety.SafetyStop` settings, and objects of your own
    that implement :class:`~triswerve.sim.faults.types.PlantFault`.
    """

    faults: tuple[Fault, ...] = ()
    """Faults in the order given; several of one kind are allowed except ``payload``."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "faults", tuple(self.faults))
        for f in self.faults:
            if not isinstance(f, Fault):
                raise ConfigError(f"faults: expected fault objects (a 'kind' and a "
                                  f"validate(where) method), got {f!r}")
            f.validate(f"faults.{f.kind}")
        if sum(isinstance(f, Payload) for f in self.faults) > 1:
            raise ConfigError("faults.payload: at most one payload; add the masses up")
        if sum(isinstance(f, SafetyStop) for f in self.faults) > 1:
            raise ConfigError("faults.safety: given more than once")

    @property
    def safety(self) -> SafetyStop:
        """The steering watchdog's settings (default :class:`SafetyStop`)."""
        found = self.of(SafetyStop)
        return found[-1] if found else SafetyStop()

    def __bool__(self) -> bool:
        return bool(self.faults)

    def of(self, cls: type[F]) -> list[F]:
        """The faults of one kind."""
        return [f for f in self.faults if isinstance(f, cls)]

    @classmethod
    def from_dict(cls, d: object, where: str = "faults") -> FaultConfig:
        """Validate a ``[faults]`` table: ``[faults.NAME]`` sub-tables, or arrays of tables
        ``[[faults.NAME]]`` for several faults of one kind."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where}: expected a table, got {d!r}")
        out: list[Fault] = []
        for name, value in d.items():
            items = value if isinstance(value, list) else [value]
            for i, item in enumerate(items):
                w = f"{where}.{name}" + (f"[{i}]" if isinstance(value, list) else "")
                out.append(make_fault(name, item, w))
        return cls(tuple(out))

    @classmethod
    def from_cli(cls, specs: list[str] | None) -> FaultConfig:
        """Parse ``--fault NAME[:FIELD=VALUE,...]`` arguments."""
        out: list[Fault] = []
        for spec in specs or []:
            name, _, rest = spec.partition(":")
            values: dict[str, FieldValue] = {}
            for part in filter(None, (p.strip() for p in rest.split(","))):
                key, eq, val = part.partition("=")
                if not eq:
                    raise ConfigError(f"--fault {spec}: expected FIELD=VALUE, got '{part}'")
                values[key.strip()] = val
            out.append(make_fault(name.strip(), values, f"--fault {name.strip()}"))
        return cls(tuple(out))

    def merged(self, other: FaultConfig) -> FaultConfig:
        """These faults followed by ``other``'s."""
        return FaultConfig(self.faults + other.faults)
