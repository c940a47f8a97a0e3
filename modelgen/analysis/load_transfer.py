"""The rollover indicator from a road estimate: each axle's load transfer ratio against the truth.

An estimate with the wheels' states (an observer's, the Kalman filter's) gives every tyre's
vertical force, F = F_static + k_t (u - z_w) + c_t (u' - z_w') (:func:`modelgen.metrics.loads.
tyre_forces`; u' the estimated road's central difference), and so each axle's load transfer
ratio LTR = (F_right - F_left) / (F_right + F_left) (axles: inputs named ``<axle>_left`` /
``<axle>_right``). Scored against the simulated truth's LTR after the first ``skip_m`` of the
drive (the estimators' start-up): the RMS error and both peaks (largest magnitude, signed).

Runtime-safe: NumPy only (the vehicle's tyres and static loads come from the compiled core).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from modelgen.errors import DataError
from modelgen.estimation.inputs import parameters_of, vehicle_of
from modelgen.metrics.loads import axle_load_transfer, axle_pairs, tyre_forces
from modelgen.runtime.core import compiled_model

DEFAULT_SKIP_M = 100.0


def estimated_tyre_forces(estimate: Any, measurement: Any) -> np.ndarray | None:
    """Every tyre's vertical force (N, n_u) in N from an estimate with wheel states, or None
    for an estimate without them (the inertial profiler)."""
    if getattr(estimate, "q_hat", None) is None or getattr(estimate, "qd_hat", None) is None:
        return None
    model = vehicle_of(measurement)
    linear, static, _ = compiled_model(model, parameters_of(measurement, model))
    rows = list(linear.wheel_rows)
    kt, ct = linear.tyres()
    u = np.asarray(estimate.u, dtype=float)
    road_rate = np.gradient(u, float(measurement.dt), axis=0)
    return tyre_forces(estimate.q_hat[:, rows], estimate.qd_hat[:, rows], u, road_rate, kt, ct,
                       static).force


def load_transfer_accuracy(estimate: Any, measurement: Any, skip_m: float = DEFAULT_SKIP_M
                           ) -> dict[str, dict[str, float]]:
    """Per axle: ``rms_error`` (LTR, dimensionless), ``true_peak`` and ``estimated_peak``.

    Empty for a vehicle without left/right axle pairs or an estimate without wheel states.

    Raises
    ------
    DataError
        For a measurement without truth.
    """
    if getattr(measurement, "truth", None) is None:
        raise DataError("the measurement carries no truth to score the load transfer against")
    axles = axle_pairs(measurement.truth.inputs)
    forces = estimated_tyre_forces(estimate, measurement) if axles else None
    if forces is None:
        return {}
    pairs = [(i, j) for _, i, j in axles]
    true_ltr = axle_load_transfer(measurement.truth.tyre_forces, pairs)
    est_ltr = axle_load_transfer(forces, pairs)
    keep = np.asarray(measurement.distance) >= np.asarray(measurement.distance)[0] + skip_m
    out = {}
    for k, (label, _, _) in enumerate(axles):
        t, e = true_ltr[keep, k], est_ltr[keep, k]
        ok = np.isfinite(t) & np.isfinite(e)
        out[label] = {"rms_error": float(np.sqrt(np.mean((e[ok] - t[ok]) ** 2))),
                      "true_peak": _peak(t), "estimated_peak": _peak(e)}
    return out


def _peak(ltr: np.ndarray) -> float:
    finite = ltr[np.isfinite(ltr)]
    return float(finite[np.argmax(np.abs(finite))]) if finite.size else float("nan")
