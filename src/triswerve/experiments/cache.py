"""Each distinct closed-loop run of a reproduction runs once.

Several parts of the reproduction ask for the same run under other names: with one R
factor the trade-off's sweep runs on the reported seed, so its MPC Np = 10 Nc = 5, DMPC
and preview runs are Table 2's; a tuned controller whose best R is 1 is Table 2's run
again.  A run is deterministic in its task, so :class:`RunCache` keys results by
:func:`~triswerve.experiments.tasks.run_record` (what determines the result) and runs
each record once, whatever keys ask for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from triswerve.experiments.executor import Executor
from triswerve.experiments.table1 import ArcSearch, run_arc_search
from triswerve.experiments.tasks import RunResult, RunTask, TaskKey, run_record, run_task
from triswerve.io import ProgressFn, no_progress


def run_job(job: RunTask | ArcSearch) -> list[RunResult]:
    """One executor job: a run, or a Table-1 search (several runs, one after the other)."""
    return run_arc_search(job) if isinstance(job, ArcSearch) else [run_task(job)]


class RunCache:
    """Results by run record, filled through an executor."""

    def __init__(self) -> None:
        self._by_record: dict[str, RunResult] = {}
        self.requested = 0
        """Runs asked for (task keys)."""
        self.ran = 0
        """Closed loops actually run."""

    def run(self, executor: Executor, tasks: Sequence[RunTask],
            progress: ProgressFn = no_progress, searches: Sequence[ArcSearch] = ()
            ) -> dict[TaskKey, RunResult]:
        """key -> result for every task, running only the records not yet known (a
        record known without a trace runs again when a task asks for one), and for the
        runs each of ``searches`` makes (in the same executor pass)."""
        keys = [t.key for t in tasks] + [t.key for s in searches for t in s.tasks]
        if len(set(keys)) != len(keys):
            raise RuntimeError("duplicate task keys")  # a programming error, not user input
        records = [run_record(t) for t in tasks]
        todo: dict[str, RunTask] = {}
        for t, rec in zip(tasks, records, strict=True):
            have = self._by_record.get(rec)
            if have is not None and (have.trace is not None or not t.keep_trace):
                continue
            cur = todo.get(rec)
            if cur is None or (t.keep_trace and not cur.keep_trace):
                todo[rec] = t
        jobs: list[RunTask | ArcSearch] = [*searches, *todo.values()]
        results = executor.map(run_job, jobs, progress)
        found = [r for rs in results[: len(searches)] for r in rs]
        self._by_record.update(zip(todo, (rs[0] for rs in results[len(searches):]),
                                   strict=True))
        self.requested += len(tasks) + sum(len(s.tasks) for s in searches)
        self.ran += len(todo) + len(found)
        out = {r.key: r for r in found}
        out.update({t.key: self._as(t, self._by_record[rec])
                    for t, rec in zip(tasks, records, strict=True)})
        return out

    @staticmethod
    def _as(task: RunTask, result: RunResult) -> RunResult:
        """``result`` under ``task``'s key and controller (label), with a trace only if
        the task asked for one."""
        return replace(result, key=task.key, controller=task.controller,
                       trace=result.trace if task.keep_trace else None)
