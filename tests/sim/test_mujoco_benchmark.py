"""``triswerve benchmark mujoco``: the result's structure and table (no timing asserted)."""

from __future__ import annotations

import pytest

from triswerve.benchmarks.mujoco import PARTS, format_table, run_benchmark


@pytest.fixture(scope="module")
def result() -> dict:
    seen = []
    out = run_benchmark(quick=True, progress=lambda d, n, w: seen.append((d, n)))
    assert seen[-1][0] == seen[-1][1]
    return out


def test_quick_benchmark_reports_every_part(result) -> None:
    (run,) = result["runs"]
    assert run["trajectory"] == "figure-eight" and run["steps"] > 500
    assert run["physics_steps_per_period"] == 5 and run["repeats"] == 2
    for part in PARTS:
        pp = run["per_period"][part]
        assert pp["cpu_us"] > 0 and pp["wall_us"] > 0
        assert pp["cpu_spread"] >= 0 and pp["wall_spread"] >= 0
        if part != "bare":
            ratio = run["ratios"][f"{part}_per_bare"]
            assert ratio["cpu"] == pytest.approx(pp["cpu_us"] / run["per_period"]["bare"]["cpu_us"])
    for part, st in run["per_step"].items():
        assert st["median_us"] > 0 and st["p99_us"] >= st["median_us"], part
    kin = result["kinematic"]
    assert kin["plant_step"]["cpu_us"] > 0 and kin["tracker"]["cpu_us"] > 0
    assert kin["plant_per_tracker_cpu"] == pytest.approx(
        kin["plant_step"]["cpu_us"] / kin["tracker"]["cpu_us"])
    for t in result["targets"].values():
        assert t["met"] == (t["worst_cpu"] <= t["target"])
    table = format_table(result)
    assert "figure-eight" in table and "real-time factor" in table and "loop-trk/bare" in table
    assert "kinematic plant step" in table


def test_replays_end_in_the_closed_loops_state(result) -> None:
    # Both replays and every repeat of the closed loop end in exactly the first closed
    # loop's MuJoCo state: the comparison times the same physics.
    (run,) = result["runs"]
    assert run["replay_max_abs_diff"] == 0.0 and run["replay_identical"] and result["valid"]


def test_parts_add_up_within_one_repeat() -> None:
    # Means over one run are additive: wrapper + physics = plant, plant + runner = the loop
    # without the tracker, that + tracker = the loop (checked on one repeat, where the
    # minimum over repeats does not mix runs).
    from triswerve.benchmarks.mujoco import _Run
    from triswerve.robot.params import RobotParams

    run = _Run(RobotParams.paper(), "straight", 0)
    run.closed_loop()
    s = {p: v[0] for p, v in run.samples.items() if v}
    for k in (0, 1):
        assert s["loop_wrapper"][k] + s["loop_physics"][k] == pytest.approx(s["loop_plant"][k])
        assert s["loop_plant"][k] + s["loop_runner"][k] == pytest.approx(s["loop_no_tracker"][k])
        assert s["loop_no_tracker"][k] + s["tracker"][k] == pytest.approx(s["loop_total"][k])
