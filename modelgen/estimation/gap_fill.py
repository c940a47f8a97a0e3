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
at it, each piece's long-wave trend is undetermined at its ends. Filled, the logger corpus's
0.5 s gap scores as the clean drive there (0.12 mm band-passed over the 2 s around it, clean
0.10 mm, sta-implicit): the filled rows are data, valid, as rows whose coordinates the other
channels determine (their y is not missing).

A fit that explains less than :data:`MIN_EXPLAINED` of the channel's variance (channels that
do not see the coordinate's zero dynamics) fills nothing: the integration is then split at the
gap (:func:`modelgen.estimation.preprocess.long_gaps`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
#: The share of the channel's variance the fit must explain to fill a gap. The quarter car's
#: body accelerometer from its deflection sensor explains 0.9994 at 1 kHz on a class C road
#: at 36 km/h (the rest is the accelerometer's own 0.02 m/s^2 noise, which no fit predicts;
#: 0.988 with the derivatives low-passed at 20 Hz only, which cuts the wheel hop's share); a
#: channel unrelated to the others explains about 0.
MIN_EXPLAINED = 0.98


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
    cutoff_hz : float, Hz: the lowest low-pass of the derivatives tried (the fit takes the
        best of it and four octaves above, below 0.4 / dt).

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
    seen = ~lost[:, others].any(axis=1)
    train = seen & ~lost[:, k]
    target = gap & seen
    if not target.any():
        return out, none, 0.0
    var = float(np.var(out[train])) if train.any() else 0.0
    best = None
    # the derivatives' low-pass: the fit's own choice among octaves above the shortest
    # wave's frequency (too low cuts the body's response to the wheel hop, too high lets
    # the differentiated sensor noise in)
    for f in sorted({min(cutoff_hz * 2.0 ** i, 0.4 / dt) for i in range(5)}):
        sos = butter(4, f, fs=1.0 / dt, output="sos")
        features = [np.ones(n_rows)]
        for j in others:
            v = values[:, j]
            if integrated[j]:
                features.append(v)
                continue
            rate = np.gradient(sosfiltfilt(sos, v), dt)
            features += [v, rate, np.gradient(rate, dt)]
        F = np.column_stack(features)
        if train.sum() < 10 * F.shape[1] or var <= 0:
            return out, none, 0.0
        scale = np.maximum(np.abs(F[train]).max(axis=0), 1e-300)  # columns of unlike units
        coef, *_ = np.linalg.lstsq(F[train] / scale, out[train], rcond=None)
        fit = (F / scale) @ coef
        explained = 1.0 - float(np.var(out[train] - fit[train])) / var
        if best is None or explained > best[0]:
            best = (explained, fit)
    explained, fit = best
    if explained < MIN_EXPLAINED:
        return out, none, explained
    out[target] = fit[target]
    return out, target, explained
