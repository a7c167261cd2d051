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

``--fit TUNE_SEED`` fits the demand law instead of taking the default, the way the paper
fits b0, b1 to (κ, Np*) pairs: on the tuning seed, every fixed-Np run of every family
gives its lateral error over the second after each sample; the Np with the least of it is
that sample's Np*, and least squares fits b0, b1 (Np 5..20, demand scale 4 1/m) to the
(look-ahead demand, Np*) pairs of all families, for each demand variant.  The fitted
policies then run on ``--seed`` (the reported one), beside the fixed horizons::

    python scripts/preview_fronts.py --fit 210 --seed 10 --out fit_s10.json
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from triswerve.analysis.metrics import metrics_from_log, path_errors
from triswerve.control.config import BodyWeights, TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.control.horizon import HorizonLaw, demand_terms, lookahead_curvature, preview_law
from triswerve.control.horizon_fit import fit_least_squares, local_best_horizons
from triswerve.experiments import settings as rsettings
from triswerve.experiments.reproduce import experiment_trajectories
from triswerve.reference.trajectory import Trajectory
from triswerve.robot.params import load_robot
from triswerve.sim.factory import make_plant
from triswerve.sim.runner import run_closed_loop

PARAMS = load_robot("paper")
FIXED = (5, 8, 10, 12, 15, 20)
VARIANTS = {"all (PreviewHorizon before)": ("k", "w", "dw", "dv"), "no dv": ("k", "w", "dw"),
            "k, w": ("k", "w"), "rel, dw": ("rel", "dw"), "rel (PreviewHorizon now)": ("rel",)}


def families() -> dict[str, Trajectory]:
    from triswerve.planning.maps import load_map
    from triswerve.planning.planner import plan

    out = experiment_trajectories(PARAMS, rsettings.default_settings())
    path = plan(load_map("paper"), PARAMS, (0, 0, 0), (0, 3, 0), planner="se2")
    out["se2_plan"] = path.to_trajectory(PARAMS, name="se2 plan, planner output")
    return out


SHORT = {"k": "curvature", "w": "yaw_rate", "dw": "yaw_rate_change", "dv": "speed_change",
         "rel": "heading"}


def terms(traj: Trajectory) -> dict[str, np.ndarray]:
    """The demand terms of :func:`triswerve.control.horizon.demand_terms`, short names."""
    t = demand_terms(traj)
    return {short: t[name] for short, name in SHORT.items()}


