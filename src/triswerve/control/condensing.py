"""Condensed prediction of the Δu-augmented LTV error model (SPEC §4, paper Eq. 21–23).

Augmented system, step j of the horizon (A~_j = I + T A_j, B~_j = T B_j)::

    ξ(j+1) = [[A~_j, B~_j], [0, I]] ξ(j) + [[B~_j], [I]] Δu(j),   ξ = [X_e; u_e(j-1)]
    η(j)   = [I 0] ξ(j) = X_e(j)

Stacked over j = 1..Np with Δu = 0 after Nc:  Y = Ψ ξ(0) + Θ ΔU.

Why this is cheap: A_j only has entries in the first two rows of its theta column and a
zero third row, so A_i A_j = 0 and any product of the A~ is I + T Σ A (exactly).  Then,
with c_j = Σ_{l<j} T a_l (a_l that theta column) and b2_l the theta row of B~_l,

    Θ(j, i) = Σ_{l=i}^{j-1} Φ(j, l+1) B~_l
            = (SB_j - SB_i) + rows_xy[ c_j ⊗ (Sb2_j - Sb2_i) - (SC_j - SC_i) ]   (j > i)

with SB, Sb2, SC the prefix sums of B~, of b2 and of c_{l+1} ⊗ b2_l.  In code the windowed
sums Σ_{l=i}^{j-1} of E_l = B~_l - rows_xy[c_{l+1} ⊗ b2_l] are all taken at once as one
product with a constant 0/1 matrix per (Np, Nc), and c_j ⊗ (theta row) is added after, so a
step costs one cumulative sum, one small matmul and a few broadcasts, no loop over the
Np·Nc blocks.  The free response is
Ψ ξ(0) = X_e(0) + c_j X_e,theta(0) + Θ(j, 0) u_e(-1), since Θ(j, 0) already sums every
B~_l before j.  The identity is checked against a step-by-step roll-out in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from triswerve.types import FloatArray


@dataclass(frozen=True)
class Prediction:
    """Y = free + theta @ ΔU over the horizon."""

    theta: FloatArray
    """Θ, shape (3 Np, m Nc): rows [x, y, theta] of step 1, step 2, ...; columns Δu(0)
    components, Δu(1), ..."""
    free: FloatArray
    """Ψ ξ(0): predicted errors with ΔU = 0, shape (3 Np,)."""
    augmented: FloatArray
    """``[Θ | Ψ ξ]``, shape (3 Np, m Nc + 1); ``theta`` and ``free`` are views of it."""


class HorizonShape:
    """Everything that depends only on (Np, Nc) and m, built once and cached."""

    def __init__(self, np_: int, nc: int, m: int) -> None:
        if not 1 <= nc <= np_:
            raise ValueError(f"need 1 <= Nc <= Np, got Np={np_}, Nc={nc}")
        self.np, self.nc, self.m = np_, nc, m
        self.nu = nc * m
        jj = np.arange(np_)[:, None, None]  # row block jj predicts step j = jj + 1
        ii = np.arange(nc)[None, :, None]
        ll = np.arange(np_)[None, None, :]
        # window[(jj, i), l] = 1 where B~_l contributes to Θ(jj + 1, i): i <= l <= jj.
        self.window = ((ll >= ii) & (ll <= jj)).astype(float).reshape(np_ * nc, np_)


def predict(a_theta: FloatArray, b: FloatArray, xe0: FloatArray, ue_prev: FloatArray,
            shape: HorizonShape) -> Prediction:
    """Condense the horizon window.

    Parameters
    ----------
    a_theta : array (Np, 2)
        T · (x, y rows of A_j's theta column) for j = 0..Np-1.
    b : array (Np, 3, m)
        B~_j = T · B_j.
    xe0 : array (3,)
        Current state error X - X_r (theta wrapped).
    ue_prev : array (m,)
        u_e(k-1) = u(k-1) - u_r(k-1).
    shape : HorizonShape
        Cached (Np, Nc) constants.

    Returns
    -------
    Prediction
        Θ and Ψ ξ as views of one (3 Np, m Nc + 1) array ``[Θ | Ψ ξ]`` (what the cost
        builder multiplies in one product).
    """
    np_, nc, m, nu = shape.np, shape.nc, shape.m, shape.nu
    c = np.cumsum(a_theta, axis=0)  # c[l] = c_{l+1}
    # E_l = B~_l with c_{l+1} ⊗ b2_l taken off its x, y rows: the windowed sums of E then
    # need only "+ c_j ⊗ (theta row)" to become Θ (c_j depends on the output step only).
    e = b.copy()
    e[:, :2] -= c[:, :, None] * b[:, 2:3, :]
    s = (shape.window @ e.reshape(np_, 3 * m)).reshape(np_, nc, 3, m)
    out = np.empty((3 * np_, nu + 1))
    np.copyto(out[:, :nu].reshape(np_, 3, nc, m), s.transpose(0, 2, 1, 3))
    free = out[:, nu].reshape(np_, 3)
    np.matmul(s[:, 0], ue_prev, out=free)
    free += xe0
    # The same correction turns the free column's xe0 + ΣE u_e into Ψ ξ (c_j θe0 added).
    out3 = out.reshape(np_, 3, nu + 1)
    out3[:, :2] += c[:, :, None] * out3[:, 2:3]
    return Prediction(theta=out[:, :nu], free=out[:, nu], augmented=out)


def global_sums(a_theta: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per-trajectory arrays that turn :func:`predict` into slicing plus one product.

    Parameters
    ----------
    a_theta : array (K, 2)
        T · (x, y rows of A's theta column) at every reference sample.
    b : array (K, 3, m)
        B~ at every reference sample.

    Returns
    -------
    c : array (K + 1, 2)
        Global prefix sums, c[p] = Σ_{l<p} a_theta[l].
    e : array (K, 3, m)
        E_l = B~_l - rows_xy[c[l+1] ⊗ b2_l].

    With these, the window starting at k has Θ_xy(j) = Σ_window E + c[k + j] ⊗ Θ_theta(j)
    (the c[k] offsets of the local prefix sums cancel), see :func:`predict_window`.
    """
    c = np.zeros((a_theta.shape[0] + 1, 2))
    np.cumsum(a_theta, axis=0, out=c[1:])
    e = b.copy()
    e[:, :2] -= c[1:, :, None] * b[:, 2:3, :]
    return c, e


def predict_window(e: FloatArray, c_next: FloatArray, c_k: FloatArray, xe0: FloatArray,
                   ue_prev: FloatArray, shape: HorizonShape) -> FloatArray:
    """Same result as :func:`predict` (as the ``augmented`` array) from the global sums.

    Parameters
    ----------
    e : array (Np, 3, m)
        ``global_sums(...)[1][k : k + Np]``.
    c_next : array (Np, 2)
        ``c[k + 1 : k + 1 + Np]``.
    c_k : array (2,)
        ``c[k]``.
    xe0, ue_prev, shape
        As in :func:`predict`.

    Returns
    -------
    array (3 Np, m Nc + 1)
        ``[Θ | Ψ ξ]``.
    """
    np_, nc, m, nu = shape.np, shape.nc, shape.m, shape.nu
    s = (shape.window @ e.reshape(np_, 3 * m)).reshape(np_, nc, 3, m)
    out = np.empty((3 * np_, nu + 1))
    np.copyto(out[:, :nu].reshape(np_, 3, nc, m), s.transpose(0, 2, 1, 3))
    free = out[:, nu].reshape(np_, 3)
    np.matmul(s[:, 0], ue_prev, out=free)
    x0 = xe0.copy()
    x0[:2] -= c_k * xe0[2]  # the local c_j = c[k + j] - c[k]
    free += x0
    out3 = out.reshape(np_, 3, nu + 1)
    out3[:, :2] += c_next[:, :, None] * out3[:, 2:3]
    return out
