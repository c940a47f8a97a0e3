"""Model-based third-order sliding-mode observer (HOSM-model): the oracle's equations.

The higher-order sliding-mode observer for systems with unknown inputs of L. Fridman,
Y. Shtessel, C. Edwards and X.-G. Yan, "Higher-order sliding-mode observer for state estimation
and input reconstruction in nonlinear systems", Int. J. Robust Nonlinear Control 18, 2008
(section 3): the known model f drives the velocity estimate and a Levant order-2 injection on
sigma = z0 - y reconstructs the unknown-input acceleration. Per coordinate, with
k0 = lam0, k1 = lam1 lam0^(1/2), k2 = lam2 (the non-recursive coefficients of the recursive
values 3, 1.5, 1.1; :func:`~modelgen.observers.oracle.common.hosm_coefficients`):

    z0' = z1 - k0 L^(1/3) |sigma|^(2/3) sign(sigma)
    z1' = f(y, z1) + z2 - k1 L^(2/3) |sigma|^(1/3) sign(sigma)
    z2' = -k2 L sign(sigma)

z0 -> q, z1 -> q', z2 -> G zeta = M^-1 (C u + D u'). L bounds the derivative of the unknown-input
acceleration |d/dt (G zeta)| (plus model mismatch), about 1e4 m/s^3 on a wheel on an ISO class C
road at 20 m/s (DESIGN.md section 6). Output: w_hat = z2, zeta = (M z2)[wheel rows].

The implicit scheme adds the linear terms of :mod:`modelgen.observers.oracle.hosm` (a triple
pole at -omega), which make its map contractive on noisy data; the explicit scheme ignores omega.

State blocks: z0, z1, z2 (n_q each). Parameters: L_<q> (m/s^3 or rad/s^3), lam0, lam1, lam2,
omega (rad/s).
The scaffold (:mod:`modelgen.observers.oracle.step`) adds the tyre state. Powers as in
:mod:`modelgen.observers.oracle.hosm`.
"""

from __future__ import annotations

import numpy as np

from modelgen.observers.methods import Step
from modelgen.observers.oracle.common import (
    Array,
    ModelMatrices,
    cbrt,
    differentiator_linear_terms,
    drift,
    hosm_coefficients,
    hosm_projection,
    sign,
    zeta_from_w,
)


def explicit(s: dict[str, Array], gains: dict, y: Array, dt: float,
             mats: ModelMatrices) -> Step:
    """Forward Euler (Fridman et al. 2008, section 3), everything from x_k and y_k.

        sigma  = z0 - y_k,  c = |sigma|^(1/3),  g = sign(sigma),  f = f(y_k, z1)
        r      = -k2 * L * g
        z0_k+1 = z0 + dt * (z1 - k0 * L^(1/3) * c^2 * g)
        z1_k+1 = z1 + dt * (f + z2 - k1 * L^(2/3) * c * g)
        z2_k+1 = z2 + dt * r

    Outputs of sample k: q_hat = z0_k, qd_hat = z1_k, residual = -sigma, w_hat = z2_k,
    zeta = (M z2_k)[rows], injection = r (m/s^3 or rad/s^3).
    """
    L = gains["L"]
    k0, k1, k2 = hosm_coefficients(gains)
    L13 = cbrt(L)
    sigma = s["z0"] - y
    c = cbrt(np.abs(sigma))
    g = sign(sigma)
    f = drift(mats, y, s["z1"])
    r = -k2 * L * g
    new = {
        "z0": s["z0"] + dt * (s["z1"] - k0 * L13 * (c * c) * g),
        "z1": s["z1"] + dt * (f + s["z2"] - k1 * (L13 * L13) * c * g),
        "z2": s["z2"] + dt * r,
    }
    out = {"zeta": zeta_from_w(mats, s["z2"]), "q_hat": s["z0"], "qd_hat": s["z1"],
           "residual": -sigma, "w_hat": s["z2"], "injection": r}
    return Step(new, out, zeta_from_w(mats, new["z2"]))


def implicit(s: dict[str, Array], gains: dict, y: Array, dt: float,
             mats: ModelMatrices) -> Step:
    """Backward Euler with linear terms, f explicit, from x_{k-1} and y_k.

    The injections, and the linear terms -l_i sigma (l1 = 3 omega^2, l2 = omega^3, l0 through
    a = (1 + omega dt)^3: :func:`~modelgen.observers.oracle.common.differentiator_linear_terms`),
    are taken at sigma_k = z0_k - y_k (s in Sign(sigma_k)), the drift at the old rate,
    f = f(y_k, z1_{k-1}):

        w = z0 + dt * z1 + dt * dt * (z2 + f) - y_k
        a sigma + (dt k0 L^(1/3) |sigma|^(2/3) + dt^2 k1 L^(2/3) |sigma|^(1/3) + dt^3 k2 L) s = w
                          (solved by :func:`~modelgen.observers.oracle.common.hosm_projection`)
        r    = -k2 * L * s - l2 * sigma
        z2_k = z2 + dt * r
        z1_k = z1 + dt * (f + z2_k - k1 * L^(2/3) * |sigma|^(1/3) * s - l1 * sigma)
        z0_k = y_k + sigma

    Outputs of sample k, from x_k: q_hat = z0_k, qd_hat = z1_k, residual = -sigma,
    w_hat = z2_k, zeta = (M z2_k)[rows], injection = r.
    """
    L = gains["L"]
    k0, k1, k2 = hosm_coefficients(gains)
    a, l1, l2 = differentiator_linear_terms(gains["omega"], dt)
    L13 = cbrt(L)
    f = drift(mats, y, s["z1"])
    w = s["z0"] + dt * s["z1"] + dt * dt * (s["z2"] + f) - y
    sigma, sel = hosm_projection(w, dt, L, k0, k1, k2, a)
    r = -k2 * L * sel - l2 * sigma
    new = {"z2": s["z2"] + dt * r}
    new["z1"] = s["z1"] + dt * (f + new["z2"] - k1 * (L13 * L13) * cbrt(np.abs(sigma)) * sel
                                - l1 * sigma)
    new["z0"] = y + sigma
    zeta = zeta_from_w(mats, new["z2"])
    out = {"zeta": zeta, "q_hat": new["z0"], "qd_hat": new["z1"], "residual": -sigma,
           "w_hat": new["z2"], "injection": r}
    return Step(new, out, zeta)
