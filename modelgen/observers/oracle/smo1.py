"""First-order step-by-step sliding-mode observer (SMO1): the oracle's equations.

The step-by-step observer with equivalent output injection of H. Imine, N. K. M'Sirdi and
Y. Delanne, Vehicle System Dynamics 44(4), 2006 (section 3, after J.-P. Barbot et al.'s
step-by-step observers). Per coordinate, with e1 = y - x1_hat:

    x1_hat'  = x2_hat + L1 sign(e1)
    x2_tilde = x2_hat + E1 L1 sign_eq(e1)
    x2_hat'  = f(y, x2_tilde) + E1 L2 sign(x2_tilde - x2_hat)
    w_hat    = L2 sign_eq(E1 sign(x2_tilde - x2_hat))    (~ G zeta)
    zeta     = (M w_hat)[wheel rows]

E1 (element-wise, 0 or 1) latches to 1 once the first stage has reached its sliding surface
e1 = 0, and switches the second stage on. sign_eq is the equivalent value of a switching term:
its first-order low-pass with time constant tau_eq, discretized exactly (a = exp(-dt/tau_eq)).
L1 must bound the velocity error |x2 - x2_hat| and L2 the acceleration error (|G zeta| plus the
model mismatch).

State blocks: x1, x2, s1_f, s2_f, E1 (n_q each); s1_f and s2_f are the filtered first- and
second-stage switching terms (dimensionless, in [-1, 1]). Parameters: L1_<q> (m/s or rad/s),
L2_<q> (m/s^2 or rad/s^2), tau_eq (s). The scaffold (:mod:`modelgen.observers.oracle.step`) adds
the tyre state.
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
    """Forward Euler (Imine et al. 2006, section 3), everything from x_k and y_k.

    With e1 = y_k - x1_k and a = exp(-dt / tau_eq):

        x2t     = x2_k + E1_k * L1 * s1f_k                  (x2_tilde)
        f       = f(y_k, x2t)
        g1      = sign(e1),   g2 = E1_k * sign(x2t - x2_k)
        x1_k+1  = x1_k + dt * (x2_k + L1 * g1)
        x2_k+1  = x2_k + dt * (f + L2 * g2)
        s1f_k+1 = a * s1f_k + (1 - a) * g1
        s2f_k+1 = a * s2f_k + (1 - a) * g2
        E1_k+1  = max(E1_k, 1 if |e1| <= 2 L1 dt else 0)

    The latch threshold 2 L1 dt is the band forward Euler keeps e1 in once it slides. Outputs of
    sample k: q_hat = x1_k, qd_hat = x2_k, residual = e1, w_hat = L2 * s2f_k,
    zeta = (M w_hat)[rows], injection = L2 * g2; the tyre inversion reads zeta(L2 * s2f_k+1).
    """
    a = lowpass_coefficient(dt, g["tau_eq"])
    L1, L2 = g["L1"], g["L2"]
    e1 = y - s["x1"]
    x2t = s["x2"] + s["E1"] * L1 * s["s1_f"]
    f = drift(mats, y, x2t)
    g1 = sign(e1)
    g2 = s["E1"] * sign(x2t - s["x2"])
    new = {
        "x1": s["x1"] + dt * (s["x2"] + L1 * g1),
        "x2": s["x2"] + dt * (f + L2 * g2),
        "s1_f": lowpass(s["s1_f"], g1, a),
        "s2_f": lowpass(s["s2_f"], g2, a),
        "E1": np.maximum(s["E1"], np.where(np.abs(e1) <= 2.0 * L1 * dt, 1.0, 0.0)),
    }
    w_hat = L2 * s["s2_f"]
    out = {"zeta": zeta_from_w(mats, w_hat), "q_hat": s["x1"], "qd_hat": s["x2"],
           "residual": e1, "w_hat": w_hat, "injection": L2 * g2}
    return Step(new, out, zeta_from_w(mats, L2 * new["s2_f"]))


def implicit(s: dict[str, Array], g: dict, y: Array, dt: float, mats: ModelMatrices) -> Step:
    """Backward Euler, stage by stage, from x_{k-1} and y_k.

    Each stage's set-valued sign is taken at the new error and solved in closed form by a
    projection (the implicit discretization of B. Brogliato, A. Polyakov and D. Efimov,
    IEEE TAC 65(8), 2020). With a = exp(-dt / tau_eq) and x = x_{k-1}:

        first stage:  w1 = y_k - x1 - dt * x2
                      s1 = sat(w1 / (dt * L1))
                      e1 = sign(w1) * max(|w1| - dt * L1, 0)    (= w1 - dt * L1 * s1, and
                                                  exactly 0 while sliding)
                      x1_k = y_k - e1             (= x1 + dt * (x2 + L1 * s1))
                      E1_k = max(E1, 1 if |w1| <= dt * L1 else 0)   (projection not saturated)
                      s1f_k = a * s1f + (1 - a) * s1
        second stage: x2t = x2 + E1_k * L1 * s1f_k                   (x2_tilde, fixed)
                      vm = (x2 + x2t) / 2,  f = f(y_k - dt vm / 2, vm)   (at mid-step)
                      w2 = x2t - x2 - dt * f
                      s2 = sat(w2 / (dt * L2))
                      x2_k = x2 + dt * (f + E1_k * L2 * s2)
                      s2f_k = a * s2f + (1 - a) * E1_k * s2

    The model's acceleration is taken at mid-step: the second stage's injection compares the
    rate's backward difference (x2t - x2) / dt, which is the acceleration at t_k - dt / 2, with
    f, so f at t_k (the position y_k) would leave an error of dt / 2 times the rate of change
    of f in the unknown input, largest at wheel hop where the tyre force changes fastest. The
    mid-step position comes from the rate, not from x1, which is far from y_{k-1} before the
    first stage slides. Measured on the quarter car noise-free: 0.27 -> 0.16 mm band-passed RMS
    (an error that halved with dt).

    s1 and s2 are already the (continuous, non-chattering) equivalent values of the signs; they
    are still passed through the same low-pass, so that tau_eq means the same in both schemes.
    Setting tau_eq much below dt makes a = 0 and removes the filter. Outputs of sample k, from
    x_k: q_hat = x1_k, qd_hat = x2_k, residual = e1, w_hat = L2 * s2f_k,
    zeta = (M w_hat)[rows], injection = E1_k * L2 * s2.
    """
    a = lowpass_coefficient(dt, g["tau_eq"])
    L1, L2 = g["L1"], g["L2"]
    w1 = y - s["x1"] - dt * s["x2"]
    s1 = sat(w1 / (dt * L1))
    e1 = sign(w1) * np.maximum(np.abs(w1) - dt * L1, 0.0)
    E1 = np.maximum(s["E1"], np.where(np.abs(w1) <= dt * L1, 1.0, 0.0))
    s1_f = lowpass(s["s1_f"], s1, a)
    x2t = s["x2"] + E1 * L1 * s1_f
    vm = 0.5 * (s["x2"] + x2t)
    f = drift(mats, y - (0.5 * dt) * vm, vm)  # at mid-step (docstring)
    w2 = x2t - s["x2"] - dt * f
    s2 = sat(w2 / (dt * L2))
    v = E1 * L2 * s2
    new = {"x1": y - e1, "x2": s["x2"] + dt * (f + v), "s1_f": s1_f,
           "s2_f": lowpass(s["s2_f"], E1 * s2, a), "E1": E1}
    w_hat = L2 * new["s2_f"]
    zeta = zeta_from_w(mats, w_hat)
    out = {"zeta": zeta, "q_hat": new["x1"], "qd_hat": new["x2"], "residual": e1,
           "w_hat": w_hat, "injection": v}
    return Step(new, out, zeta)
