"""Run configuration: one TOML file with ``[tracker]``, ``[plant]`` and ``[faults]`` tables.

Every field is optional; ``docs/config.md`` lists each with its default, and
``examples/run.toml`` is a complete example.  Unknown tables and fields are rejected
with the field named, so a typo never silently falls back to a default.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from triswerve.control.config import TrackerConfig
from triswerve.errors import ConfigError
from triswerve.io import read_document
from triswerve.sim.config import PlantConfig
from triswerve.sim.faults import FaultConfig

TABLES = ("tracker", "plant", "faults")
"""The top-level tables a run TOML may hold."""


@dataclass(frozen=True)
class RunConfig:
    """Tracker and plant settings of one run."""

    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    """MPC / DMPC settings (``[tracker]``)."""
    plant: PlantConfig = field(default_factory=PlantConfig)
    """Simulated robot's deviations from the ideal model (``[plant]``)."""
    faults: FaultConfig = field(default_factory=FaultConfig)
    """Faults injected into the actuated / mujoco plant (``[faults]``, see
    :mod:`triswerve.sim.faults`); none by default."""

    @classmethod
    def from_dict(cls, d: object, source: str = "<dict>") -> RunConfig:
        """Validate the parsed TOML; errors read ``<source>: <table>.<field>: ...``."""
        try:
            if not isinstance(d, dict):
                raise ConfigError(f"expected a table at the top level, got {d!r}")
            for key in d:
                if key not in TABLES:
                    raise ConfigError(f"{key}: unknown table; expected one of {list(TABLES)}")
            tracker = (TrackerConfig.from_dict(d["tracker"], where="tracker")
                       if "tracker" in d else TrackerConfig())
            plant = (PlantConfig.from_dict(d["plant"], where="plant")
                     if "plant" in d else PlantConfig())
            faults = (FaultConfig.from_dict(d["faults"], where="faults")
                      if "faults" in d else FaultConfig())
        except ConfigError as e:
            raise ConfigError(f"{source}: {e}") from None
        return cls(tracker=tracker, plant=plant, faults=faults)


def load_run_config(path: str | Path | None) -> RunConfig:
    """Read a run TOML; ``None`` gives the defaults.

    Raises
    ------
    ConfigError
        Naming the file: missing or unreadable, invalid TOML (with its line), or a bad
        table / field / value.
    """
    if path is None:
        return RunConfig()
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such config file")
    return RunConfig.from_dict(read_document(p, ConfigError), source=str(p))
