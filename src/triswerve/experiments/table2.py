"""Table 2: MPC against DMPC, our numbers beside the paper's, improvements the paper's way.

The paper's improvement of a metric is (MPC - DMPC) / MPC.  Applied to its own Table 2
this gives 50.0 % (lateral max), 59.8 % (lateral RMSE), 28.7 % (heading max) and 29.6 %
(heading RMSE): none of them is the 62.94 % / 34.81 % the paper claims
(:func:`paper_claim_check`).  The paper's RMSE is also larger than its maximum, which no
error sequence can give (SPEC §5).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, replace
from importlib import resources
from typing import TypedDict

from triswerve.experiments.timing import ComputeSummary

METRICS = ("lateral_max_m", "lateral_rmse_m", "heading_max_deg", "heading_rmse_deg")
"""The paper's four Table-2 columns."""


def paper_claims() -> dict[str, float]:
    """The numbers the paper states in its text, not its tables (``paper_claims.csv``):
    the claimed improvements [%] and the straight line's largest heading errors [deg]."""
    text = resources.files("triswerve.data").joinpath("paper_claims.csv").read_text()
    return {r["name"]: float(r["value"]) for r in csv.DictReader(text.splitlines())}


def relative_improvement(mpc: float, dmpc: float) -> float:
    """(MPC - DMPC) / MPC in percent (positive: DMPC has the smaller error); NaN if MPC
    is 0 or either is not finite."""
    if not (math.isfinite(mpc) and math.isfinite(dmpc)) or mpc == 0:
        return math.nan
    return 100.0 * (mpc - dmpc) / mpc


def paper_table2() -> dict[str, dict[str, float]]:
    """The paper's Table 2 as printed: method -> metric -> value."""
    text = resources.files("triswerve.data").joinpath("paper_table2.csv").read_text()
    return {r["method"]: {m: float(r[m]) for m in METRICS}
            for r in csv.DictReader(text.splitlines())}


CsvCell = float | str | int
"""One cell of a CSV row before it is formatted."""


class ClaimCheck(TypedDict):
    """The paper's Table 2 against its text (:func:`paper_claim_check`)."""

    claimed_pct: dict[str, float]
    """The improvements the text claims [%], ``lateral`` and ``heading``."""
    implied_by_table2_pct: dict[str, float]
    """:func:`relative_improvement` of each of :data:`METRICS` on the paper's Table 2 [%]."""
    rmse_exceeds_max: dict[str, bool]
    """Whether a row's RMSE is above its maximum, ``lateral`` and ``heading``."""


def paper_claim_check() -> ClaimCheck:
    """What the paper's Table 2 implies against what the paper claims."""
    t = paper_table2()
    implied = {m: relative_improvement(t["MPC"][m], t["DMPC"][m]) for m in METRICS}
    rmse_above_max = {
        "lateral": t["MPC"]["lateral_rmse_m"] > t["MPC"]["lateral_max_m"]
        or t["DMPC"]["lateral_rmse_m"] > t["DMPC"]["lateral_max_m"],
        "heading": t["MPC"]["heading_rmse_deg"] > t["MPC"]["heading_max_deg"]
        or t["DMPC"]["heading_rmse_deg"] > t["DMPC"]["heading_max_deg"],
    }
    c = paper_claims()
    claimed = {"lateral": c["lateral_improvement_pct"], "heading": c["heading_improvement_pct"]}
    return {"claimed_pct": claimed, "implied_by_table2_pct": implied,
            "rmse_exceeds_max": rmse_above_max}


@dataclass(frozen=True)
class Improvement:
    """(MPC - method) / MPC of each Table-2 metric [%], positive = the method better
    (NaN on MPC rows and where there is no MPC row)."""

    lateral_max_m: float = math.nan
    """Of max |lateral error|."""
    lateral_rmse_m: float = math.nan
    """Of the RMS lateral error."""
    heading_max_deg: float = math.nan
    """Of max |heading error|."""
    heading_rmse_deg: float = math.nan
    """Of the RMS heading error."""

    def values(self) -> tuple[float, float, float, float]:
        """The four values in :data:`METRICS` order."""
        return (self.lateral_max_m, self.lateral_rmse_m, self.heading_max_deg,
                self.heading_rmse_deg)


@dataclass(frozen=True)
class Table2Row:
    """One controller on one experiment."""

    experiment: str
    """``complex`` or ``straight``."""
    source: str
    """``paper`` or ``ours``."""
    method: str
    """``MPC``, ``DMPC`` or a named variant."""
    increments: str
    """Increment-bound semantics of our run (``total`` / ``error``); ``""`` for the paper."""
    horizon: str
    """The horizon: ``Np=10 Nc=5`` for MPC, ``5..15 (mean 7.0)`` for DMPC."""
    lateral_max_m: float
    """max |lateral error| [m]."""
    lateral_rmse_m: float
    """RMS lateral error [m]."""
    heading_max_deg: float
    """max |heading error| [deg]."""
    heading_rmse_deg: float
    """RMS heading error [deg]."""
    improvement_pct: Improvement = field(default_factory=Improvement)
    """Against the MPC row of the same experiment, source and semantics."""
    compute: ComputeSummary = field(default_factory=ComputeSummary)
    """Compute per step from the serial timing pass, both accountings (NaN: not timed)."""


