"""A missing optional extra gives one line naming it (the imports are hidden here)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from triswerve.cli import main
from triswerve.errors import ConfigError


def test_missing_ros_extra(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                           capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "rosbags", None)  # import rosbags -> ImportError
    bag = tmp_path / "bag"
    bag.mkdir()
    rc = main(["evaluate", "--log", str(bag), "--topic", "/odom", "--reference", "circle",
               "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert "pip install 'triswerve[ros]'" in err
    rc = main(["track", "--trajectory", "circle", "--mcap", str(tmp_path / "r.mcap"),
               "--out", str(tmp_path / "t")])
    assert rc == 2 and "triswerve[ros]" in capsys.readouterr().err


def test_missing_cluster_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    from triswerve.experiments.executor import DaskExecutor

    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ConfigError, match=r"pip install 'triswerve\[cluster\]'"):
        DaskExecutor("tcp://127.0.0.1:1")


def test_missing_gym_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.delitem(sys.modules, "triswerve.gym", raising=False)
    monkeypatch.delitem(sys.modules, "triswerve.gym.tracking_env", raising=False)
    with pytest.raises(ConfigError, match=r"pip install 'triswerve\[gym\]'"):
        import triswerve.gym  # noqa: F401
