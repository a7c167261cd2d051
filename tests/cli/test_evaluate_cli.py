"""``triswerve evaluate`` on logs made by ``triswerve track``: same metrics, messy logs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from triswerve.cli import main

METRICS = (
    "steps",
    "lateral_error_max_m",
    "lateral_error_rmse_m",
    "heading_error_max_deg",
    "heading_error_rmse_deg",
    "along_track_error_max_m",
    "along_track_error_rmse_m",
    "final_position_error_m",
)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short actuated-plant run with a start offset, so the errors are not zero."""
    out = tmp_path_factory.mktemp("run")
    rc = main(
        [
            "track",
            "--trajectory",
            "circle",
            "--controller",
            "mpc",
            "--horizon",
            "8",
            "--plant",
            "actuated",
            "--initial-offset",
            "0.05,-0.03,0.1",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    return out


def _rows(run_dir: Path) -> tuple[str, np.ndarray]:
    lines = (run_dir / "log.csv").read_text().splitlines()
    header = lines[0].split(",")
    cols = [header.index(c) for c in ("t", "x", "y", "theta")]
    data = np.array([[float(r.split(",")[c]) for c in cols] for r in lines[1:]])
    return "t,x,y,theta", data


def _write(path: Path, header: str, data: np.ndarray) -> Path:
    path.write_text(
        header + "\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in data)
    )
    return path


def _evaluate(log: Path, out: Path, *extra: str) -> dict:
    rc = main(["evaluate", "--log", str(log), "--reference", "circle", "--out", str(out), *extra])
    assert rc == 0
    assert (out / "tracking.png").stat().st_size > 10_000
    return json.loads((out / "summary.json").read_text())


def test_evaluating_a_runs_own_log_gives_its_metrics(run_dir: Path, tmp_path: Path) -> None:
    run = json.loads((run_dir / "summary.json").read_text())
    ev = _evaluate(run_dir / "log.csv", tmp_path / "ev")
    assert run["lateral_error_max_m"] > 1e-3  # the offset makes this a real test
    for k in METRICS:
        assert ev[k] == pytest.approx(run[k], rel=1e-12, abs=1e-15), k


def test_shifted_clock_whitespace_and_duplicates_change_nothing(
    run_dir: Path, tmp_path: Path
) -> None:
    run = json.loads((run_dir / "summary.json").read_text())
    _, data = _rows(run_dir)
    shifted = data.copy()
    shifted[:, 0] += 1234.5  # a robot's clock does not start at 0
    dup = np.insert(shifted, 10, shifted[10], axis=0)
    f = tmp_path / "robot.txt"
    f.write_text(
        "# logged by the robot\nt x y theta\n"
        + "".join(" ".join(repr(float(v)) for v in r) + "\n" for r in dup)
    )
    ev = _evaluate(f, tmp_path / "ev")
    assert ev["log_duplicates_dropped"] == 1
    for k in METRICS:
        assert ev[k] == pytest.approx(run[k], rel=1e-9, abs=1e-12), k


def test_lower_rate_log_agrees_with_full_rate(run_dir: Path, tmp_path: Path) -> None:
    run = json.loads((run_dir / "summary.json").read_text())
    header, data = _rows(run_dir)
    ev = _evaluate(_write(tmp_path / "20hz.csv", header, data[::5]), tmp_path / "ev")
    assert ev["steps"] == len(data[::5])
    # Subsampling a smooth error signal at 20 Hz changes its RMSE by a few per cent.
    assert ev["lateral_error_rmse_m"] == pytest.approx(run["lateral_error_rmse_m"], rel=0.1)
    assert ev["lateral_error_max_m"] <= run["lateral_error_max_m"] + 1e-12


def test_gap_is_reported(run_dir: Path, tmp_path: Path) -> None:
    header, data = _rows(run_dir)
    gappy = np.concatenate([data[:100], data[150:]])
    ev = _evaluate(_write(tmp_path / "gap.csv", header, gappy), tmp_path / "ev")
    assert len(ev["log_gaps"]) == 1
    # Rows 100..149 removed: the interval from row 99 to row 150 lasts 51 periods.
    assert ev["log_gap_time_s"] == pytest.approx(0.51, abs=1e-9)


def test_unsorted_log_is_rejected_then_sorted_on_request(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = json.loads((run_dir / "summary.json").read_text())
    header, data = _rows(run_dir)
    swapped = data.copy()
    swapped[[20, 21]] = swapped[[21, 20]]
    f = _write(tmp_path / "unsorted.csv", header, swapped)
    out = tmp_path / "ev"
    rc = main(["evaluate", "--log", str(f), "--reference", "circle", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "unsorted.csv:23" in err[0] and "backwards" in err[0]
    assert not out.exists()  # nothing half-written
    ev = _evaluate(f, out, "--sort")
    assert ev["log_reordered"] is True
    assert ev["lateral_error_rmse_m"] == pytest.approx(run["lateral_error_rmse_m"], rel=1e-12)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x,y\n0,0,0\n1,1,0\n", "missing column"),
        ("t,x,y,theta\n0,0,0,0\n0.01,0,x,0\n", "log.csv:3: column y"),
        ("t,x,y,theta\n0,0,0,0\n0,0.1,0,0\n", "repeats line 2"),
    ],
)
def test_bad_logs_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str
) -> None:
    f = tmp_path / "log.csv"
    f.write_text(text)
    rc = main(["evaluate", "--log", str(f), "--reference", "circle", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and message in err[0]


def test_log_outside_the_reference_time_is_rejected(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    header, data = _rows(run_dir)
    f = _write(tmp_path / "late.csv", header, data)
    rc = main(
        [
            "evaluate",
            "--log",
            str(f),
            "--reference",
            "circle",
            "--time-offset",
            "1000",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert rc == 2
    assert "no sample falls within" in capsys.readouterr().err


def test_log_that_starts_late_keeps_its_lateral_error(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    header, data = _rows(run_dir)
    late = _write(tmp_path / "late.csv", header, data[200:])  # recording began 2 s in
    assert data[0, 0] == 0.0  # the run's clock is the reference's: offset 0 aligns it
    aligned = _evaluate(late, tmp_path / "aligned", "--time-offset", "0")
    ev = _evaluate(late, tmp_path / "ev")  # first sample taken as t = 0: 2 s off
    # The nearest path point does not depend on the clock: same lateral and heading.
    for k in ("lateral_error_max_m", "lateral_error_rmse_m", "heading_error_max_deg"):
        assert ev[k] == pytest.approx(aligned[k], rel=1e-9, abs=1e-12), k
    assert aligned["along_track_error_max_m"] < 0.1
    assert ev["along_track_error_rmse_m"] > 1.0  # the clock offset shows as "ahead"
    same = _evaluate(late, tmp_path / "gs", "--global-search")  # kept: the default
    assert same["lateral_error_rmse_m"] == ev["lateral_error_rmse_m"]
    # The old time-windowed search reads the 2 s (~2.8 m) offset as lateral error.
    old = _evaluate(late, tmp_path / "old", "--window", "1")
    assert old["lateral_error_max_m"] > 0.5


def test_log_far_from_the_path_is_refused(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    header, data = _rows(run_dir)
    moved = data.copy()
    moved[:, 1] += 5.0  # e.g. logged in another frame: nowhere near the circle
    f = _write(tmp_path / "elsewhere.csv", header, moved)
    out = tmp_path / "o"
    rc = main(["evaluate", "--log", str(f), "--reference", "circle", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert "elsewhere.csv" in err[0] and "more than 1 m from the path" in err[0]
    assert "Traceback" not in err[0]
    assert not out.exists()


def test_bad_window_exits_2_with_one_line(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:  # argparse's usage error
        main(["evaluate", "--log", str(run_dir / "log.csv"), "--reference", "circle",
              "--window", "0", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "--window" in err[0]
