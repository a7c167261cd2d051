"""Cost of the physics closed loop against bare MuJoCo: ``triswerve benchmark mujoco``.

DMPC (default config, body model) tracks built-in trajectories on the ``mujoco`` plant
(default noisy sensors, 2 ms physics step, 100 Hz control: 5 physics steps per control
period) through the ordinary runner (:func:`triswerve.sim.runner.run_closed_loop`).
Each run is then replayed twice from the same start state:

* ``plant replay``: the recorded commands through ``MujocoPlant.step`` alone (set-point
  limits, ctrl write, ``mj_step``, ground truth, contacts / tip-over / slip checks,
  sensors), no tracker in between;
* ``bare``: the recorded ctrl vectors written into a second ``MjData`` and one
  ``mj_step(model, data, nstep=5)`` per control period: the physics and nothing else.

All three end in the same MuJoCo state (checked exactly: ``replay_max_abs_diff``, and
``valid`` is false otherwise).  The closed loop and both replays run ``repeats`` times,
interleaved (loop, plant replay, bare, loop, ...), so that a slow spell of the shared
machine spreads over all three; per control period, from the mean over the run:

* ``bare``: bare physics;
* ``plant_replay``: plant wrapper + physics;
* ``loop_plant``: ``plant.step`` inside the closed loop, split into ``loop_physics``
  (its ``mj_step`` call, slower there than bare: the tracker evicts MuJoCo's data and
  code from the caches between two periods) and ``loop_wrapper`` (the plant's Python);
* ``loop_runner``: the runner's own work (pose estimate, recording the row);
* ``tracker``: ``tracker.compute``, reported beside the plant, not as its cost;
* ``loop_no_tracker`` = ``loop_plant + loop_runner``: what simulating costs the closed loop.

Each figure is given as the minimum over the repeats and the spread (max - min) / min,
in wall time and in the thread's CPU time (which leaves out the time the OS gave to
other processes).  Targets, on CPU time, worst run (``targets`` in the JSON):

* ``loop_no_tracker / bare <= 1.5``: in the closed loop, the plant's wrapper, its physics
  and the runner together cost at most 1.5x the bare physics of the same steps — the
  figure that counts for a simulation campaign;
* ``plant_replay / bare <= 1.5``: the same for the plant alone, its wrapper measured
  without a tracker evicting the caches in between — the figure the plant's own code
  sets;
* the kinematic plant's step costs less than the tracker's in one closed loop (DMPC,
  ``figure-eight``): ``kinematic`` in the JSON.

The tracker itself is timed, against bare DAQP, by ``triswerve benchmark control``.

Also reported: per-period medians and p99 of the closed loop's parts, and the real-time
factor (simulated time / wall time of the whole first closed-loop run, the plant's and
the tracker's resets included, which prebuild the QP costs; target >= 50x).  Wall time
is the machine's, shared with whatever else runs: tests never assert it.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from triswerve.io import ProgressFn, no_progress
from triswerve.types import JsonObject

TARGET_REALTIME = 50.0
"""Real-time factor the closed loop should reach (from the task)."""
TARGET_RATIO = 1.5
"""Largest (plant + runner) / bare-physics CPU time per control period (from the task)."""
PARTS = ("bare", "plant_replay", "loop_physics", "loop_wrapper", "loop_plant", "loop_runner",
         "loop_no_tracker", "tracker", "loop_total")
"""The per-period figures of a run, in the order of the table."""
TRAJECTORY_KINEMATIC = "figure-eight"
"""Reference of the kinematic plant's loop."""


class _TimedMujoco:
    """Stands in for the ``mujoco`` module inside the plant (its ``_mj``) during the
    closed loop and times each ``mj_step`` (wall and thread CPU)."""

    def __init__(self, mujoco: Any) -> None:
        self._mujoco = mujoco
        self.stamps: list[tuple[float, float]] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self._mujoco, name)

    def mj_step(self, model: Any, data: Any, nstep: int = 1) -> None:
        t0, c0 = time.perf_counter(), time.thread_time()
        self._mujoco.mj_step(model, data, nstep=nstep)
        self.stamps.append((time.perf_counter() - t0, time.thread_time() - c0))


