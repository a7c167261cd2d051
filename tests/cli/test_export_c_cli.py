"""``triswerve export-c``: writes the library; bad settings are one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from triswerve.cli import main


def test_export_c_writes_the_library(tmp_path: Path) -> None:
    out = tmp_path / "c"
    assert main(["export-c", "--robot", "paper", "--out", str(out)]) == 0
    cfg = (out / "tsw_config.h").read_text()
    assert "#define TSW_N_MODULES 3" in cfg and "#define TSW_NP_MAX 15" in cfg
    assert (out / "Makefile").is_file() and (out / "daqp" / "LICENSE").is_file()


def test_export_c_fixed_horizon_from_config(tmp_path: Path) -> None:
    toml = tmp_path / "run.toml"
    toml.write_text("[tracker]\nprediction_horizon = 12\ncontrol_horizon = 4\n")
    out = tmp_path / "c"
    assert main(["export-c", "--controller", "mpc", "--config", str(toml),
                 "--out", str(out)]) == 0
    cfg = (out / "tsw_config.h").read_text()
    assert "#define TSW_NP_MIN 12" in cfg and "#define TSW_NP_MAX 12" in cfg
    assert "#define TSW_NC_MAX 4" in cfg


@pytest.mark.parametrize("table, needle", [
    ('model = "module"', "tracker.model"),
    ('linearisation = "frozen"', "tracker.linearisation"),
    ('solver = "piqp"', "tracker.solver"),
])
def test_export_c_rejects_unsupported(tmp_path: Path, capsys, table: str, needle: str) -> None:
    toml = tmp_path / "run.toml"
    toml.write_text(f"[tracker]\n{table}\n")
    out = tmp_path / "c"
    assert main(["export-c", "--config", str(toml), "--out", str(out)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists()
