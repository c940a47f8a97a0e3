"""An accelerometer's long gap filled from the other channels, before it is integrated.

A gap in one accelerometer while the other channels still record is not a gap in what the
vehicle did: a coordinate's acceleration along a row of the model that no road input drives
(its zero dynamics, :class:`~modelgen.estimation.preprocess.ZeroDynamics`) is a fixed linear
combination of the other coordinates' positions, rates and accelerations. The quarter car's
body row is m_b z_b'' = -k_s d - c_s d': its body accelerometer is the deflection sensor's
value and rate times constants. So over the rows where the channel is present the channel is
regressed (least squares) on the other channels' values and their smoothed first and second
derivatives (an integrated channel on its values only), and the fit predicts it in its gap;
the vehicle's parameters are not needed, and a model that is off does not bias the bridge.

Integrated twice, the filled acceleration carries the velocity and height of the body
across the gap: interpolated linearly instead, the gap's end values are held across it
(0.5 s of a body accelerometer on a class C road: up to 210 mm over +-5 s around it); split
at it, each piece's long-wave trend is undetermined at its ends (several mm over the seconds
next to it). The rows stay marked missing (the estimate does not count them valid): the fill
is a bridge for the integrators, not a measurement.

A fit that explains less than :data:`MIN_EXPLAINED` of the channel's variance (channels that
do not see the coordinate's zero dynamics) fills nothing: the integration is then split at the
gap (:func:`modelgen.estimation.preprocess.long_gaps`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
#: The share of the channel's variance the fit must explain to fill a gap. The quarter car's
#: body accelerometer from its deflection sensor explains 0.988 at 1 kHz on a class C road at
#: 36 km/h (the rest is mostly the accelerometer's own 0.02 m/s^2 noise, which no fit
#: predicts); a channel unrelated to the others explains about 0.
MIN_EXPLAINED = 0.95


def filled_from_others(values: Array, lost: NDArray[np.bool_], gap: NDArray[np.bool_],
                       integrated: tuple[bool, ...], k: int, dt: float, cutoff_hz: float
                       ) -> tuple[Array, NDArray[np.bool_], float]:
    """Channel ``k``'s values (N,) with its rows ``gap`` predicted from the other channels.

    Parameters
    ----------
    values : (N, n) the channels, SI, their short gaps interpolated.
    lost : (N, n) bool, where each channel was missing.
    gap : (N,) bool, the rows of channel ``k`` to fill (its long gaps).
    integrated : (n,) whether each channel is an acceleration (used by value only).
    k : int, the channel to fill.
    dt : float, s.
    cutoff_hz : float, Hz: the low-pass of the derivatives (below the Nyquist frequency).

    Returns
    -------
    values : (N,) channel ``k``, filled where the fit holds (the other channels present).
    filled : (N,) bool, the rows filled.
    explained : float, the share of the variance the fit explains (0 when nothing is fitted).
    """
    from scipy.signal import butter, sosfiltfilt

    n_rows = values.shape[0]
    out = np.array(values[:, k], dtype=np.float64)
    none = np.zeros(n_rows, dtype=bool)
    others = [j for j in range(values.shape[1]) if j != k]
    if not others or n_rows < 30:
        return out, none, 0.0
    sos = butter(4, min(cutoff_hz, 0.4 / dt), fs=1.0 / dt, output="sos")
    features = [np.ones(n_rows)]
    for j in others:
        v = values[:, j]
        if integrated[j]:
            features.append(v)
            continue
        smooth = sosfiltfilt(sos, v)
        rate = np.gradient(smooth, dt)
        features += [v, rate, np.gradient(rate, dt)]
    F = np.column_stack(features)
    seen = ~lost[:, others].any(axis=1)
    train = seen & ~lost[:, k]
    target = gap & seen
    if train.sum() < 10 * F.shape[1] or not target.any():
        return out, none, 0.0
    scale = np.maximum(np.abs(F[train]).max(axis=0), 1e-300)  # columns of unlike units
    coef, *_ = np.linalg.lstsq(F[train] / scale, out[train], rcond=None)
    fit = (F / scale) @ coef
    var = float(np.var(out[train]))
    explained = 1.0 - float(np.var(out[train] - fit[train])) / var if var > 0 else 0.0
    if explained < MIN_EXPLAINED:
        return out, none, explained
    out[target] = fit[target]
    return out, target, explained
