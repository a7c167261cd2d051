"""Fingerprint the trackers' behaviour, to show that a refactor changed nothing.

Runs 40 closed loops (paper and swerve4 robots; figure-eight and circle; body and module
models; MPC and DMPC; kinematic and actuated plants; with and without a start offset) and
saves every run's true poses, commands, module set points, guard and active-row counts.
``--mujoco`` adds 4 MuJoCo closed loops (paper robot, figure-eight and circle, body model,
DMPC, default noisy sensors, with and without a start offset); the true poses, module
states and the plant's info columns are saved as well.  Run it before and after a change,
then compare the two files::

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


def fingerprint(out: str, *, mujoco: bool = False) -> None:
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
    if mujoco:
        runs.update(_mujoco_runs())
    np.savez(out, **runs)
    print(f"{len(runs)} runs -> {out}")


def _mujoco_runs() -> dict[str, np.ndarray]:
    from triswerve.reference.builtin import builtin_trajectory
    from triswerve.robot.params import load_robot
    from triswerve.tracking import track

    runs: dict[str, np.ndarray] = {}
    params = load_robot("paper")
    for name in ("figure-eight", "circle"):
        traj = builtin_trajectory(name, params)
        for offset in ((0.0, 0.0, 0.0), (0.1, -0.05, 0.6)):
            log = track(params, traj, controller="dmpc", plant="mujoco", model="body",
                        seed=0, initial_offset=offset).log
            cols = [log.true_pose, log.true_twist, log.act_speed, log.act_angle,
                    np.nan_to_num(log.meas_pose, nan=-1e9), log.fk_residual,
                    log.cmd_twist, log.set_speed, log.set_angle]
            runs[f"mujoco_{name}_{offset[2]}"] = np.concatenate(
                [np.asarray(a, float).ravel() for a in cols])
    runs["mujoco_open_loop"] = _mujoco_open_loop(params)
    return runs


def _mujoco_open_loop(params: object) -> np.ndarray:
    """Every output of the MuJoCo plant's step (info and observation included) under a
    fixed command sequence, and its final physics state."""
    from triswerve.sim.factory import make_plant
    from triswerve.types import BodyTwist, ControlCommand, ModuleStates

    plant = make_plant(params, "mujoco")  # type: ignore[arg-type]
    n = plant.params.n_modules  # type: ignore[attr-defined]
    rows = []
    step = plant.reset(seed=3)
    for k in range(300):
        t = 0.01 * k
        speeds = np.full(n, 0.6 * np.sin(0.9 * t)) + 0.05 * np.arange(n)
        angles = np.full(n, 1.4 * np.sin(0.5 * t)) + (4.0 if k == 150 else 0.0)
        step = plant.step(ControlCommand(BodyTwist(0.0, 0.0, 0.0),
                                         ModuleStates(speeds, angles)))
        obs = step.observation
        pose = [np.nan] * 3 if obs.pose is None else list(obs.pose.as_array())
        rows.append(np.concatenate([
            step.true_pose.as_array(), step.true_twist.as_array(), step.true_modules.speeds,
            step.true_modules.angles, pose, [obs.yaw_rate], obs.modules.speeds,
            obs.modules.angles, [v for _, v in sorted(step.info.items())],
            [float(step.terminated)]]))
    d = plant.data  # type: ignore[attr-defined]
    return np.nan_to_num(np.concatenate([np.ravel(rows), d.qpos, d.qvel, d.ctrl, d.act]),
                         nan=-1e9)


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
    ap.add_argument("--mujoco", action="store_true", help="add 4 MuJoCo closed loops")
    args = ap.parse_args()
    if args.compare:
        compare(*args.files)
    else:
        fingerprint(args.files[0], mujoco=args.mujoco)


if __name__ == "__main__":
    main()
