"""Baseline road-profile estimators to compare the sliding-mode observers with.

``inertial``  the inertial profiler (laser height sensor + body accelerometer per track,
              :mod:`modelgen.estimation.baselines.inertial`); needs the ``instrumented`` suite.
``akf``       augmented-state Kalman filter with the road heights as states, steady-state gain
              (:mod:`modelgen.estimation.baselines.akf`); the observers' measurement y = q.
``akf-rts``   the same filter followed by the Rauch-Tung-Striebel smoother (offline).

Each returns a :class:`BaselineEstimate` whose ``u`` has the layout of
:attr:`modelgen.estimation.estimate.Estimate.u`, so
:func:`modelgen.analysis.evaluation.accuracy` takes either.
Runtime-safe: NumPy and SciPy only (no SymPy, CasADi or the truth simulator).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError

Array = NDArray[np.float64]
BASELINES = ("inertial", "akf", "akf-rts")


@dataclass
class BaselineEstimate:
    """A baseline's road estimate, one row per sample.

    Attributes
    ----------
    method : str
        One of :data:`BASELINES`.
    time, distance : ndarray, (N,)
        s and m (front axle).
    u : ndarray, (N, n_u)
        Road height under each tyre (m), in the vehicle's input order.
    inputs : tuple of str
    q_hat, qd_hat : ndarray (N, n_q) or None
        Estimated coordinates and rates, when the method has them.
    metadata : dict
        How it was made (the method's settings, parameters, the sensor check's record).
    vehicle : str
        The vehicle's name.
    valid : ndarray (N,) bool or None
        False where a channel was missing (a gap and its margins), during the settling after
        a restart and at a standstill; None: all valid.
    """

    method: str
    time: Array
    distance: Array
    u: Array
    inputs: tuple[str, ...]
    q_hat: Array | None = None
    qd_hat: Array | None = None
    metadata: dict[str, Any] = field(default_factory=dict)
    vehicle: str = ""
    valid: NDArray[np.bool_] | None = None

    def road(self, name: str) -> Array:
        """The road height (m) under the tyre ``name``."""
        if name not in self.inputs:
            raise SpecError(f"no road input {name!r}; valid: {', '.join(self.inputs)}")
        return self.u[:, self.inputs.index(name)]


def available(measurement: Any) -> list[str]:
    """The baselines that can run on the measurement's channels, in :data:`BASELINES` order:
    the inertial profiler where every tyre has a body accelerometer and a laser, the Kalman
    filter and smoother where the reconstructability check does not say ``no``
    (:func:`modelgen.estimation.preprocess.channel_verdict`)."""
    from modelgen.errors import DataError
    from modelgen.estimation.baselines.inertial import has_channels
    from modelgen.estimation.inputs import parameters_of, vehicle_of
    from modelgen.estimation.preprocess import channel_verdict

    out = ["inertial"] if has_channels(measurement) else []
    model = vehicle_of(measurement)
    try:
        channel_verdict(measurement, model, parameters_of(measurement, model))
    except DataError:
        return out
    return out + ["akf", "akf-rts"]


def run_baseline(name: str, measurement: Any, **options: Any) -> BaselineEstimate:
    """Run the baseline ``name`` on a measurement (options go to the method's function).

    Raises
    ------
    SpecError
        For an unknown name.
    """
    if name == "inertial":
        from modelgen.estimation.baselines.inertial import inertial_profile

        return inertial_profile(measurement, **options)
    if name in ("akf", "akf-rts"):
        from modelgen.estimation.baselines.akf import akf

        return akf(measurement, smooth=name == "akf-rts", **options)
    raise SpecError(f"unknown baseline {name!r}; valid: {', '.join(BASELINES)}")


__all__ = ["BASELINES", "BaselineEstimate", "available", "run_baseline"]
