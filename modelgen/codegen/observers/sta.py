"""Super-twisting observer (IJVD 2008; Davila, Fridman, Levant, IEEE TAC 50(11), 2005) in CasADi.

State blocks: x1 (q estimate), x2 (q' estimate), w_f (low-passed injection). Gains: lambda,
alpha (per coordinate), tau_eq. The equations and the sample convention are those of
:mod:`modelgen.observers.oracle.sta`.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from modelgen.codegen.observers.common import ModelTerms, lowpass, saturate
from modelgen.observers.methods import Step


def build(T: ModelTerms, scheme: str, s: dict[str, Any], g: dict[str, Any], y: Any,
          dt: Any) -> Step:
    """One step of the observer (see :class:`~modelgen.observers.methods.Step`)."""
    x1, x2, wf = s["x1"], s["x2"], s["w_f"]
    lam, alpha = g["lambda"], g["alpha"]
    if scheme == "explicit":
        f = T.known_acceleration(y, x2)
        e = y - x1
        sg = ca.sign(e)
        v = alpha * sg
        new = {"x1": x1 + dt * (x2 + lam * ca.sqrt(ca.fabs(e)) * sg),
               "x2": x2 + dt * (f + v), "w_f": lowpass(wf, v, g["tau_eq"], dt)}
        shown = {"q_hat": x1, "qd_hat": x2, "w_hat": wf}
    else:
        f = T.known_acceleration(y - (0.5 * dt) * x2, x2)  # the position at mid-step, as the oracle
        w = y - x1 - dt * x2 - dt * dt * f
        h = dt * dt * alpha
        sel = saturate(w / h)
        c = ca.fmax(ca.fabs(w) - h, 0.0)
        b = dt * lam
        r = 2.0 * c / (b + ca.sqrt(b * b + 4.0 * c))
        e = sel * (r * r)
        v = alpha * sel
        new = {"x1": y - e, "x2": x2 + dt * (f + v), "w_f": lowpass(wf, v, g["tau_eq"], dt)}
        shown = {"q_hat": new["x1"], "qd_hat": new["x2"], "w_hat": new["w_f"]}
    return Step(new, {**shown, "zeta": T.zeta_from_w(shown["w_hat"]), "residual": e,
                      "injection": v}, T.zeta_from_w(new["w_f"]))
