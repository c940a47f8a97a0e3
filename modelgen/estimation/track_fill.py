"""A gap's road from the wheel that rolls the same track.

A wheel's road is not observed while a coordinate it depends on is missing: the observer is
bridged across the gap (:mod:`modelgen.estimation.gaps`), and its road there is an
interpolation, not a measurement (a 50 ms gap at 72 km/h is a metre of road). On a vehicle
with two axles the other wheel of the same track rolls over that metre too, a wheelbase
earlier or later, and its estimate there was made from data. Offline, with the whole drive
known, :func:`track_filled` takes each such stretch of the road from that partner wheel,
read at the same position of the track (interpolated linearly in distance), wherever the
partner's estimate there is valid. Measured on lcpc-plates (a 50 ms gap in one channel every
10 s, smo1-implicit, seeds 1-5): the gaps' cost in band-passed RMS 0.0 to +6.6 % bridged
alone, <= +1 % filled (docs/robustness.md).

What is filled is u only (the observer's states and zeta stay its own), and ``valid`` keeps
its meaning (the observer was bridged there); the estimate's ``metadata["gaps"]`` counts the
filled samples per input. A causal estimate (stream, the ECU) cannot look a wheelbase ahead
and is never filled.

Runtime-safe: NumPy only.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
#: Two tyres of one track closer than this (m) along the vehicle are one axle, not partners.
MIN_PARTNER_GAP_M = 0.1


def track_filled(u: Array, valid: NDArray[np.bool_], distance: Array, tracks: Sequence[str],
                 offsets: Sequence[float], lead: int = 0) -> tuple[Array, list[int]]:
    """u with each wheel's not-valid samples taken from a same-track partner wheel.

    Parameters
    ----------
    u : ndarray (N, n_u)
        Road height under each tyre (m).
    valid : ndarray (N,) bool
        The estimate's valid samples (False where the observer was bridged).
    distance : ndarray (N,)
        The front axle's travelled distance (m), non-decreasing.
    tracks, offsets : sequence of n_u
        Each tyre's track name and its distance behind the front axle (m).
    lead : int
        Samples of u before each not-valid run that it also reaches (an estimate advanced by
        its latency shows a gap that many samples early).

    Returns
    -------
    filled : ndarray (N, n_u)
        A copy of u.
    counts : list of n_u int
        Samples filled per input.
    """
    u = np.array(u, dtype=np.float64)
    bad = ~np.asarray(valid, dtype=bool)
    for _ in range(max(0, int(lead))):
        bad[:-1] |= bad[1:]
    counts = [0] * u.shape[1]
    if not bad.any():
        return u, counts
    s = np.asarray(distance, dtype=np.float64)
    # Distance must advance for a position to name one sample: keep the first sample of
    # every stand-still (the road under a standing wheel does not change).
    moving = np.concatenate([[True], np.diff(s) > 0])
    good = ~bad
    for i, (track, offset) in enumerate(zip(tracks, offsets, strict=True)):
        partners = [j for j, (t, o) in enumerate(zip(tracks, offsets, strict=True))
                    if t == track and abs(o - offset) >= MIN_PARTNER_GAP_M]
        todo = np.flatnonzero(bad)
        for j in partners:
            if todo.size == 0:
                break
            # the partner was where wheel i is now when the front axle stood at s_here
            s_here = s[todo] - offset + offsets[j]
            xs, uj, ok = s[moving], u[moving, j], good[moving]
            inside = (s_here >= xs[0]) & (s_here <= xs[-1])
            k = np.clip(np.searchsorted(xs, s_here), 1, xs.size - 1)
            usable = inside & ok[k] & ok[k - 1]
            w = (s_here - xs[k - 1]) / np.where(xs[k] > xs[k - 1], xs[k] - xs[k - 1], 1.0)
            value = uj[k - 1] + np.clip(w, 0.0, 1.0) * (uj[k] - uj[k - 1])
            u[todo[usable], i] = value[usable]
            counts[i] += int(usable.sum())
            todo = todo[~usable]
    return u, counts
