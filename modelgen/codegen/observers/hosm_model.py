"""Model-based higher-order sliding-mode observer (Fridman, Shtessel, Edwards, Yan, IJRNC 2008).

State blocks: z0, z1, z2 with z2 -> G zeta, the unknown-input acceleration. Gains: L (per
coordinate, bound of the unknown input's derivative), lam0, lam1, lam2 and omega (the implicit
scheme's linear terms). Equations and sample convention:
:mod:`modelgen.observers.oracle.hosm_model`.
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


def build(T: ModelTerms, scheme: str, s: dict[str, Any], g: dict[str, Any], y: Any,
          dt: Any) -> Step:
    """One step of the observer (see :class:`~modelgen.observers.methods.Step`)."""
    z0, z1, z2, L = s["z0"], s["z1"], s["z2"], g["L"]
    k0, k1, k2 = hosm_coefficients(g)
    L13 = cbrt(L)
    f = T.known_acceleration(y, z1)
    if scheme == "explicit":
        sigma = z0 - y
        c = cbrt(ca.fabs(sigma))
        sg = ca.sign(sigma)
        r = -k2 * L * sg
        new = {"z0": z0 + dt * (z1 - k0 * L13 * (c * c) * sg),
               "z1": z1 + dt * (f + z2 - k1 * (L13 * L13) * c * sg),
               "z2": z2 + dt * r}
        shown = {"z0": z0, "z1": z1, "z2": z2}
    else:
        a, l1, l2 = differentiator_linear_terms(g["omega"], dt)
        w = z0 + dt * z1 + dt * dt * (z2 + f) - y
        sigma, sel = hosm_projection(w, dt, L, k0, k1, k2, a, HOSM_NEWTON_ITERATIONS)
        r = -k2 * L * sel - l2 * sigma
        z2n = z2 + dt * r
        z1n = z1 + dt * (f + z2n - k1 * (L13 * L13) * cbrt(ca.fabs(sigma)) * sel - l1 * sigma)
        new = {"z0": y + sigma, "z1": z1n, "z2": z2n}
        shown = new
    outputs = {"zeta": T.zeta_from_w(shown["z2"]), "q_hat": shown["z0"], "qd_hat": shown["z1"],
               "residual": -sigma, "w_hat": shown["z2"], "injection": r}
    return Step(new, outputs, T.zeta_from_w(new["z2"]))
