"""A small fixed-seed stress campaign end to end: files, structure, reproduction of a
case by its command, and the checker's independence from the tracker's books."""

from __future__ import annotations

import csv
import json
import shlex
from dataclasses import replace

import numpy as np
import pytest

from triswerve.cli import main
from triswerve.experiments.executor import ProcessExecutor
from triswerve.robot.params import RobotParams
from triswerve.stress.campaign import CampaignSettings, make_case, run_campaign, track_case
from triswerve.stress.checks import CHECKS, check_run
from triswerve.stress.report import CSV_COLUMNS, write_report

SETTINGS = CampaignSettings(runs=12, seed=7)  # both models, kinematic + actuated, both controllers
PARAMS = RobotParams.paper()
TIMING = ("time", "_us")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("stress")
    result = run_campaign(SETTINGS, params=PARAMS)
    write_report(result, out)
    return result, out


def test_campaign_covers_every_combination(campaign):
    result, _ = campaign
    combos = {(o.case.plant, o.case.model, o.case.controller) for o in result.outcomes}
    assert len(combos) == 8
    assert [o.index for o in result.outcomes] == list(range(12))
    assert all(o.error is None for o in result.outcomes), [o.error for o in result.outcomes]


def test_output_files_exist_and_parse(campaign):
    result, out = campaign
    with open(out / "stress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 12 and list(rows[0]) == list(CSV_COLUMNS)
    data = json.loads((out / "stress.json").read_text())
    assert data["cases"] == 12 and data["passed"] + data["failed"] == 12
    assert data["failed"] == sum(r["passed"] == "0" for r in rows) == len(result.failures)
    assert set(data["by_plant"]) == {"kinematic", "actuated"}
    assert set(data["limit_checks"]) | set(data["increment_checks"]) | set(
        data["run_checks"]) == {*CHECKS, "error"}
    for check, counts in {**data["limit_checks"], **data["increment_checks"]}.items():
        assert counts["pass"] + counts["fail"] + counts["excused"] == 12, check
    assert (out / "stress.png").read_bytes()[:4] == b"\x89PNG"
    for i in range(12):
        assert (out / "cases" / str(i) / "case.csv").is_file()
        assert "triswerve track" in (out / "cases" / str(i) / "command.txt").read_text()
    failed = {int(r["index"]) for r in rows if r["passed"] == "0"}
    assert {int(p.name) for p in (out / "failures").glob("*")} == failed
    for i in failed:
        folder = out / "failures" / str(i)
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["trajectory"] == "case.csv"
        checks = json.loads((folder / "checks.json").read_text())
        assert checks["kinds"] == rows[i]["failures"].split(";")
        assert all(": " in r for r in checks["reasons"])


def test_a_case_command_reproduces_the_campaigns_run(campaign, tmp_path, monkeypatch,
                                                       capsys):
    result, out = campaign
    o = result.outcomes[6]  # actuated plant: noise and latency, seeded
    folder = out / "cases" / "6"
    argv = shlex.split((folder / "command.txt").read_text().splitlines()[-1])
    argv[argv.index("--out") + 1] = str(tmp_path / "run")
    monkeypatch.chdir(folder)
    rc = main(argv[1:])
    capsys.readouterr()
    assert rc in (0, 4)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert o.summary is not None
    same = {k: v for k, v in summary.items() if not any(s in k for s in TIMING)}
    theirs = {k: v for k, v in o.summary.items() if not any(s in k for s in TIMING)}
    assert same == theirs


def test_checker_does_not_read_the_trackers_books(campaign):
    result, _ = campaign
    for o in result.outcomes[:8:3]:
        case = o.case
        log = track_case(case, PARAMS).log
        k = len(log)
        scrubbed = replace(log, guard=np.ones(k), active=np.full(k, 99.0),
                           status=("fallback_stop",) * k)
        a = check_run(log, PARAMS, reference_steps=len(case.reference), settings=SETTINGS.checks)
        b = check_run(scrubbed, PARAMS, reference_steps=len(case.reference),
                      settings=SETTINGS.checks)
        assert [(c.name, c.status, c.worst) for c in a.checks if c.name != "step_time"] == [
            (c.name, c.status, c.worst) for c in b.checks if c.name != "step_time"]
        # And the campaign's verdict is this one (timing aside).
        assert [(c.name, c.status) for c in o.verdict.checks if c.name != "step_time"] == [
            (c.name, c.status) for c in a.checks if c.name != "step_time"]


def test_results_do_not_depend_on_the_executor(campaign):
    result, _ = campaign
    small = replace(SETTINGS, runs=3)
    parallel = run_campaign(small, params=PARAMS, executor=ProcessExecutor(2))
    for p, s in zip(parallel.outcomes, result.outcomes[:3], strict=True):
        assert np.array_equal(p.case.poses, s.case.poses)
        assert p.verdict.lateral_max_m == s.verdict.lateral_max_m
        assert [c.status for c in p.verdict.checks if c.name != "step_time"] == [
            c.status for c in s.verdict.checks if c.name != "step_time"]


def test_same_case_from_make_case(campaign):
    result, _ = campaign
    from triswerve.stress.campaign import CaseTask

    again = make_case(CaseTask(SETTINGS, PARAMS, 5))
    assert again.command() == result.outcomes[5].case.command()


def test_campaign_has_no_failures(campaign):
    # Every check but step_time: wall time is the benchmark's and the command's to report,
    # not a test's to assert (a loaded machine makes a step slow in every replay too).
    result, _ = campaign
    bad = [(o.index, [r for r in o.reasons if not r.startswith("step_time")])
           for o in result.failures]
    assert not [b for b in bad if b[1]], bad


def test_cli_writes_the_files_and_exits_4_on_failures(tmp_path, capsys):
    out = tmp_path / "s"
    rc = main(["stress", "--runs", "2", "--seed", "7", "--plant", "kinematic",
               "--model", "body", "--controller", "mpc", "--out", str(out)])
    captured = capsys.readouterr()
    data = json.loads((out / "stress.json").read_text())
    assert rc == (4 if data["failed"] else 0)
    assert data["settings"]["plants"] == ["kinematic"]
    last = captured.err.strip().splitlines()[-1]
    assert last.startswith("triswerve stress: ") and str(out) in last
    assert "stress: 2/2 tasks" in captured.err  # progress on stderr
    assert "body_accel" in captured.out  # the table


def test_cli_rejects_bad_options(tmp_path, capsys):
    assert main(["stress", "--runs", "0", "--out", str(tmp_path)]) == 2
    assert "--runs" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["stress", "--runs", "2", "--plant", "gazebo", "--out", str(tmp_path)])
    assert e.value.code == 2


