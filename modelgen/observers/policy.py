"""The run-loop policy every implementation of an observer follows (compiled core and oracle).

Sample convention: ``step(x, y, p, dt) -> (x_next, out)`` with y = y_k the measurement of sample
k; every output belongs to sample k. A run over samples 0..N-1 starts from x0 and returns, per
sample, the state *after* the step of that sample and the outputs of that sample. For the
explicit (forward-Euler) scheme x0 is the state whose estimates belong to sample 0, and the
outputs of sample k are read from the state before its step; for the implicit (backward-Euler)
scheme x0 is the state of sample -1 and the outputs are read from the state after the step.

Initial state: the position block (the first state block of every method) starts at y_0, every
other state at 0.

Inputs: every measurement must be finite; a non-finite value is a DataError naming the
measured coordinate and the sample.

Divergence: a residual |y_k - q_hat_k| beyond :data:`DIVERGENCE_BOUND` (1 m or 1 rad: far
beyond any road or ride motion) or a non-finite state means the observer has left the region
where its estimate means anything: a DivergenceError naming the sample and the coordinate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError, DivergenceError
from modelgen.observers.layout import ObserverLayout

Array = NDArray[np.float64]

#: |y - q_hat| (m or rad) beyond which a run has diverged.
DIVERGENCE_BOUND = 1.0


def initial_state(layout: ObserverLayout, y0: Array) -> Array:
    """x0 (n_x,): the position block at ``y0`` (n_q,), every other state 0."""
    x0 = np.zeros(layout.nx)
    x0[:layout.ny] = y0
    return x0


def check_measurements(layout: ObserverLayout, Y: object) -> Array:
    """Y as a C-contiguous float64 array (N >= 1, n_q); DataError naming a bad shape or the
    first non-finite value (coordinate and sample)."""
    Y = np.ascontiguousarray(Y, dtype=np.float64)
    if Y.ndim != 2 or Y.shape[1] != layout.ny or Y.shape[0] < 1:
        raise DataError(f"measurements must have shape (N >= 1, {layout.ny}) with columns "
                        f"{', '.join(layout.measurement)}, got {Y.shape}")
    bad = np.argwhere(~np.isfinite(Y))
    if bad.size:
        k, j = bad[0]
        raise DataError(f"measurement {layout.measurement[j]!r} is {float(Y[k, j])!r} at "
                        f"sample {k}; measurements must be finite")
    return Y


def check_divergence(layout: ObserverLayout, residual: Array, states: Array, dt: float,
                     label: str, bound: float = DIVERGENCE_BOUND, first_sample: int = 0
                     ) -> None:
    """Raise DivergenceError at the first sample whose residual leaves ``bound`` or whose state
    is not finite.

    Parameters
    ----------
    layout : ObserverLayout
    residual : ndarray, (N, n_q)
        y_k - q_hat_k, m or rad.
    states : ndarray, (N, n_x)
    dt : float
        Sample time (s), to state the time of the divergence.
    label : str
        What diverged (e.g. the core's name).
    bound : float
        The residual bound (default :data:`DIVERGENCE_BOUND`).
    first_sample : int
        The sample number of row 0 (a chunk of a longer run).
    """
    bad_res = ~(np.abs(residual) <= bound)
    bad_x = ~np.isfinite(states)
    rows = np.flatnonzero(bad_res.any(axis=1) | bad_x.any(axis=1))
    if not rows.size:
        return
    k = int(rows[0])
    sample = first_sample + k
    where = f"at sample {sample} (t = {sample * dt:.6g} s)"
    if bad_res[k].any():
        j = int(np.flatnonzero(bad_res[k])[0])
        raise DivergenceError(
            f"{label} diverged {where}: residual of {layout.coordinates[j]!r} is "
            f"{float(residual[k, j]):.6g}, beyond {bound} (m or rad); the gains may not bound "
            "the data, or dt is too large")
    j = int(np.flatnonzero(bad_x[k])[0])
    raise DivergenceError(f"{label} diverged {where}: state {layout.state[j]!r} is "
                          f"{float(states[k, j])!r}")

