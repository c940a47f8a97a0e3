"""First-order step-by-step sliding-mode observer (VSD 2006) in CasADi.

State blocks: x1, x2, s1_f, s2_f (low-passed switching terms, the equivalent values), E1 (the
element-wise latch "e1 has reached 0"). Gains: L1, L2 (per coordinate), tau_eq. Equations and
sample convention: :mod:`modelgen.observers.oracle.smo1`.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from modelgen.codegen.observers.common import ModelTerms, lowpass, saturate
from modelgen.observers.methods import Step


def build(T: ModelTerms, scheme: str, s: dict[str, Any], g: dict[str, Any], y: Any,
          dt: Any) -> Step:
    """One step of the observer (see :class:`~modelgen.observers.methods.Step`)."""
    x1, x2, s1f, s2f, E1 = s["x1"], s["x2"], s["s1_f"], s["s2_f"], s["E1"]
    L1, L2, tau = g["L1"], g["L2"], g["tau_eq"]
    if scheme == "explicit":
        e1 = y - x1
        x2t = x2 + E1 * L1 * s1f
        f = T.known_acceleration(y, x2t)
        g1 = ca.sign(e1)
        g2 = E1 * ca.sign(x2t - x2)
        new = {"x1": x1 + dt * (x2 + L1 * g1), "x2": x2 + dt * (f + L2 * g2),
               "s1_f": lowpass(s1f, g1, tau, dt), "s2_f": lowpass(s2f, g2, tau, dt),
               "E1": ca.fmax(E1, ca.if_else(ca.fabs(e1) <= 2.0 * L1 * dt, 1.0, 0.0))}
        w_hat, injection = L2 * s2f, L2 * g2
        shown = {"q_hat": x1, "qd_hat": x2}
    else:
        w1 = y - x1 - dt * x2
        s1 = saturate(w1 / (dt * L1))
        # sign(w1) max(|w1| - dt L1, 0) (= w1 - dt L1 s1): exactly 0 while sliding, as in the
        # oracle; the difference form leaves a last-bit residue.
        e1 = ca.sign(w1) * ca.fmax(ca.fabs(w1) - dt * L1, 0.0)
        E1n = ca.fmax(E1, ca.if_else(ca.fabs(w1) <= dt * L1, 1.0, 0.0))
        s1fn = lowpass(s1f, s1, tau, dt)
        x2t = x2 + E1n * L1 * s1fn
        vm = 0.5 * (x2 + x2t)
        f = T.known_acceleration(y - (0.5 * dt) * vm, vm)  # at mid-step, as the oracle
        w2 = x2t - x2 - dt * f
        s2 = saturate(w2 / (dt * L2))
        injection = E1n * L2 * s2
        new = {"x1": y - e1, "x2": x2 + dt * (f + injection), "s1_f": s1fn,
               "s2_f": lowpass(s2f, E1n * s2, tau, dt), "E1": E1n}
        w_hat = L2 * new["s2_f"]
        shown = {"q_hat": new["x1"], "qd_hat": new["x2"]}
    outputs = {**shown, "zeta": T.zeta_from_w(w_hat), "residual": e1, "w_hat": w_hat,
               "injection": injection}
    return Step(new, outputs, T.zeta_from_w(L2 * new["s2_f"]))