class TermPolicy:
    """A HorizonPolicy: the default preview law on the max of some demand terms."""

    def __init__(self, use: tuple[str, ...], law: HorizonLaw | None = None) -> None:
        self.use, self.law = use, law or preview_law()
        self.np_max = self.law.np_max

    def demand(self, traj: Trajectory) -> np.ndarray:
        t = terms(traj)
        return lookahead_curvature(np.maximum.reduce([t[u] for u in self.use]), self.np_max)

    def tables(self, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        np_ = self.law.horizon(self.demand(traj))
        return np_, np.minimum(np_, 5)


def run(job: tuple) -> dict:  # type: ignore[type-arg]
    fam, name, seed, r, *law = job
    traj = FAMILIES[fam]
    base = BodyWeights()
    body = BodyWeights(q=base.q, r=tuple(r * x for x in base.r))  # type: ignore[arg-type]
    if name in VARIANTS:
        fitted = HorizonLaw(law[0], law[1], 5, 20, 4.0) if law else None
        tracker = make_tracker(PARAMS, TrackerConfig(body=body), "dmpc",
                               policy=TermPolicy(VARIANTS[name], fitted))
    else:
        np_ = int(name.split("=")[1].split()[0])
        tracker = make_tracker(PARAMS, TrackerConfig(prediction_horizon=np_, control_horizon=5,
                                                     body=body), "mpc", horizon=np_)
    log = run_closed_loop(make_plant(PARAMS, "mujoco", dt=traj.dt), tracker, traj, seed=seed,
                          params=PARAMS)
    m = metrics_from_log(log, traj)
    lateral = np.abs(path_errors(log.t, log.true_pose, traj).lateral)
    return {"family": fam, "controller": name, "seed": seed, "r_scale": r,
            "law": list(law), "lateral_rmse_m": m.lateral_error_rmse_m,
            "lateral_max_m": m.lateral_error_max_m, "mean_np": float(np.mean(log.horizon)),
            "lateral_abs_m": lateral.tolist()}


def fit_laws(rows: list[dict], window: int = 100, every: int = 10  # type: ignore[type-arg]
             ) -> dict[str, dict[str, float]]:
    """Per demand variant: b0, b1 (and the residual) fitted to the per-sample Np* of the
    fixed-Np runs in ``rows`` (Np* = the Np with the least RMS lateral error over the
    ``window`` samples after each sample)."""
    out = {}
    for vname, use in VARIANTS.items():
        dem, star = [], []
        for fam, traj in FAMILIES.items():
            runs = {int(r["controller"].split("=")[1].split()[0]): np.asarray(r["lateral_abs_m"])
                    for r in rows if r["family"] == fam and r["controller"] not in VARIANTS}
            best = local_best_horizons(runs, window)
            k = len(best)
            d = TermPolicy(use).demand(traj)[:k]
            dem.append(d[::every])
            star.append(best[::every].astype(float))
        f = fit_least_squares(np.concatenate(dem), np.concatenate(star), np_min=5, np_max=20,
                              kappa_max=4.0)
        out[vname] = {"b0": float(max(f.b0, 1e-6)), "b1": float(f.b1),
                      "residual_rms": float(f.residual_rms)}
    return out


FAMILIES = families()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=210)
    ap.add_argument("--r", type=float, default=1.0, help="factor on the default R")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--fit", type=int, default=None, metavar="TUNE_SEED",
                    help="fit each variant's law on this seed's fixed-Np runs first")
    ap.add_argument("--out", default="preview_fronts.json")
    a = ap.parse_args()
    if a.fit is not None and a.fit == a.seed:
        raise SystemExit("preview_fronts: --fit must use another seed than --seed (a law is "
                         "never fitted on the runs it is reported on)")
    fixed = [f"MPC Np={n} Nc=5" for n in FIXED]
    t0 = time.perf_counter()
    laws: dict[str, dict[str, float]] = {}
    with ProcessPoolExecutor(a.jobs) as ex:
        if a.fit is not None:
            tune = list(ex.map(run, [(f, n, a.fit, a.r) for f in FAMILIES for n in fixed]))
            laws = fit_laws(tune)
            for v, law in laws.items():
                print(f"fitted on seed {a.fit}: {v}: b0 {law['b0']:.4f} b1 {law['b1']:.4f} "
                      f"residual {law['residual_rms']:.2f} steps")
        jobs = [(f, n, a.seed, a.r) for f in FAMILIES for n in fixed]
        jobs += [(f, v, a.seed, a.r, *((laws[v]["b0"], laws[v]["b1"]) if laws else ()))
                 for f in FAMILIES for v in VARIANTS]
        rows = list(ex.map(run, jobs))
    with open(a.out, "w") as f:
        json.dump({"laws": laws, "runs": [{k: v for k, v in r.items() if k != "lateral_abs_m"}
                                          for r in rows]}, f, indent=1)
    for fam in FAMILIES:
        mine = [r for r in rows if r["family"] == fam]
        best = min((r for r in mine if r["controller"] not in VARIANTS),
                   key=lambda r: r["lateral_rmse_m"])
        print(f"{fam}: best fixed {best['controller']} {1e3 * best['lateral_rmse_m']:.4f} mm")
        for r in mine:
            print(f"  {r['controller']:22s} lateral RMSE {1e3 * r['lateral_rmse_m']:.4f} mm, "
                  f"max {1e3 * r['lateral_max_m']:.3f} mm, mean Np {r['mean_np']:.1f}")
    print(f"{len(jobs) + (len(FAMILIES) * len(fixed) if laws else 0)} runs in "
          f"{time.perf_counter() - t0:.0f} s; wrote {a.out}")


if __name__ == "__main__":
    main()
