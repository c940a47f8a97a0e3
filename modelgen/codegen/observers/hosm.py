"""Third-order observer: Levant's second-order robust exact differentiator (IJVD 2008) in CasADi.

State blocks: z0, z1, z2 (estimates of q, q', q''). Gains: L (per coordinate, bound of |q'''|)
and the coefficients lam0, lam1, lam2, omega. The explicit scheme is the recursive form, the
implicit one the non-recursive form with linear terms (a triple pole at -omega) and a
backward-Euler set-valued sign. Equations and sample convention:
:mod:`modelgen.observers.oracle.hosm`.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from modelgen.codegen.observers.common import (
    ModelTerms,
    cbrt,
    differentiator_linear_terms,
    hosm_coefficients,
    hosm_projection,
)
from modelgen.observers.methods import HOSM_NEWTON_ITERATIONS, Step


def readout(T: ModelTerms, z0: Any, z1: Any, z2: Any) -> tuple[Any, Any]:
    """(zeta, w_hat): g = M z2 + B z1 + K z0, zeta = g[rows], w_hat = M^-1 g."""
    g = T.M @ z2 + T.B @ z1 + T.K @ z0
    return T.wheel_rows(g), T.Minv @ g


def build(T: ModelTerms, scheme: str, s: dict[str, Any], g: dict[str, Any], y: Any,
          dt: Any) -> Step:
    """One step of the observer (see :class:`~modelgen.observers.methods.Step`)."""
    z0, z1, z2, L = s["z0"], s["z1"], s["z2"], g["L"]
    L13 = cbrt(L)
    if scheme == "explicit":
        d0 = z0 - y
        c0 = cbrt(ca.fabs(d0))
        v0 = -g["lam0"] * L13 * (c0 * c0) * ca.sign(d0) + z1
        d1 = z1 - v0
        v1 = -g["lam1"] * ca.sqrt(L) * ca.sqrt(ca.fabs(d1)) * ca.sign(d1) + z2
        r = -g["lam2"] * L * ca.sign(z2 - v1)
        new = {"z0": z0 + dt * v0, "z1": z1 + dt * v1, "z2": z2 + dt * r}
        shown, residual = {"z0": z0, "z1": z1, "z2": z2}, -d0
    else:
        k0, k1, k2 = hosm_coefficients(g)
        a, l1, l2 = differentiator_linear_terms(g["omega"], dt)
        w = z0 + dt * z1 + dt * dt * z2 - y
        sigma, sel = hosm_projection(w, dt, L, k0, k1, k2, a, HOSM_NEWTON_ITERATIONS)
        r = -k2 * L * sel - l2 * sigma
        z2n = z2 + dt * r
        z1n = z1 + dt * (z2n - k1 * (L13 * L13) * cbrt(ca.fabs(sigma)) * sel - l1 * sigma)
        new = {"z0": y + sigma, "z1": z1n, "z2": z2n}
        shown, residual = new, -sigma
    zeta, w_hat = readout(T, shown["z0"], shown["z1"], shown["z2"])
    outputs = {"zeta": zeta, "q_hat": shown["z0"], "qd_hat": shown["z1"], "residual": residual,
               "w_hat": w_hat, "injection": r}
    return Step(new, outputs, readout(T, new["z0"], new["z1"], new["z2"])[0])
