"""The robot's limits as linear rows of the MPC's QP (SPEC §4; the trackers issue).

Each control model states its limits per predicted step j = 0..Nc-1 as rows on the total
control u(j) (*level* rows, ``lo <= C_j u(j) <= hi``) or on its change
u(j) - u(j-1) (*increment* rows).  :func:`assemble` turns them into rows on the QP's
increments ΔU, with u(j) = base(j) + Σ_{l<=j} Δu(l) and base(j) = u_r(k+j) + u_e(k-1).

Norm limits become polygons: the body speed |(vx, vy)| <= v_max is the regular 16-gon
inscribed in the circle (its vertices on the circle, directions 0 and 90 degrees among
them), so every point it admits is within the limit and it cuts at most
1 - cos(pi/16) = 1.9 % off the circle.  Module limits of the body model are linearised
about the wheel's direction one step earlier (the last command's steering angle for j = 0,
the shifted previous plan after that), with the sign of each wheel's direction carried
along the horizon so that the delta / delta + pi choice stays consistent:

- wheel speed      |d·w_i(u)| <= v_wheel cos(srT)   (with the steering row below this
                                                    bounds |w_i| by v_wheel exactly)
- steering rate    |n·w_i(u)| <= (|v_i,prev| + a_w T) sin(srT)
- wheel accel      |d·(w_i(u(j)) - w_i(u(j-1)))| <= a_w T

with w_i(u) = (vx - ω y_i, vy + ω x_i) the module velocity, d the wheel's unit direction,
n its normal, s_r the steering-rate limit and a_w the wheel-acceleration limit.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from triswerve.control import jit
from triswerve.robot.params import Limits
from triswerve.types import FloatArray

POLYGON_SIDES = 16
"""Sides of the polygon that stands for a norm limit (inscribed: never above the limit)."""


@dataclass(frozen=True)
class StepRows:
    """Rows ``lo <= coef_j · v_j <= hi`` for every predicted step j of the control horizon,
    with v_j = u(j) (``increment=False``) or u(j) - u(j-1) (``increment=True``)."""

    name: str
    """What the rows limit (``body_speed``, ``yaw_rate``, ``wheel_speed``, ...)."""
    coef: FloatArray
    """Row coefficients, shape (Nc, r, m)."""
    lo: FloatArray
    """Lower bounds, shape (Nc, r)."""
    hi: FloatArray
    """Upper bounds, shape (Nc, r)."""
    increment: bool = False
    """Rows on the change of the control rather than on its level."""
    prev_coef: FloatArray | None = None
    """Rows ``lo <= coef_j · u(j) - prev_coef_j · u(j-1) <= hi`` instead, (Nc, r, m): a
    change measured in a moving frame (``increment=True`` is ``prev_coef = coef``)."""
    prev0: FloatArray | None = None
    """u(-1) of these rows, (m,), when it is not the QP's last applied control (the
    wheels' last command seen in another frame)."""


ROW_STEPS = 5
"""Predicted steps that get the limit rows; past them only the increment box holds.  The
command sent is step 0's, and the rows' count grows with Nc: at Np = Nc = 20 the rows of
every step (520) made DAQP's solve alone take over a millisecond."""


def row_steps(nc: int) -> int:
    """How many of the Nc predicted steps get limit rows (:data:`ROW_STEPS` at most)."""
    return min(nc, ROW_STEPS)


