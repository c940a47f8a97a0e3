"""The truth simulator: the vehicle's nonlinear equations integrated over a road.

Integration: classical Runge-Kutta (RK4) with ``substeps`` fixed sub-steps per output sample,
the road input between two samples k, k+1 being the cubic Hermite interpolant of
(u_k, u'_k, u_{k+1}, u'_{k+1}), so u and u' stay consistent inside each interval. The step is
built in CasADi from the SymPy equations (:mod:`modelgen.codegen.truth`) and generated as C; the
compiled core loops it over the trace. With other sub-steps than the compiled ones CasADi maps
it over the trace (``mapaccum``).
At 1 kHz with 4 sub-steps (h = 0.25 ms) the wheel-hop mode
(about 13 Hz) has omega h = 0.02, RK4's local error is of order (omega h)^5 / 120 ~ 3e-11 of the
amplitude: the estimators are not judged against integration error (the tests check it by
halving h).

With the compiled core, simulating imports neither CasADi nor SymPy; other sub-steps do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from modelgen.codegen.truth import COMPILED_SUBSTEPS
from modelgen.errors import SpecError
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel, as_vehicle
from modelgen.runtime.core import compiled_linear_model, run_truth

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Truth:
    """True states and forces at every output sample.

    Attributes
    ----------
    time : ndarray, (N,)  s
    q, qd, qdd : ndarray, (N, n_q)
        Coordinates (m, rad), rates and accelerations: deviations from static equilibrium.
    u, ud : ndarray, (N, n_u)
        Road height (m) and rate (m/s) under each tyre.
    tyre_forces : ndarray, (N, n_u)
        Vertical tyre load (N): static load + k_t (u - z_w) + c_t (u' - z_w').
    deflections : ndarray, (N, n_u)
        Suspension deflection above each tyre (m, extension positive).
    corner_accelerations : ndarray, (N, n_u)
        Vertical acceleration of the body point above each tyre (m/s^2).
    body_heights : ndarray, (N, n_u)
        Height of the body point above each tyre (m): the wheel's height plus the deflection.
    inputs : tuple of str
        The road inputs, in column order.
    body_point_accelerations : ndarray, (N, 3)
        a0, ax, ay: the body point x m ahead and y m left of the body's reference point
        accelerates at a0 + x ax + y ay (m/s^2; zeros when the vehicle declares no body points).
    """

    time: Array
    q: Array
    qd: Array
    qdd: Array
    u: Array
    ud: Array
    tyre_forces: Array
    deflections: Array
    corner_accelerations: Array
    body_heights: Array
    inputs: tuple[str, ...]
    body_point_accelerations: Array


def _casadi(vehicle: VehicleModel, nonlinear: bool, substeps: int, x0: Array, u: Array, ud: Array,
            p: Array, dt: float) -> tuple[Array, Array]:
    """The same states and outputs by CasADi's virtual machine (any number of sub-steps)."""
    from modelgen.codegen.truth import truth_functions

    step, out = truth_functions(vehicle, nonlinear, substeps)
    N = u.shape[0]
    X = np.array(step.mapaccum("run", N - 1)(x0, u[:-1].T, ud[:-1].T, u[1:].T, ud[1:].T, p,
                                               dt))
    X = np.hstack([x0[:, None], X]).T
    n = x0.size // 2
    OUT = np.array(out.map(N)(X[:, :n].T, X[:, n:].T, u.T, ud.T, p)).T
    return X, OUT


def integrate(
    vehicle: str | VehicleModel,
    params: ParameterSet,
    u: Array,
    ud: Array,
    dt: float,
    *,
    nonlinear: bool = True,
    substeps: int = COMPILED_SUBSTEPS,
    backend: str = "auto",
) -> Truth:
    """Integrate the vehicle from rest at static equilibrium over sampled road inputs.

    Parameters
    ----------
    vehicle : str, path or VehicleModel
    params : ParameterSet
    u, ud : ndarray, (N, n_u)
        Road height (m) and its time rate (m/s) under each tyre at the output samples.
    dt : float
        Output sample interval (s).
    nonlinear : bool
        Integrate M(q) q'' = f (True) or the linearization (False).
    substeps : int
        RK4 sub-steps per sample.
    backend : {"auto", "compiled", "casadi"}
        The generated C loop (``compiled``, needs ``substeps`` = 4) or CasADi's virtual
        machine (imports CasADi); ``auto`` takes the compiled one when ``substeps`` allows.
        Both evaluate the same CasADi expressions.

    Returns
    -------
    Truth
    """
    model = as_vehicle(vehicle)
    u = np.ascontiguousarray(u, dtype=np.float64)
    ud = np.ascontiguousarray(ud, dtype=np.float64)
    n_u = len(model.inputs)
    if u.ndim != 2 or u.shape[1] != n_u or ud.shape != u.shape or u.shape[0] < 2:
        raise SpecError(f"road inputs must have shape (N, {n_u}) each, N >= 2 samples; "
                        f"got {u.shape}, {ud.shape}")
    if not (np.isfinite(u).all() and np.isfinite(ud).all()):
        raise SpecError("road inputs hold NaN or infinite values")
    if not (dt > 0 and np.isfinite(dt)):
        raise SpecError(f"sample interval dt must be a positive number of seconds, got {dt!r}")
    if int(substeps) < 1:
        raise SpecError(f"substeps must be >= 1, got {substeps!r}")
    p = model.parameter_vector(params)
    N, n = u.shape[0], len(model.coordinates)
    x0 = np.zeros(2 * n)
    if backend not in ("auto", "compiled", "casadi"):
        raise SpecError(f"backend {backend!r} unknown; valid: 'auto', 'compiled', 'casadi'")
    compiled = backend == "compiled" or (backend == "auto" and substeps == COMPILED_SUBSTEPS)
    if compiled and substeps != COMPILED_SUBSTEPS:
        raise SpecError(f"the compiled truth runs {COMPILED_SUBSTEPS} RK4 sub-steps per sample, "
                        f"not {substeps}; use backend='casadi'")
    if compiled:
        X, OUT = run_truth(model, bool(nonlinear), x0, u, ud, p, dt)
    else:
        X, OUT = _casadi(model, bool(nonlinear), int(substeps), x0, u, ud, p, dt)
    q, qd = X[:, :n], X[:, n:]
    qdd, deflections = OUT[:, :n], OUT[:, n:n + n_u]
    corner_acc, body_acc = OUT[:, n + n_u:n + 2 * n_u], OUT[:, n + 2 * n_u:]
    lin, static = compiled_linear_model(model, params)
    rows = list(lin.wheel_rows)
    kt, ct = lin.tyres()
    forces = static + kt * (u - q[:, rows]) + ct * (ud - qd[:, rows])
    time = np.arange(N) * dt
    return Truth(time, q, qd, qdd, u, ud, forces, deflections, corner_acc,
                 q[:, rows] + deflections, model.inputs, body_acc)
