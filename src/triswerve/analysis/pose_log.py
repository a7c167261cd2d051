"""Reading recorded pose logs (``t,x,y,theta``) from a real robot or any other source.

A file whose first line is eight numbers is read as TUM (``t x y z qx qy qz qw``,
:mod:`triswerve.analysis.tum`): x, y and the quaternion's yaw.  ROS 2 bags are read by
:mod:`triswerve.ros`; every source goes through :func:`pose_log_from_samples`.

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

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from triswerve.analysis.tum import is_tum_row, read_tum, split_fields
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
    if is_tum_row(split_fields(head)):
        t, poses, line_nos = read_tum(path, numbered)
        return pose_log_from_samples(t, poses, str(path), numbers=line_nos, unit="line",
                                     sort=sort, gap_factor=gap_factor)
    names = [n.strip().lower() for n in split_fields(head)]
    missing = [c for c in REQUIRED if c not in names]
    if missing:
        raise LogError(
            f"{path}:{head_no}: missing column(s) {', '.join(missing)}; expected a header "
            f"with t,x,y,theta, got {','.join(names)}"
        )
    cols = [names.index(c) for c in REQUIRED]
    rows, line_nos = [], []
    for no, ln in numbered[1:]:
        fields = split_fields(ln)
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
    return pose_log_from_samples(data[:, 0], data[:, 1:], str(path), numbers=line_nos,
                                 unit="line", sort=sort, gap_factor=gap_factor)


def pose_log_from_samples(
    t: FloatArray, poses: FloatArray, source: str, *, numbers: list[int] | None = None,
    unit: str = "sample", sort: bool = False, gap_factor: float = 3.0,
) -> PoseLog:
    """Check and clean time-stamped poses read from any source (see the module docstring).

    Parameters
    ----------
    t, poses : arrays (K,) and (K, 3)
        Sample times [s] and poses [x, y, theta] [m, m, rad], in the source's order.
    source : str
        What they came from, for :attr:`PoseLog.source` and error messages.
    numbers : list of int, optional
        Number of each sample in the source (default 1, 2, ...), named in errors as
        ``source:N`` when ``unit`` is ``"line"``, else ``source <unit> N``.
    """
    data = np.column_stack([np.asarray(t, dtype=float), np.asarray(poses, dtype=float)])
    nums = np.asarray(numbers if numbers is not None else np.arange(1, len(data) + 1))
    sep = ":" if unit == "line" else f" {unit} "
    labels = np.array([f"{source}{sep}{n}" for n in nums])
    refs = np.array([f"{unit} {n}" for n in nums])
    if not np.all(np.isfinite(data)):
        i = int(np.argmax(~np.all(np.isfinite(data), axis=1)))
        raise LogError(f"{labels[i]}: expected finite time and pose, got {data[i].tolist()}")
    dt = np.diff(data[:, 0])
    reordered = False
    if np.any(dt < 0):
        if not sort:
            i = int(np.argmax(dt < 0)) + 1
            raise LogError(
                f"{labels[i]}: time {data[i, 0]:g} s goes backwards (previous row "
                f"{data[i - 1, 0]:g} s); sort the log or pass sort=True (--sort)"
            )
        order = np.argsort(data[:, 0], kind="stable")
        data, labels, refs, reordered = data[order], labels[order], refs[order], True
    same = np.diff(data[:, 0]) == 0
    keep = np.ones(len(data), dtype=bool)
    for i in (int(j) for j in np.flatnonzero(same)):
        if np.array_equal(data[i, 1:], data[i + 1, 1:]):
            keep[i + 1] = False
        else:
            raise LogError(
                f"{labels[i + 1]}: time {data[i, 0]:g} s repeats {refs[i]} with a different "
                "pose; expected one pose per timestamp"
            )
    data = data[keep]
    if len(data) < 2:
        raise LogError(f"{source}: expected at least 2 distinct samples, got {len(data)}")
    dts = np.diff(data[:, 0])
    median_dt = float(np.median(dts))
    big = np.flatnonzero(dts > gap_factor * median_dt)
    gaps = tuple((float(data[i, 0]), float(data[i + 1, 0])) for i in big)
    out = data[:, 1:].copy()
    out[:, 2] = np.unwrap(out[:, 2])
    return PoseLog(
        t=data[:, 0].copy(),
        poses=out,
        source=source,
        duplicates_dropped=int(np.count_nonzero(~keep)),
        reordered=reordered,
        gaps=gaps,
        median_dt=median_dt,
    )
