"""The observers' known latency, and its removal from an offline estimate.

The first-order observers (smo1, sta) read the unknown input from the equivalent value of a
switching term: its first-order low-pass with time constant tau_eq
(:mod:`modelgen.observers.oracle.smo1`). Below its corner a first-order low-pass delays a signal
by tau_eq (group delay tau / (1 + (omega tau)^2)), so the road estimate is, to first order, the
road tau_eq seconds late. Measured on lcpc-plates seed 1 (paper suite, band-passed RMS):
smo1-implicit 0.286 mm as estimated, 0.094 mm advanced by tau_eq (4.6 ms); noise-free 0.278 ->
0.05-0.07 mm, so the delay, not the noise, was most of the error. An offline estimate (the whole
recording known) is therefore advanced by the latency: u and zeta at sample k are the values at
time t_k + latency, linearly interpolated between samples, the last values held over the final
latency. A causal estimate (the ECU, ``estimate --causal``) cannot look ahead and keeps the
delay; the estimate's metadata records both the latency and whether it was removed.

The differentiator-based observers (hosm, hosm-model) have no such filter: latency 0.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import replace
from math import floor
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
FILTERED_METHODS = frozenset({"smo1", "sta"})


def latency_s(method: str, gains: dict[str, float]) -> float:
    """The estimate's latency (s): tau_eq for the methods whose input is an equivalent value,
    else 0."""
    return float(gains["tau_eq"]) if method in FILTERED_METHODS and "tau_eq" in gains else 0.0


def advanced(a: Array, samples: float) -> Array:
    """``a`` (N, ...) advanced by ``samples`` (>= 0, fractional): row k is a at k + samples,
    linear between rows, the last row held past the end.

    Arithmetic, for n = floor(samples), f = samples - n: ``a[i] + f * (a[j] - a[i])`` with
    i = min(k + n, N - 1), j = min(k + n + 1, N - 1), so a stream gives the same bits
    (:func:`advance_stream`); in double, a float32 ``a`` rounded back once at the end.
    """
    a = np.asarray(a)
    if samples <= 0.0 or a.shape[0] == 0:
        return a.copy()
    n = int(floor(samples))
    f = samples - n
    k = np.arange(a.shape[0])
    i, j = np.minimum(k + n, a.shape[0] - 1), np.minimum(k + n + 1, a.shape[0] - 1)
    # float32 (a float run's arrays): in double, rounded once, so the result is the double
    # run's rounded to float32 rather than float arithmetic's own rounding of each step
    wide = a.astype(np.float64, copy=False)
    out = wide[i] + f * (wide[j] - wide[i])
    return out.astype(np.float32) if a.dtype == np.float32 else out


def aligned(estimate: Any, samples: float, latency: float) -> Any:
    """An Estimate whose u and zeta are advanced by ``samples`` (its latency, ``latency`` s,
    recorded in the metadata)."""
    meta = {**estimate.metadata, "latency": {"seconds": latency, "removed": samples > 0.0}}
    return replace(estimate, u=advanced(estimate.u, samples),
                   zeta=advanced(estimate.zeta, samples), metadata=meta)


def advance_stream(pieces: Iterable[Any], samples: float, latency: float) -> Iterator[Any]:
    """The estimates of consecutive pieces, each advanced as :func:`aligned` would advance the
    whole: a piece is yielded once the samples it looks ahead to have arrived (so up to
    ``ceil(samples)`` samples, possibly several short pieces, late), the last at the end."""
    need = int(floor(samples)) + 1
    pending: list[Any] = []
    for piece in pieces:
        pending.append(piece)
        while pending and sum(len(p.u) for p in pending[1:]) >= need:
            yield _first_advanced(pending, samples, latency, need)
            pending.pop(0)
    while pending:
        yield _first_advanced(pending, samples, latency, need)
        pending.pop(0)


def _first_advanced(pending: list[Any], samples: float, latency: float, need: int) -> Any:
    """pending[0] advanced with the samples of the pieces after it (at most ``need``)."""
    first = pending[0]
    n = len(first.u)

    def joined(name: str) -> Array:
        rows = [getattr(first, name)] + [getattr(p, name) for p in pending[1:]]
        return np.concatenate(rows, axis=0)[:n + need]

    meta = {**first.metadata, "latency": {"seconds": latency, "removed": samples > 0.0}}
    return replace(first, u=advanced(joined("u"), samples)[:n],
                   zeta=advanced(joined("zeta"), samples)[:n], metadata=meta)