COMPUTE_COLUMNS = {"compute_median_us": "median_us", "compute_p99_us": "p99_us"}
"""The compute columns before the improvements -> :class:`ComputeSummary` fields."""
COMPUTE_EXTRA = {"compute_spread_us": "spread_us", "compute_p999_us": "p999_us",
                 "compute_max_us": "max_us", "prebuild_amortised_us": "amortised_us",
                 "online_median_us": "online_median_us", "online_p999_us": "online_p999_us",
                 "online_max_us": "online_max_us"}
"""The compute columns after the improvements: spread, worst case, the prebuild's share,
and the online-condensing accounting (-> :class:`ComputeSummary` fields)."""
COLUMNS = ["experiment", "source", "method", "increments", "horizon", *METRICS,
           *COMPUTE_COLUMNS, *(f"{m}_improvement_pct" for m in METRICS), *COMPUTE_EXTRA]
"""Header of ``table2.csv``."""


def paper_rows() -> list[Table2Row]:
    """The paper's Table 2 (complex curve) as rows, improvements computed from it."""
    t = paper_table2()
    imp = Improvement(**{m: relative_improvement(t["MPC"][m], t["DMPC"][m]) for m in METRICS})
    return [Table2Row("complex", "paper", name, "", "not given" if name == "MPC" else "5..15",
                      t[name]["lateral_max_m"], t[name]["lateral_rmse_m"],
                      t[name]["heading_max_deg"], t[name]["heading_rmse_deg"],
                      Improvement() if name == "MPC" else imp)
            for name in ("MPC", "DMPC")]


def with_improvements(rows: list[Table2Row]) -> list[Table2Row]:
    """Fill ``improvement_pct`` of every non-MPC row from its group's MPC row."""
    base = {(r.experiment, r.source, r.increments): r for r in rows if r.method == "MPC"}
    out = []
    for r in rows:
        b = base.get((r.experiment, r.source, r.increments))
        if r.method == "MPC" or b is None:
            imp = Improvement()
        else:
            imp = Improvement(**{m: relative_improvement(getattr(b, m), getattr(r, m))
                                 for m in METRICS})
        out.append(replace(r, improvement_pct=imp))
    return out


def row_values(r: Table2Row) -> list[CsvCell]:
    """The CSV cells of a row."""
    c = r.compute
    return [r.experiment, r.source, r.method, r.increments, r.horizon,
            *(getattr(r, m) for m in METRICS), *(getattr(c, f) for f in COMPUTE_COLUMNS.values()),
            *r.improvement_pct.values(), *(getattr(c, f) for f in COMPUTE_EXTRA.values())]


def _fmt(v: CsvCell, spec: str) -> str:
    if isinstance(v, float):
        return "–" if not math.isfinite(v) else format(v, spec)
    return str(v)


def _pm(spread: float) -> str:
    return f" ± {spread / 2:.0f}" if math.isfinite(spread) else ""


def markdown(rows: list[Table2Row]) -> str:
    """Table 2 as a Markdown table (errors in mm / deg, improvements in %)."""
    head = ("| experiment | source | method | increments | horizon | lat. max [mm] | "
            "lat. RMSE [mm] | head. max [deg] | head. RMSE [deg] | compute median [µs] | "
            "compute p99.9 / max [µs] | prebuild per step [µs] | online median [µs] | "
            "online p99.9 / max [µs] | Δ lat. max | Δ lat. RMSE | Δ head. max | "
            "Δ head. RMSE |")
    lines = [head, "|" + "---|" * 18]
    for r in rows:
        imp = [_fmt(v, "+.1f") + (" %" if math.isfinite(v) else "")
               for v in r.improvement_pct.values()]
        c = r.compute
        lines.append(
            f"| {r.experiment} | {r.source} | {r.method} | {r.increments or '–'} | {r.horizon} "
            f"| {_fmt(1e3 * r.lateral_max_m, '.2f')} | {_fmt(1e3 * r.lateral_rmse_m, '.2f')} "
            f"| {_fmt(r.heading_max_deg, '.3f')} | {_fmt(r.heading_rmse_deg, '.3f')} "
            f"| {_fmt(c.median_us, '.0f')}{_pm(c.spread_us)} "
            f"| {_fmt(c.p999_us, '.0f')} / {_fmt(c.max_us, '.0f')} "
            f"| {_fmt(c.amortised_us, '.1f')} | {_fmt(c.online_median_us, '.0f')} "
            f"| {_fmt(c.online_p999_us, '.0f')} / {_fmt(c.online_max_us, '.0f')} | "
            + " | ".join(imp) + " |")
    return "\n".join(lines) + "\n"


def csv_rows(rows: list[Table2Row]) -> list[list[str]]:
    """The CSV body (strings; NaN written as ``nan``)."""
    out = []
    for r in rows:
        cells = []
        for v in row_values(r):
            cells.append(format(v, ".9g") if isinstance(v, float) else str(v))
        out.append(cells)
    return out
