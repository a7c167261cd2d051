"""Output sets appear whole: temporary folder renamed into place, previous results kept
on failure, foreign folders refused, usual file modes, progress quiet for logs."""

import io
import os
import stat

import pytest

from triswerve.cli import main
from triswerve.cli.progress import progress_printer
from triswerve.errors import ConfigError
from triswerve.io import write_json
from triswerve.outputs import MARKER, check_output_file, output_folder


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_failed_run_leaves_previous_results_untouched(tmp_path):
    out = tmp_path / "res"
    with output_folder(out) as tmp:
        (tmp / "a.txt").write_text("first")
    with pytest.raises(KeyboardInterrupt), output_folder(out) as tmp:
        (tmp / "b.txt").write_text("half")
        raise KeyboardInterrupt
    assert _names(out) == [MARKER, "a.txt"]
    assert (out / "a.txt").read_text() == "first"
    assert _names(tmp_path) == ["res"]  # no temporary folder left


def test_second_run_replaces_the_set_as_a_whole(tmp_path):
    out = tmp_path / "res"
    with output_folder(out) as tmp:
        (tmp / "old_only.txt").write_text("x")
    with output_folder(out) as tmp:
        (tmp / "new.txt").write_text("y")
    assert _names(out) == [MARKER, "new.txt"]
    assert _names(tmp_path) == ["res"]


def test_foreign_folder_needs_force(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("keep me")
    with pytest.raises(ConfigError, match="not empty and was not written by triswerve"):
        with output_folder(out):
            pass
    assert (out / "thesis.tex").read_text() == "keep me"
    with output_folder(out, force=True) as tmp:
        (tmp / "r.txt").write_text("r")
    assert _names(out) == [MARKER, "r.txt"]


def test_current_folder_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match="current folder"):
        with output_folder(tmp_path, force=True):
            pass


def test_files_and_folder_get_the_usual_mode(tmp_path):
    old = os.umask(0o022)
    try:
        with output_folder(tmp_path / "res") as tmp:
            write_json(tmp / "s.json", {"a": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "res" / "s.json").stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "res").stat().st_mode) == 0o755


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_unwritable_out_fails_before_the_work_naming_the_folder(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        rc = main(["trajectory", "circle", "--out", str(locked / "res")])
        with pytest.raises(ConfigError, match=r"--video .*locked"):
            check_output_file(locked / "v.mp4", "--video")
    finally:
        locked.chmod(0o700)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and str(locked / "res") in err[0]
    assert ".partial" not in err[0]


def test_cli_writes_whole_set_and_replaces_it(tmp_path, capsys):
    out = tmp_path / "t"
    assert main(["trajectory", "straight", "--out", str(out)]) == 0
    assert _names(out) == [MARKER, "trajectory.csv", "trajectory.png"]
    (out / "stale.txt").write_text("from some other run")
    assert main(["trajectory", "circle", "--out", str(out)]) == 0
    assert _names(out) == [MARKER, "trajectory.csv", "trajectory.png"]


def test_progress_without_terminal_is_plain_lines():
    buf = io.StringIO()
    report = progress_printer("job", buf)
    for i in range(1, 501):
        report(i, 500, "steps")
    text = buf.getvalue()
    assert "\r" not in text and "\033" not in text
    lines = text.splitlines()
    assert lines[-1].startswith("job: 500/500 steps")
    assert len(lines) <= 2  # the first report and the last, not 500 updates


def test_out_below_a_file_fails_before_the_work_naming_the_folder(tmp_path, capsys):
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    rc = main(["trajectory", "circle", "--out", str(blocker / "res")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert f"--out {blocker / 'res'}: cannot write there" in err[0]
    with pytest.raises(ConfigError, match=r"--video .*file.txt"):
        check_output_file(blocker / "v.mp4", "--video")


def test_a_file_named_inside_the_target_is_staged_with_it(tmp_path) -> None:
    from triswerve.outputs import published, staged

    target, staging = tmp_path / "out", tmp_path / ".out.partial"
    inside = staged(target / "bags" / "run.mcap", target, staging)
    outside = staged(tmp_path / "run.mcap", target, staging)
    assert inside == staging / "bags" / "run.mcap" and outside == tmp_path / "run.mcap"
    assert published([inside, outside], staging, target) == [
        target / "bags" / "run.mcap", tmp_path / "run.mcap"]