class _LoopProbe:
    """Wraps the plant inside the closed loop: records each command and when each
    ``step`` starts and ends (wall and thread CPU)."""

    def __init__(self, plant: Any) -> None:
        self._plant = plant
        self.dt = plant.dt
        self.params = plant.params
        self.commands: list[Any] = []
        self.stamps: list[tuple[float, float, float, float]] = []

    def reset(self, **kw: Any) -> Any:
        return self._plant.reset(**kw)

    def step(self, command: Any) -> Any:
        t0, c0 = time.perf_counter(), time.thread_time()
        out = self._plant.step(command)
        t1, c1 = time.perf_counter(), time.thread_time()
        self.stamps.append((t0, c0, t1, c1))
        self.commands.append(command)
        return out


def _state(mujoco: Any, model: Any, data: Any) -> np.ndarray:
    """MuJoCo's whole integration state (time, qpos, qvel, act, warm start, ctrl, ...)."""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    out = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, out, spec)
    return out


def _stats(x_s: np.ndarray) -> dict[str, float]:
    us = np.asarray(x_s, dtype=float) * 1e6
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
            "mean_us": float(np.mean(us))}


def _min_spread(rows: list[tuple[float, float]]) -> dict[str, float]:
    """Minimum over repeats [us] and spread (max - min) / min of (wall, CPU) samples [s]."""
    w, c = np.array(rows).T
    return {"wall_us": float(w.min() * 1e6), "cpu_us": float(c.min() * 1e6),
            "wall_spread": float(np.ptp(w) / w.min()), "cpu_spread": float(np.ptp(c) / c.min())}


def _kinematic(params: Any, repeats: int) -> dict[str, Any]:
    """``KinematicPlant.step`` against ``tracker.compute`` in one closed loop (DMPC,
    ``figure-eight``, the plant's default ideal sensors), per period, repeated."""
    from triswerve.control.factory import make_tracker
    from triswerve.reference import load_trajectory
    from triswerve.sim.factory import make_plant
    from triswerve.sim.runner import run_closed_loop

    traj = load_trajectory(TRAJECTORY_KINEMATIC, params)
    plant: list[tuple[float, float]] = []
    tracker: list[tuple[float, float]] = []
    for _ in range(repeats):
        probe = _LoopProbe(make_plant(params, "kinematic"))
        log = run_closed_loop(probe, make_tracker(params, None, "dmpc"), traj, seed=0)
        st = np.array(probe.stamps)
        assert log.call_cpu_us is not None  # the runner records it
        plant.append((float(np.mean(st[:, 2] - st[:, 0])), float(np.mean(st[:, 3] - st[:, 1]))))
        tracker.append((float(np.mean(log.call_us)) * 1e-6, float(np.mean(log.call_cpu_us)) * 1e-6))
    p, t = _min_spread(plant), _min_spread(tracker)
    return {"trajectory": TRAJECTORY_KINEMATIC, "repeats": repeats, "plant_step": p,
            "tracker": t, "plant_per_tracker_cpu": p["cpu_us"] / t["cpu_us"]}


def _timed(fn: Callable[[], None], periods: int) -> tuple[float, float]:
    """Mean wall and CPU time per control period of ``fn`` [s]."""
    t0, c0 = time.perf_counter(), time.thread_time()
    fn()
    return (time.perf_counter() - t0) / periods, (time.thread_time() - c0) / periods


