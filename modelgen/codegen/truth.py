"""The truth simulator's step as CasADi functions (also generated as C by the code generator).

One output interval of classical Runge-Kutta (RK4) with ``substeps`` fixed sub-steps, the road
input between two samples k, k+1 being the cubic Hermite interpolant of
(u_k, u'_k, u_{k+1}, u'_{k+1}), so u and u' stay consistent inside each interval; and the
outputs at an instant (accelerations, suspension deflections, body-corner accelerations). The
runtime loop over a trace is :func:`modelgen.world.simulation.integrate`.

Imports CasADi (inside the functions): code generation only.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from modelgen.model.vehicle import VehicleModel, as_vehicle

#: RK4 sub-steps per output sample of the compiled truth step.
COMPILED_SUBSTEPS = 4


@cache
def truth_functions(vehicle: str | VehicleModel, nonlinear: bool, substeps: int,
                    prefix: str = "truth") -> tuple[Any, Any]:
    """The CasADi truth functions of a vehicle (also generated as C by the code generator).

    Returns
    -------
    step : casadi.Function
        ``(x, u0, v0, u1, v1, p, dt) -> x_next``: one output interval of RK4 with ``substeps``
        sub-steps, x = [q; q'], road (u0, v0) at the interval's start and (u1, v1) at its end.
    out : casadi.Function
        ``(q, qd, u, ud, p) -> [q''; deflections; corner accelerations; body-point
        acceleration components]`` at one instant (:func:`modelgen.model.flat.truth_output_sizes`).
    """
    import casadi as ca

    from modelgen.codegen.casadi_model import casadi_model

    model = as_vehicle(vehicle)
    cm = casadi_model(model)
    n = cm.q.shape[0]
    qdd = cm.accelerations() if nonlinear else cm.linear_accelerations()
    rhs = ca.Function("rhs", [cm.q, cm.qd, cm.u, cm.ud, cm.p], [qdd])
    rows = model.wheel_rows

    x = ca.SX.sym("x", 2 * n)
    u0, v0, u1, v1 = (ca.SX.sym(name, cm.u.shape[0]) for name in ("u0", "v0", "u1", "v1"))
    dt = ca.SX.sym("dt")

    def road(s: Any) -> tuple[Any, Any]:
        # Cubic Hermite on [0, 1] scaled by dt: height and rate at the fraction s.
        h00, h01 = 2 * s**3 - 3 * s**2 + 1, -2 * s**3 + 3 * s**2
        h10, h11 = s**3 - 2 * s**2 + s, s**3 - s**2
        height = h00 * u0 + h10 * dt * v0 + h01 * u1 + h11 * dt * v1
        rate = (6 * s**2 - 6 * s) * (u0 - u1) / dt + (3 * s**2 - 4 * s + 1) * v0 + (
            3 * s**2 - 2 * s) * v1
        return height, rate

    def f(state: Any, s: Any) -> Any:
        h, r = road(s)
        return ca.vertcat(state[n:], rhs(state[:n], state[n:], h, r, cm.p))

    xk, hs = x, 1.0 / substeps
    for j in range(substeps):
        s0 = j * hs
        k1 = f(xk, s0)
        k2 = f(xk + dt * hs / 2 * k1, s0 + hs / 2)
        k3 = f(xk + dt * hs / 2 * k2, s0 + hs / 2)
        k4 = f(xk + dt * hs * k3, s0 + hs)
        xk = xk + dt * hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    kind = "nonlinear" if nonlinear else "linear"
    step = ca.Function(f"mg_{model.name}_{prefix}_{kind}_step", [x, u0, v0, u1, v1, cm.p, dt],
                       [xk], {"cse": True})

    def acceleration(height: Any) -> Any:
        """d^2/dt^2 of heights h(q): J(q) q'' + q'^T H(q) q'."""
        rate = ca.jtimes(height, cm.q, cm.qd)
        return ca.jtimes(rate, cm.q, cm.qd) + ca.jtimes(rate, cm.qd, qdd)

    wheel_acc = ca.vertcat(*[qdd[i] for i in rows])
    # Body point above a wheel: height z_w + d(q), so its acceleration is z_w'' + d''.
    corner_acc = wheel_acc + acceleration(cm.deflections)
    out = ca.Function(f"mg_{model.name}_{prefix}_{kind}_out", [cm.q, cm.qd, cm.u, cm.ud, cm.p],
                      [ca.vertcat(qdd, cm.deflections, corner_acc,
                                  acceleration(cm.body_point))], {"cse": True})
    return step, out
