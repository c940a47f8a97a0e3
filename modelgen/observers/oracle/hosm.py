"""Third-order sliding-mode observer (HOSM differentiator): the oracle's equations.

Each measured coordinate is differentiated twice by A. Levant's robust exact differentiator of
order 2 ("Higher-order sliding modes, differentiation and output-feedback control", Int. J.
Control 76(9/10), 2003, eq. 6 with n = 2), as used by H. Imine et al., Int. J. Vehicle Design 47,
2008, for the tractor's roll plane; the model then gives the unknown input. Recursive form, per
coordinate, with L the bound on |q'''|:

    v0  = -lam0 L^(1/3) |z0 - y|^(2/3) sign(z0 - y) + z1,      z0' = v0
    v1  = -lam1 L^(1/2) |z1 - v0|^(1/2) sign(z1 - v0) + z2,    z1' = v1
    z2' = -lam2 L sign(z2 - v1)

z0, z1, z2 converge in finite time to q, q', q''. The unknown input follows from the model with
no filtering:

    g = M z2 + B z1 + K z0,   zeta = g[wheel rows],   w_hat = M^-1 g  (~ G zeta).

lam0, lam1, lam2 = 3, 1.5, 1.1 are Levant's values for n = 2; they are parameters so that they
can change without recompiling.

The implicit scheme adds linear terms -l_i sigma with a triple pole at -omega
(:func:`~modelgen.observers.oracle.common.differentiator_linear_terms`), a differentiator
"homogeneous in the bi-limit" (Angulo, Moreno, Fridman, Automatica 49, 2013): the linear terms
vanish on the sliding set sigma = 0, so the differentiator stays exact there (its fixed point
on a signal with a zero third derivative is unchanged), and outside it they correct z2, which
the sign term alone never does (its Jacobian has an eigenvalue of exactly 1 there): without
them the backward-Euler map is chaotic on noisy data (largest Lyapunov exponent +0.05 per
sample on lcpc-plates), with them it contracts (docs/accuracy.md). The explicit scheme is
Levant's differentiator alone (forward Euler of the linear terms at omega dt = 3 would be
unstable) and ignores omega.

State blocks: z0, z1, z2 (n_q each). Parameters: L_<q> (m/s^3 or rad/s^3), lam0, lam1, lam2,
omega (rad/s).
The scaffold (:mod:`modelgen.observers.oracle.step`) adds the tyre state.

Powers are computed as: |d|^(1/2) = sqrt(|d|), |d|^(1/3) = cbrt(|d|), |d|^(2/3) =
cbrt(|d|) * cbrt(|d|), L^(1/3) = cbrt(L), L^(2/3) = cbrt(L) * cbrt(L), L^(1/2) = sqrt(L).
cbrt is :func:`~modelgen.observers.oracle.common.cbrt`, libm's pow(x, 1/3) as in the generated C
(numpy's own cbrt differs in the last bit, which the differentiator amplifies over a trajectory).
"""

from __future__ import annotations

import numpy as np

from modelgen.observers.methods import Step
from modelgen.observers.oracle.common import (
    Array,
    ModelMatrices,
    cbrt,
    differentiator_linear_terms,
    hosm_coefficients,
    hosm_projection,
    sign,
)


def readout(mats: ModelMatrices, z0: Array, z1: Array, z2: Array) -> tuple[Array, Array]:
    """(zeta, w_hat) from the differentiator: g = M @ z2 + B @ z1 + K @ z0 (summed in this
    order), zeta = g[rows] (n_u, N), w_hat = M^-1 @ g (n_q)."""
    g = mats.M @ z2 + mats.B @ z1 + mats.K @ z0
    return g[mats.rows], mats.Minv @ g


