"""Reading the numeric text tables triswerve writes and accepts (CSV files, run logs,
pose logs, horizon tables), one way everywhere.

Fields are separated by commas, semicolons or whitespace (what ``evaluate`` has always
accepted), blank lines and lines starting with ``#`` are skipped, the first remaining
line is the header (names lower-cased), and extra columns are ignored by readers that
look columns up by name.  Numbers are parsed strictly: Python's ``float`` also reads
``3_0`` (as 30), which no table means.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from triswerve.bounds import MAX_TABLE_ROWS, check_size
from triswerve.errors import TriswerveError

_SEPARATORS = re.compile(r"[,\s;]+")


def split_fields(line: str) -> list[str]:
    """The fields of one line (commas, semicolons or whitespace between them)."""
    return [f for f in _SEPARATORS.split(line.strip()) if f]


def parse_number(field: str) -> float:
    """A float from a table field; ValueError for anything but a plain number (no
    underscores)."""
    if "_" in field:
        raise ValueError(field)
    return float(field)


def read_rows(text: str, source: str, error: type[TriswerveError],
              expected: str = "a header row and data rows",
              ) -> tuple[list[str], int, list[tuple[int, list[str]]]]:
    """Header names, the header's line number and ``(line number, fields)`` of each
    data row of a table's text.

    Raises ``error`` naming ``source`` for an empty table (saying ``expected``) or more
    rows than :data:`~triswerve.bounds.MAX_TABLE_ROWS`.
    """
    rows: list[tuple[int, list[str]]] = []
    header: list[str] | None = None
    header_line = 0
    for no, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = split_fields(line)
        if header is None:
            header = [f.lower() for f in fields]
            header_line = no
            continue
        rows.append((no, fields))
        if len(rows) > MAX_TABLE_ROWS:
            check_size(len(rows), MAX_TABLE_ROWS, f"{source}: data rows", error)
    if header is None:
        raise error(f"{source}: empty file: expected {expected}")
    return header, header_line, rows


def read_text(path: Path, error: type[TriswerveError]) -> str:
    """The file's text, or ``error`` naming it."""
    try:
        return path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise error(f"{path}: cannot read: {e}") from None


def finite(field: str) -> bool:
    """Whether a field parses as a finite number."""
    try:
        return math.isfinite(parse_number(field))
    except ValueError:
        return False
