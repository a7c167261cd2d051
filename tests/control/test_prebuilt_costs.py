"""The prebuilt per-sample costs equal the cost condensed online, sample by sample."""

from __future__ import annotations

import numpy as np
import pytest
from ctl_helpers import builtin

from triswerve.control import prebuilt
from triswerve.control.config import TrackerConfig
from triswerve.control.dmpc import Dmpc
from triswerve.control.mpc import LtvMpc
from triswerve.robot.params import RobotParams
from triswerve.types import Pose


def _tracker(model: str, controller: str, np_: int, nc: int) -> LtvMpc:
    params = RobotParams.paper()
    cfg = TrackerConfig(model=model, prediction_horizon=np_, control_horizon=nc)
    return Dmpc(params, cfg) if controller == "dmpc" else LtvMpc(params, cfg)


@pytest.mark.parametrize("model", ["body"])  # the module model condenses online
@pytest.mark.parametrize("controller, np_, nc", [("mpc", 10, 5), ("mpc", 15, 15),
                                                 ("mpc", 6, 1), ("dmpc", 10, 5)])
def test_prebuilt_cost_equals_online_condensing(model: str, controller: str, np_: int,
                                                nc: int) -> None:
    # H and g of random errors at random samples (the end of the run included, where the
    # window runs into the padding), from the lookup and from predict_window: equal to
    # 1e-9 relative (round-off of a different summation order).
    mpc = _tracker(model, controller, np_, nc)
    traj = builtin("figure-eight")
    mpc.reset(traj, Pose(*traj.states[0]))
    costs = mpc._prebuilt
    assert costs is not None
    rng = np.random.default_rng(7)
    ks = [0, len(traj) - 1, *rng.integers(0, len(traj), 30).tolist()]
    for k in ks:
        sh = mpc.shape(*mpc._horizons[k])
        xe0 = rng.normal(0.0, 0.05, 3)
        ue = rng.normal(0.0, 0.3, mpc.model.m)
        H_ref, g_ref = mpc._cost(k, sh, xe0, ue)
        H, gx, gu = costs.at(k)
        g = gx @ xe0 + gu @ ue
        scale_h = np.abs(H_ref).max()
        assert np.abs(H - H_ref).max() <= 1e-9 * scale_h, k
        assert np.abs(g - g_ref).max() <= 1e-9 * max(np.abs(g_ref).max(), scale_h * 1e-6), k


def test_dmpc_run_mixes_horizons_in_a_block() -> None:
    # The figure-eight's curvature makes DMPC use several Np, mixed inside blocks.
    mpc = _tracker("body", "dmpc", 10, 5)
    traj = builtin("figure-eight")
    mpc.reset(traj, Pose(*traj.states[0]))
    assert len(set(mpc._horizons[: len(traj)])) >= 3
    costs = mpc._prebuilt
    assert costs is not None and costs.blocks_built == min(2, -(-len(traj) // costs.block))
    for k in range(len(traj)):
        nc = mpc._horizons[k][1]
        assert costs.at(k)[0].shape == (3 * nc, 3 * nc)
    assert costs.blocks_built == -(-len(traj) // costs.block)  # each block once


@pytest.mark.parametrize("controller, np_, nc", [("mpc", 10, 5), ("mpc", 20, 20),
                                                 ("dmpc", 10, 5)])
def test_blocks_are_built_ahead_one_task_per_period(controller: str, np_: int,
                                                    nc: int) -> None:
    # Walking a run builds at most one task of at most `chunk` samples per lookup, every
    # block once and ahead of the period that needs it (no lookup finishes a block
    # itself), and the chunk follows the time budget's estimate.
    traj = builtin("complex")
    mpc = _tracker("body", controller, np_, nc)
    mpc.reset(traj, Pose(*traj.states[0]))
    costs = mpc._prebuilt
    assert costs is not None
    nu = 3 * max(n for _, n in mpc._horizons)
    npm = max(n for n, _ in mpc._horizons)
    assert costs.chunk == max(1, int(prebuilt.BLOCK_BUDGET_US
                                     // prebuilt.sample_cost_us(npm, nu)))
    assert costs.block < len(traj)
    built = costs.blocks_built
    for k in range(len(traj)):
        costs.at(k)
        assert costs.last_task_samples <= costs.chunk
        if k % costs.block:  # inside a block: the next one is being built, not finished
            assert costs.blocks_built - built <= 1
        built = costs.blocks_built
        nxt = costs._next
        # By the time the run reaches the next block, all its tasks have been done.
        if nxt is not None and k % costs.block == costs.block - 1:
            assert not nxt.tasks
    assert costs.blocks_built == -(-len(traj) // costs.block)


def test_small_blocks_equal_one_whole_block(monkeypatch: pytest.MonkeyPatch) -> None:
    # With a budget of a few samples a block, the looked-up costs are those of one
    # block holding the whole run, also after a jump back to an earlier block.
    traj = builtin("straight")
    monkeypatch.setattr(prebuilt, "BLOCK_BUDGET_US", 1e12)
    monkeypatch.setattr(prebuilt, "BLOCK_BYTES", 2**40)
    whole = _tracker("body", "mpc", 10, 5)
    whole.reset(traj, Pose(*traj.states[0]))
    monkeypatch.setattr(prebuilt, "BLOCK_BYTES", 8 * 15 * (15 + 3 + 3) * 7)
    monkeypatch.setattr(prebuilt, "BLOCK_BUDGET_US", 10.0)  # chunks of 2 samples
    small = _tracker("body", "mpc", 10, 5)
    small.reset(traj, Pose(*traj.states[0]))
    costs, ref_costs = small._prebuilt, whole._prebuilt
    assert costs is not None and ref_costs is not None
    assert costs.block == 7 and costs.chunk == 2 and ref_costs.block == len(traj)
    for k in [*range(len(traj)), 3]:
        for a, b in zip(costs.at(k), ref_costs.at(k), strict=True):
            np.testing.assert_array_equal(a, b)


def test_frozen_linearisation_condenses_online() -> None:
    params = RobotParams.paper()
    mpc = LtvMpc(params, TrackerConfig(linearisation="frozen"))
    traj = builtin("straight")
    mpc.reset(traj, Pose(*traj.states[0]))
    assert mpc._prebuilt is None
    cmd, info = mpc.compute(0, Pose(*traj.states[0]))
    assert info.success and np.all(np.isfinite(cmd.modules.speeds))