@pytest.mark.parametrize("index", [262, 914])
def test_module_model_converges_on_the_cases_a_1000_run_campaign_failed(index: int) -> None:
    # Seed 1, cases 262 (actuated, tangent heading) and 914 (kinematic, spin while
    # translating), started 0.40 / 0.48 m and 67 / 90 degrees off: the module model
    # ended 22 and 60 mm off (the convergence check allows 20 mm): its wheel-angle cost
    # held the wheels at the reference's angles in the reference's heading, and its
    # error-control weights (10, 3), three times the body model's per twist, closed the
    # position error with a ~1 s time constant.  Measured after both fixes: 6.1 / 0.2 mm
    # (each fix alone also passes: 15.9 / 6.5 mm and about 6 / 0.2 mm).
    from triswerve.robot.params import load_robot
    from triswerve.stress.campaign import track_case
    from triswerve.stress.cases import generate_case
    from triswerve.stress.checks import check_run

    params = load_robot("paper")
    case = generate_case(1, index, params)
    assert case.model == "module"
    log = track_case(case, params).log
    verdict = check_run(log, params, reference_steps=len(case.reference), faulted=False,
                        replays=())
    assert verdict.check("convergence").status == "pass", verdict.check("convergence").reason
    assert verdict.check("divergence").status == "pass"
