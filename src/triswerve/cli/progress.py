"""Progress for people, quiet for logs: how the CLI renders the library's progress
callbacks (:data:`triswerve.io.ProgressFn`).

On a terminal: a tqdm bar with rate and ETA.  Otherwise (a log file, a pipe, CI): one
plain line at most every :data:`LOG_INTERVAL_S` seconds and one at the end, without
carriage returns or escape codes.
"""

from __future__ import annotations

import sys
import time
from typing import IO

from tqdm import tqdm

from triswerve.io import ProgressFn

LOG_INTERVAL_S = 10.0
"""Shortest time between two progress lines when stderr is not a terminal [s]."""


def progress_printer(label: str, stream: IO[str] | None = None) -> ProgressFn:
    """A progress callback ``(done, total, what)`` for ``label`` on ``stream`` (stderr)."""
    out = stream if stream is not None else sys.stderr
    if out.isatty():
        return _bar(label, out)
    return _lines(label, out)


def _bar(label: str, out: IO[str]) -> ProgressFn:
    bar: tqdm | None = None

    def report(done: int, total: int, what: str) -> None:
        nonlocal bar
        if bar is None or bar.total != total or done < bar.n:
            if bar is not None:
                bar.close()
            bar = tqdm(total=total, desc=label, file=out, dynamic_ncols=True, leave=True)
        bar.set_postfix_str(what, refresh=False)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()
            bar = None

    return report


def _lines(label: str, out: IO[str]) -> ProgressFn:
    start = time.monotonic()
    # The first line after LOG_INTERVAL_S, not at once: work that ends (or fails, with its
    # one error line) sooner prints no progress at all.
    last = 0.0

    def report(done: int, total: int, what: str) -> None:
        nonlocal last
        now = time.monotonic() - start
        if done < total and now - last < LOG_INTERVAL_S:
            return
        last = now
        print(f"{label}: {done}/{total} {what} ({now:.0f} s)", file=out, flush=True)

    return report