class _Run:
    """One trajectory and seed: the closed loop and its two replays, repeated."""

    def __init__(self, params: Any, name: str, seed: int) -> None:
        from triswerve.reference import load_trajectory
        from triswerve.sim.factory import make_plant
        from triswerve.sim.mujoco_model import import_mujoco
        from triswerve.sim.mujoco_plant import MujocoPlant
        from triswerve.sim.runner import initial_pose

        self.params, self.name, self.seed = params, name, seed
        self.mujoco = import_mujoco()
        self.traj = load_trajectory(name, params)
        self.start = initial_pose(self.traj)
        plant = make_plant(params, "mujoco")
        assert isinstance(plant, MujocoPlant)
        self.plant = plant
        self.samples: dict[str, list[tuple[float, float]]] = {p: [] for p in PARTS}
        self.first: dict[str, Any] = {}
        self.final: np.ndarray | None = None
        self.diff = 0.0

    def closed_loop(self) -> None:
        from triswerve.control.factory import make_tracker
        from triswerve.sim.runner import run_closed_loop

        probe = _LoopProbe(self.plant)
        tracker = make_tracker(self.params, None, "dmpc")
        mj = _TimedMujoco(self.mujoco)
        self.plant._mj = mj  # type: ignore[assignment]
        try:
            t0 = time.perf_counter()
            log = run_closed_loop(probe, tracker, self.traj, seed=self.seed)
            wall = time.perf_counter() - t0
        finally:
            self.plant._mj = self.mujoco
        st = np.array(probe.stamps)
        # The plant's first mj_step call settles the reset; one per step follows.
        phys_w, phys_c = np.array(mj.stamps[-len(st):]).T[:, :-1]
        steps = len(st)
        # Period k runs step k, the runner, then compute k + 1 (the runner times it).
        span_w, span_c = np.diff(st[:, 0]), np.diff(st[:, 1])
        plant_w, plant_c = (st[:, 2] - st[:, 0])[:-1], (st[:, 3] - st[:, 1])[:-1]
        track_w = log.call_us[1:steps] * 1e-6
        assert log.call_cpu_us is not None  # the runner records it
        track_c = log.call_cpu_us[1:steps] * 1e-6
        run_w, run_c = span_w - plant_w - track_w, span_c - plant_c - track_c
        for part, w, c in (("loop_physics", phys_w, phys_c),
                           ("loop_wrapper", plant_w - phys_w, plant_c - phys_c),
                           ("loop_plant", plant_w, plant_c), ("loop_runner", run_w, run_c),
                           ("loop_no_tracker", plant_w + run_w, plant_c + run_c),
                           ("tracker", track_w, track_c), ("loop_total", span_w, span_c)):
            self.samples[part].append((float(np.mean(w)), float(np.mean(c))))
        final = _state(self.mujoco, self.plant.model, self.plant.data)
        if not self.first:
            self.commands = probe.commands
            self.final = final
            self.first = {
                "steps": steps, "sim_time_s": steps * self.traj.dt, "wall_s": wall,
                "realtime_factor": steps * self.traj.dt / wall,
                "per_step": {"loop_total": _stats(span_w), "loop_plant": _stats(plant_w),
                             "loop_physics": _stats(phys_w),
                             "loop_runner": _stats(run_w), "tracker": _stats(track_w)},
            }
            self._record_bare_inputs()
        else:
            self._compare(final)

    def _record_bare_inputs(self) -> None:
        """The start state and the ctrl vector of every period, from a plant replay."""
        plant, d = self.plant, self.plant.data
        plant.reset(seed=self.seed, initial_state=self.start)
        self.start_state = _state(self.mujoco, plant.model, d)
        ctrls = []
        for c in self.commands:
            plant.step(c)
            ctrls.append(d.ctrl.copy())
        self.ctrls = ctrls
        self._compare(_state(self.mujoco, plant.model, d))
        self.bare_data = self.mujoco.MjData(plant.model)

    def _compare(self, final: np.ndarray) -> None:
        assert self.final is not None
        self.diff = max(self.diff, float(np.max(np.abs(final - self.final))))

    def plant_replay(self) -> None:
        plant, commands = self.plant, self.commands
        plant.reset(seed=self.seed, initial_state=self.start)

        def replay() -> None:
            for c in commands:
                plant.step(c)

        self.samples["plant_replay"].append(_timed(replay, len(commands)))
        self._compare(_state(self.mujoco, plant.model, plant.data))

    def bare(self) -> None:
        mj, m, d = self.mujoco, self.plant.model, self.bare_data
        mj.mj_setState(m, d, self.start_state, mj.mjtState.mjSTATE_INTEGRATION)
        ctrl, step, nstep, ctrls = d.ctrl, mj.mj_step, self.plant.n_substeps, self.ctrls

        def replay() -> None:
            for u in ctrls:
                ctrl[:] = u
                step(m, d, nstep=nstep)

        self.samples["bare"].append(_timed(replay, len(ctrls)))
        self._compare(_state(mj, m, d))

    def result(self) -> dict[str, Any]:
        per_period = {part: _min_spread(rows) for part, rows in self.samples.items()}
        bare = per_period["bare"]
        ratios = {f"{p}_per_bare": {"wall": per_period[p]["wall_us"] / bare["wall_us"],
                                    "cpu": per_period[p]["cpu_us"] / bare["cpu_us"]}
                  for p in PARTS if p != "bare"}
        return {"trajectory": self.name, "seed": self.seed, **self.first,
                "physics_steps_per_period": self.plant.n_substeps,
                "repeats": len(self.samples["bare"]), "per_period": per_period,
                "ratios": ratios, "replay_max_abs_diff": self.diff,
                "replay_identical": self.diff == 0.0}


