"""docs/real-robot.md runs as written: its Python example records a stand-in robot bag,
then every ``triswerve`` command of its bash blocks runs on it (exit status 0), and the
Foxglove layout names only topics a run bag has."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from triswerve.cli import main
from triswerve.planning.maps import load_map
from triswerve.ros import RUN_TOPICS, bag_topics

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "real-robot.md"


def _blocks(kind: str) -> list[str]:
    return re.findall(rf"```{kind}\n(.*?)```", DOC.read_text(), re.S)


def test_commands_of_the_page_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    exec(compile(_blocks("python")[0], "real-robot.md#0", "exec"), {"__name__": "__doc__"})
    commands = [ln for b in _blocks("bash") for ln in b.splitlines()
                if ln.startswith("triswerve ")]
    assert len(commands) == 6
    for line in commands:
        assert main(shlex.split(line)[1:]) == 0, line
    summary = json.loads((tmp_path / "report/odom/summary.json").read_text())
    assert summary["lateral_error_rmse_m"] < 0.01  # the stand-in's few-mm error
    tf = json.loads((tmp_path / "report/tf/summary.json").read_text())
    tum = json.loads((tmp_path / "report/tum/summary.json").read_text())
    assert tum["lateral_error_rmse_m"] == pytest.approx(tf["lateral_error_rmse_m"], abs=1e-7)
    nav = tmp_path / "runs/nav.mcap"
    assert bag_topics(nav) == RUN_TOPICS
    with AnyReader([nav]) as reader:  # navigate's bag holds the map: walls, then obstacles
        conn = next(c for c in reader.connections if c.topic == "/map/obstacles")
        (msg,) = [reader.deserialize(raw, conn.msgtype) for _, _, raw in reader.messages([conn])]
    world = load_map("paper")
    assert len(msg.markers) == 1 + len(world.obstacles)
    x0, x1, y0, y1 = world.bounds
    walls = np.array([[p.x, p.y] for p in msg.markers[0].points])
    assert np.allclose(walls.min(axis=0), [x0, y0]) and np.allclose(walls.max(axis=0), [x1, y1])
    assert msg.markers[0].header.frame_id == "map"
    assert (tmp_path / "runs/nav/executed.tum").is_file()


def test_foxglove_layout_names_run_topics() -> None:
    layout = json.loads((ROOT / "docs" / "foxglove" / "triswerve-layout.json").read_text())
    named: set[str] = set()
    for panel in layout["configById"].values():
        named |= set(panel.get("topics", {}))
        for p in panel.get("paths", []):
            named.add(re.match(r"(/[\w/]+?)\.", p["value"]).group(1))  # type: ignore[union-attr]
        if "topicPath" in panel:
            named.add(panel["topicPath"].split(".")[0])
    assert named and named <= set(RUN_TOPICS), named - set(RUN_TOPICS)
    ids = set(re.findall(r'"(\w+![\w-]+)"', json.dumps(layout["layout"])))
    assert ids == set(layout["configById"])