@functools.lru_cache(maxsize=8)
def polygon_normals(sides: int = POLYGON_SIDES) -> tuple[FloatArray, float]:
    """Unit normals of half the faces of the regular ``sides``-gon inscribed in the unit
    circle with a vertex at angle 0 (each row is two-sided, so half suffice), and the
    faces' distance from the centre, cos(pi / sides)."""
    if sides < 4 or sides % 2:
        raise ValueError(f"sides: expected an even number >= 4, got {sides}")
    ang = (np.arange(sides // 2) + 0.5) * (2.0 * math.pi / sides)
    normals = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    normals.setflags(write=False)  # cached: shared by every caller
    return normals, math.cos(math.pi / sides)


@functools.lru_cache(maxsize=64)
def _masks(nr: int, nc: int) -> tuple[FloatArray, FloatArray]:
    """(tril, strictly lower tril) of shape (nr, 1, nc, 1): u(j) holds Δu(l) for l <= j,
    u(j-1) those for l < j."""
    return np.tri(nr, nc)[:, None, :, None], np.tri(nr, nc, k=-1)[:, None, :, None]


def assemble(rows: list[StepRows], base: FloatArray, u_prev: FloatArray, nc: int
             ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Rows on ΔU (stacked Δu(0), ..., Δu(Nc-1)) of every ``StepRows``.

    Parameters
    ----------
    rows : list of StepRows
        The limits, each of Nc steps.
    base : array (Nc, m)
        u(j) with ΔU = 0: u_r(k+j) + u_e(k-1).
    u_prev : array (m,)
        The control applied last period, u(-1).
    nc : int
        Control horizon.

    Returns
    -------
    A : array (R, Nc m), lo, hi : arrays (R,)
    """
    m = base.shape[1]
    nu = nc * m
    if not rows:
        return np.zeros((0, nu)), np.zeros(0), np.zeros(0)
    blocks, los, his = [], [], []
    prevs: dict[int, FloatArray] = {}  # u(j-1) with ΔU = 0, per row count
    for r in rows:
        c = r.coef
        nr, k = c.shape[0], c.shape[1]  # rows for steps 0..nr-1 of the Nc (nr <= Nc)
        tril, stril = _masks(nr, nc)
        bj = base[:nr, :, None]
        pc = c if r.increment else r.prev_coef
        a = c[:, :, None, :] * tril
        off = (c @ bj)[:, :, 0]
        if pc is not None:
            a = a - pc[:, :, None, :] * stril
            if r.prev0 is None:
                p_ = prevs.get(nr)
                if p_ is None:
                    p_ = prevs[nr] = np.concatenate((u_prev[None], base[: nr - 1]))[:, :, None]
            else:
                p_ = np.concatenate((r.prev0[None], base[: nr - 1]))[:, :, None]
            off = off - (pc @ p_)[:, :, 0]
        blocks.append(a.reshape(nr * k, nu))
        los.append((r.lo - off).reshape(-1))
        his.append((r.hi - off).reshape(-1))
    return np.concatenate(blocks), np.concatenate(los), np.concatenate(his)


@functools.lru_cache(maxsize=64)
def _block_major(nr: int, sizes: tuple[int, ...]) -> FloatArray:
    """Indices that reorder rows stacked step-major (step j's rows of every block, then
    step j + 1's) into :func:`assemble`'s block-major order (each block's steps in turn)."""
    total = sum(sizes)
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    return np.concatenate([(np.arange(nr)[:, None] * total + k0 + np.arange(k)[None, :])
                           .reshape(-1) for k0, k in zip(starts, sizes, strict=True)])


def assemble_stacked(rows: list[StepRows], base: FloatArray, u_prev: FloatArray, nc: int
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`assemble` for rows that all cover the same steps and measure changes from
    the QP's last applied control (``prev0`` None): the blocks stacked into one array
    first, so that a period costs a few broadcast products instead of a few per block
    (the module model's five to six blocks took a tenth of its step).  The result is
    :func:`assemble`'s, rows in the same order (a test checks it)."""
    if not rows or any(r.prev0 is not None or r.coef.shape[0] != rows[0].coef.shape[0]
                       for r in rows):
        return assemble(rows, base, u_prev, nc)
    nr, m = rows[0].coef.shape[0], base.shape[1]
    sizes = tuple(r.coef.shape[1] for r in rows)
    coef = np.concatenate([r.coef for r in rows], axis=1)  # (nr, K, m)
    prev_coef = np.concatenate([r.coef if r.increment else
                                (np.zeros_like(r.coef) if r.prev_coef is None else r.prev_coef)
                                for r in rows], axis=1)
    tril, stril = _masks(nr, nc)
    a = coef[:, :, None, :] * tril - prev_coef[:, :, None, :] * stril
    p_ = np.concatenate((u_prev[None], base[: nr - 1]))[:, :, None]
    off = (coef @ base[:nr, :, None])[:, :, 0] - (prev_coef @ p_)[:, :, 0]
    lo = np.concatenate([r.lo for r in rows], axis=1) - off
    hi = np.concatenate([r.hi for r in rows], axis=1) - off
    perm = _block_major(nr, sizes)
    return (a.reshape(nr * sum(sizes), nc * m)[perm], lo.reshape(-1)[perm],
            hi.reshape(-1)[perm])


def module_rows_matrix(positions: FloatArray) -> FloatArray:
    """W (N, 2, 3): module velocity w_i = W_i @ (vx, vy, omega), w_i = (vx - ω y_i, vy + ω x_i)."""
    n = positions.shape[0]
    w = np.zeros((n, 2, 3))
    w[:, 0, 0] = w[:, 1, 1] = 1.0
    w[:, 0, 2] = -positions[:, 1]
    w[:, 1, 2] = positions[:, 0]
    return w


class BodyLimitRows:
    """The body model's limit rows for one control horizon Nc, assembled fast.

    The same rows as :func:`body_step_rows` through :func:`assemble` (a test checks it),
    written into one preallocated matrix: the polygon and yaw-rate blocks are constant,
    the wheel blocks are a few broadcast products per period.  Every wheel's rows are
    linearised about its steering direction in the last command, over the whole horizon
    (the δ / δ + π choice is the last command's, so it cannot flip inside the horizon);
    at step j the steering row's slab widens to what j + 1 periods of steering can
    reach, ``(|v_i(j-1)| + (j+1) a_w T) sin((j+1) s_r T)``, and the wheel-speed row is
    tightened by cos(s_r T) at step 0 only (where the command is sent).  The body's
    acceleration is a 16-gon on the world-frame change of the translation,
    ``v(j) - Rot(-omega(j-1) T) v(j-1)``, with omega(j-1) of the operating point.
    """

    def __init__(self, positions: FloatArray, limits: Limits, nc: int, dt: float) -> None:
        lim = limits
        self.nc = nc
        self.nr = nr = row_steps(nc)
        self.wmat = module_rows_matrix(np.asarray(positions, dtype=float))
        n = self.n = self.wmat.shape[0]
        normals, face = polygon_normals()
        p = np.zeros((normals.shape[0], 3))
        p[:, :2] = normals
        self.p = p
        npoly = p.shape[0]
        tril = np.tri(nr, nc)
        self._tril = tril[:, None, :, None]
        self._eye = np.eye(nr, nc)[:, None, :, None]
        self.n_rows = nr * (2 * npoly + 1 + 3 * n)
        self._constant_rows(tril)
        self._dt = dt
        self._npoly = npoly
        srt = lim.max_steer_rate * dt
        self.awt = awt = lim.max_wheel_accel * dt
        self.vcap, self.yaw = lim.max_body_speed * face, lim.max_yaw_rate
        steps = np.arange(1, nr + 1, dtype=float)
        self._sin = np.sin(steps * srt)[:, None]
        self._reach = (steps * awt)[:, None]
        pos = np.asarray(positions, dtype=float)
        self._px, self._py = pos[:, 0].copy(), pos[:, 1].copy()
        self._work_arrays(lim, face, srt)
        self._body_accel_slabs()
        # The compiled loops of the same rows (numba, where installed; control.jit).
        self._kernel = jit.body_rows()
        self._caps = np.array([self.vcap, self.yaw, lim.max_wheel_speed,
                               lim.max_wheel_speed * math.cos(srt), awt,
                               lim.max_body_accel * dt * face])
        self._sin1, self._reach1 = self._sin[:, 0].copy(), self._reach[:, 0].copy()
        self._p2c = np.ascontiguousarray(p[:, :2])

    def _constant_rows(self, tril: FloatArray) -> None:
        """The matrix with its constant blocks (velocity polygon, yaw rate) filled, and
        the row slices of the blocks filled per period."""
        nr, n, p = self.nr, self.n, self.p
        npoly = p.shape[0]
        a = np.zeros((self.n_rows, 3 * self.nc))
        a[: nr * npoly] = np.kron(tril, p)
        yaw = np.zeros((1, 3))
        yaw[0, 2] = 1.0
        a[nr * npoly : nr * (npoly + 1)] = np.kron(tril, yaw)
        self._a = a
        o = nr * (npoly + 1)
        self._speed = slice(o, o + nr * n)
        self._steer = slice(o + nr * n, o + 2 * nr * n)
        self._accel = slice(o + 2 * nr * n, o + 3 * nr * n)
        self._baccel = slice(o + 3 * nr * n, o + 3 * nr * n + nr * npoly)

    def _work_arrays(self, lim: Limits, face: float, srt: float) -> None:
        """The step-major work arrays, their caps and the permutation into the matrix's
        row layout."""
        nr, n, npoly, dt = self.nr, self.n, self._npoly, self._dt
        vw = lim.max_wheel_speed
        # Step-major work arrays: column blocks polygon (npoly), yaw (1), wheel speed (N),
        # steering (N), wheel acceleration (N), body acceleration (npoly); _perm reorders
        # them into the row layout of the matrix (block-major, step-major inside a
        # block, as assemble() does).
        ncol = 2 * npoly + 1 + 3 * n
        self._cmat = np.zeros((3, npoly + 1 + 2 * n))
        self._cmat[:, :npoly] = self.p.T
        self._cmat[2, npoly] = 1.0
        self._ca = slice(npoly + 1, npoly + 1 + n)
        self._cb = slice(npoly + 1 + n, npoly + 1 + 2 * n)
        self._off = np.zeros((nr, ncol))
        cap = np.zeros((nr, ncol))
        cap[:, :npoly] = self.vcap
        cap[:, npoly] = self.yaw
        cap[:, self._ca] = vw
        cap[0, self._ca] = vw * math.cos(srt)
        cap[:, npoly + 1 + 2 * n : npoly + 1 + 3 * n] = self.awt
        cap[:, npoly + 1 + 3 * n :] = lim.max_body_accel * dt * face
        self._cap = cap
        self._cacc = slice(npoly + 1 + 2 * n, npoly + 1 + 3 * n)
        self._cbody = slice(npoly + 1 + 3 * n, ncol)
        blocks = [(0, npoly), (npoly, 1), (npoly + 1, n), (npoly + 1 + n, n),
                  (npoly + 1 + 2 * n, n), (npoly + 1 + 3 * n, npoly)]
        self._perm = np.concatenate([(np.arange(nr)[:, None] * ncol + c0
                                      + np.arange(w)[None, :]).reshape(-1)
                                     for c0, w in blocks])

    def _body_accel_slabs(self) -> None:
        """The constant slabs of the body-acceleration block.

        The block is stril ⊗ (P - P Rot_j) + eye ⊗ P, and P - P Rot_j = (1 - cos t_j) P +
        sin t_j P⊥ on the (vx, vy) columns: per step j the block is [1, 1 - cos t_j,
        sin t_j] times three constant slabs (one batched product).
        """
        nr, nc, p, npoly = self.nr, self.nc, self.p, self._npoly
        p2 = p[:, :2]
        perp = np.zeros((npoly, 3))
        perp[:, 0], perp[:, 1] = p2[:, 1], -p2[:, 0]
        stril = np.tri(nr, nc, k=-1)[:, None, :, None]
        slabs = np.zeros((nr, 3, npoly, nc, 3))
        slabs[np.arange(nr), 0, :, np.arange(nr), :] = p
        slabs[:, 1] = stril * p[None, :, None, :]
        slabs[:, 2] = stril * perp[None, :, None, :]
        self._slabs = slabs.reshape(nr, 3, npoly * nc * 3)
        self._coef = np.ones((nr, 1, 3))
        self._p2t = np.ascontiguousarray(p2.T)  # (2, npoly)
        self._bprev = np.zeros((nr, 3))
        self._rot = np.zeros((nr, 2))

    def build(self, base: FloatArray, prev: FloatArray, angles: FloatArray,
              turns: FloatArray, heading_error: float, wheel_prev: FloatArray
              ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Rows on ΔU and their bounds (the arguments of ``BodyModel.rows``).

        Parameters
        ----------
        base : array (Nc, 3)
            u(j) with ΔU = 0.
        prev : array (Nc, 3)
            u(j-1) of the operating point (``prev[0]`` the last applied control).
        angles : array (N,)
            Steering angles of the last command [rad].
        turns : array (Nc,)
            How far the controls' frame turns into each step [rad].
        heading_error : float
            The controls' frame is the body frame turned by this angle [rad].
        wheel_prev : array (3,)
            The last command as the wheels saw it, in the controls' frame.

        Notes
        -----
        Written for a 100 Hz loop: the compiled loops of :mod:`.kernels` where numba
        is installed (a few microseconds), else :meth:`build_numpy`, a dozen numpy calls
        (45 µs on a loaded 2-core machine, most of it numpy's per-call cost).
        """
        if self._kernel is not None:
            lo, hi = self._kernel(self._a, base, prev, angles, turns, float(heading_error),
                                  wheel_prev, self._px, self._py, self._p2c, self._caps,
                                  self._sin1, self._reach1)
            return self._a, lo, hi
        return self.build_numpy(base, prev, angles, turns, heading_error, wheel_prev)

    def build_numpy(self, base: FloatArray, prev: FloatArray, angles: FloatArray,
                    turns: FloatArray, heading_error: float, wheel_prev: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`build` in numpy (the path without numba, and the kernel's reference)."""
        nc, nr, n = self.nc, self.nr, self.n
        base, prev, turns = base[:nr], prev[:nr], turns[:nr]
        c, s = np.cos(angles), np.sin(angles)
        cm = self._cmat  # columns: polygon normals, yaw, d_i·w_i, n_i·w_i (as rows on u)
        # d_i·w_i(body) = c vx_b + s vy_b + (s x_i - c y_i) omega, and the body xy is the
        # controls' xy turned by -heading_error.
        he_c, he_s = math.cos(heading_error), math.sin(heading_error)
        cr, sr = c * he_c - s * he_s, c * he_s + s * he_c
        cm[0, self._ca], cm[1, self._ca] = cr, sr
        cm[2, self._ca] = s * self._px - c * self._py
        cm[0, self._cb], cm[1, self._cb] = -sr, cr
        cm[2, self._cb] = c * self._px + s * self._py
        av = cm[:, self._ca].T  # (N, 3): d_i·w_i(u) = av_i·u
        bv = cm[:, self._cb].T
        a = self._a
        np.multiply(self._tril, av[None, :, None, :],
                    out=a[self._speed].reshape(nr, n, nc, 3))
        np.multiply(self._tril, bv[None, :, None, :],
                    out=a[self._steer].reshape(nr, n, nc, 3))
        np.multiply(self._eye, av[None, :, None, :],
                    out=a[self._accel].reshape(nr, n, nc, 3))
        # Body acceleration: P v(j) - P Rot_j v(j-1), i.e. P on Δu(j), P (I - Rot_j) on
        # the earlier increments.
        rc, rs = np.cos(turns), np.sin(turns)
        coef = self._coef
        np.subtract(1.0, rc, out=coef[:, 0, 1])
        coef[:, 0, 2] = rs
        np.matmul(coef, self._slabs, out=a[self._baccel].reshape(nr, 1, -1))
        off = self._off
        np.matmul(base, cm, out=off[:, : cm.shape[1]])
        bprev = self._bprev  # u(j-1) with ΔU = 0 (step 0: the last applied control)
        bprev[0] = prev[0]
        bprev[1:] = base[:-1]
        wheel_d = base - bprev
        wheel_d[0] = base[0] - wheel_prev
        np.matmul(wheel_d, av.T, out=off[:, self._cacc])
        # P v(j) - P Rot_j v(j-1) of the offsets: P (v(j) - Rot_j v(j-1)).
        rot = self._rot
        rot[:, 0] = rc * bprev[:, 0] + rs * bprev[:, 1]
        rot[:, 1] = rc * bprev[:, 1] - rs * bprev[:, 0]
        np.matmul(base[:, :2] - rot, self._p2t, out=off[:, self._cbody])
        cap = self._cap
        wprev = prev.copy()
        wprev[0] = wheel_prev
        np.matmul(wprev, av.T, out=cap[:, self._cb])
        np.abs(cap[:, self._cb], out=cap[:, self._cb])
        cap[:, self._cb] += self._reach
        cap[:, self._cb] *= self._sin
        flat_off, flat_cap = off.reshape(-1)[self._perm], cap.reshape(-1)[self._perm]
        return a, -flat_cap - flat_off, flat_cap - flat_off