def run_benchmark(*, quick: bool = False, progress: ProgressFn = no_progress) -> JsonObject:
    """Time the DMPC + MuJoCo closed loop against bare MuJoCo; see the module docstring.

    Parameters
    ----------
    quick : bool
        One run of ``figure-eight``, 2 repeats, instead of ``straight``, ``figure-eight``
        and ``complex`` with seeds 0-2, 3 repeats.
    progress : ProgressFn
        Called after each repeat of each run.
    """
    from triswerve.robot.params import RobotParams
    from triswerve.sim.mujoco_model import import_mujoco

    mujoco = import_mujoco()
    params = RobotParams.paper()
    names = ["figure-eight"] if quick else ["straight", "figure-eight", "complex"]
    seeds = [0] if quick else [0, 1, 2]
    repeats = 2 if quick else 3
    runs = []
    total = len(names) * len(seeds) * repeats
    done = 0
    for name in names:
        for seed in seeds:
            run = _Run(params, name, seed)
            for _ in range(repeats):
                run.closed_loop()
                run.plant_replay()
                run.bare()
                done += 1
                progress(done, total, f"{name} seed {seed}")
            runs.append(run.result())
    kinematic = _kinematic(params, repeats)
    sim = sum(r["sim_time_s"] for r in runs)
    wall = sum(r["wall_s"] for r in runs)

    def worst(ratio: str) -> float:
        return max(r["ratios"][ratio]["cpu"] for r in runs)

    targets = {
        "loop_no_tracker_per_bare": {"target": TARGET_RATIO,
                                     "worst_cpu": worst("loop_no_tracker_per_bare")},
        "plant_replay_per_bare": {"target": TARGET_RATIO,
                                  "worst_cpu": worst("plant_replay_per_bare")},
        "kinematic_plant_per_tracker": {"target": 1.0,
                                        "worst_cpu": kinematic["plant_per_tracker_cpu"]},
    }
    for t in targets.values():
        t["met"] = t["worst_cpu"] <= t["target"]
    return {
        "benchmark": "mujoco",
        "quick": quick,
        "robot": params.name,
        "controller": "dmpc (default config, body model)",
        "plant": "mujoco (2 ms physics step, 100 Hz control, default noisy sensors)",
        "compared": ("per control period (5 physics steps), mean over the run, min over "
                     "interleaved repeats, thread CPU time: the closed loop without the "
                     "tracker (plant.step + runner; loop_no_tracker) and the plant alone "
                     "replaying the run's commands (plant_replay) against bare "
                     "mj_step(nstep=5) replaying the run's ctrl from its start state (bare); "
                     "the tracker is reported beside them, not as the plant's cost"),
        "mujoco_version": mujoco.__version__,
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(),
                    "processor": platform.processor() or platform.machine()},
        "target_realtime_factor": TARGET_REALTIME,
        "realtime_factor": sim / wall,
        "targets": targets,
        "valid": all(r["replay_identical"] for r in runs),
        "runs": runs,
        "kinematic": kinematic,
    }


