"""The exported observer core as CasADi functions: coefficients from the speed, then the step.

``step(x, y, s) -> (x_next, road, loads, residual)`` is the observer's step function
(:func:`modelgen.codegen.observers.step.step_function`) with the vehicle's parameters and the
sample time baked in as constants, except the forward speed, which joins the observer's
parameters in the schedule vector ``s = [speed, gains...]`` (m/s, then SI gains in layout
order). Its outputs are what a controller needs:

* ``road`` (n_u, m): the road height under each tyre, u;
* ``loads`` (n_u, N): the vertical tyre force F = F_static + kt (u - z_w) + ct (u' - z_w'),
  with the causal road rate u' = (u_k - u_{k-1}) / dt and the wheel's estimated position and
  rate, 0 where the tyre has left the road (the force would be negative);
* ``residual`` (1, m or rad): max |y - q_hat| over the coordinates, the sliding check.

The step is split as the committed cores are (:func:`modelgen.codegen.render.split_parametric`):
``coef(s) -> c`` holds every subexpression of the speed and the gains only, so the per-sample
``fast(x, y, c)`` reads no gain; the package runs ``coef`` when the scheduled speed changes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel
from modelgen.observers.layout import ObserverLayout, observer_layout


@dataclass(frozen=True)
class ExportCore:
    """The CasADi functions of one exported observer.

    Attributes
    ----------
    step : casadi.Function
        (x, y, s) -> (x_next, road, loads, residual).
    coef : casadi.Function
        (s) -> (c).
    fast : casadi.Function
        (x, y, c) -> (x_next, road, loads, residual), equal to ``step(x, y, s)`` at
        ``c = coef(s)``.
    layout : ObserverLayout
    schedule_names : tuple of str
        The entries of s: the speed parameter's name, then the observer's parameters.
    """

    step: Any
    coef: Any
    fast: Any
    layout: ObserverLayout
    schedule_names: tuple[str, ...]


def export_core(model: VehicleModel, method: str, scheme: str, params: ParameterSet,
                dt: float) -> ExportCore:
    """Build the exported core of ``method`` on ``model`` at sample time ``dt`` (s).

    Parameters
    ----------
    model : VehicleModel
    method, scheme : str
    params : ParameterSet
        The vehicle's parameters, baked in (its speed parameter, if any, is replaced by s[0]).
    dt : float
        Sample time (s), baked in.
    """
    import casadi as ca

    from modelgen.codegen.observers.step import step_function

    layout = observer_layout(model, method)
    n_v = layout.n_vehicle_parameters
    gains = layout.parameters[n_v:]
    speed_name = model.speed_parameter or "speed"
    f = step_function(model, method, scheme)
    x = ca.SX.sym("x", layout.nx)
    y = ca.SX.sym("y", layout.ny)
    s = ca.SX.sym("s", 1 + len(gains))
    values = model.parameter_vector(params)
    vehicle = [ca.SX(float(v)) for v in values]
    if model.speed_parameter is not None:
        vehicle[model.parameter_names.index(model.speed_parameter)] = s[0]
    p = ca.vertcat(*vehicle, s[1:])
    x_next, out = f(x, y, p, float(dt))
    groups = _output_groups(layout, out)
    linear, static = model.linear(params), model.static_loads(params)
    kt, ct = linear.tyres()
    rows = list(linear.wheel_rows)
    u_prev = x[layout.slices("x")["u"]]
    u = groups["u"]
    rate = (u - u_prev) / float(dt)
    force = ca.vertcat(*[
        static[j] + kt[j] * (u[j] - groups["q_hat"][r]) + ct[j] * (rate[j] - groups["qd_hat"][r])
        for j, r in enumerate(rows)])
    loads = ca.fmax(force, 0.0)
    residual = groups["residual"]
    worst = ca.fabs(residual[0])
    for k in range(1, residual.shape[0]):
        worst = ca.fmax(worst, ca.fabs(residual[k]))
    symbol = f"mg_{model.name}_{method.replace('-', '_')}_{scheme}_ecu"
    step = ca.Function(symbol, [x, y, s], [x_next, u, loads, worst],
                       ["x", "y", "s"], ["x_next", "road", "loads", "residual"], {"cse": True})
    coef, fast = _split(step)
    return ExportCore(step, coef, fast, layout, (speed_name, *gains))


def _output_groups(layout: ObserverLayout, out: Any) -> dict[str, Any]:
    groups, start = {}, 0
    for name, names in layout.outputs:
        groups[name] = out[start:start + len(names)]
        start += len(names)
    return groups


def _split(step: Any) -> tuple[Any, Any]:
    """coef(s) -> c and fast(x, y, c) (the split of :func:`split_parametric`, on s alone).

    Without the host cores' reciprocals (:mod:`modelgen.codegen.reciprocals`): on the
    Cortex-M4F they cut the mean step by 5-8 % of its cycles but cost the worst step (a
    coefficient renewal, what the CPU budget is set by) 2.4 % and the flash 140-200 bytes
    (``modelgen bench ecu``, full car, sta and smo1 implicit)."""
    import casadi as ca

    x, y, s = step.sx_in()
    outputs = step.call([x, y, s])
    rest, symbols, parametric = ca.extract_parametric(outputs, s, {"extract_trivial": True})
    c = ca.vertcat(*symbols) if symbols else ca.SX(0, 1)
    values = ca.vertcat(*parametric) if parametric else ca.SX(0, 1)
    name = step.name()
    coef = ca.Function(f"{name}_coef", [s], [values], ["s"], ["c"], {"cse": True})
    fast = ca.Function(f"{name}_fast", [x, y, c], rest, ["x", "y", "c"],
                       ["x_next", "road", "loads", "residual"], {"cse": True})
    return coef, fast


def evaluate(core: ExportCore, x: np.ndarray, y: np.ndarray, s: np.ndarray
             ) -> tuple[np.ndarray, ...]:
    """One double-precision step of the exported core (CasADi's evaluation): the reference the
    emitted C is checked against."""
    res = core.step(x, y, s)
    return tuple(np.asarray(r, dtype=float).ravel() for r in res)
