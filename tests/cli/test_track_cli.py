"""``triswerve track`` end to end (in-process): files, keys, and one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from triswerve.cli import main

SUMMARY_KEYS = {
    "controller", "plant", "model", "robot", "trajectory", "seed", "steps",
    "lateral_error_max_m", "lateral_error_rmse_m", "heading_error_max_deg",
    "heading_error_rmse_deg", "along_track_error_max_m", "along_track_error_rmse_m",
    "solve_time_median_us", "solve_time_p99_us", "horizon_min", "horizon_mean",
    "horizon_max", "solver_failures",
}


def test_track_writes_summary_log_and_figure(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["track", "--trajectory", "figure-eight", "--controller", "dmpc",
               "--plant", "actuated", "--seed", "3", "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    s = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(s)
    assert (s["controller"], s["plant"], s["model"], s["trajectory"], s["seed"]) == (
        "dmpc", "actuated", "body", "figure-eight", 3)
    header = (out / "log.csv").read_text().splitlines()
    assert len(header) == s["steps"] + 1
    assert (out / "tracking.png").read_bytes()[:4] == b"\x89PNG"
    # DMPC adapts its horizon on a curved reference within the configured [5, 15].
    assert 5 <= s["horizon_min"] < s["horizon_max"] <= 15
    assert s["solver_failures"] == 0
    assert "lateral" in captured.out and "steps" in captured.err  # summary; progress


def test_track_mpc_options(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["track", "--trajectory", "straight", "--controller", "mpc", "--horizon", "7",
               "--model", "module", "--plant", "kinematic", "--initial-offset", "0,0.02,0",
               "--speed", "1.0", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    s = json.loads((out / "summary.json").read_text())
    assert (s["horizon_min"], s["horizon_max"], s["model"]) == (7, 7, "module")
    assert s["initial_offset"] == [0.0, 0.02, 0.0]
    # A 2 cm start offset on the ideal plant: the largest lateral error is the offset.
    assert s["lateral_error_max_m"] == pytest.approx(0.02, abs=1e-9)


@pytest.mark.parametrize(("argv", "match"), [
    (["--trajectory", "spiral"], "unknown trajectory 'spiral'"),
    (["--trajectory", "straight", "--initial-offset", "0.1,0.2"], "--initial-offset"),
    (["--trajectory", "straight", "--initial-offset", "a,b,c"], "--initial-offset"),
    (["--trajectory", "straight", "--horizon", "0"], "--horizon"),
    (["--trajectory", "straight", "--controller", "dmpc", "--horizon", "8"], "mpc"),
    (["--trajectory", "straight", "--config", "CONFIG"], "plant.latency_steps"),
    (["--trajectory", "straight", "--config", "/nonexistent.toml"], "no such config file"),
    (["--trajectory", "straight", "--dt", "0"], "--dt: expected a positive number [s]"),
    (["--trajectory", "straight", "--dt", "nan"], "--dt: expected a positive number [s]"),
    (["--trajectory", "straight", "--dt", "1e300"], "--dt: expected a control period <= 1 s"),
    (["--trajectory", "straight", "--dt", "0.0125"], "plant.substep: the control period "
                                                     "0.0125 s is not a whole multiple"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, match):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[plant]\nlatency_steps = -3\n")
    argv = [str(cfg) if a == "CONFIG" else a for a in argv]
    rc = main(["track", *argv, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and match in err
    assert not (tmp_path / "o" / "summary.json").exists()


def _log_times(folder):
    rows = (folder / "log.csv").read_text().splitlines()
    col = rows[0].split(",").index("t")
    return np.array([float(r.split(",")[col]) for r in rows[1:]])


def test_track_dt_runs_at_that_period_end_to_end(tmp_path, capsys):
    """--dt samples the reference, steps the plant and the tracker: the log's time stamps
    are 0.02 s apart (half as many steps as at the default 0.01 s)."""
    runs = {}
    for dt in ("0.01", "0.02"):
        out = tmp_path / dt
        rc = main(["track", "--trajectory", "straight", "--controller", "mpc",
                   "--plant", "kinematic", "--dt", dt, "--out", str(out)])
        assert rc == 0, capsys.readouterr().err
        runs[dt] = (json.loads((out / "summary.json").read_text()), _log_times(out))
    s, t = runs["0.02"]
    assert s["dt_s"] == 0.02 and runs["0.01"][0]["dt_s"] == 0.01
    assert np.allclose(np.diff(t), 0.02, rtol=0, atol=1e-9)
    # The same reference duration, sampled half as often.
    assert t[-1] == pytest.approx(runs["0.01"][1][-1], abs=0.02)
    assert len(t) == pytest.approx(len(runs["0.01"][1]) / 2, abs=1)
    assert s["lateral_error_max_m"] < 1e-6  # ideal plant: the tracker's model matched it


def test_track_dt_resamples_a_time_stamped_csv(tmp_path, capsys):
    csv = tmp_path / "timed.csv"
    csv.write_text("t,x,y,theta\n" + "".join(f"{0.1 * i:.1f},{0.02 * i:.3f},0,0\n"
                                             for i in range(21)))
    out = tmp_path / "o"
    rc = main(["track", "--trajectory", str(csv), "--plant", "kinematic", "--controller",
               "mpc", "--dt", "0.025", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    t = _log_times(out)
    assert np.allclose(np.diff(t), 0.025, rtol=0, atol=1e-9)
    assert t[-1] == pytest.approx(2.0, abs=0.025)
