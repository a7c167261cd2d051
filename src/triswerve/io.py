"""Output helpers that never leave a half-written file: write to a temporary name in
the same folder, then rename over the target (atomic on POSIX)."""

from __future__ import annotations

import csv
import json
import os
import tempfile
import tomllib
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np
from numpy.typing import ArrayLike

from triswerve.errors import TriswerveError
from triswerve.outputs import umask

if TYPE_CHECKING:
    from matplotlib.figure import Figure


@contextmanager
def atomic_path(target: str | Path, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``target``; on success rename it to ``target``.

    ``suffix`` keeps the file extension on the temporary name for writers that look at
    it (matplotlib, video encoders).  On an exception the temporary file is removed and
    ``target`` is left as it was.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=suffix or target.suffix, dir=target.parent
    )
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp makes the file 0600; results get the usual mode (0666 less the umask).
        os.chmod(tmp_path, 0o666 & ~umask())
        os.replace(tmp_path, target)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


@contextmanager
def atomic_open(target: str | Path, *, newline: str | None = None) -> Iterator[TextIO]:
    """Open a temporary text file for writing that replaces ``target`` when closed
    cleanly (``newline`` as in :func:`open`; ``""`` for the csv module)."""
    with atomic_path(target) as tmp, open(tmp, "w", newline=newline) as f:
        yield f


def write_json(target: str | Path, data: object) -> None:
    """Write ``data`` as indented JSON (numpy scalars and arrays converted; anything
    else :mod:`json` cannot write raises TypeError)."""

    def default(o: object) -> object:
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
        raise TypeError(f"not JSON serialisable: {type(o).__name__}")

    with atomic_open(target) as f:
        json.dump(data, f, indent=2, default=default, allow_nan=False)
        f.write("\n")


def write_csv(target: str | Path, header: Sequence[str], rows: ArrayLike,
              fmt: str = "%.9g") -> None:
    """Write a numeric table (2-D array-like) with a header row."""
    arr = np.asarray(rows, dtype=float)
    with atomic_open(target, newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in arr:
            w.writerow([fmt % v for v in r])


def save_figure(fig: Figure, target: str | Path, *, dpi: float | None = None,
                bbox_inches: str | None = None) -> None:
    """``fig.savefig`` through a temporary file, then close the figure (``dpi`` and
    ``bbox_inches`` as in savefig; None: matplotlib's defaults)."""
    import matplotlib.pyplot as plt

    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches=bbox_inches)
    plt.close(fig)


def read_document(path: Path, error: type[TriswerveError]) -> dict[str, object]:
    """Parse a TOML file (JSON when its name ends in ``.json``) into a dict.

    Unreadable files and syntax errors raise ``error`` with a message naming the file
    (and, for syntax errors, the line).
    """
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise error(f"{path}: cannot read: {e}") from None
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise error(f"{path}: invalid TOML: {e}") from None
    except json.JSONDecodeError as e:
        raise error(f"{path}: invalid JSON: line {e.lineno}: {e.msg}") from None
    if not isinstance(data, dict):
        raise error(f"{path}: expected a table (object) at the top level")
    return data


def read_named_document(
    key: str, builtins: Sequence[str], folder: str, kind: str, error: type[TriswerveError]
) -> tuple[dict[str, object], str]:
    """A built-in document by name (package data ``data/<folder>/<key>.toml``) or a file.

    Returns the parsed document and its source for error messages (``"robot 'paper'"``
    or the file path).  Neither a built-in nor a file: ``error`` naming both options.
    """
    if key in builtins:
        text = resources.files("triswerve.data").joinpath(f"{folder}/{key}.toml").read_text()
        return tomllib.loads(text), f"{kind} '{key}'"
    path = Path(key)
    if not path.is_file():
        raise error(f"{kind} '{key}': not a built-in ({', '.join(builtins)}) and no such file")
    return read_document(path, error), str(path)


ProgressFn = Callable[[int, int, str], None]
"""Progress callback ``(done, total, label)``; library code reports, the CLI prints."""


def no_progress(done: int, total: int, label: str) -> None:
    """A progress callback that ignores everything."""
