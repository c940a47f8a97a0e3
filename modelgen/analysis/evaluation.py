"""Accuracy of a road-profile estimate against the simulated truth (definitions: docs/accuracy.md).

Every metric is computed per wheel in the distance domain, along the wheel's own path:

1. The estimate and the true road height under the tyre, sampled in time, are resampled onto a
   regular grid of the wheel's path coordinate x_w(t) = s(t) - offset_w (s the front axle's
   travelled distance, offset_w the wheel's distance behind it; grid spacing the mean distance
   per sample). Samples with x_w < ``skip_m`` (default 100 m) are dropped: the start-up
   transient of the estimators and the drift removal of integrated channels live there.
2. ``rms_mm``: RMS of the error after a zero-phase Butterworth band-pass (4th order, applied
   forward and backward) to wavelengths ``band`` = 0.5-50 m, in mm. ``corr``: Pearson
   correlation of the band-passed estimate and truth. Edges: the error is faded in by a raised
   cosine over the run-in of 2 x 50 m before ``skip_m`` (so the filter neither starts on a
   kink at ``skip_m`` nor carries the estimators' start-up transients past it), the truth is
   filtered over the whole path, and the record is extended at both ends by a quadratic
   continuation plus the odd reflection of the residual (no curvature kink) about the end
   point of a line fitted to its last tenth of the longest wavelength (5 m). An estimate's
   error is noise on a smooth part: reflected about its last sample, one noise draw offsets
   the whole extension by twice its value, a step the 50 m high-pass smears back over the
   last tens of metres (on the 49 m RIVA events road a 2.2 mm last-sample error made 0.73 mm
   of a 0.22 mm RMS; lcpc-plates sta-implicit 0.099 for 0.084 mm over its first 400 m, where
   the same drive 150 m longer, its end out of reach, gives 0.084; quarter-car sta-implicit
   0.383 for 0.178). Truth and error are extended alike (a linear operation), so an estimate
   that is a multiple of the truth scores exactly.
3. ``band_db``: 10 log10(E_est / E_true) per waveband (PO 0.7-2.8 m, MO 2.8-11.3 m,
   GO 11.3-45 m by default), E the variance of the unfiltered profile in the band
   (:func:`modelgen.metrics.spectrum.waveband_energies`).
4. ``plates_err_mm``: for every plate crossed by the wheel, |h_est - h_true| in mm, with
   h = median(profile over the plate's central half) - median(profile over the metre before
   and the metre after the plate, both beyond its edge ramps), the same statistic applied to
   the estimate and to the true road (so the road texture under and beside the plate is part
   of both), each profile first smoothed by the 250 mm moving average with which profile
   software reads a profile (ASTM E1926 for the IRI: the tyre's footprint) and the reference
   windows moved out by half of it. Unsmoothed, the half-metre median reads wavelengths under
   0.5 m, outside the band every other metric scores (an observer's ringing, the sensor
   noise, the texture it cannot follow): ``plates_raw_err_mm`` keeps that statistic.

The vehicle-level figures are the means over wheels (``band_db``: the mean of the per-wheel dB
values); the plate errors of all wheels are listed in crossing order.

Runtime-safe: NumPy and SciPy only (no SymPy, CasADi or the truth simulator).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d

from modelgen.errors import DataError, SpecError
from modelgen.estimation.inputs import parameters_of, vehicle_of
from modelgen.estimation.preprocess import extend_smoothly
from modelgen.metrics.iri import BASE_LENGTH
from modelgen.metrics.spectrum import (
    WAVEBANDS,
    band_difference_db,
    bandpass,
    time_to_distance,
    waveband_energies,
)
from modelgen.runtime.core import compiled_geometry
from modelgen.world.obstacles import Plate

Array = NDArray[np.float64]
DEFAULT_SKIP_M = 100.0
DEFAULT_BAND = (0.5, 50.0)
PLATE_WINDOW_M = 1.0
#: The profile's moving average before its plate heights are read: the IRI's (ASTM E1926).
PLATE_SMOOTH_M = BASE_LENGTH
ABSOLUTE_SEGMENT_M = 100.0
END_FIT_SHARE = 0.1  # of the longest wavelength: the line the record's ends turn about


@dataclass(frozen=True)
class PlateCrossing:
    """One plate as seen by one wheel: its track and extent along the road (m)."""

    wheel: str
    start: float
    length: float
    height: float
    ramp: float = 0.0


@dataclass
class WheelAccuracy:
    """The metrics of one wheel (see the module doc); lengths in mm."""

    rms_mm: float
    corr: float
    band_db: dict[str, float]
    plates_err_mm: list[float]
    absolute_mm: float = float("nan")
    plates_raw_err_mm: list[float] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return {"rms_mm": self.rms_mm, "corr": self.corr, "band_db": dict(self.band_db),
                "plates_err_mm": list(self.plates_err_mm), "absolute_mm": self.absolute_mm,
                "plates_raw_err_mm": list(self.plates_raw_err_mm)}


@dataclass
class Accuracy:
    """Vehicle-level metrics (means over wheels) and the per-wheel figures.

    Attributes
    ----------
    rms_mm : float
        Mean over wheels of the band-passed RMS error (mm).
    corr : float
        Mean over wheels of the band-passed correlation.
    band_db : dict of str to float
        Mean over wheels of 10 log10(E_est / E_true) per waveband (dB).
    plates_err_mm : list of float
        |h_est - h_true| (mm) of every plate crossing, in wheel order, both profiles smoothed
        by :data:`PLATE_SMOOTH_M` (:func:`plate_height`).
    per_wheel : dict of str to WheelAccuracy
    metadata : dict
        Free-form context (the benchmark stores the estimator's run time, ``seconds``).
    absolute_mm : float
        Mean over wheels of the RMS of the unfiltered error, its mean removed per
        :data:`ABSOLUTE_SEGMENT_M` segment (mm): sees the sensor bias and drift the band-pass
        hides.
    plates_raw_err_mm : list of float
        The same plate errors read from the unsmoothed profiles (``smooth=0``).
    """

    rms_mm: float
    corr: float
    band_db: dict[str, float]
    plates_err_mm: list[float]
    per_wheel: dict[str, WheelAccuracy] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)
    absolute_mm: float = float("nan")
    plates_raw_err_mm: list[float] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """Plain-JSON form: the keys of the benchmark's ``estimators`` entries."""
        return {"rms_mm": self.rms_mm, "corr": self.corr, "band_db": dict(self.band_db),
                "plates_err_mm": list(self.plates_err_mm), "absolute_mm": self.absolute_mm,
                "plates_raw_err_mm": list(self.plates_raw_err_mm),
                "per_wheel": {k: v.as_dict() for k, v in self.per_wheel.items()}}


def plate_height(x: Array, z: Array, start: float, length: float,
                 window: float = PLATE_WINDOW_M, ramp: float = 0.0,
                 smooth: float = PLATE_SMOOTH_M) -> float:
    """Height (m) of a plate in a profile: median over the central half minus the median over
    ``window`` m before and after it (beyond its edge ramps, ``ramp`` m long and centred on the
    edges, and half the smoothing base), the profile first smoothed by a centred moving average
    ``smooth`` m long.

    Parameters
    ----------
    x, z : ndarray, (N,)
        Path coordinate (m, increasing, evenly spaced) and profile (m).
    start, length : float
        The plate's extent along the path (m).
    window, ramp : float
        The reference windows' length and the plate's edge-ramp length (m).
    smooth : float
        Base length (m) of the moving average (an odd number of samples, at least one);
        0 reads the profile as it is.

    Raises
    ------
    DataError
        If the windows are not covered by the profile.
    """
    margin = ramp / 2 + smooth / 2
    lo, hi = start - margin, start + length + margin
    centre = (x >= start + 0.25 * length) & (x <= start + 0.75 * length)
    beside = ((x >= lo - window) & (x < lo)) | ((x > hi) & (x <= hi + window))
    reach = window + smooth / 2  # the outer windows' ends average half a base beyond them
    if not (centre.any() and beside.any()) or x[0] > lo - reach or x[-1] < hi + reach:
        raise DataError(f"the profile ({x[0]:.2f}..{x[-1]:.2f} m) does not cover the plate at "
                        f"{start:g} m and {window:g} m either side")
    if smooth > 0 and x.size > 1:
        half = int(round(smooth / (2.0 * float(x[1] - x[0]))))
        if half > 0:  # every average lies inside the record: the filter's end mode never counts
            z = uniform_filter1d(np.asarray(z, dtype=float), 2 * half + 1, mode="nearest")
    return float(np.median(z[centre]) - np.median(z[beside]))


def vehicle_wheels(measurement: Any) -> list[tuple[str, str, float]]:
    """(input name, track, offset behind the front axle m) of every tyre of a drive."""
    model = vehicle_of(measurement)
    geometry = compiled_geometry(model, parameters_of(measurement, model))
    return [(name, track, float(offset)) for name, track, offset in
            zip(geometry.inputs, geometry.tracks, geometry.offsets, strict=True)]


def scenario_plates(measurement: Any) -> list[Plate]:
    """The :class:`~modelgen.world.obstacles.Plate` obstacles a measurement records."""
    records = measurement.metadata.get("obstacles") or []
    fields = ("height", "length", "start", "track", "ramp")
    return [Plate(*(r[k] for k in fields)) for r in records if r.get("type") == "Plate"]


def _crossings(plates: Sequence[Any], name: str, track: str) -> list[PlateCrossing]:
    return [PlateCrossing(name, float(p.start), float(p.length), float(p.height),
                          float(getattr(p, "ramp", 0.0)))
            for p in plates if p.track in (track, "both")]


def _bandpassed(x: Array, z: Array, band: tuple[float, float]) -> Array:
    """Zero-phase band-pass of a whole path (metrics.spectrum.bandpass) over the record
    extended at both ends by twice the longest wavelength
    (:func:`modelgen.estimation.preprocess.extend_smoothly`, turning about a line over
    ``END_FIT_SHARE`` of the longest wavelength), so that neither pass starts inside the
    record, on a curvature kink or on a step."""
    dx = float(x[1] - x[0])
    fit = min(x.size, int(np.ceil(3.0 * band[1] / dx)))
    pad = min(fit - 1, int(np.ceil(2.0 * band[1] / dx)))
    ends = int(np.clip(round(END_FIT_SHARE * band[1] / dx), 2, fit))
    grid = x[0] + dx * np.arange(-pad, x.size + pad)
    return bandpass(grid, extend_smoothly(z, pad, fit, end_samples=ends), band[0],
                    band[1])[pad:pad + x.size]


def _wheel_metrics(x: Array, est: Array, true: Array, skip_m: float,
                   band: tuple[float, float], bands: Any,
                   crossings: Sequence[PlateCrossing]) -> WheelAccuracy:
    keep = x >= skip_m
    if keep.sum() < 16:
        raise DataError(f"less than 16 samples beyond the skipped first {skip_m:g} m of the path")
    xs, e, t = x[keep], est[keep], true[keep]
    # The error is faded in over the run-in before skip_m (raised cosine): the filter starts
    # smoothly at the first evaluated sample, and transients from the start of the estimate
    # do not leak past skip_m through the long-wave corner's slow decay.
    runin = min(skip_m - x[0], 2.0 * band[1])
    fade = np.clip((x - (skip_m - runin)) / runin, 0.0, 1.0) if runin > 0 else np.ones_like(x)
    fade = 0.5 - 0.5 * np.cos(np.pi * fade)
    bt = _bandpassed(x, true, band)
    err = _bandpassed(x, fade * (est - true), band)[keep]
    be, bt = bt[keep] + err, bt[keep]
    rms = float(np.sqrt(np.mean(err**2)) * 1e3)
    corr = float(np.corrcoef(be, bt)[0, 1]) if np.std(be) > 0 and np.std(bt) > 0 else 0.0
    band_db = band_difference_db(waveband_energies(xs, e, bands), waveband_energies(xs, t, bands))
    plates, raw = ([abs(plate_height(xs, e, c.start, c.length, ramp=c.ramp, smooth=smooth)
                        - plate_height(xs, t, c.start, c.length, ramp=c.ramp, smooth=smooth))
                    * 1e3 for c in crossings] for smooth in (PLATE_SMOOTH_M, 0.0))
    return WheelAccuracy(rms, corr, band_db, plates, absolute_error_mm(xs, e - t), raw)


def absolute_error_mm(x: Array, err: Array, segment_m: float = ABSOLUTE_SEGMENT_M) -> float:
    """RMS (mm) of an unfiltered error along a path after removing its mean per segment of
    ``segment_m`` metres (a profile's level is arbitrary per segment; its slope and drift
    within a segment are not)."""
    seg = np.floor((x - x[0]) / segment_m).astype(np.int64)
    means = np.bincount(seg, weights=err) / np.bincount(seg)
    return float(np.sqrt(np.mean((err - means[seg]) ** 2)) * 1e3)


def accuracy(estimate: Any, measurement: Any, *, truth_u: Array | None = None,
             wheels: Sequence[tuple[str, str, float]] | None = None,
             plates: Sequence[Any] | None = None, skip_m: float = DEFAULT_SKIP_M,
             band: tuple[float, float] = DEFAULT_BAND,
             wavebands: str | Sequence[tuple[str, float, float]] = "po-mo-go",
             spacing: float | None = None) -> Accuracy:
    """The accuracy metrics of a road estimate (module doc; docs/accuracy.md).

    Parameters
    ----------
    estimate : Estimate, object with ``.u`` (N, n_u), or ndarray (N, n_u)
        Road height under each tyre (m) at the measurement's samples, in input order.
    measurement : Measurement
        Time, speed and (unless ``truth_u`` is given) the simulated truth.
    truth_u : ndarray (N, n_u), optional
        The true road under each tyre (m); default ``measurement.truth.u``.
    wheels : sequence of (name, track, offset m), optional
        Default: the vehicle's layout for the measurement's parameter set.
    plates : sequence of Plate, optional
        Default: the plates of the measurement's named scenario (none for other data).
    skip_m : float
        Path length (m) dropped at the start of each wheel's path.
    band : (float, float)
        Shortest and longest wavelength (m) of the band-pass of ``rms_mm`` and ``corr``.
    wavebands : preset name or sequence of (name, shortest m, longest m)
        The bands of ``band_db`` (:data:`modelgen.metrics.spectrum.WAVEBANDS`).
    spacing : float, optional
        Distance step (m) of the resampling; default the mean distance per sample.

    Returns
    -------
    Accuracy

    Raises
    ------
    DataError
        Without a truth, on shape mismatches or when a path is too short.
    SpecError
        On invalid bands.
    """
    u = np.asarray(getattr(estimate, "u", estimate), dtype=float)
    if truth_u is None:
        if getattr(measurement, "truth", None) is None:
            raise DataError("the measurement carries no truth; pass truth_u to evaluate it")
        truth_u = measurement.truth.u
    truth = np.asarray(truth_u, dtype=float)
    if u.ndim == 1:
        u = u[:, None]
    if truth.ndim == 1:
        truth = truth[:, None]
    if u.shape != truth.shape or u.shape[0] != len(measurement.time):
        raise DataError(f"estimate {u.shape} and truth {truth.shape} must both have shape "
                        f"(N={len(measurement.time)}, n_u)")
    if not np.all(np.isfinite(u)):
        raise DataError("the estimate holds NaN or infinite values")
    if not (0 < band[0] < band[1]):
        raise SpecError(f"band must be (shortest, longest) wavelengths with 0 < shortest < "
                        f"longest, got {band}")
    bands = WAVEBANDS[wavebands] if isinstance(wavebands, str) and wavebands in WAVEBANDS \
        else wavebands
    wheels = vehicle_wheels(measurement) if wheels is None else list(wheels)
    if len(wheels) != u.shape[1]:
        raise DataError(f"{len(wheels)} wheels for {u.shape[1]} estimated road inputs")
    plates = scenario_plates(measurement) if plates is None else list(plates)
    time, speed = np.asarray(measurement.time, float), np.asarray(measurement.speed, float)
    if spacing is None:
        spacing = float(np.mean(speed)) * float(time[1] - time[0])
    per_wheel, all_plates = {}, []
    for j, (name, track, offset) in enumerate(wheels):
        x, both = time_to_distance(time, np.column_stack([u[:, j], truth[:, j]]), speed, spacing,
                                   start=-offset)
        res = _wheel_metrics(x, both[:, 0], both[:, 1], skip_m, band, bands,
                             _crossings(plates, name, track))
        per_wheel[name] = res
        all_plates += res.plates_err_mm
    rows = list(per_wheel.values())
    names = list(rows[0].band_db)
    return Accuracy(float(np.mean([r.rms_mm for r in rows])),
                    float(np.mean([r.corr for r in rows])),
                    {b: float(np.mean([r.band_db[b] for r in rows])) for b in names},
                    all_plates, per_wheel,
                    absolute_mm=float(np.mean([r.absolute_mm for r in rows])),
                    plates_raw_err_mm=[v for r in rows for v in r.plates_raw_err_mm])


def summarize(results: Mapping[str, Accuracy | str]) -> str:
    """A fixed-width table of several estimators' metrics, one line each, in the given order.

    A string value (an estimator that failed, e.g. diverged) is printed as its message.
    """
    scored = [r for r in results.values() if isinstance(r, Accuracy)]
    bands = list(scored[0].band_db) if scored else []
    head = f"{'estimator':<22}{'rms_mm':>9}{'corr':>8}" + "".join(f"{b + '_dB':>8}"
                                                                  for b in bands)
    lines = [head + "  plates_err_mm"]
    for name, r in results.items():
        if not isinstance(r, Accuracy):
            lines.append(f"{name:<22}{str(r)}")
            continue
        plates = " ".join(f"{p:.2f}" for p in r.plates_err_mm) or "-"
        lines.append(f"{name:<22}{r.rms_mm:9.3f}{r.corr:8.4f}" +
                     "".join(f"{r.band_db[b]:8.2f}" for b in bands) + f"  {plates}")
    return "\n".join(lines)
