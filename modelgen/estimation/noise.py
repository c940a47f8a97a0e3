"""The measurement noise of y, estimated from the data.

White noise n of standard deviation sigma has a third difference of variance 20 sigma^2 (the
binomial weights 1, 3, 3, 1). The vehicle's own motion contributes q''' dt^3 to it, which at
1 kHz is orders of magnitude below the noise of any displacement sensor (a wheel hopping at
12 Hz with 1 mm amplitude: 4e-7 m against 2e-4 m for 0.05 mm of noise). So sigma is the third
difference's robust scale over sqrt(20): the median absolute deviation times 1.4826, which
plates, potholes and gaps (NaN, ignored) do not move.

For a coordinate made from integrated accelerations the noise is not white; the estimate is
then the noise seen from one sample to the next, which is what the switching gains must cover
(:mod:`modelgen.estimation.gain_design`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
MAD_TO_SIGMA = 1.4826  # 1 / Phi^-1(3/4): the MAD of a normal variable is 0.6745 sigma


def estimated_sigmas(Y: Array) -> Array:
    """The noise std of each column of y (N, n_q), in its unit (m or rad); NaN rows ignored.

    Returns zeros for a column with fewer than 8 finite third differences.
    """
    d3 = np.diff(np.asarray(Y, dtype=np.float64), 3, axis=0)
    out = np.zeros(d3.shape[1])
    for j in range(d3.shape[1]):
        col = d3[np.isfinite(d3[:, j]), j]
        if col.size >= 8:
            out[j] = MAD_TO_SIGMA * np.median(np.abs(col - np.median(col))) / np.sqrt(20.0)
    return out
