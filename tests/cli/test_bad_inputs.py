"""The bad-input catalogue (tests/cli/bad_inputs.py) through the CLI, in-process: each
case exits with its status and ONE stderr line naming the problem, without a traceback,
and leaves no output behind."""

from __future__ import annotations

import pytest
from bad_inputs import catalogue

from triswerve.cli import main

CASES = catalogue()


def test_catalogue_is_large_enough():
    assert len(CASES) >= 80
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_gets_one_line_and_leaves_nothing(case, tmp_path, capsys, monkeypatch):
    _, files, argv, status, text = case
    monkeypatch.chdir(tmp_path)
    paths = {}
    for fname, body in files.items():
        (tmp_path / fname).write_text(body)
        paths[fname] = str(tmp_path / fname)
    out = tmp_path / "out"
    paths["out"] = str(out)
    args = []
    for a in argv:
        for key, value in paths.items():
            a = a.replace("{" + key + "}", value)
        args.append(a)
    before = sorted(p.name for p in tmp_path.iterdir())
    try:
        rc = main(args)
    except SystemExit as e:  # argparse
        rc = e.code
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == status, err
    assert len(lines) == 1, err
    assert "error" in lines[0] and text in lines[0], lines[0]
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written
