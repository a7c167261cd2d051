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

with prefix sums SB of B~, Sb2 of b2 and SC of c_{l+1} ⊗ b2_l: three cumulative sums and a
few broadcasts per step, no loop over the Np·Nc blocks.  The free response is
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


class HorizonShape:
    """Everything that depends only on (Np, Nc) and m, built once and cached."""

    def __init__(self, np_: int, nc: int, m: int) -> None:
        if not 1 <= nc <= np_:
            raise ValueError(f"need 1 <= Nc <= Np, got Np={np_}, Nc={nc}")
        self.np, self.nc, self.m = np_, nc, m
        jj = np.arange(np_)[:, None]  # row block jj predicts step j = jj + 1
        ii = np.arange(nc)[None, :]
        self.mask = (jj + 1 > ii).astype(float)[:, :, None, None]
        self.steps = np.arange(np_)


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
    """
    np_, nc, m = shape.np, shape.nc, shape.m
    c = np.cumsum(a_theta, axis=0)  # c[jj] = c_{jj+1}
    sb = np.cumsum(b, axis=0)  # sb[jj] = SB_{jj+1}
    sc = np.cumsum(c[:, :, None] * b[:, 2:3, :], axis=0)  # SC_{jj+1}
    # Prefix sums at i = 0..Nc-1 (SB_0 = 0): shift by one.
    sb_i = np.empty((nc, 3, m))
    sb_i[0] = 0.0
    sb_i[1:] = sb[: nc - 1]
    sc_i = np.empty((nc, 2, m))
    sc_i[0] = 0.0
    sc_i[1:] = sc[: nc - 1]
    t4 = sb[:, None] - sb_i[None]  # (Np, Nc, 3, m)
    t4[:, :, :2] += c[:, None, :, None] * t4[:, :, 2:3, :] - (sc[:, None] - sc_i[None])
    t4 *= shape.mask
    theta = t4.transpose(0, 2, 1, 3).reshape(3 * np_, m * nc)
    free = np.empty((np_, 3))
    free[:] = xe0
    free[:, :2] += c * xe0[2]
    free += t4[:, 0] @ ue_prev
    return Prediction(theta=theta, free=free.reshape(-1))
