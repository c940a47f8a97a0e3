"""Assemble an observer's CasADi step function: step(x, y, p, dt) -> (x_next, out).

x: the method's state blocks (each n_q long, named ``<block>_<coordinate>``) then the tyre
inversion state ``u_<input>``; y: the measured coordinates (n_q); p: the vehicle's parameters
then the observer's (``<gain>_<coordinate>`` per gain block, then the scalars); out: zeta (n_u),
u (n_u), q_hat (n_q), qd_hat (n_q), residual (n_q), w_hat (n_q), injection (n_q). Blocks and
names come from the catalog (:mod:`modelgen.observers.methods`) through
:func:`modelgen.observers.layout.observer_layout`; each method module only writes its equations.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

import casadi as ca

from modelgen.codegen.casadi_model import casadi_model
from modelgen.codegen.observers.common import model_terms, tyre_inversion
from modelgen.model.vehicle import VehicleModel, as_vehicle
from modelgen.observers.layout import observer_layout
from modelgen.observers.methods import check_method, check_scheme, method_spec


def method_module(method: str) -> ModuleType:
    """The CasADi module of an observer method."""
    return importlib.import_module(
        f"modelgen.codegen.observers.{check_method(method).replace('-', '_')}")


def function_name(vehicle: str, method: str, scheme: str, variant: str = "") -> str:
    """The C symbol of a step function, e.g. ``mg_full_car_sta_implicit``; ``variant`` is ``""``
    (double), ``"f32"`` or ``"baked"``."""
    tail = f"_{variant}" if variant else ""
    return f"mg_{vehicle}_{method.replace('-', '_')}_{scheme}{tail}"


def step_function(vehicle: str | VehicleModel, method: str, scheme: str,
                  baked_vehicle_params: Any = None, name: str | None = None) -> ca.Function:
    """Build the step function of ``method`` on ``vehicle`` with ``scheme``.

    Parameters
    ----------
    baked_vehicle_params : array (n_vehicle_p,), optional
        Bake these vehicle parameters in as constants: the function's ``p`` then holds only the
        observer's parameters.
    """
    check_scheme(scheme)
    model = as_vehicle(vehicle)
    module = method_module(method)
    spec = method_spec(method)
    layout = observer_layout(model, method)
    cm = casadi_model(model)
    n, n_v = len(model.coordinates), len(model.parameter_names)

    x = ca.SX.sym("x", layout.nx)
    y = ca.SX.sym("y", n)
    dt = ca.SX.sym("dt")
    p_obs = ca.SX.sym("p", layout.np - n_v)
    p_vehicle = ca.SX.sym("pv", n_v) if baked_vehicle_params is None else ca.DM(
        baked_vehicle_params)
    terms = model_terms(cm, model.wheel_rows, p_vehicle)

    xs = layout.slices("x")
    blocks = {b: x[xs[b]] for b in spec.state_blocks}
    ps = layout.slices("p")
    offset = layout.n_vehicle_parameters
    gains = {b: p_obs[ps[b].start - offset:ps[b].stop - offset] for b in spec.gain_blocks}
    gains.update({b: p_obs[ps[b].start - offset] for b in spec.scalars})

    step = module.build(terms, scheme, blocks, gains, y, dt)
    u_prev = x[xs["u"]]
    u_next = tyre_inversion(u_prev, step.zeta_next, terms.kt, terms.ct, dt)
    # Explicit: outputs are read from x_k (u_k); implicit: from x_k = x_next (u_k = u_next).
    out = {**step.outputs, "u": u_prev if scheme == "explicit" else u_next}
    x_next = ca.vertcat(*[step.next_blocks[b] for b in spec.state_blocks], u_next)
    outputs = ca.vertcat(*[out[group] for group, _ in layout.outputs])
    p = p_obs if baked_vehicle_params is not None else ca.vertcat(p_vehicle, p_obs)
    name = name or function_name(model.name, method, scheme)
    return ca.Function(name, [x, y, p, dt], [x_next, outputs], ["x", "y", "p", "dt"],
                       ["x_next", "out"], {"cse": True})


def vm_runner(f: ca.Function, x0: Any, Y: Any, p: Any, dt: float) -> Any:
    """A callable running ``f`` over the rows of Y (N, n_y) in CasADi's virtual machine
    (``mapaccum``), its inputs converted to DM beforehand: what the speed benchmark times."""
    import numpy as np

    n = Y.shape[0]
    vm = f.mapaccum("vm", n)
    args = [ca.DM(x0), ca.DM(Y.T), ca.DM(np.tile(np.asarray(p)[:, None], (1, n))),
            ca.DM(np.full((1, n), dt))]
    return lambda: vm(*args)
