"""Loop forms of numpy code of the control step, for numba (see :mod:`.jit`).

Each function computes exactly what the numpy code it names computes, element by
element; they run as plain Python too (slowly), which is how the tests compare them with
the numpy code where numba is missing.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar

import numpy as np

from triswerve.types import FloatArray

_F = TypeVar("_F", bound=Callable[..., object])


def _inlinable(fn: _F) -> _F:
    """Mark a kernel callable from another compiled kernel (numba's register_jitable);
    without numba, the plain function."""
    try:
        from numba.extending import register_jitable
    except ImportError:
        return fn
    return register_jitable(fn)


@_inlinable
def body_rows(a: FloatArray, base: FloatArray, prev: FloatArray, angles: FloatArray,
              turns: FloatArray, he: float, wheel_prev: FloatArray, px: FloatArray,
              py: FloatArray, normals: FloatArray, caps: FloatArray, sin_j: FloatArray,
              reach_j: FloatArray) -> tuple[FloatArray, FloatArray]:
    """:meth:`~triswerve.control.constraints.BodyLimitRows.build`'s rows (its docstring
    says what each block limits, in the same order): fill the variable blocks of ``a`` in
    place and return (lo, hi).

    Parameters
    ----------
    a : array (rows, 3 Nc)
        The row matrix; its polygon and yaw blocks (constant) are already filled, the
        wheel and body-acceleration blocks are written here.  Entries of step j on the
        increments l > j are never written (they stay zero).
    base, prev : arrays (>= nr, 3)
        u(j) with ΔU = 0 and u(j-1) of the operating point.
    angles : array (N,)
        Last command's steering angles [rad].
    turns : array (>= nr,)
        The controls' frame turn into each step [rad].
    he : float
        Heading error the controls' frame is turned by [rad].
    wheel_prev : array (3,)
        The last command as the wheels saw it.
    px, py : arrays (N,)
        Module positions.
    normals : array (npoly, 2)
        Polygon face normals.
    caps : array (6,)
        body speed face cap, yaw rate, wheel speed, wheel speed at step 0, wheel
        acceleration a_w T, body acceleration cap.
    sin_j, reach_j : arrays (nr,)
        sin((j + 1) s_r T) and (j + 1) a_w T.
    """
    nr = sin_j.shape[0]
    n = angles.shape[0]
    npoly = normals.shape[0]
    o_yaw = nr * npoly
    o_speed = o_yaw + nr
    o_steer = o_speed + nr * n
    o_acc = o_steer + nr * n
    o_bacc = o_acc + nr * n
    total = o_bacc + nr * npoly
    lo = np.empty(total)
    hi = np.empty(total)
    vcap, yaw, vw, vw0, awt, bcap = caps[0], caps[1], caps[2], caps[3], caps[4], caps[5]
    hc, hs = math.cos(he), math.sin(he)
    av = np.empty((n, 3))
    bv = np.empty((n, 3))
    for i in range(n):
        c, s = math.cos(angles[i]), math.sin(angles[i])
        cr, sr = c * hc - s * hs, c * hs + s * hc
        av[i, 0], av[i, 1], av[i, 2] = cr, sr, s * px[i] - c * py[i]
        bv[i, 0], bv[i, 1], bv[i, 2] = -sr, cr, c * px[i] + s * py[i]
    for j in range(nr):
        b0, b1, b2 = base[j, 0], base[j, 1], base[j, 2]
        if j == 0:
            w0, w1, w2 = wheel_prev[0], wheel_prev[1], wheel_prev[2]
            q0, q1 = prev[0, 0], prev[0, 1]
        else:
            w0, w1, w2 = prev[j, 0], prev[j, 1], prev[j, 2]
            q0, q1 = base[j - 1, 0], base[j - 1, 1]
        # wheel_d: the change from the command before (step 0: as the wheels saw it).
        if j == 0:
            d0, d1, d2 = b0 - wheel_prev[0], b1 - wheel_prev[1], b2 - wheel_prev[2]
        else:
            d0, d1, d2 = b0 - base[j - 1, 0], b1 - base[j - 1, 1], b2 - base[j - 1, 2]
        rc, rs = math.cos(turns[j]), math.sin(turns[j])
        t0 = b0 - (rc * q0 + rs * q1)
        t1 = b1 - (rc * q1 - rs * q0)
        for r in range(npoly):
            n0, n1 = normals[r, 0], normals[r, 1]
            row = j * npoly + r
            off = n0 * b0 + n1 * b1
            lo[row], hi[row] = -vcap - off, vcap - off
            row = o_bacc + j * npoly + r
            off = n0 * t0 + n1 * t1
            lo[row], hi[row] = -bcap - off, bcap - off
            e0 = (1.0 - rc) * n0 + rs * n1
            e1 = (1.0 - rc) * n1 - rs * n0
            for l_ in range(j):
                a[row, 3 * l_] = e0
                a[row, 3 * l_ + 1] = e1
                a[row, 3 * l_ + 2] = 0.0
            a[row, 3 * j] = n0
            a[row, 3 * j + 1] = n1
            a[row, 3 * j + 2] = 0.0
        lo[o_yaw + j], hi[o_yaw + j] = -yaw - b2, yaw - b2
        cap_v = vw0 if j == 0 else vw
        for i in range(n):
            a0, a1, a2 = av[i, 0], av[i, 1], av[i, 2]
            c0, c1, c2 = bv[i, 0], bv[i, 1], bv[i, 2]
            rs_, rt, ra = o_speed + j * n + i, o_steer + j * n + i, o_acc + j * n + i
            off = a0 * b0 + a1 * b1 + a2 * b2
            lo[rs_], hi[rs_] = -cap_v - off, cap_v - off
            off = c0 * b0 + c1 * b1 + c2 * b2
            cap = (abs(a0 * w0 + a1 * w1 + a2 * w2) + reach_j[j]) * sin_j[j]
            lo[rt], hi[rt] = -cap - off, cap - off
            off = a0 * d0 + a1 * d1 + a2 * d2
            lo[ra], hi[ra] = -awt - off, awt - off
            for l_ in range(j + 1):
                a[rs_, 3 * l_], a[rs_, 3 * l_ + 1], a[rs_, 3 * l_ + 2] = a0, a1, a2
                a[rt, 3 * l_], a[rt, 3 * l_ + 1], a[rt, 3 * l_ + 2] = c0, c1, c2
            a[ra, 3 * j], a[ra, 3 * j + 1], a[ra, 3 * j + 2] = a0, a1, a2
    return lo, hi


def module_controls(twists: FloatArray, angles0: FloatArray, px: FloatArray,
                    py: FloatArray, rest_speed: float) -> FloatArray:
    """:meth:`~triswerve.control.models.ModuleModel.controls_for_twists`: module
    controls (L, 2N) realising body twists (L, 3), continuing from the steering angles
    ``angles0`` (N,) (nearer of delta and delta + pi, a wheel at rest holding its angle,
    the angle sequence unwrapped modulo pi as ``unwrap_pi`` does)."""
    steps, n = twists.shape[0], angles0.shape[0]
    half = 0.5 * math.pi
    out = np.empty((steps, 2 * n))
    for i in range(n):
        held = angles0[i]  # the angle sequence's last value (a wheel at rest keeps it)
        corr = 0.0  # the unwrap's running correction
        for k in range(steps):
            vx, vy, om = twists[k, 0], twists[k, 1], twists[k, 2]
            wx, wy = vx - om * py[i], vy + om * px[i]
            speed = math.hypot(wx, wy)
            raw = math.atan2(wy, wx)
            val = raw if speed > rest_speed else held
            dd = val - held
            if abs(dd) >= half:
                ddmod = (dd + half) % math.pi - half
                if ddmod == -half and dd > 0:
                    ddmod = half
                corr += ddmod - dd
            cont = val + corr
            out[k, i] = speed if math.cos(cont - raw) >= 0.0 else -speed
            out[k, n + i] = cont
            held = val
    return out


@_inlinable
def body_increment_shift(prev: FloatArray, turns: FloatArray) -> FloatArray:
    """:meth:`~triswerve.control.models.BodyModel.increment_shift`:
    (I - Rot_j) u(j-1) for the previous controls ``prev`` (Nc, 3) and frame turns (Nc,)."""
    out = np.zeros_like(prev)
    for j in range(prev.shape[0]):
        c, s = math.cos(turns[j]), math.sin(turns[j])
        x, y = prev[j, 0], prev[j, 1]
        out[j, 0] = x - (c * x + s * y)
        out[j, 1] = y - (c * y - s * x)
    return out


def body_bounds(a: FloatArray, box_lo: FloatArray, box_hi: FloatArray, urw: FloatArray,
                ur_prev: FloatArray, ue_prev: FloatArray, u_prev: FloatArray,
                ubar: FloatArray, turns: FloatArray, he: float, angles: FloatArray,
                wheel_prev: FloatArray, px: FloatArray, py: FloatArray,
                normals: FloatArray, caps: FloatArray, sin_j: FloatArray,
                reach_j: FloatArray) -> tuple[FloatArray, FloatArray]:
    """One period's bounds of the body model's QP in DAQP's layout (the ΔU box, then the
    limit rows of :func:`body_rows`, written into ``a``): what ``LtvMpc._bounds``
    computes for the body model with total increments and no heading-recovery rows.

    The box of step j is the increment box moved by what the reference and the frame's
    turn add to the plain change of u: u_r(j) - u_r(j-1) + (I - Rot_j) u(j-1)."""
    nc = box_lo.shape[0] // 3
    base = np.empty((nc, 3))
    prev = np.empty((nc, 3))  # u(j-1) with ΔU = 0 (step 0: the last applied control)
    op_prev = np.empty((nc, 3))  # u(j-1) of the operating point
    for j in range(nc):
        for q in range(3):
            base[j, q] = urw[j, q] + ue_prev[q]
    for q in range(3):
        prev[0, q] = u_prev[q]
        op_prev[0, q] = u_prev[q]
    for j in range(1, nc):
        for q in range(3):
            prev[j, q] = base[j - 1, q]
            op_prev[j, q] = ubar[j - 1, q]
    extra = body_increment_shift(prev, turns)
    lo_rows, hi_rows = body_rows(a, base, op_prev, angles, turns, he, wheel_prev, px, py,
                                 normals, caps, sin_j, reach_j)
    nb = 3 * nc
    lower = np.empty(nb + lo_rows.shape[0])
    upper = np.empty(nb + hi_rows.shape[0])
    for j in range(nc):
        for q in range(3):
            before = ur_prev[q] if j == 0 else urw[j - 1, q]
            shift = (urw[j, q] - before) + extra[j, q]
            lower[3 * j + q] = box_lo[3 * j + q] - shift
            upper[3 * j + q] = box_hi[3 * j + q] - shift
    lower[nb:] = lo_rows
    upper[nb:] = hi_rows
    return lower, upper
