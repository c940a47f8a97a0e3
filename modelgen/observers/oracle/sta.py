"""Super-twisting observer (STA): the oracle's equations.

The second-order sliding-mode observer of J. Davila, L. Fridman and A. Levant, "Second-order
sliding-mode observer for mechanical systems", IEEE TAC 50(11), 2005 (eqs. 3-4), as used on the
tractor roll plane by H. Imine et al., Int. J. Vehicle Design 47, 2008. Per coordinate, with
e1 = y - x1_hat:

    x1_hat' = x2_hat + lambda |e1|^(1/2) sign(e1)
    x2_hat' = f(y, x2_hat) + alpha sign(e1)
    w_hat   = low-pass_tau_eq(alpha sign(e1))        (equivalent output injection ~ G zeta)
    zeta    = (M w_hat)[wheel rows]

f(x1, x2) = -M^-1 (B x2 + K x1) is evaluated at the measured position y. The observer converges
in finite time when alpha exceeds the bound f+ of the error-dynamics perturbation (here
|G zeta - M^-1 B (x2 - x2_hat)|) and lambda is large enough (Davila et al. 2005, Theorem 1;
alpha = 1.1 f+, lambda = 1.5 sqrt(f+) is the usual choice).

State blocks: x1, x2, w_f (n_q each). Parameters: lambda_<q> (m^(1/2)/s), alpha_<q> (m/s^2 or
rad/s^2), tau_eq (s). The scaffold (:mod:`modelgen.observers.oracle.step`) adds the tyre state.
"""

from __future__ import annotations

import numpy as np

from modelgen.observers.methods import Step
from modelgen.observers.oracle.common import (
    Array,
    ModelMatrices,
    drift,
    lowpass,
    lowpass_coefficient,
    sat,
    sign,
    zeta_from_w,
)


def explicit(s: dict[str, Array], g: dict, y: Array, dt: float, mats: ModelMatrices) -> Step:
    """Forward Euler (Davila et al. 2005, eqs. 3-4), everything from x_k and y_k.

    With e1 = y_k - x1_k and a = exp(-dt / tau_eq):

        v      = alpha * sign(e1)                                   (injection)
        x1_k+1 = x1_k + dt * (x2_k + lambda * sqrt(|e1|) * sign(e1))
        x2_k+1 = x2_k + dt * (f(y_k, x2_k) + v)
        wf_k+1 = a * wf_k + (1 - a) * v

    Outputs of sample k: q_hat = x1_k, qd_hat = x2_k, residual = e1, w_hat = wf_k,
    zeta = (M wf_k)[rows], injection = v.
    """
    a = lowpass_coefficient(dt, g["tau_eq"])
    e1 = y - s["x1"]
    sg = sign(e1)
    v = g["alpha"] * sg
    new = {
        "x1": s["x1"] + dt * (s["x2"] + g["lambda"] * np.sqrt(np.abs(e1)) * sg),
        "x2": s["x2"] + dt * (drift(mats, y, s["x2"]) + v),
        "w_f": lowpass(s["w_f"], v, a),
    }
    out = {"zeta": zeta_from_w(mats, s["w_f"]), "q_hat": s["x1"], "qd_hat": s["x2"],
           "residual": e1, "w_hat": s["w_f"], "injection": v}
    return Step(new, out, zeta_from_w(mats, new["w_f"]))


def sta_projection(w: Array, dt: float, lam: Array, alpha: Array) -> tuple[Array, Array]:
    """Solve e + (dt^2 alpha + dt lambda |e|^(1/2)) s = w with s in Sign(e), element-wise.

    s = sat(w / (dt^2 alpha)); with c = max(|w| - dt^2 alpha, 0) the root r = |e|^(1/2) of
    r^2 + dt lambda r = c is r = 2 c / (dt lambda + sqrt(dt^2 lambda^2 + 4 c)) (the same value as
    (-dt lambda + sqrt(dt^2 lambda^2 + 4 c)) / 2, written without the cancellation), and
    e = s * r^2. If |w| <= dt^2 alpha this gives e = 0 and s = w / (dt^2 alpha) in [-1, 1];
    otherwise s = sign(w) and |e| = r^2. Branch-free.

    Returns
    -------
    e, s : ndarray, (n,)
    """
    h = dt * dt * alpha
    s = sat(w / h)
    c = np.maximum(np.abs(w) - h, 0.0)
    b = dt * lam
    r = 2.0 * c / (b + np.sqrt(b * b + 4.0 * c))
    return s * (r * r), s


def implicit(s: dict[str, Array], g: dict, y: Array, dt: float, mats: ModelMatrices) -> Step:
    """Backward Euler of the set-valued sign (f explicit), from x_{k-1} and y_k.

    Following the implicit discretization of set-valued sliding-mode terms of B. Brogliato,
    A. Polyakov and D. Efimov, IEEE TAC 65(8), 2020: the injections are taken at the new error
    e = y_k - x1_k with s in Sign(e), and f at the old rate and the mid-step position,
    f = f(y_k - dt x2_{k-1} / 2, x2_{k-1}) (the injection is a second difference centred half
    a step back: f at y_k would put dt / 2 times the rate of change of f into the unknown
    input; quarter car noise-free 0.29 -> 0.21 mm). Substituting
    x2_k = x2 + dt (f + alpha s) into x1_k = x1 + dt (x2_k + lambda |e|^(1/2) s) gives

        w = y_k - x1 - dt * x2 - dt * dt * f
        e + (dt^2 alpha + dt lambda |e|^(1/2)) s = w,   s in Sign(e)   (:func:`sta_projection`)
        x2_k = x2 + dt * (f + alpha * s)
        x1_k = y_k - e
        wf_k = a * wf + (1 - a) * alpha * s,  a = exp(-dt / tau_eq)

    s is continuous in the data, so the injection alpha s does not chatter. Outputs of sample
    k, from x_k: q_hat = x1_k, qd_hat = x2_k, residual = e, w_hat = wf_k,
    zeta = (M wf_k)[rows], injection = alpha s.
    """
    a = lowpass_coefficient(dt, g["tau_eq"])
    f = drift(mats, y - (0.5 * dt) * s["x2"], s["x2"])  # the position at mid-step (docstring)
    w = y - s["x1"] - dt * s["x2"] - dt * dt * f
    e, sel = sta_projection(w, dt, g["lambda"], g["alpha"])
    v = g["alpha"] * sel
    new = {"x1": y - e, "x2": s["x2"] + dt * (f + v), "w_f": lowpass(s["w_f"], v, a)}
    zeta = zeta_from_w(mats, new["w_f"])
    out = {"zeta": zeta, "q_hat": new["x1"], "qd_hat": new["x2"], "residual": e,
           "w_hat": new["w_f"], "injection": v}
    return Step(new, out, zeta)
