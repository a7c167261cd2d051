"""``triswerve benchmark mujoco``: the result's structure and table (no timing asserted)."""

from __future__ import annotations

from triswerve.benchmarks.mujoco import format_table, run_benchmark


def test_quick_benchmark_reports_every_part() -> None:
    seen = []
    result = run_benchmark(quick=True, progress=lambda d, n, w: seen.append((d, n)))
    assert seen[-1][0] == seen[-1][1]
    (run,) = result["runs"]
    assert run["trajectory"] == "figure-eight" and run["steps"] > 500
    for part in ("step_total", "physics", "mj_step", "plant_python", "controller", "logging"):
        assert run[part]["median_us"] > 0 and run[part]["p99_us"] >= run[part]["median_us"]
    # The parts add up to the step (medians need not, means do).
    parts = sum(run[p]["mean_us"] for p in ("physics", "controller", "logging"))
    assert abs(parts - run["step_total"]["mean_us"]) < 1e-6 * run["step_total"]["mean_us"] + 1e-6
    table = format_table(result)
    assert "figure-eight" in table and "real-time factor" in table
