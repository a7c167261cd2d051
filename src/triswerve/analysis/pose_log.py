"""Reading recorded pose logs (``t,x,y,theta``) from a real robot or any other source.

Real logs are messy.  Each problem is either handled in a way the result reports, or
rejected with an error naming the file and line — never silently wrong:

- comment lines (``#``) and blank lines are skipped; commas or whitespace separate fields;
  extra columns are ignored (a triswerve run's ``log.csv`` is a valid pose log);
- a missing column, a non-numeric or non-finite value: rejected (file, line, column);
- timestamps that go backwards: rejected, naming the line, unless ``sort=True``;
- the same timestamp twice with the same pose: the copy is dropped and counted; with a
  different pose: rejected, naming both lines;
- gaps (an interval longer than ``gap_factor`` times the median interval): kept, and
  listed in :attr:`PoseLog.gaps` so the report can say where data is missing;
- fewer than 2 distinct samples: rejected.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from triswerve.errors import LogError
from triswerve.tables import parse_number
from triswerve.types import FloatArray

REQUIRED = ("t", "x", "y", "theta")


@dataclass(frozen=True)
class PoseLog:
    """A cleaned pose log."""

    t: FloatArray
    """Strictly increasing sample times [s], shape (K,)."""
    poses: FloatArray
    """Poses [x, y, theta] in {W} [m, m, rad], shape (K, 3); theta unwrapped."""
    source: str
    """The file it came from."""
    duplicates_dropped: int
    """Exact duplicate rows removed."""
    reordered: bool
    """True when rows were out of time order and ``sort=True`` put them in order."""
    gaps: tuple[tuple[float, float], ...]
    """(start, end) times [s] of intervals longer than gap_factor x the median interval."""
    median_dt: float
    """Median sample interval [s]."""


def _split(line: str) -> list[str]:
    return [f for f in re.split(r"[,\s;]+", line.strip()) if f]


def load_pose_log(path: str | Path, *, sort: bool = False, gap_factor: float = 3.0) -> PoseLog:
    """Read and check a pose log; see the module docstring for what is handled how."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise LogError(f"{path}: cannot read: {e}") from None
    numbered = [
        (i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not numbered:
        raise LogError(f"{path}: empty; expected a header t,x,y,theta and rows")
    head_no, head = numbered[0]
    names = [n.strip().lower() for n in _split(head)]
    missing = [c for c in REQUIRED if c not in names]
    if missing:
        raise LogError(
            f"{path}:{head_no}: missing column(s) {', '.join(missing)}; expected a header "
            f"with t,x,y,theta, got {','.join(names)}"
        )
    cols = [names.index(c) for c in REQUIRED]
    rows, line_nos = [], []
    for no, ln in numbered[1:]:
        fields = _split(ln)
        if len(fields) < len(names):
            raise LogError(f"{path}:{no}: expected {len(names)} fields, got {len(fields)}")
        vals = []
        for c, name in zip(cols, REQUIRED, strict=True):
            try:
                v = parse_number(fields[c])
            except ValueError:
                raise LogError(
                    f"{path}:{no}: column {name}: expected a number, got '{fields[c]}'"
                ) from None
            if not np.isfinite(v):
                raise LogError(
                    f"{path}:{no}: column {name}: expected a finite number, got '{fields[c]}'"
                )
            vals.append(v)
        rows.append(vals)
        line_nos.append(no)
    data = np.array(rows, dtype=float).reshape(-1, 4)
    lines_arr = np.array(line_nos)
    dt = np.diff(data[:, 0])
    reordered = False
    if np.any(dt < 0):
        if not sort:
            i = int(np.argmax(dt < 0)) + 1
            raise LogError(
                f"{path}:{lines_arr[i]}: time {data[i, 0]:g} s goes backwards (previous row "
                f"{data[i - 1, 0]:g} s); sort the log or pass sort=True (--sort)"
            )
        order = np.argsort(data[:, 0], kind="stable")
        data, lines_arr, reordered = data[order], lines_arr[order], True
    same = np.diff(data[:, 0]) == 0
    keep = np.ones(len(data), dtype=bool)
    for i in (int(j) for j in np.flatnonzero(same)):
        if np.array_equal(data[i, 1:], data[i + 1, 1:]):
            keep[i + 1] = False
        else:
            raise LogError(
                f"{path}:{lines_arr[i + 1]}: time {data[i, 0]:g} s repeats line "
                f"{lines_arr[i]} with a different pose; expected one pose per timestamp"
            )
    data = data[keep]
    if len(data) < 2:
        raise LogError(f"{path}: expected at least 2 distinct samples, got {len(data)}")
    dts = np.diff(data[:, 0])
    median_dt = float(np.median(dts))
    big = np.flatnonzero(dts > gap_factor * median_dt)
    gaps = tuple((float(data[i, 0]), float(data[i + 1, 0])) for i in big)
    poses = data[:, 1:].copy()
    poses[:, 2] = np.unwrap(poses[:, 2])
    return PoseLog(
        t=data[:, 0].copy(),
        poses=poses,
        source=str(path),
        duplicates_dropped=int(np.count_nonzero(~keep)),
        reordered=reordered,
        gaps=gaps,
        median_dt=median_dt,
    )
