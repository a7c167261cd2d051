"""The QP cost of every reference sample, built in batches ahead of the control periods.

With the error model linearised along the reference (the default ``linearisation =
"reference"``), the condensed prediction Θ_k of the window starting at sample k depends
only on k and on its (Np, Nc), which the horizon policy fixes per sample at reset: nothing
the robot measures enters it.  The measurements enter the cost linearly, through the free
response Ψξ = F_k X_e(0) + Θ_k[:, :m] u_e(-1) (:mod:`triswerve.control.condensing`), so

    H_k = Θ_kᵀ 2Q Θ_k + H_const,k
    g   = G_x,k X_e(0) + G_u,k u_e(-1),   G_x,k = Θ_kᵀ 2Q F_k,
                                          G_u,k = (Θ_kᵀ 2Q Θ_k)[:, :m] + (S and
                                                  compatibility terms)

and a control period only looks up H_k and does two small products, instead of
condensing and multiplying out the horizon (a dozen numpy calls whose fixed cost, not
their arithmetic, dominated the step).  The samples are built vectorised, all samples of
one (Np, Nc) at once, a block at a time (at most :data:`BLOCK_BYTES`).  Blocks 0 and 1
are built at reset; while the run is in block b, each period builds one *task* of block
b + 1 — the samples of one horizon, at most :attr:`PrebuiltCosts.chunk` of them, sized so
that a task takes about :data:`BLOCK_BUDGET_US` (measured on a quiet machine: 4 µs a sample at
Np = 10, Nc = 5 and 43 µs at Np = Nc = 20, plus ~50-80 µs a task) — and a block spans
enough periods for all its tasks.  So no period builds more than one task (the trackers
issue measured 72-181 ms periods when a 32 MB block was built mid-run, and whole DMPC
blocks of 62 samples and 11 horizons took 1.2 ms) and at most two blocks are held,
whatever the reference's length.

The identity with the online build (:func:`~triswerve.control.condensing.predict_window`
and the cost assembly of :class:`~triswerve.control.mpc.LtvMpc`) is checked in the tests.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from triswerve.control.models import LinearisedReference
from triswerve.control.qp_shape import QpShape
from triswerve.types import FloatArray

BLOCK_BYTES = 8 * 2**20
"""Most memory one block of prebuilt costs may take [bytes]."""
BLOCK_BUDGET_US = 100.0
"""Target time to build one task [µs] (estimated from the QP size, see
:func:`sample_cost_us`).  The estimate is a quiet machine's: under load a task took 2-3
times as long (stress, 1000 cases on a loaded 2-core machine: at 250 µs the periods that
built a task took 0.6-1.3 ms of CPU, the only body-model steps over 1 ms)."""


def sample_cost_us(np_: int, nu: int) -> float:
    """Estimated time to prebuild one sample's cost [µs]: the Θᵀ2QΘ product (3 Np rows,
    nu columns) at ~5 Gflop/s plus ~2 µs of per-sample overhead (measured on 2 cores:
    4 µs at Np = 10, nu = 15; 43 µs at Np = 20, nu = 60)."""
    return 2.0 + 2e-4 * 3 * np_ * nu * nu


@dataclass
class _Block:
    """The costs of samples start .. start + len(h) - 1, and what is left to build."""

    start: int
    h: list[FloatArray | None]
    gx: list[FloatArray | None]
    gu: list[FloatArray | None]
    tasks: list[tuple[tuple[int, int], list[int]]]
    """(horizon, samples) still to build, at most ``chunk`` samples each."""


class PrebuiltCosts:
    """H_k, G_x,k and G_u,k of every sample of one run (see the module docstring).

    Parameters
    ----------
    ref : LinearisedReference
        The linearised reference (padded so that every window fits).
    horizons : sequence of (Np, Nc)
        The horizon of each real sample k = 0..K-1.
    shape : callable
        ``shape(np_, nc)``: the cached QP constants of that horizon.
    compat_weight : float
        Weight of the module model's compatibility term (0 for the body model).
    couple_heading : bool
        Whether the present heading error turns the predicted x, y (True for twists in
        the body frame; False for twists in the reference's frame, whose world velocity
        only turns with the heading error's change).
    """

    def __init__(self, ref: LinearisedReference, horizons: Sequence[tuple[int, int]],
                 shape: Callable[[int, int], QpShape], compat_weight: float = 0.0, *,
                 couple_heading: bool = True) -> None:
        self._ref = ref
        self._horizons = list(horizons)
        self._shape = shape
        self._wc = float(compat_weight)
        self._couple = couple_heading
        m = ref.controls.shape[1]
        nu_max = max((nc * m for _, nc in self._horizons), default=m)
        np_max = max((np_ for np_, _ in self._horizons), default=1)
        per_sample = 8 * nu_max * (nu_max + 3 + m)
        self.chunk = max(1, int(BLOCK_BUDGET_US // sample_cost_us(np_max, nu_max)))
        """Most samples one period builds ahead (one task)."""
        # A block spans enough periods to build the next one task by task: its samples
        # in chunks, each horizon of a DMPC block a task of its own.
        n_hz = len(set(self._horizons)) if self._horizons else 1
        by_tasks = self.chunk * 4 + 4 * n_hz
        self.block = max(1, min(len(self._horizons), BLOCK_BYTES // per_sample,
                                max(by_tasks, 2 * self.chunk)))
        """Samples per block."""
        self._cur = -1
        self._cur_block: _Block | None = None
        self._next: _Block | None = None
        self.blocks_built = 0
        """How many blocks were completed so far (for diagnostics and tests)."""
        self.last_task_samples = 0
        """Samples the last lookup built ahead (0 when it built nothing)."""
        first = self._plan(0)
        if first is not None:
            self._cur, self._cur_block = 0, self._finish(first)
            self._next = self._plan(self.block)
            if self._next is not None:
                self._finish(self._next)

    def at(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(H_k, G_x,k, G_u,k)`` of sample k, shapes (nu, nu), (nu, 3), (nu, m).

        The arrays belong to the cache: read them, do not write to them.  A lookup also
        builds one task (at most :attr:`chunk` samples) of the next block.
        """
        start = k - k % self.block
        self.last_task_samples = 0
        if start != self._cur:
            nxt = self._next
            if nxt is None or nxt.start != start:  # a jump: build that block now
                nxt = self._plan(start)
            if nxt is None:
                raise IndexError(f"sample {k} is past the run's {len(self._horizons)}")
            self._cur, self._cur_block = start, self._finish(nxt)  # normally done already
            self._next = self._plan(start + self.block)
        elif self._next is not None and self._next.tasks:
            self.last_task_samples = self._run_task(self._next)
            if not self._next.tasks:
                self.blocks_built += 1
        blk = self._cur_block
        i = k - start
        if blk is None or (h := blk.h[i]) is None or (gx := blk.gx[i]) is None \
                or (gu := blk.gu[i]) is None:
            raise IndexError(f"sample {k}: no cost was built for it")
        return h, gx, gu

    def _plan(self, start: int) -> _Block | None:
        """The tasks of the block starting at ``start`` (None past the end)."""
        stop = min(start + self.block, len(self._horizons))
        if start >= stop:
            return None
        groups: dict[tuple[int, int], list[int]] = {}
        for k in range(start, stop):
            groups.setdefault(self._horizons[k], []).append(k)
        tasks = [(hz, ks[i : i + self.chunk]) for hz, ks in groups.items()
                 for i in range(0, len(ks), self.chunk)]
        count = stop - start
        return _Block(start, [None] * count, [None] * count, [None] * count, tasks)

    def _run_task(self, blk: _Block) -> int:
        (np_, nc), ks = blk.tasks.pop(0)
        hs, gxs, gus = self._group(np.array(ks), self._shape(np_, nc))
        for j, k in enumerate(ks):
            blk.h[k - blk.start], blk.gx[k - blk.start], blk.gu[k - blk.start] = \
                hs[j], gxs[j], gus[j]
        return len(ks)

    def _finish(self, blk: _Block) -> _Block:
        if blk.tasks:
            while blk.tasks:
                self._run_task(blk)
            self.blocks_built += 1
        return blk

    def _group(self, ks: np.ndarray, sh: QpShape
               ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The costs of the samples ``ks`` (all of horizon ``sh``), stacked on axis 0."""
        ref = self._ref
        np_, nc, m, nu = sh.np, sh.nc, sh.m, sh.nu
        count = ks.shape[0]
        steps = ks[:, None] + np.arange(np_)  # sample of each horizon step, (G, Np)
        e = ref.e[steps].reshape(count, np_, 3 * m)
        c_next = ref.c[steps + 1]  # (G, Np, 2)
        # Θ exactly as predict_window builds it: windowed sums of E, then the c ⊗ theta
        # row correction of the x, y rows.
        s = (sh.cond.window @ e).reshape(count, np_, nc, 3, m)
        theta = np.ascontiguousarray(s.transpose(0, 1, 3, 2, 4))  # (G, Np, 3, Nc, m)
        theta[:, :, :2] += c_next[:, :, :, None, None] * theta[:, :, 2:3]
        theta = theta.reshape(count, 3 * np_, nu)
        # F_k: the free response's dependence on X_e(0) = (ex, ey, etheta): identity plus
        # the local prefix sums c[k + j + 1] - c[k] on the x, y rows' theta column.
        f = np.zeros((count, np_, 3, 3))
        f[:, :, 0, 0] = f[:, :, 1, 1] = f[:, :, 2, 2] = 1.0
        if self._couple:
            f[:, :, :2, 2] = c_next - ref.c[ks][:, None, :]
        q_theta = sh.q2 * theta  # 2Q Θ, (G, 3 Np, nu)
        theta_t = theta.transpose(0, 2, 1)
        tqt = theta_t @ q_theta  # Θᵀ 2Q Θ
        h = tqt + sh.h_const
        gx = theta_t @ (sh.q2 * f.reshape(count, 3 * np_, 3))
        gu = tqt[:, :, :m].copy()
        if sh.has_s:
            gu += sh.s_gmat
        if self._wc > 0.0 and ref.compat is not None:
            # The compatibility term of LtvMpc._cost, for all samples at once.
            w = ref.compat[steps]  # (G, Np, m, m)
            wc = w[:, :nc].copy()
            wc[:, nc - 1] = w[:, nc - 1:].sum(axis=1)  # Δu = 0 after Nc: the tail shares u_e
            sw = np.cumsum(wc[:, ::-1], axis=1)[:, ::-1]
            h += (2.0 * self._wc) * sw[:, sh.max_idx].transpose(0, 1, 3, 2, 4).reshape(
                count, nu, nu)
            gu += (2.0 * self._wc) * sw.reshape(count, nu, m)
        return h, gx, gu