def explicit(s: dict[str, Array], g: dict, y: Array, dt: float, mats: ModelMatrices) -> Step:
    """Forward Euler of the recursive differentiator (Levant 2003, eq. 6, n = 2).

    From x_k and y_k, per coordinate:

        d0 = z0 - y_k
        v0 = -lam0 * L^(1/3) * |d0|^(2/3) * sign(d0) + z1
        d1 = z1 - v0
        v1 = -lam1 * L^(1/2) * |d1|^(1/2) * sign(d1) + z2
        d2 = z2 - v1
        r  = -lam2 * L * sign(d2)
        z0_k+1 = z0 + dt * v0,  z1_k+1 = z1 + dt * v1,  z2_k+1 = z2 + dt * r

    Outputs of sample k: q_hat = z0_k, qd_hat = z1_k, residual = y_k - z0_k, zeta and w_hat from
    :func:`readout` at z_k, injection = r (m/s^3 or rad/s^3).
    """
    L = g["L"]
    L13 = cbrt(L)
    d0 = s["z0"] - y
    c0 = cbrt(np.abs(d0))
    v0 = -g["lam0"] * L13 * (c0 * c0) * sign(d0) + s["z1"]
    d1 = s["z1"] - v0
    v1 = -g["lam1"] * np.sqrt(L) * np.sqrt(np.abs(d1)) * sign(d1) + s["z2"]
    r = -g["lam2"] * L * sign(s["z2"] - v1)
    new = {"z0": s["z0"] + dt * v0, "z1": s["z1"] + dt * v1, "z2": s["z2"] + dt * r}
    zeta, w_hat = readout(mats, s["z0"], s["z1"], s["z2"])
    out = {"zeta": zeta, "q_hat": s["z0"], "qd_hat": s["z1"], "residual": -d0,
           "w_hat": w_hat, "injection": r}
    return Step(new, out, readout(mats, new["z0"], new["z1"], new["z2"])[0])


def implicit(s: dict[str, Array], g: dict, y: Array, dt: float, mats: ModelMatrices) -> Step:
    """Backward Euler of the non-recursive differentiator with linear terms, from x_{k-1}, y_k.

    The non-recursive form (Levant 2003, eq. 7) with k0 = lam0, k1 = lam1 lam0^(1/2),
    k2 = lam2 (:func:`~modelgen.observers.oracle.common.hosm_coefficients`), sigma = z0 - y and
    the linear terms of the module doc (l0, l1, l2 = 3 omega, 3 omega^2, omega^3):

        z0' = z1 - k0 L^(1/3) |sigma|^(2/3) sign(sigma) - l0 sigma
        z1' = z2 - k1 L^(2/3) |sigma|^(1/3) sign(sigma) - l1 sigma
        z2' = -k2 L sign(sigma) - l2 sigma

    Backward Euler with every term at sample k (sigma_k = z0_k - y_k, s in Sign(sigma_k)) and
    x = x_{k-1}, a = (1 + omega dt)^3
    (:func:`~modelgen.observers.oracle.common.differentiator_linear_terms`):

        w = z0 + dt * z1 + dt * dt * z2 - y_k
        a sigma + (dt k0 L^(1/3) |sigma|^(2/3) + dt^2 k1 L^(2/3) |sigma|^(1/3) + dt^3 k2 L) s = w
                          (solved by :func:`~modelgen.observers.oracle.common.hosm_projection`)
        r    = -k2 * L * s - l2 * sigma
        z2_k = z2 + dt * r
        z1_k = z1 + dt * (z2_k - k1 * L^(2/3) * |sigma|^(1/3) * s - l1 * sigma)
        z0_k = y_k + sigma

    On a signal with q''' = 0 the fixed point is exact: z0 = q(t_k), z1 = (q_k - q_{k-1}) / dt
    (= q'(t_k - dt/2)), z2 = q''. Outputs of sample k, from x_k: q_hat = z0_k, qd_hat = z1_k,
    residual = -sigma, zeta and w_hat from :func:`readout` at z_k, injection = r.
    """
    L = g["L"]
    k0, k1, k2 = hosm_coefficients(g)
    a, l1, l2 = differentiator_linear_terms(g["omega"], dt)
    L13 = cbrt(L)
    w = s["z0"] + dt * s["z1"] + dt * dt * s["z2"] - y
    sigma, sel = hosm_projection(w, dt, L, k0, k1, k2, a)
    r = -k2 * L * sel - l2 * sigma
    new = {"z2": s["z2"] + dt * r}
    new["z1"] = s["z1"] + dt * (new["z2"] - k1 * (L13 * L13) * cbrt(np.abs(sigma)) * sel
                                - l1 * sigma)
    new["z0"] = y + sigma
    zeta, w_hat = readout(mats, new["z0"], new["z1"], new["z2"])
    out = {"zeta": zeta, "q_hat": new["z0"], "qd_hat": new["z1"], "residual": -sigma,
           "w_hat": w_hat, "injection": r}
    return Step(new, out, zeta)
