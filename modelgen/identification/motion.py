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
