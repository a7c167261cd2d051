"""Fingerprint the trackers' behaviour, to show that a refactor changed nothing.

Runs 40 closed loops (paper and swerve4 robots; figure-eight and circle; body and module
models; MPC and DMPC; kinematic and actuated plants; with and without a start offset) and
saves every run's true poses, commands, module set points, guard and active-row counts.
Run it before and after a change, then compare the two files::

    python scripts/run_fingerprint.py before.npz
    ... change the code ...
    python scripts/run_fingerprint.py after.npz
    python scripts/run_fingerprint.py --compare before.npz after.npz

``--compare`` prints the largest absolute difference over all runs (round-off is about
1e-12 over a whole run; anything larger is a change of behaviour).
"""

from __future__ import annotations

import argparse

import numpy as np


def fingerprint(out: str) -> None:
    from triswerve.reference.builtin import builtin_trajectory
    from triswerve.robot.params import load_robot
    from triswerve.tracking import track

    runs: dict[str, np.ndarray] = {}
    for robot in ("paper", "swerve4"):
        params = load_robot(robot)
        for name in ("figure-eight", "circle"):
            traj = builtin_trajectory(name, params)
            for model in ("body", "module"):
                for controller in ("mpc", "dmpc"):
                    for plant in ("kinematic", "actuated"):
                        for offset in ((0.0, 0.0, 0.0), (0.1, -0.05, 0.6)):
                            if robot == "swerve4" and (name == "circle" or controller == "mpc"):
                                continue
                            log = track(params, traj, controller=controller, plant=plant,
                                        model=model, seed=0, initial_offset=offset).log
                            key = f"{robot}_{name}_{model}_{controller}_{plant}_{offset[2]}"
                            runs[key] = np.concatenate([np.asarray(a, float).ravel() for a in (
                                log.true_pose, log.cmd_twist, log.set_speed, log.set_angle,
                                log.guard, log.active)])
    np.savez(out, **runs)
    print(f"{len(runs)} runs -> {out}")


def compare(a: str, b: str) -> None:
    x, y = np.load(a), np.load(b)
    if set(x.files) != set(y.files):
        raise SystemExit(f"different runs: {sorted(set(x.files) ^ set(y.files))}")
    worst = max((float(np.max(np.abs(x[k] - y[k]))), k) for k in x.files)
    print(f"largest difference {worst[0]:.3g} (run {worst[1]})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", help="OUT.npz, or two files with --compare")
    ap.add_argument("--compare", action="store_true")
    args = ap.parse_args()
    if args.compare:
        compare(*args.files)
    else:
        fingerprint(args.files[0])


if __name__ == "__main__":
    main()
