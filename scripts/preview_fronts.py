"""Where the preview-demand horizon stands against fixed horizons on four reference
families, and which of its demand terms costs or gains what (an investigation, not part
of ``reproduce``).

Families: the straight line, the ``complex`` curve (planner headings), the same path with
a tangent heading, and a path planned by the SE(2) lattice on the paper map and tracked
from the planner's output as it is (``PlannedPath.to_trajectory``, no extra smoothing).
Controllers: fixed Np in 5, 8, 10, 12, 15, 20 with Nc = 5, and PreviewHorizon-style
policies over Np 5..20 (the default law) whose demand uses a subset of the terms
(``k`` = |κ|, ``w`` = |ω_r|/v, ``dw`` = τ|dω_r/dt|/v, ``dv`` = |dv_r/dt|/v², ``rel`` =
|ω_r − vκ|/v, the heading rate beyond the path's turn).  MuJoCo plant, default weights
scaled by ``--r``; run it on a seed that is not reported (the reproduction reports 0, 10
and 20)::

    python scripts/preview_fronts.py --seed 210 --out fronts_s210.json
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from triswerve.analysis.metrics import metrics_from_log
from triswerve.control.config import BodyWeights, TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.control.horizon import PREVIEW_V_FLOOR, lookahead_curvature, preview_law
from triswerve.experiments import settings as rsettings
from triswerve.experiments.reproduce import experiment_trajectories
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import load_robot
from triswerve.sim.factory import make_plant
from triswerve.sim.runner import run_closed_loop

PARAMS = load_robot("paper")
FIXED = (5, 8, 10, 12, 15, 20)
VARIANTS = {"all (PreviewHorizon)": ("k", "w", "dw", "dv"), "no dv": ("k", "w", "dw"),
            "k, w": ("k", "w"), "rel, dw": ("rel", "dw"), "rel": ("rel",)}


def families() -> dict[str, Trajectory]:
    from triswerve.planning.maps import load_map
    from triswerve.planning.planner import plan

    out = experiment_trajectories(PARAMS, rsettings.default_settings())
    path = plan(load_map("paper"), PARAMS, (0, 0, 0), (0, 3, 0), planner="se2")
    out["se2_plan"] = path.to_trajectory(PARAMS, name="se2 plan, planner output")
    return out


def terms(traj: Trajectory, tau: float = 0.1) -> dict[str, np.ndarray]:
    """The demand terms of :func:`triswerve.control.horizon.preview_demand`, and ``rel``."""
    u = np.asarray(traj.controls, float)
    sp = np.hypot(u[:, 0], u[:, 1])
    v = np.maximum(sp, PREVIEW_V_FLOOR)
    w = u[:, 2]
    kappa = np.asarray(traj.kappa, float)
    dw = np.abs(np.diff(w, append=w[-1:])) / traj.dt
    dv = np.abs(np.diff(sp, append=sp[-1:])) / traj.dt
    return {"k": np.abs(kappa), "w": np.abs(w) / v, "dw": tau * dw / v, "dv": dv / v**2,
            "rel": np.abs(w - sp * kappa) / v}


class TermPolicy:
    """A HorizonPolicy: the default preview law on the max of some demand terms."""

    def __init__(self, use: tuple[str, ...]) -> None:
        self.use, self.law = use, preview_law()
        self.np_max = self.law.np_max

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        t = terms(traj)
        demand = lookahead_curvature(np.maximum.reduce([t[u] for u in self.use]), self.np_max)
        np_ = self.law.horizon(demand)
        return np_, np.minimum(np_, 5)


def run(job: tuple[str, str, int, float]) -> dict[str, float | str]:
    fam, name, seed, r = job
    traj = FAMILIES[fam]
    base = BodyWeights()
    body = BodyWeights(q=base.q, r=tuple(r * x for x in base.r))  # type: ignore[arg-type]
    if name in VARIANTS:
        tracker = make_tracker(PARAMS, TrackerConfig(body=body), "dmpc",
                               policy=TermPolicy(VARIANTS[name]))
    else:
        np_ = int(name.split("=")[1].split()[0])
        tracker = make_tracker(PARAMS, TrackerConfig(prediction_horizon=np_, control_horizon=5,
                                                     body=body), "mpc", horizon=np_)
    log = run_closed_loop(make_plant("mujoco", PARAMS, dt=traj.dt), tracker, traj, seed=seed,
                          params=PARAMS)
    m = metrics_from_log(log, traj)
    return {"family": fam, "controller": name, "seed": seed, "r_scale": r,
            "lateral_rmse_m": m.lateral_error_rmse_m, "lateral_max_m": m.lateral_error_max_m,
            "mean_np": float(np.mean(log.horizon))}


FAMILIES = families()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=210)
    ap.add_argument("--r", type=float, default=1.0, help="factor on the default R")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="preview_fronts.json")
    a = ap.parse_args()
    names = [f"MPC Np={n} Nc=5" for n in FIXED] + list(VARIANTS)
    jobs = [(f, n, a.seed, a.r) for f in FAMILIES for n in names]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(run, jobs))
    with open(a.out, "w") as f:
        json.dump(rows, f, indent=1)
    for fam in FAMILIES:
        mine = [r for r in rows if r["family"] == fam]
        best = min((r for r in mine if r["controller"] not in VARIANTS),
                   key=lambda r: r["lateral_rmse_m"])
        print(f"{fam}: best fixed {best['controller']} {1e3 * best['lateral_rmse_m']:.4f} mm")
        for r in mine:
            print(f"  {r['controller']:22s} lateral RMSE {1e3 * r['lateral_rmse_m']:.4f} mm, "
                  f"max {1e3 * r['lateral_max_m']:.3f} mm, mean Np {r['mean_np']:.1f}")
    print(f"{len(jobs)} runs in {time.perf_counter() - t0:.0f} s; wrote {a.out}")


if __name__ == "__main__":
    main()
