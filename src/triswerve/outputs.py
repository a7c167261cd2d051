"""Output sets that appear whole or not at all.

A command's files are written into a temporary folder beside the target
(``.NAME.partial-XXXX``) and the folder is renamed into place at the end, so an
interrupted or failed run leaves the previous results as they were, and a results
folder never mixes files from two runs.  What happens to an existing target:

* missing or empty: created;
* a results folder written earlier by triswerve (it holds :data:`MARKER`): replaced as
  a whole;
* anything else (a non-empty folder of other files): refused unless ``force``, so that
  ``--out ~/Documents`` cannot delete a user's files by mistake.

Files and folders get the usual modes (``0666`` / ``0777`` less the umask).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from triswerve.errors import ConfigError

MARKER = ".triswerve-output"
"""File in every results folder triswerve writes; marks it as safe to replace."""


def umask() -> int:
    """The process's file-creation mask (read without changing it for long)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def check_output_folder(target: Path, *, force: bool = False, what: str = "--out") -> None:
    """Raise a ConfigError naming ``target`` unless it can take a new results set."""
    if target.exists() and not target.is_dir():
        raise ConfigError(f"{what} {target}: exists and is not a folder")
    here = Path.cwd().resolve()
    if target.exists() and (target.resolve() == here or target.resolve() in here.parents):
        raise ConfigError(f"{what} {target}: is the current folder or holds it; "
                          "choose a folder for the results")
    if (target.is_dir() and not force and not (target / MARKER).is_file()
            and any(target.iterdir())):
        raise ConfigError(f"{what} {target}: folder is not empty and was not written by "
                          "triswerve; choose a new or empty folder, or pass --force to "
                          "replace it")


@contextmanager
def output_folder(target: str | Path, *, force: bool = False,
                  what: str = "--out") -> Iterator[Path]:
    """Yield a temporary folder beside ``target``; on success it replaces ``target``.

    The temporary folder is made before the caller's work starts, so an unwritable
    target fails at once, with a message naming ``target`` (``what`` names the option).
    On any exception (Ctrl-C included) the temporary folder is removed and ``target`` is
    untouched.

    Raises
    ------
    ConfigError
        ``target`` is a file, the current folder, a foreign non-empty folder (without
        ``force``), or cannot be created or written.
    """
    target = Path(target)
    check_output_folder(target, force=force, what=what)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    except OSError as e:
        raise ConfigError(f"{what} {target}: cannot write there: "
                          f"{e.strerror or e}") from None
    try:
        yield tmp
        (tmp / MARKER).write_text("written by triswerve; the folder is replaced as a "
                                  "whole by the next run\n")
        os.chmod(tmp, 0o777 & ~umask())
        old = None
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
            os.replace(target, old / target.name)
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        with suppress(FileNotFoundError):
            shutil.rmtree(tmp)


def staged(path: str | Path, target: Path, staging: Path) -> Path:
    """Where a file the user named (``path``) is written while :func:`output_folder`
    builds ``staging`` for ``target``: inside ``staging`` when ``path`` lies inside
    ``target`` (a file written into the old ``target`` is lost when ``staging`` replaces
    it), else ``path`` itself."""
    p = Path(path)
    try:
        inside = p.resolve().relative_to(Path(target).resolve())
    except ValueError:
        return p
    return staging / inside


def published(paths: Iterable[Path], staging: Path, target: Path) -> list[Path]:
    """The paths that files written into ``staging`` have once it has replaced
    ``target`` (paths outside ``staging`` unchanged): what a command reports it wrote."""
    return [target / p.relative_to(staging) if p.is_relative_to(staging) else p
            for p in paths]


def check_output_file(target: str | Path, what: str) -> None:
    """Raise a ConfigError naming ``target`` unless a file can be written there
    (its folder is created if missing); called before the work, not after."""
    target = Path(target)
    if target.is_dir():
        raise ConfigError(f"{what} {target}: is a folder; expected a file name")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise ConfigError(f"{what} {target}: cannot write there: {e.strerror or e}") from None
