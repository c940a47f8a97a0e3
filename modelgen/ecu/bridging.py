"""Gaps on the vehicle: what the exported step does when input channels are missing.

A channel is missing at a sample when its value is NaN or infinite, or when the caller marks
it invalid (``<prefix>_step_masked``'s ``ok`` flags: a bus timeout, a sensor's own fault bit).
The step then bridges the sample on the observer's model, causally, as
:func:`modelgen.estimation.gaps.run_bridged` does with ``bridge="predict"``:

* every coordinate of y the missing channels feed (through y = G b) takes the observer's
  one-step prediction ``A x`` (:func:`prediction_matrix`), so that coordinate injects nothing;
  the others are used as measured;
* a missing integrated accelerometer is integrated as 0, its velocity held through the gap
  (measured on lcpc-plates with the instrumented suite, a 50 ms gap in one channel every
  10 s: 0.68 mm RMS against 0.53 mm clean; restarting the integrators from rest costs 2.1 mm,
  their slow high-pass settles for many seconds, and the acceleration of the observer's own
  rates 0.72 mm, but 40 mm with a gap every 2 s: bridged, a wheel's rate misses the tyre
  force of the unknown road);
* a gap longer than ``max_gap`` samples restarts the observer and the preprocessing at the
  first complete sample after it (as at the start of a drive);
* a gap at the very start, with nothing to predict from, skips those samples (outputs 0).

The status marks what is not a measurement: ``BRIDGED`` on a missing sample, ``SETTLING`` for
``recover`` samples after a bridged gap and ``settle`` after a restart (the observer
re-entering its sliding mode). This module is the Python mirror of that logic; the C is
written by :mod:`modelgen.ecu.csource` from the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.ecu.causal import CausalPlan
from modelgen.estimation.gaps import DEFAULT_MAX_GAP_S, RECOVER_S, SETTLE_S, GapPlan

Array = NDArray[np.float64]


@dataclass(frozen=True)
class GapCounts:
    """The gap rules in samples at the package's rate.

    Attributes
    ----------
    max_gap : int
        The longest run of missing samples bridged without a restart.
    recover, settle : int
        Samples flagged ``SETTLING`` after a bridged gap and after a restart.
    dt : float
        The sample time (s).
    """

    max_gap: int
    recover: int
    settle: int
    dt: float

    @classmethod
    def at(cls, dt: float, max_gap_s: float = DEFAULT_MAX_GAP_S) -> GapCounts:
        """The counts at sample time ``dt`` (s)."""
        return cls(int(round(max_gap_s / dt)), int(round(RECOVER_S / dt)),
                   int(round(SETTLE_S / dt)), float(dt))


def prediction_matrix(observer: Any, dt: float, speed: float) -> Array:
    """A (n_q, n_x): the observer's one-step prediction of y from its state, y = A x
    (:func:`modelgen.estimation.gaps.prediction` is linear in x; its columns are taken here).

    Parameters
    ----------
    observer : Observer
    dt : float, s
    speed : float, m/s (the model matrices at this speed)
    """
    predict = observer._predictor({"speed_mps": float(speed)}, dt)
    n_x = observer.layout.nx
    return np.column_stack([predict(np.eye(n_x)[:, k]) for k in range(n_x)])


def coordinate_uses(plan: CausalPlan, n_q: int) -> NDArray[np.bool_]:
    """(n_q, n_channels): which channels each coordinate of y is formed from."""
    if plan.direct:
        return np.eye(n_q, len(plan.channels), dtype=bool)
    return np.asarray(plan.G) != 0.0


def causal_gap_plan(plan: CausalPlan, channels: Array, n_q: int, counts: GapCounts
                    ) -> tuple[GapPlan, int]:
    """The package's gap plan for input channels (N, n_channels) with NaN where missing, and
    the first complete sample (the package skips the samples before it).

    Returns
    -------
    GapPlan
        ``missing`` per coordinate (N, n_q), ``restarts`` (the first sample, if a gap opens
        the drive, then the first complete sample after each gap that restarts), ``valid``.
    first : int
    """
    b = np.asarray(channels, dtype=np.float64)
    missing_channel = ~np.isfinite(b)
    row = missing_channel.any(axis=1)
    complete = np.flatnonzero(~row)
    if complete.size == 0:
        from modelgen.errors import DataError

        raise DataError("no sample has every input channel: nothing to start the observer "
                        "from")
    first = int(complete[0])
    uses = coordinate_uses(plan, n_q)
    missing = (missing_channel.astype(np.int64) @ uses.T.astype(np.int64)) > 0
    valid = ~row
    restarts: list[int] = [first] if first > 0 else []
    longest = 0
    edges = np.diff(np.concatenate([[0], row.astype(np.int8), [0]]))
    for start, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1),
                          strict=True):
        longest = max(longest, int(end - start))
        if end >= len(row):
            continue
        if start == 0 or end - start > counts.max_gap:
            if start > 0:
                restarts.append(int(end))
            valid[end:end + counts.settle] = False
        else:
            valid[end:end + counts.recover] = False
    return GapPlan(missing, tuple(restarts), valid, longest * counts.dt), first
