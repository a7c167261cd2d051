"""Every executor returns the same results, in task order."""

from __future__ import annotations

import numpy as np
import pytest

from triswerve.errors import ConfigError
from triswerve.experiments.executor import (
    DaskExecutor,
    ProcessExecutor,
    SerialExecutor,
    make_executor,
)


def _noisy_sum(task: tuple[int, int]) -> float:
    """A deterministic task: its result depends only on its own seed."""
    seed, n = task
    return float(np.random.default_rng(seed).normal(size=n).sum())


TASKS = [(s, 1000 + 37 * s) for s in range(12)]


def test_serial_and_processes_agree() -> None:
    serial = SerialExecutor().map(_noisy_sum, TASKS)
    assert serial == [_noisy_sum(t) for t in TASKS]
    assert ProcessExecutor(2).map(_noisy_sum, TASKS) == serial


def test_progress_is_reported() -> None:
    seen: list[tuple[int, int]] = []
    SerialExecutor().map(_noisy_sum, TASKS[:3], progress=lambda d, t, _: seen.append((d, t)))
    assert seen == [(1, 3), (2, 3), (3, 3)]


def test_dask_local_cluster_agrees() -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        got = DaskExecutor(client=client).map(_noisy_sum, TASKS)
    assert got == SerialExecutor().map(_noisy_sum, TASKS)


def test_bad_jobs_and_scheduler() -> None:
    with pytest.raises(ConfigError, match="--jobs"):
        make_executor(jobs=0)
    with pytest.raises(ConfigError, match="cannot connect"):
        make_executor(scheduler="tcp://127.0.0.1:1", connect_timeout_s=1.0)
    assert isinstance(make_executor(jobs=1), SerialExecutor)
