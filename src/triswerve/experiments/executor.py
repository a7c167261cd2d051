"""One executor interface for every sweep (Table 1, trade-off grids, tuning).

Sweeps are lists of independent, deterministic tasks (each carries its own seed), so the
results depend only on the tasks, never on how many workers ran them or in which order
they finished: every executor returns results in task order.

- :class:`SerialExecutor` runs in this process (``--jobs 1``; easiest to debug).
- :class:`ProcessExecutor` uses local worker processes (the default for ``--jobs N``).
- :class:`DaskExecutor` sends the tasks to a Dask distributed scheduler
  (``--scheduler ADDRESS``) for sweeps that outgrow one machine.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import TYPE_CHECKING, Protocol, TypeVar

from triswerve.errors import ConfigError
from triswerve.io import ProgressFn, no_progress

if TYPE_CHECKING:  # the [cluster] extra; imported where a DaskExecutor is built
    from distributed import Client

T = TypeVar("T")
R = TypeVar("R")


class Executor(Protocol):
    """Runs ``fn`` over ``tasks`` and returns the results in task order."""

    name: str
    """Short description for reports (e.g. ``"processes x2"``)."""

    def map(
        self, fn: Callable[[T], R], tasks: Sequence[T], progress: ProgressFn = no_progress
    ) -> list[R]:
        """``[fn(t) for t in tasks]``, possibly in parallel."""
        ...


class SerialExecutor:
    """Run every task in this process, one after the other."""

    name = "serial"

    def map(
        self, fn: Callable[[T], R], tasks: Sequence[T], progress: ProgressFn = no_progress
    ) -> list[R]:
        out: list[R] = []
        for i, t in enumerate(tasks):
            out.append(fn(t))
            progress(i + 1, len(tasks), "tasks")
        return out


class ProcessExecutor:
    """Run tasks in ``jobs`` local worker processes (``fn`` and tasks must pickle)."""

    def __init__(self, jobs: int) -> None:
        if jobs < 1:
            raise ConfigError(f"--jobs: expected a positive integer, got {jobs}")
        self.jobs = jobs
        self.name = f"processes x{jobs}"

    def map(
        self, fn: Callable[[T], R], tasks: Sequence[T], progress: ProgressFn = no_progress
    ) -> list[R]:
        results: dict[int, R] = {}
        with ProcessPoolExecutor(max_workers=self.jobs) as pool:
            futures = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
            for done, fut in enumerate(as_completed(futures), start=1):
                results[futures[fut]] = fut.result()
                progress(done, len(tasks), "tasks")
        return [results[i] for i in range(len(tasks))]


class DaskExecutor:
    """Run tasks on a Dask distributed cluster at ``address`` (``tcp://host:port``).

    The workers must have triswerve installed.  ``client`` may be given directly (tests
    pass one connected to a ``LocalCluster``).
    """

    def __init__(self, address: str | None = None, client: Client | None = None,
                 connect_timeout_s: float = 10.0) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError(
                "--scheduler needs Dask: pip install 'triswerve[cluster]'"
            ) from None
        if client is None:
            if not address:
                raise ConfigError("--scheduler: expected an address like tcp://host:8786")
            try:
                client = Client(address, timeout=connect_timeout_s)
            except OSError as e:
                raise ConfigError(f"--scheduler {address}: cannot connect: {e}") from None
        if client.scheduler is None:
            raise ConfigError("--scheduler: the Dask client given is not connected")
        self.client = client
        self.name = f"dask {address or client.scheduler.address}"

    def map(
        self, fn: Callable[[T], R], tasks: Sequence[T], progress: ProgressFn = no_progress
    ) -> list[R]:
        from distributed import as_completed as dask_completed

        # pure=False: identical tasks (same seed) still run; results are deterministic anyway.
        futures = self.client.map(fn, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: dict[int, R] = {}
        for done, fut in enumerate(dask_completed(futures), start=1):
            results[index[fut.key]] = fut.result()
            progress(done, len(futures), "tasks")
        return [results[i] for i in range(len(futures))]


def make_executor(
    jobs: int | None = None, scheduler: str | None = None, connect_timeout_s: float = 10.0
) -> Executor:
    """The executor for ``--jobs`` / ``--scheduler`` (default: one process per core)."""
    if scheduler:
        return DaskExecutor(scheduler, connect_timeout_s=connect_timeout_s)
    n = jobs if jobs is not None else (os.cpu_count() or 1)
    if n < 1:
        raise ConfigError(f"--jobs: expected a positive integer, got {n}")
    return SerialExecutor() if n == 1 else ProcessExecutor(n)
