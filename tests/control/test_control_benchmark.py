"""The control benchmark runs end to end (structure only: no timing is asserted)."""

from __future__ import annotations

import json

from triswerve.benchmarks.control import format_table, run_benchmark


def test_quick_benchmark_structure() -> None:
    calls = []
    res = run_benchmark(quick=True, progress=lambda d, t, s: calls.append((d, t)))
    assert calls[-1][0] == calls[-1][1]
    rows = res["rows"]
    assert {(r["model"], r["controller"]) for r in rows} == {
        ("body", "mpc"), ("body", "dmpc"), ("module", "mpc"), ("module", "dmpc")}
    for r in rows:
        assert r["statuses"] == {"optimal": r["steps"]}  # the loop itself tracked
        assert r["step_median_us"] > 0 and r["build_median_us"] > 0
    json.dumps(res, allow_nan=False)
    table = format_table(res)
    assert len(table.splitlines()) == len(rows) + 6
    # The exported C step ran beside them (gcc is on every machine the suite runs on),
    # tracked (its statuses are the C step's own) and has a time.
    nat = res["native_c"]
    assert nat["available"], nat
    assert nat["c_step_median_us"] > 0 and sum(nat["statuses"].values()) == rows[0]["steps"]
    assert "exported C step" in table.splitlines()[-1]