def format_table(result: JsonObject) -> str:
    """A fixed-width table of :func:`run_benchmark`'s result."""
    doc: Any = result  # the JSON run_benchmark built, read by the keys it wrote
    heads = ("bare", "plant rep", "loop phys", "wrapper", "loop plant", "runner", "loop-trk",
             "tracker", "loop")
    lines = [
        f"DMPC on the MuJoCo plant ({doc['robot']} robot), mujoco "
        f"{doc['mujoco_version']}; per control period (5 physics steps), CPU [us], "
        "min over repeats (spread %)",
        f"{'trajectory':14s}{'seed':>5s}{'steps':>7s}{'RTF':>8s}"
        + "".join(f"{h:>13s}" for h in heads) + f"{'loop-trk/bare':>15s}",
    ]
    for r in doc["runs"]:
        pp = r["per_period"]
        cells = "".join(f"{pp[k]['cpu_us']:7.1f} ({100 * pp[k]['cpu_spread']:2.0f}%)"
                        for k in PARTS)
        ratio = r["ratios"]["loop_no_tracker_per_bare"]
        ident = "" if r["replay_identical"] else "  REPLAY DIFFERS"
        lines.append(f"{r['trajectory']:14s}{r['seed']:5d}{r['steps']:7d}"
                     f"{r['realtime_factor']:7.1f}x{cells}{ratio['cpu']:9.2f} "
                     f"(wall {ratio['wall']:.2f}){ident}")
    lines.append("bare = mj_step(nstep=5) on the run's ctrl from its start state; plant rep = "
                 "plant.step replaying the run's commands; loop phys / wrapper = mj_step / the "
                 "rest of plant.step in the closed loop; loop-trk = loop plant + runner")
    t = doc["targets"]
    for key, what in (("loop_no_tracker_per_bare", "closed loop without the tracker / bare"),
                      ("plant_replay_per_bare", "plant wrapper + physics (replay) / bare")):
        lines.append(f"worst {what}: {t[key]['worst_cpu']:.2f} "
                     f"({'meets' if t[key]['met'] else 'misses'} the {t[key]['target']:.1f}x "
                     "target)")
    k = doc["kinematic"]
    lines.append(f"kinematic plant step {k['plant_step']['cpu_us']:.1f} us vs tracker "
                 f"{k['tracker']['cpu_us']:.1f} us per period (CPU, DMPC, {k['trajectory']}): "
                 f"{k['plant_per_tracker_cpu']:.2f} of the tracker "
                 f"({'meets' if t['kinematic_plant_per_tracker']['met'] else 'misses'} < 1)")
    rtf = doc["realtime_factor"]
    verdict = "meets" if rtf >= doc["target_realtime_factor"] else "misses"
    lines.append(f"overall real-time factor {rtf:.1f}x ({verdict} the "
                 f"{doc['target_realtime_factor']:.0f}x target; tracker included)")
    if not doc["valid"]:
        lines.append("the replays did not end in the closed loop's state: the comparison "
                     "is not valid")
    return "\n".join(lines)
