"""Band-limited motion for the equation-error fit: q, q', q'' (and the road u, u' when known).

The fit uses the vehicle's linear equations M q'' + B q' + K q = C u + D u' sample by sample,
so it needs the coordinates with their first two derivatives. q comes from the sensor channels
through :func:`modelgen.estimation.preprocess.measured_coordinates` (direct, or from integrated
accelerations and deflections); every signal then goes through the same zero-phase Butterworth
band-pass (``band`` Hz, 4th order, forward and backward) and is differentiated. A linear
time-invariant filter applied to every term keeps the equations true, so
the band only chooses where the fit looks: above the drift removal of integrated channels,
below the frequencies where sensor noise dominates the differentiated signals. The
derivatives are five-point central differences (:func:`derivatives`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from modelgen.errors import DataError, SpecError
from modelgen.estimation.gaps import interpolated_measurement
from modelgen.estimation.inputs import vehicle_of
from modelgen.estimation.preprocess import measured_coordinates
from modelgen.model.parameters import ParameterSet

Array = NDArray[np.float64]
DEFAULT_BAND_HZ = (0.5, 20.0)
EDGE_S = 1.0  # dropped at each end: the zero-phase filter's start-up
#: The upper band edges an automatic band tries, highest first (:func:`noise_limited_band`).
UPPER_EDGES_HZ = (20.0, 14.0, 10.0, 7.0, 5.0, 3.5, 2.5)
#: The largest share of an excited coordinate's band-limited q'' variance its differentiated
#: sensor noise may take. Noise in the regressors biases an equation-error fit towards zero by
#: about that share (errors in variables): measured on lcpc-plates' `paper` suite, where the
#: body coordinates' share is 5-18 % at 20 Hz, 0.3-1.1 % at 10 Hz and 0.02-0.04 % at 5 Hz,
#: the suspension came out 13-25 %, 1.5-2.7 % and 0.1-0.6 % low.
NOISE_SHARE = 1e-3
#: A coordinate whose q'' is at least this share noise even at the lowest edge is not excited
#: (a yaw no sensor sees): it does not limit the band.
UNEXCITED_SHARE = 0.5
#: Seconds of each drive (from its middle) the band choice looks at: noise and excitation are
#: properties of the sensors and the road class, so a long drive need not be filtered seven
#: times whole.
BAND_PROBE_S = 120.0


@dataclass(frozen=True)
class Motion:
    """One drive's band-limited motion, edges dropped.

    Attributes
    ----------
    q, qd, qdd : (N, n_q)  m or rad, per s, per s^2
    u, ud : (N, n_u) or None  m, m/s (the known road)
    source : str
    dt : float, s
    """

    q: Array
    qd: Array
    qdd: Array
    u: Array | None
    ud: Array | None
    source: str
    dt: float

    def stacked(self) -> Array:
        """z_k = [q''; q'; q; u; u'] per row: (N, 3 n_q (+ 2 n_u))."""
        parts = [self.qdd, self.qd, self.q]
        if self.u is not None:
            parts += [self.u, self.ud]
        return np.hstack(parts)


def _bandpassed(x: Array, dt: float, band: tuple[float, float]) -> Array:
    nyquist = 0.5 / dt
    if not (0 < band[0] < band[1] < nyquist):
        raise SpecError(f"band must be 0 < low < high < {nyquist:g} Hz (Nyquist), got {band}")
    sos = butter(4, [band[0], band[1]], btype="bandpass", fs=1.0 / dt, output="sos")
    return sosfiltfilt(sos, x, axis=0)


def derivatives(x: Array, dt: float) -> tuple[Array, Array]:
    """First and second derivatives (N, ...) by five-point central differences: relative error
    of order (omega dt)^4 / 30, 1e-6 at 10 Hz and 1 kHz (three-point differences leave
    (omega dt)^2 / 6, a 0.1 % bias on the dampings). The two samples at each end are copied
    from their neighbours (the edges are dropped anyway)."""
    d1 = np.empty_like(x)
    d2 = np.empty_like(x)
    d1[2:-2] = (-x[4:] + 8.0 * x[3:-1] - 8.0 * x[1:-3] + x[:-4]) / (12.0 * dt)
    d2[2:-2] = (-x[4:] + 16.0 * x[3:-1] - 30.0 * x[2:-2] + 16.0 * x[1:-3] - x[:-4]) / \
        (12.0 * dt * dt)
    for d in (d1, d2):
        d[:2], d[-2:] = d[2], d[-3]
    return d1, d2


def drive_motion(meas: object, params: ParameterSet, band: tuple[float, float] = DEFAULT_BAND_HZ,
                 road: Array | None = None) -> Motion:
    """The band-limited motion of one measurement.

    Parameters
    ----------
    meas : Measurement
    params : ParameterSet
        The start values (the geometry the channels are read with).
    band : (low, high) Hz
    road : (N, n_u) m, optional
        The road under each tyre at the samples, when known.

    Raises
    ------
    DataError
        If the drive is shorter than twice the edges plus 2 s, or the road has the wrong shape.
    """
    model = vehicle_of(meas)
    dt = float(meas.dt)
    edge = int(round(EDGE_S / dt))
    if len(meas) < 2 * edge + int(2.0 / dt):
        raise DataError(f"{meas.metadata.get('source', 'the drive')}: {len(meas) * dt:.1f} s "
                        f"is too short to identify from (at least {2 * EDGE_S + 2:g} s)")
    # gaps: the fit's filters need whole records (the samples are few; the fit is global)
    whole = interpolated_measurement(meas)
    q = _bandpassed(measured_coordinates(whole, model, params), dt, band)
    qd, qdd = derivatives(q, dt)
    u = ud = None
    if road is not None:
        road = np.asarray(road, dtype=np.float64)
        if road.shape != (len(meas), len(model.inputs)):
            raise DataError(f"the known road has shape {road.shape}, expected "
                            f"({len(meas)}, {len(model.inputs)})")
        u = _bandpassed(road, dt, band)
        ud = derivatives(u, dt)[0][edge:-edge]
        u = u[edge:-edge]
    keep = slice(edge, -edge)
    return Motion(q[keep], qd[keep], qdd[keep], u, ud,
                  str(meas.metadata.get("source") or meas.metadata.get("scenario", "drive")), dt)


def noise_limited_band(measurements: Sequence[object], params: ParameterSet,
                       coordinates: Sequence[int], low: float = DEFAULT_BAND_HZ[0]
                       ) -> tuple[float, float]:
    """The band (``low``, high) Hz whose upper edge is the highest of :data:`UPPER_EDGES_HZ`
    at which the sensor noise differentiated into q'' stays below :data:`NOISE_SHARE` of the
    band-limited q'' of every excited coordinate in ``coordinates`` (indices into q), on every
    drive.

    The noise of each coordinate is estimated from the data
    (:func:`~modelgen.estimation.noise.estimated_sigmas`: white noise of displacement
    sensors; coordinates integrated from accelerometers come out nearly noise-free, so they
    keep the widest band) and its share in q'' measured by passing unit white noise through
    the same band-pass and differences, over at most :data:`BAND_PROBE_S` from the middle of
    each drive. Edges above 0.4 x the sample rate are skipped; when no edge qualifies, the
    lowest.
    """
    from modelgen.estimation.noise import estimated_sigmas

    edges = [f for f in UPPER_EDGES_HZ if f > 2.0 * low]
    for meas in measurements:
        dt = float(meas.dt)  # type: ignore[attr-defined]
        edges = [f for f in edges if f < 0.4 / dt]
    if not edges:
        raise SpecError(f"no upper band edge among {UPPER_EDGES_HZ} Hz above twice the lower "
                        f"edge {low:g} Hz and below 0.4 x the sample rate")
    worst = np.zeros(len(edges))
    for meas in measurements:
        model = vehicle_of(meas)
        dt = float(meas.dt)  # type: ignore[attr-defined]
        whole = interpolated_measurement(meas)
        q = measured_coordinates(whole, model, params)[:, list(coordinates)]
        probe = int(round(BAND_PROBE_S / dt))
        if len(q) > probe:
            start = (len(q) - probe) // 2
            q = q[start:start + probe]
        edge = int(round(EDGE_S / dt))
        if len(q) <= 2 * edge + 8:
            continue  # too short to judge: drive_motion refuses it with the reason
        sigma = estimated_sigmas(q)
        white = np.random.default_rng(0).standard_normal(min(len(q), 200_000))
        shares = []
        for high in edges:
            keep = slice(edge, -edge)
            signal = derivatives(_bandpassed(q, dt, (low, high)), dt)[1][keep].var(axis=0)
            unit = derivatives(_bandpassed(white, dt, (low, high)), dt)[1][keep].var()
            with np.errstate(divide="ignore", invalid="ignore"):
                shares.append(np.where(signal > 0, sigma**2 * unit / signal, np.inf))
        excited = shares[-1] < UNEXCITED_SHARE
        worst = np.maximum(worst, [float(np.max(s[excited], initial=0.0)) for s in shares])
    chosen = next((f for f, w in zip(edges, worst, strict=True) if w <= NOISE_SHARE), edges[-1])
    return (float(low), float(chosen))
