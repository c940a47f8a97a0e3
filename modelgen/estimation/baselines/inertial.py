"""The inertial profiler (General Motors Research / Spangler and Kelly's method).

Per measured track, a body-mounted accelerometer and a laser height sensor beside it, both above
the wheel's track. The accelerometer integrated twice gives the body point's height h(t); the
laser gives that point's height above the road, l(t) = h - u; so

    u(t) = h(t) - l(t),        h(t) = double integral of a_body(t) dt^2,

which is free of any vehicle model. Double integration leaves an unknown initial velocity and
position, an accelerometer bias gives a parabola, and the noise a random walk: a quadratic fit
is removed from u over the run, then u is high-pass filtered in the distance domain (zero-phase
4th-order Butterworth, forward and backward, :func:`modelgen.metrics.spectrum.bandpass`) at
``longest_wave_m`` = 100 m, the profiler's long-wave limit. Distances come from the speed,
u is resampled onto a regular grid of the travelled distance, filtered, and sampled back at the
measurement's times. The forward-backward filter runs over the record extended at both ends
by two cut-off wavelengths (:func:`modelgen.estimation.preprocess.extend_smoothly`: a quadratic
fitted over the last three wavelengths, continued, plus the residual's odd reflection). A plain odd
reflection flips the long-wave curvature at the ends and the high-pass rings on it: on the
instrumented quarter car (class C) that left 1.3 mm of in-band error over the last 100 m and
0.18-0.43 mm over the whole drive; with the extension 0.06-0.07 mm.

Channels: per tyre w a body accelerometer above it and a laser (the ``instrumented`` suite's
``acc_body_<w>_mps2`` and ``laser_<w>_m``, or any columns a sensor file describes so).
The laser reads the road under the sensor, beside the tyre; in the simulation it sits on the
wheel's track at the axle, so it reads the road the tyre rolls on (no tyre enveloping).

Runtime-safe: NumPy and SciPy only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError, SpecError
from modelgen.estimation.baselines import BaselineEstimate
from modelgen.estimation.gaps import interpolated_measurement

Array = NDArray[np.float64]
DEFAULT_LONGEST_WAVE = 100.0
EXTENSION_FIT = 3.0  # quadratic fit over 3 cut-off wavelengths at each end
EXTENSION_PAD = 2.0  # extension of 2 cut-off wavelengths at each end


def _inputs(measurement: Any) -> tuple[str, ...]:
    from modelgen.estimation.inputs import vehicle_of

    return vehicle_of(measurement).inputs


def profiler_channels(measurement: Any) -> dict[str, tuple[str | None, str | None]]:
    """Per tyre, the measurement's body accelerometer above it and its laser (channel names,
    None where there is none), whatever the columns are called (the measurement's channel
    descriptions, else the default names)."""
    from modelgen.estimation.inputs import vehicle_of
    from modelgen.world.sensors import channel_catalog

    model = vehicle_of(measurement)
    catalog = channel_catalog(model, measurement.metadata.get("channels") or ())
    present = [catalog[n] for n in measurement.channels if n in catalog]

    def find(kind: str, w: str) -> str | None:
        return next((c.name for c in present if c.kind == kind and c.of is None and c.at == w),
                    None)

    return {w: (find("acceleration", w), find("laser", w)) for w in model.inputs}


def has_channels(measurement: Any) -> bool:
    """Whether every tyre has a body accelerometer and a laser channel."""
    return all(a and b for a, b in profiler_channels(measurement).values())


def inertial_profile(measurement: Any, *, longest_wave_m: float = DEFAULT_LONGEST_WAVE
                     ) -> BaselineEstimate:
    """The inertial profiler's road under each tyre (module doc).

    Parameters
    ----------
    measurement : Measurement
        With ``acc_body_<w>_mps2`` (m/s^2) and ``laser_<w>_m`` (m) for every tyre.
    longest_wave_m : float
        Cut-off wavelength (m) of the distance-domain high-pass.

    Returns
    -------
    BaselineEstimate
        ``u`` (N, n_u) in m.

    Raises
    ------
    DataError
        If a channel is missing or the vehicle does not move.
    SpecError
        If ``longest_wave_m`` is not positive.
    """
    from scipy.integrate import cumulative_trapezoid

    from modelgen.estimation.preprocess import extend_smoothly
    from modelgen.metrics.spectrum import bandpass

    if not (longest_wave_m > 0 and np.isfinite(longest_wave_m)):
        raise SpecError(f"longest_wave_m must be > 0 m, got {longest_wave_m!r}")
    inputs = _inputs(measurement)
    pairs = profiler_channels(measurement)
    lacking = [f"{what} above {w} ({default.format(w)})" for w, (a, b) in pairs.items()
               for what, default, name in (("a body accelerometer", "acc_body_{}_mps2", a),
                                           ("a laser", "laser_{}_m", b)) if name is None]
    if lacking:
        raise DataError(f"the inertial profiler needs per tyre a body accelerometer and a laser "
                        f"above it; missing {', '.join(lacking)}; present: "
                        f"{', '.join(measurement.channels)}")
    measurement.validate(gaps=True)
    if any(np.isnan(v).any() for v in measurement.channels.values()):
        # offline, as the observers' default bridge: each gap interpolated between its ends
        measurement = interpolated_measurement(measurement)
    time = np.asarray(measurement.time, float)
    speed = np.asarray(measurement.speed, float)
    dt = float(time[1] - time[0])
    s = cumulative_trapezoid(speed, time, initial=0.0)
    if s[-1] <= 0:
        raise DataError("the vehicle does not move: no distance to filter over")
    acc = np.column_stack([measurement.channels[pairs[w][0]] for w in inputs])
    laser = np.column_stack([measurement.channels[pairs[w][1]] for w in inputs])
    height = cumulative_trapezoid(cumulative_trapezoid(acc, dx=dt, axis=0, initial=0.0),
                                  dx=dt, axis=0, initial=0.0)
    raw = height - laser
    step = s[-1] / (s.size - 1)
    grid = step * np.arange(int(np.floor(s[-1] / step + 1e-9)) + 1)
    fit = min(grid.size, int(np.ceil(EXTENSION_FIT * longest_wave_m / step)))
    pad = min(fit - 1, int(np.ceil(EXTENSION_PAD * longest_wave_m / step)))
    ext = step * np.arange(-pad, grid.size + pad)
    u = np.empty_like(raw)
    for j in range(raw.shape[1]):
        profile = np.interp(grid, s, raw[:, j])
        profile = profile - np.polyval(np.polyfit(grid, profile, 2), grid)
        filtered = bandpass(ext, extend_smoothly(profile, pad, fit), None, longest_wave_m)
        u[:, j] = np.interp(s, grid, filtered[pad:pad + grid.size])
    return BaselineEstimate("inertial", time, np.asarray(measurement.distance, float), u, inputs,
                            metadata={"longest_wave_m": float(longest_wave_m)},
                            vehicle=str(measurement.vehicle))
