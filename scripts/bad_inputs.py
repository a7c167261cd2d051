"""Run mutated input files through the CLI and count tracebacks, hangs and accepted nonsense.

Usage::

    python scripts/bad_inputs.py [--count 500] [--seed 0] [--out bad-inputs.json]

Each case mutates one valid input once (tests/cli/mutations.py: one leaf of a robot,
map or run-config document replaced by NaN, inf, a string, a bool, 0, -1, 1e30, 1e-320,
an empty list or table, deleted, or given an unknown neighbour; one cell of a path CSV,
time-stamped CSV or pose log replaced by nan, inf, 1e400, 3_0, text, empty, +-1e30, 0,
-1, 1e-320, or a cell dropped, a row repeated or two rows swapped), writes it to a file
and runs the command that reads it, in this process (``triswerve.cli.main``), with a
60 s alarm.  A case is

* a **traceback** when main() raises anything (main turns TriswerveError and OSError
  into one line and an exit status; anything else would reach the user as a traceback),
* a **hang** when it takes longer than 10 s,
* **accepted nonsense** when it exits 0 although the mutation is certainly nonsense
  (non-finite, a string or bool for a number, an unknown key, an underscore number),
* a **bad message** when it exits non-zero without exactly one stderr line.

Prints the counts and writes every case to the JSON file.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import signal
import sys
import tempfile
import time
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "cli"))

from mutations import mutate_document, mutate_table  # noqa: E402

from triswerve.cli import main  # noqa: E402

DATA = resources.files("triswerve.data")
DOCS = {
    "robot": tomllib.loads(DATA.joinpath("robots/paper.toml").read_text()),
    "map": tomllib.loads(DATA.joinpath("maps/doorway.toml").read_text()),
    "config": tomllib.loads((ROOT / "examples/run.toml").read_text()),
}
TABLES = {
    "path": "x,y,theta\n" + "".join(f"{0.1 * i:.2f},{0.2 * np.sin(0.3 * i):.4f},"
                                    f"{0.01 * i:.2f}\n" for i in range(12)),
    "timed": "t,x,y,theta\n" + "".join(f"{0.1 * i:.1f},{0.02 * i:.3f},0,0\n"
                                       for i in range(12)),
    "log": "t,x,y,theta\n" + "".join(f"{0.1 * i:.1f},{0.02 * i:.3f},0,0\n" for i in range(12)),
}


def command(kind: str, f: Path, out: Path) -> list[str]:
    """The CLI call that reads a ``kind`` file ``f``."""
    return {
        "robot": ["trajectory", "straight", "--robot", str(f), "--out", str(out)],
        "map": ["plan", "--map", str(f), "--planner", "triangulation", "--out", str(out)],
        "config": ["track", "--trajectory", "straight", "--plant", "kinematic", "--config",
                   str(f), "--out", str(out)],
        "path": ["trajectory", str(f), "--out", str(out)],
        "timed": ["trajectory", str(f), "--out", str(out)],
        "log": ["evaluate", "--log", str(f), "--reference", "straight", "--out", str(out)],
    }[kind]


class _Alarm(Exception):
    pass


def _on_alarm(signum: int, frame: object) -> None:
    raise _Alarm


def run_case(kind: str, rng: np.random.Generator, folder: Path) -> dict[str, object]:
    if kind in DOCS:
        doc, what, nonsense = mutate_document(DOCS[kind], rng)
        f = folder / f"{kind}.json"
        f.write_text(json.dumps(doc))  # read_document reads .json; NaN/Infinity allowed
    else:
        text, what, nonsense = mutate_table(TABLES[kind], rng)
        f = folder / f"{kind}.csv"
        f.write_text(text.replace(",", " ") if kind == "log" else text)
    out = folder / "out"
    err = io.StringIO()
    t0 = time.perf_counter()
    status: object
    signal.alarm(60)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            status = main(command(kind, f, out))
    except _Alarm:
        status = "hang"
    except SystemExit as e:
        status = e.code
    except Exception as e:  # what would be a traceback at the terminal
        status = f"traceback: {type(e).__name__}: {e}"
    finally:
        signal.alarm(0)
    wall = time.perf_counter() - t0
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    errors = [ln for ln in lines if "error" in ln]
    return {"kind": kind, "mutation": what, "nonsense": nonsense, "status": status,
            "wall_s": round(wall, 3), "stderr": errors[-1] if errors else "",
            "stderr_lines": len(lines)}


def main_(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("bad-inputs.json"))
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    kinds = list(DOCS) + list(TABLES)
    signal.signal(signal.SIGALRM, _on_alarm)
    cases = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.count):
            folder = Path(tmp) / str(i)
            folder.mkdir()
            cases.append(run_case(kinds[i % len(kinds)], rng, folder))
    tracebacks = [c for c in cases if str(c["status"]).startswith("traceback")]
    hangs = [c for c in cases if c["status"] == "hang" or float(c["wall_s"]) > 10]
    nonsense = [c for c in cases if c["status"] == 0 and c["nonsense"]]
    bad_msg = [c for c in cases if isinstance(c["status"], int) and c["status"] != 0
               and not (c["stderr_lines"] == 1 and c["stderr"])]
    accepted = sum(c["status"] == 0 for c in cases)
    print(f"{len(cases)} mutated inputs: {accepted} accepted, {len(cases) - accepted} refused; "
          f"{len(tracebacks)} tracebacks, {len(hangs)} hangs (> 10 s), {len(nonsense)} "
          f"accepted nonsense, {len(bad_msg)} refusals without exactly one line")
    for c in tracebacks + hangs + nonsense + bad_msg:
        print(f"  {c['kind']}: {c['mutation']}: {c['status']} {c['stderr']}")
    args.out.write_text(json.dumps({"seed": args.seed, "cases": cases}, indent=1) + "\n")
    return 1 if tracebacks or hangs or nonsense or bad_msg else 0


if __name__ == "__main__":
    sys.exit(main_())
