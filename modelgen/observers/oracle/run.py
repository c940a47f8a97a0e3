"""Run an oracle step over a whole measurement array: the NumPy counterpart of the compiled
core's batch call, under the same run-loop policy (:mod:`modelgen.observers.policy`)."""

from __future__ import annotations

import numpy as np

from modelgen.errors import SpecError
from modelgen.model.parameters import check_value
from modelgen.model.vehicle import VehicleModel, load_model
from modelgen.observers.layout import observer_layout
from modelgen.observers.methods import check_method, check_scheme
from modelgen.observers.oracle.common import Array, Outputs
from modelgen.observers.oracle.step import step
from modelgen.observers.policy import (
    DIVERGENCE_BOUND,
    check_divergence,
    check_measurements,
    initial_state,
)


def validate_parameters(model: VehicleModel, method: str, p: object) -> Array:
    """Check p's shape and values; return it as a float64 array, (n_p,).

    Vehicle parameters must be finite and within their declared bounds; every observer
    parameter (gains, tau_eq, lam0..lam2, omega) must be finite and > 0.

    Raises
    ------
    SpecError
        Naming the parameter at fault and what would be valid.
    """
    layout = observer_layout(model, method)
    p = np.asarray(p, dtype=np.float64)
    if p.shape != (layout.np,):
        raise SpecError(f"parameter vector for {method} on {model.name} must have shape "
                        f"({layout.np},) ({', '.join(layout.parameters)}), got {p.shape}")
    for par, value in zip(model.parameters, p, strict=False):
        check_value(f"parameter {par.name!r}", par, float(value))
    for name, value in zip(layout.parameters[layout.n_vehicle_parameters:],
                           p[layout.n_vehicle_parameters:], strict=True):
        if not (np.isfinite(value) and value > 0):
            raise SpecError(f"observer parameter {name!r} of {method} must be finite and > 0, "
                            f"got {float(value)!r}")
    return p


def run_oracle(vehicle: str | VehicleModel, method: str, scheme: str, Y: object, p: object,
               dt: float, x0: object = None, *, residual_bound: float = DIVERGENCE_BOUND,
               ) -> dict[str, Array]:
    """Run one oracle observer over a measurement array.

    Parameters
    ----------
    vehicle : str or VehicleModel
    method : {"smo1", "sta", "hosm", "hosm-model"}
    scheme : {"explicit", "implicit"}
    Y : array_like, (N, n_q)
        Measured coordinates y_k = q(t_k), m or rad, one row per sample, t_k = k dt.
    p : array_like, (n_p,)
        Parameter vector in the layout of :func:`modelgen.observers.layout.observer_layout`.
    dt : float
        Sample time, s, > 0.
    x0 : array_like, (n_x,), optional
        Initial state (default :func:`modelgen.observers.policy.initial_state` of Y[0]).
    residual_bound : float
        |y_k - q_hat_k| (m or rad) beyond which the run is declared divergent; ``inf`` turns
        the check off (non-finite states still stop the run).

    Returns
    -------
    dict of str to ndarray
        ``states`` (N, n_x): row k is the state after sample k's step, as the compiled core
        returns it; ``zeta`` (N, n_u) N; ``u`` (N, n_u) m; ``q_hat``, ``qd_hat``,
        ``residual``, ``w_hat``, ``injection`` (N, n_q).

    Raises
    ------
    SpecError
        Unknown vehicle, method or scheme; bad p (naming the parameter), dt or x0.
    DataError
        Y of the wrong shape or not finite (naming the sample and coordinate).
    DivergenceError
        A residual beyond ``residual_bound`` or a non-finite state (naming sample and coordinate).
    """
    model = load_model(vehicle) if isinstance(vehicle, str) else vehicle
    check_method(method)
    check_scheme(scheme)
    layout = observer_layout(model, method)
    p = validate_parameters(model, method, p)
    Y = check_measurements(layout, Y)
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise SpecError(f"sample time dt must be finite and > 0 s, got {dt!r}")
    if not residual_bound > 0:
        raise SpecError(f"residual_bound must be > 0, got {residual_bound!r}")
    if x0 is None:
        x = initial_state(layout, Y[0])
    else:
        x = np.array(x0, dtype=np.float64)
        if x.shape != (layout.nx,) or not np.all(np.isfinite(x)):
            raise SpecError(f"x0 must be a finite array of shape ({layout.nx},) "
                            f"({', '.join(layout.state)}), got shape {x.shape}")
    N, n_u = Y.shape[0], len(layout.inputs)
    result = {"states": np.empty((N, layout.nx))}
    for name in Outputs._fields:
        result[name] = np.empty((N, n_u if name in ("zeta", "u") else layout.ny))
    label = f"{method} ({scheme})"
    for k in range(N):
        x, out = step(method, scheme, x, Y[k], p, dt, model)
        check_divergence(layout, out.residual[None, :], x[None, :], dt, label,
                         residual_bound, first_sample=k)
        result["states"][k] = x
        for name, value in zip(Outputs._fields, out, strict=True):
            result[name][k] = value
    return result
