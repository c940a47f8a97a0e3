"""One oracle step of any method: the scaffolding the four methods share, written once.

``step(method, scheme, x, y, p, dt, model) -> (x_next, outputs)``

Parameters (every method, both schemes)
---------------------------------------
x : ndarray, (n_x,)
    The state before the step: x_k (explicit) or x_{k-1} (implicit), in the layout of
    :func:`modelgen.observers.layout.observer_layout`.
y : ndarray, (n_q,)
    The measurement y_k (m, rad).
p : ndarray, (n_p,)
    The vehicle's parameters, then the observer's.
dt : float
    Sample time, s.
model : VehicleModel

Returns
-------
x_next : ndarray, (n_x,)
    x_{k+1} (explicit) or x_k (implicit).
outputs : Outputs
    Of sample k (:mod:`modelgen.observers.policy` states which state they are read from).

The scaffold unpacks x and p, calls the method's equations (``explicit`` or ``implicit`` of
its module, which return the next state blocks, the sample's outputs and zeta of the next
state), then advances the tyre inversion u with zeta of the next state
(:func:`~modelgen.observers.oracle.common.tyre_step`) and reports u_k: the state's u before the
step for the explicit scheme, after it for the implicit one.
"""

from __future__ import annotations

from types import ModuleType

from modelgen.model.vehicle import VehicleModel
from modelgen.observers.layout import observer_layout
from modelgen.observers.methods import check_method, check_scheme
from modelgen.observers.oracle import hosm, hosm_model, smo1, sta
from modelgen.observers.oracle.common import (
    Array,
    Outputs,
    model_matrices,
    observer_gains,
    pack_state,
    tyre_coefficient,
    tyre_step,
    unpack_state,
)

#: The module holding each method's equations.
MODULES: dict[str, ModuleType] = {"smo1": smo1, "sta": sta, "hosm": hosm, "hosm-model": hosm_model}


def step(method: str, scheme: str, x: Array, y: Array, p: Array, dt: float,
         model: VehicleModel) -> tuple[Array, Outputs]:
    """One step of ``method`` with ``scheme`` (module doc)."""
    equations = getattr(MODULES[check_method(method)], check_scheme(scheme))
    layout = observer_layout(model, method)
    mats, gains = model_matrices(model, p), observer_gains(model, method, p)
    s = unpack_state(x, layout)
    result = equations(s, gains, y, dt, mats)
    u_next = tyre_step(s["u"], result.zeta_next, tyre_coefficient(dt, mats.kt, mats.ct),
                       mats.kt)
    o = result.outputs
    u = s["u"].copy() if scheme == "explicit" else u_next
    out = Outputs(o["zeta"], u, o["q_hat"].copy(), o["qd_hat"].copy(), o["residual"],
                  o["w_hat"].copy(), o["injection"])
    return pack_state({**result.next_blocks, "u": u_next}, layout), out
