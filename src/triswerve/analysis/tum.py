"""TUM trajectory files: ``t x y z qx qy qz qw`` per line, the format evo and most
trajectory tools read by default.

Reading keeps x, y and the yaw of the quaternion (z and the tilt are dropped: triswerve
works in the plane); writing puts z = 0 and a yaw-only quaternion.  Lines starting with
``#`` are comments; fields are separated by whitespace (commas are accepted too).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from triswerve.errors import LogError
from triswerve.geometry import quaternion_from_yaw, yaw_from_quaternion
from triswerve.io import atomic_open
from triswerve.types import FloatArray

TUM_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")
"""The eight fields of a TUM line: time [s], position [m], orientation quaternion."""


def split_fields(line: str) -> list[str]:
    """The fields of a line separated by commas, semicolons or whitespace."""
    return [f for f in re.split(r"[,\s;]+", line.strip()) if f]


def is_tum_row(fields: list[str]) -> bool:
    """True when ``fields`` are eight numbers (a TUM line has no header)."""
    if len(fields) != len(TUM_COLUMNS):
        return False
    try:
        [float(f) for f in fields]
    except ValueError:
        return False
    return True


def read_tum(path: str | Path, numbered: list[tuple[int, str]]
             ) -> tuple[FloatArray, FloatArray, list[int]]:
    """Times [s], planar poses [x, y, yaw] (K, 3) and line numbers of TUM lines.

    ``numbered`` holds (line number, text) of the file's non-comment, non-blank lines.

    Raises
    ------
    LogError
        Naming the file and line of a line without eight finite numbers, or a zero
        quaternion.
    """
    rows = np.empty((len(numbered), len(TUM_COLUMNS)))
    for i, (no, line) in enumerate(numbered):
        fields = split_fields(line)
        if len(fields) != len(TUM_COLUMNS):
            raise LogError(f"{path}:{no}: expected 8 fields (TUM: t x y z qx qy qz qw), "
                           f"got {len(fields)}")
        for j, (name, f) in enumerate(zip(TUM_COLUMNS, fields, strict=True)):
            try:
                v = float(f)
            except ValueError:
                raise LogError(f"{path}:{no}: field {name}: expected a number, "
                               f"got '{f}'") from None
            if not math.isfinite(v):
                raise LogError(f"{path}:{no}: field {name}: expected a finite number, "
                               f"got '{f}'")
            rows[i, j] = v
    norm = np.linalg.norm(rows[:, 4:], axis=1)
    if np.any(norm < 1e-9):
        no = numbered[int(np.argmax(norm < 1e-9))][0]
        raise LogError(f"{path}:{no}: the quaternion qx qy qz qw is zero; expected a rotation")
    yaw = yaw_from_quaternion(rows[:, 4], rows[:, 5], rows[:, 6], rows[:, 7])
    return rows[:, 0], np.column_stack([rows[:, 1], rows[:, 2], yaw]), [n for n, _ in numbered]


def write_tum(path: str | Path, t: FloatArray, poses: FloatArray) -> None:
    """Write planar poses [x, y, theta] at times ``t`` as a TUM file (atomically).

    Times and positions are written with 9 decimals (nanoseconds, nanometres)."""
    q = quaternion_from_yaw(np.asarray(poses, dtype=float)[:, 2])
    with atomic_open(path) as f:
        f.write("# t x y z qx qy qz qw (triswerve; z = 0, yaw-only rotation)\n")
        for ti, p, qi in zip(np.asarray(t, dtype=float), poses, q, strict=True):
            f.write(f"{ti:.9f} {p[0]:.9f} {p[1]:.9f} 0.0 {qi[0]:.9f} {qi[1]:.9f} "
                    f"{qi[2]:.9f} {qi[3]:.9f}\n")
