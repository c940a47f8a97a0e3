"""The largest Lyapunov exponent of an observer's discrete map along a drive.

An observer step x_k = F(x_(k-1), y_k) driven by a recorded y is a non-autonomous map; its
largest Lyapunov exponent says whether two runs that start a hair apart converge (negative:
the map contracts, round-off and a different libm are forgotten, compiled core and reference
agree over whole drives) or drift apart (positive: the trajectory is chaotic and a 1-ulp change
grows by e every 1/lambda samples until it saturates).

Measured by Benettin's method on the compiled core: the drive is run from x and from
x + delta (delta of relative size :data:`SEPARATION` along a random direction), and after every
``renormalize`` samples the separation's growth is logged and the perturbed state put back at
that relative distance along the current separation. The exponent is the mean log growth per
sample; the first ``skip_s`` seconds (the observer converging from its start) are not counted.
Implicit schemes are Lipschitz maps (the sign is resolved by a projection), so the finite
separation measures their tangent map; explicit schemes switch discontinuously and are not
meant to be measured this way.
"""

from __future__ import annotations

from typing import Any

import numpy as np

SEPARATION = 1e-9


def largest_exponent(observer: Any, measurement: Any, renormalize: int = 10,
                     skip_s: float = 1.0, seed: int = 0) -> float:
    """The largest Lyapunov exponent (1/sample) of ``observer`` on ``measurement``.

    Parameters
    ----------
    observer : Observer
    measurement : Measurement
    renormalize : int
        Samples between renormalizations (>= 1).
    skip_s : float
        Seconds at the start not counted (s).
    seed : int
        Seeds the direction of the first separation.
    """
    Y = observer.measured(measurement)
    design = observer._design_for(measurement, Y)
    p = observer.parameter_vector(design["gains"], design["speed_mps"])
    dt = measurement.dt
    skip = int(round(skip_s / dt))
    X, _ = observer.run_arrays(Y[:skip + 1], p, dt)
    x = X[-1]
    scale = SEPARATION * max(float(np.linalg.norm(x)), 1e-12)
    direction = np.random.default_rng(seed).standard_normal(x.size)
    other = x + scale * direction / np.linalg.norm(direction)
    logs, samples = 0.0, 0
    for start in range(skip + 1, Y.shape[0] - renormalize + 1, renormalize):
        chunk = Y[start:start + renormalize]
        x = observer.run_arrays(chunk, p, dt, x)[0][-1]
        other = observer.run_arrays(chunk, p, dt, other)[0][-1]
        gap = other - x
        distance = float(np.linalg.norm(gap))
        if distance == 0.0:
            # collapsed onto one trajectory (the sliding set is reached in finite time): count
            # the smallest resolvable growth and start a fresh separation
            distance, gap = np.finfo(float).eps * scale, direction
        logs += np.log(distance / scale)
        samples += renormalize
        # relative to the state's size: a separation below its last bits would be round-off
        scale = SEPARATION * max(float(np.linalg.norm(x)), 1e-12)
        other = x + gap * (scale / float(np.linalg.norm(gap)))
    return logs / max(samples, 1)
