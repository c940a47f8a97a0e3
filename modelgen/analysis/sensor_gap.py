"""The truth-free score of a road estimate: the vehicle model over it against the sensors.

The validation of Imine et al. (Vehicle System Dynamics 44(4), 2006) without a reference
profile: the estimated road under each tyre is fed to the vehicle model (the nonlinear truth
simulator, :func:`modelgen.world.simulation.integrate`, with the estimator's own parameters),
every sensor channel of the measurement is predicted from the simulated motion (the channel's
kind and position, its logger's pre-filter; no noise), and the gap ``measured - predicted`` is
summarised per channel after a run-in:

- ``rms``: RMS of the gap, in the channel's unit;
- ``std``: its standard deviation (the gap without its mean: a sensor offset or a static
  deflection the estimate cannot explain does not count);
- ``relative``: ``std`` over the standard deviation of the measured channel (0 a perfect
  prediction, 1 no better than the channel's mean);
- ``noise``: the channel's stated noise sigma when the measurement states one, the floor ``std``
  cannot go below;
- ``excited``: whether the road moves the channel at all: the prediction's standard deviation is
  at least a tenth of the measured one and, with a stated noise, the measured one at least twice
  the noise (a full car's yaw channels are pure noise on a straight drive).

The ``score`` of an estimate is the median of the excited channels' ``relative`` gaps. The road
rate the model needs is the central difference of the estimated road. The run-in (default the first
100 m, at most a fifth of the drive) is left out: the simulation starts at rest at static
equilibrium and the estimators need their own start-up.

It is the only score a real recording has, and it is a score of the road *and* the model
together: a wrong parameter set raises the gaps even under a perfect road.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from modelgen.errors import DataError
from modelgen.estimation.inputs import parameters_of, vehicle_of
from modelgen.estimation.preprocess import channel_sigmas
from modelgen.world.sensors import apply_prefilter, channel_catalog, clean_signal
from modelgen.world.simulation import integrate

__all__ = ["ChannelGap", "SensorGap", "after_run_in", "predicted_channels", "sensor_gap"]

DEFAULT_RUN_IN_M = 100.0


@dataclass(frozen=True)
class ChannelGap:
    """The gap between one measured channel and its prediction (module doc); channel units."""

    rms: float
    std: float
    relative: float
    noise: float | None = None
    excited: bool = True

    def as_dict(self) -> dict[str, float | bool | None]:
        """Plain-JSON form."""
        return {"rms": self.rms, "std": self.std, "relative": self.relative,
                "noise": self.noise, "excited": self.excited}


@dataclass
class SensorGap:
    """The truth-free score of one estimate.

    Attributes
    ----------
    score : float
        Median over the excited channels of the relative gap (dimensionless, lower is better).
    channels : dict of str to ChannelGap
        Per measured channel, in the measurement's column order.
    run_in_s : float
        Time left out at the start (s).
    """

    score: float
    channels: dict[str, ChannelGap] = field(default_factory=dict)
    run_in_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return {"score": self.score, "run_in_s": self.run_in_s,
                "channels": {k: v.as_dict() for k, v in self.channels.items()}}

    @classmethod
    def from_dict(cls, value: Mapping[str, Any]) -> SensorGap:
        """The inverse of :meth:`as_dict` (e.g. from a metrics JSON or an estimate's header)."""
        try:
            channels = {str(k): ChannelGap(float(c["rms"]), float(c["std"]),
                                           float(c["relative"]),
                                           None if c.get("noise") is None else float(c["noise"]),
                                           bool(c.get("excited", True)))
                        for k, c in dict(value.get("channels") or {}).items()}
            return cls(float(value["score"]), channels, float(value.get("run_in_s", 0.0)))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise DataError(f"not a sensor gap record ({exc!r}): keys score, run_in_s and "
                            "channels {name: {rms, std, relative, noise, excited}}") from None


def after_run_in(distance: np.ndarray, run_in_m: float = DEFAULT_RUN_IN_M) -> np.ndarray:
    """The samples (N,) bool past the run-in: ``run_in_m`` of travel, at most a fifth of it."""
    travelled = np.asarray(distance, dtype=float) - float(distance[0])
    return travelled >= min(float(run_in_m), 0.2 * float(travelled[-1]))


def _road_rate(u: np.ndarray, dt: float) -> np.ndarray:
    return np.gradient(u, dt, axis=0)


def predicted_channels(estimate: Any, measurement: Any, params: Any = None
                       ) -> dict[str, np.ndarray]:
    """Every channel of the measurement as the vehicle model predicts it over the estimated road.

    Parameters
    ----------
    estimate : Estimate, BaselineEstimate or ndarray (N, n_u)
        The road under each tyre (m) at the measurement's samples, in the vehicle's input order.
    measurement : Measurement
    params : str, path or ParameterSet, optional
        The vehicle's parameters; default the measurement's (as the estimators take them).

    Returns
    -------
    dict of channel name to ndarray (N,)
        The channels of the measurement that describe a motion of the vehicle (every kind the
        sensor files know), in its column order; others (e.g. a GPS column) are left out.
    """
    model = vehicle_of(measurement)
    pset = parameters_of(measurement, model, params)
    if model.speed_parameter:
        pset = pset.replace(**{model.speed_parameter: float(np.mean(measurement.speed))})
    u = np.asarray(getattr(estimate, "u", estimate), dtype=float)
    n = len(measurement.time)
    if u.shape != (n, len(model.inputs)):
        raise DataError(f"the estimated road has shape {u.shape}; the vehicle model needs "
                        f"({n}, {len(model.inputs)}): one column per input "
                        f"{', '.join(model.inputs)}")
    if not np.all(np.isfinite(u)):
        raise DataError("the estimated road holds NaN or infinite values: nothing to drive over")
    dt = measurement.dt
    truth = integrate(model, pset, u, _road_rate(u, dt), dt)
    catalog = channel_catalog(model, measurement.metadata.get("channels") or ())
    out = {}
    for name in measurement.channels:
        ch = catalog.get(name)
        if ch is None:
            continue
        signal = clean_signal(model, ch, truth, pset.values)
        out[name] = apply_prefilter(signal, ch.prefilter, dt) if ch.prefilter else signal
    return out


def sensor_gap(estimate: Any, measurement: Any, params: Any = None, *,
               run_in_m: float = DEFAULT_RUN_IN_M) -> SensorGap:
    """The truth-free score of an estimate (module doc).

    Parameters
    ----------
    estimate : Estimate, BaselineEstimate or ndarray (N, n_u)
        Road height under each tyre (m) at the measurement's samples.
    measurement : Measurement
    params : str, path or ParameterSet, optional
        Default the measurement's parameters.
    run_in_m : float
        Distance (m) left out at the start; at most a fifth of the drive.

    Returns
    -------
    SensorGap

    Raises
    ------
    DataError
        When the measurement has no channel the model can predict, or the road has the wrong
        shape or non-finite values.
    """
    predicted = predicted_channels(estimate, measurement, params)
    if not predicted:
        raise DataError(f"no channel of the measurement ({', '.join(measurement.channels)}) is "
                        "a motion the vehicle model predicts: no truth-free score")
    keep = after_run_in(measurement.distance, run_in_m)
    sigmas = channel_sigmas(measurement)
    gaps = {}
    for name, pred in predicted.items():
        meas = np.asarray(measurement.channels[name], dtype=float)[keep]
        there = ~np.isnan(meas)  # a gap in the recording is no evidence either way
        meas, gap = meas[there], (meas - pred[keep])[there]
        spread, std, noise = float(np.std(meas)), float(np.std(gap)), sigmas.get(name)
        excited = bool(np.std(pred[keep][there]) >= 0.1 * spread > 0) and (
            noise is None or spread > 2.0 * noise)
        gaps[name] = ChannelGap(float(np.sqrt(np.mean(gap**2))), std,
                                std / spread if spread > 0 else float("inf"), noise, excited)
    scored = [g.relative for g in gaps.values() if g.excited] or \
        [g.relative for g in gaps.values()]
    t = np.asarray(measurement.time, dtype=float)
    first = int(np.argmax(keep))
    return SensorGap(float(np.median(scored)), gaps, float(t[first] - t[0]))
