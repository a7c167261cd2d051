"""Table 2 arithmetic: improvements computed as the paper does, (MPC - DMPC) / MPC."""

from __future__ import annotations

import math

import pytest

from triswerve.experiments.table2 import (
    METRICS,
    Table2Row,
    markdown,
    paper_claim_check,
    paper_rows,
    relative_improvement,
    with_improvements,
)


def test_relative_improvement() -> None:
    assert relative_improvement(0.004, 0.002) == pytest.approx(50.0)
    assert relative_improvement(2.0, 3.0) == pytest.approx(-50.0)  # DMPC worse: negative
    assert math.isnan(relative_improvement(0.0, 1.0))
    assert math.isnan(relative_improvement(math.nan, 1.0))


def test_paper_table2_does_not_give_its_claimed_improvements() -> None:
    c = paper_claim_check()
    imp = c["implied_by_table2_pct"]
    # By hand from the paper's Table 2.
    assert imp["lateral_max_m"] == pytest.approx(100 * (0.004 - 0.002) / 0.004)  # 50.0
    assert imp["lateral_rmse_m"] == pytest.approx(100 * (0.0261 - 0.0105) / 0.0261)  # 59.77
    assert imp["heading_max_deg"] == pytest.approx(100 * (0.3101 - 0.2212) / 0.3101)  # 28.67
    assert imp["heading_rmse_deg"] == pytest.approx(100 * (0.1778 - 0.1251) / 0.1778)  # 29.64
    assert imp["lateral_rmse_m"] == pytest.approx(59.77, abs=0.01)
    # None of them is the claimed 62.94 % / 34.81 %.
    for m in ("lateral_max_m", "lateral_rmse_m"):
        assert abs(imp[m] - 62.94) > 1.0
    for m in ("heading_max_deg", "heading_rmse_deg"):
        assert abs(imp[m] - 34.81) > 1.0
    # Its lateral RMSE exceeds its lateral max: impossible for one error sequence.
    assert c["rmse_exceeds_max"] == {"lateral": True, "heading": False}


def _row(exp: str, source: str, method: str, sem: str, v: tuple[float, ...]) -> Table2Row:
    return Table2Row(exp, source, method, sem, "", v[0], v[1], v[2], v[3])


def test_improvements_are_against_the_mpc_row_of_the_same_group() -> None:
    rows = with_improvements([
        _row("complex", "ours", "MPC", "total", (4.0, 2.0, 1.0, 0.5)),
        _row("complex", "ours", "DMPC", "total", (2.0, 3.0, 1.0, 0.25)),
        _row("complex", "ours", "MPC", "error", (1.0, 1.0, 1.0, 1.0)),
        _row("complex", "ours", "DMPC", "error", (0.5, 0.5, 0.5, 0.5)),
        _row("straight", "ours", "DMPC", "total", (1.0, 1.0, 1.0, 1.0)),  # no MPC row
    ])
    assert rows[1].improvement_pct.values() == pytest.approx((50.0, -50.0, 0.0, 50.0))
    assert rows[1].improvement_pct.lateral_rmse_m == pytest.approx(-50.0)
    assert rows[3].improvement_pct.values() == pytest.approx((50.0,) * 4)
    assert all(math.isnan(v) for v in rows[0].improvement_pct.values())
    assert all(math.isnan(v) for v in rows[4].improvement_pct.values())
    # The paper's own rows: DMPC's improvements come from its Table 2.
    p = paper_rows()
    assert [r.method for r in p] == ["MPC", "DMPC"]
    assert p[1].improvement_pct.lateral_max_m == pytest.approx(50.0)
    assert p[0].lateral_rmse_m == 0.0261 and p[1].heading_max_deg == 0.2212
    md = markdown(rows + p)
    assert md.count("\n") == 2 + len(rows) + len(p)
    assert "+50.0 %" in md and "-50.0 %" in md
    assert len(METRICS) == 4
