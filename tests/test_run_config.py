"""The run-config loader, its documentation and its example."""

from __future__ import annotations

import re
import tomllib
from dataclasses import fields
from pathlib import Path

import pytest

from triswerve.config import RunConfig, load_run_config
from triswerve.control.config import BodyWeights, DmpcConfig, ModuleWeights, TrackerConfig
from triswerve.errors import ConfigError
from triswerve.sim.config import PlantConfig, SensorConfig

ROOT = Path(__file__).resolve().parents[1]


def test_defaults_without_a_file():
    assert load_run_config(None) == RunConfig()


def test_example_loads_and_equals_defaults_for_the_paper_robot():
    cfg = load_run_config(ROOT / "examples" / "run.toml")
    assert cfg.tracker == TrackerConfig.from_dict({"dmpc": {"lookahead": 15}})
    # The example spells out the paper robot's actuator values and the sensor defaults.
    assert cfg.plant.sensors == SensorConfig()
    assert (cfg.plant.steer_time_constant, cfg.plant.max_steer_rate) == (0.02, 10.0)


def _sections(doc: str) -> dict[str, str]:
    """Text under each ``## `[table]``` / ``### `[table]``` heading, by table name."""
    parts = re.split(r"^#{2,3} `\[([a-z.]+)\]`.*$", doc, flags=re.M)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts) - 1, 2)}


def test_every_field_is_documented_with_its_default():
    sections = _sections((ROOT / "docs" / "config.md").read_text())
    tables = {"tracker": TrackerConfig, "tracker.body": BodyWeights,
              "tracker.module": ModuleWeights, "tracker.dmpc": DmpcConfig,
              "plant": PlantConfig, "plant.sensors": SensorConfig}
    for table, cls in tables.items():
        assert table in sections, f"no section for [{table}] in config.md"
        text = sections[table]
        for f in fields(cls):
            if f"{table}.{f.name}" in tables:  # a sub-table, documented as its own section
                continue
            row = re.search(rf"^\| `{f.name}` \| ([^|]*) \|", text, flags=re.M)
            assert row, f"{table}.{f.name} not documented"
            literal = re.fullmatch(r"`([^`]*)`", row.group(1).strip())
            default = f.default
            if literal and isinstance(default, (int, float, str, tuple)):
                # A literal documented default must be the code's default.
                value = tomllib.loads(f"v = {literal.group(1)}")["v"]
                if isinstance(default, tuple):
                    value = tuple(value) if isinstance(value, list) else (value,)
                if isinstance(default, int) and not isinstance(default, bool) and \
                        isinstance(value, str):
                    continue  # e.g. control_horizon = "np" written for None
                assert value == default, f"{table}.{f.name}: docs say {literal.group(1)}, " \
                                         f"code {default!r}"


@pytest.mark.parametrize(("text", "match"), [
    ("[trackr]\n", "trackr: unknown table"),
    ("[plant]\nlatency_steps = -1\n", r"plant\.latency_steps"),
    ("[plant.sensors]\npose_noise_std = 1\n", r"plant\.sensors\.pose_noise_std"),
    ("[tracker]\nmodel = 'wheels'\n", r"tracker\.model"),
    ("[tracker]\nhorizon = 3\n", r"tracker\.horizon"),
    ("[plant\n", "invalid TOML"),
])
def test_bad_files_name_file_and_field(tmp_path, text, match):
    p = tmp_path / "run.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match) as e:
        load_run_config(p)
    assert str(p) in str(e.value)


def test_missing_file():
    with pytest.raises(ConfigError, match="no such config file"):
        load_run_config("/nonexistent/run.toml")
