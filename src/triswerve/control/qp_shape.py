"""Constants of the MPC's QP that depend only on the horizon (Np, Nc), the model's size,
the weights and the control period: built once per horizon and shared by the tracker
(:class:`~triswerve.control.mpc.LtvMpc`) and its prebuilt costs
(:class:`~triswerve.control.prebuilt.PrebuiltCosts`)."""

from __future__ import annotations

import math

import numpy as np

from triswerve.control.condensing import HorizonShape
from triswerve.types import FloatArray


class QpShape:
    """Constants of the QP that depend only on (Np, Nc), the model, the config and T."""

    def __init__(self, np_: int, nc: int, m: int, q: FloatArray, r: FloatArray,
                 s: FloatArray, bound: FloatArray, rho: float) -> None:
        self.cond = HorizonShape(np_, nc, m)
        self.np, self.nc, self.m = np_, nc, m
        self.nu = nu = m * nc
        self.nz = nu + 1
        self.q2 = np.tile(2.0 * np.asarray(q, dtype=float), np_)[:, None]
        self.rd2 = 2.0 * np.tile(r, nc)
        # The QP's last variable is σ = sqrt(rho)·ε: cost σ² instead of rho·ε², so H has
        # no 1e6 entry (PIQP then agrees with exact solvers to 1e-8 on ε as well).
        self.slack_scale = 1.0 / math.sqrt(rho)  # ε = slack_scale·σ; cost σ² + σ
        self.rho2 = 2.0
        self.max_idx = np.maximum.outer(np.arange(nc), np.arange(nc))
        # Σ_{j<Np} u_e(j)ᵀ S u_e(j) with u_e(j) = u_e(-1) + Σ_{i<=min(j, Nc-1)} Δu(i): Δu(a)
        # and Δu(b) share the Np - max(a, b) steps from max(a, b) on.
        share = (np_ - self.max_idx).astype(float)
        # Constant Hessian part: 2R on the diagonal plus the S term.
        self.h_const = np.diag(self.rd2) + 2.0 * np.kron(share, np.diag(s))
        # Its gradient: g_a += 2 (Np - a) S u_e(-1), as one (nu, m) matrix.
        self.s_gmat = 2.0 * np.kron((np_ - np.arange(nc, dtype=float))[:, None], np.diag(s))
        self.has_s = bool(np.any(s > 0))
        # The ΔU box (before the total-increment shift).
        self.box_hi = np.tile(bound, nc)
        self.box_lo = -self.box_hi
        self.affine = HorizonShape(np_, 1, 1)
        """Condenses the affine term of a model linearised at its operating point (a
        known input of one component)."""
