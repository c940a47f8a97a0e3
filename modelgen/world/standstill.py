"""Standstill: the stretches where the vehicle stands or crawls, kept but marked not valid.

Below a crawl the measured motion no longer carries the road. The road excites the body and
wheel at speed / wavelength: at 0.5 m/s the shortest wave the estimates report (0.5 m, the
0.5-50 m band) arrives at 1 Hz, and a 1 mm amplitude of it accelerates the wheel by
(2 pi 1 Hz)^2 x 1 mm = 0.04 m/s^2, twice an accelerometer's 0.02 m/s^2 noise; longer waves
and slower speeds fall under the noise with the square of the frequency. Where the vehicle
stands, the distance does not advance, so the profile as a function of distance folds onto
one point: no road is estimated there.

The signals are kept (:func:`mark_standstill` only records the stretches): the accelerometers
still measure the body, the deflection sensors its height over the wheel, and the
integrations and the observers run through the stop as through the drive. Cut out as a gap
instead, the integrations stopped and restarted at its ends and left 13-28 mm of error over
the 2 s before it (the logger corpus's ``standstill`` drive: 4.1x the clean file's band-passed
error, against 1.0x kept). Every estimate marks the stretch's rows not valid
(:func:`standstill_rows`, read by the observers and the baselines), so iri and batch skip them
as they skip a gap. ``below_mps`` = :data:`BELOW_MPS` follows from the noise argument above;
``min_s`` = :data:`MIN_S`: a dip shorter than a second below 0.5 m/s covers under half a
metre, less than the shortest wave reported.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import binary_closing

from modelgen.errors import DataError, SpecError

Array = NDArray[np.float64]
#: Speed (m/s) below which the vehicle stands or crawls (module doc).
BELOW_MPS = 0.5
#: The shortest stretch (s) that is cut out (module doc).
MIN_S = 1.0


def standstill_intervals(time_s: Array, speed_mps: Array, *, below_mps: float = BELOW_MPS,
                         min_s: float = MIN_S) -> list[tuple[int, int]]:
    """Half-open sample ranges ``[first, end)`` where the vehicle stands or crawls.

    A sample counts when its speed is below ``below_mps``, or when it lies in a moment above
    it shorter than ``min_s`` between two that are (a noisy speed at a standstill); runs of
    such samples lasting ``min_s`` or longer are returned.

    Parameters
    ----------
    time_s : (N,) s, increasing.
    speed_mps : (N,) m/s.
    below_mps : float, m/s, > 0.
    min_s : float, s, >= 0: runs lasting less (end - first samples x the median step) are kept.

    Returns
    -------
    list of (first, end), sample indices, in time order.
    """
    if not (below_mps > 0 and np.isfinite(below_mps) and min_s >= 0 and np.isfinite(min_s)):
        raise SpecError(f"standstill needs below_mps > 0 and min_s >= 0, got {below_mps!r}, "
                        f"{min_s!r}")
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(speed_mps, dtype=np.float64)
    if t.shape != v.shape or t.ndim != 1:
        raise DataError(f"time and speed need one value per sample, got {t.shape}, {v.shape}")
    if t.size < 2:
        return []
    step = float(np.median(np.diff(t)))
    # Moments above the threshold shorter than min_s inside a stop (a jittery wheel-speed
    # signal, a speed made from GPS fixes) do not split it: the slow samples are closed over
    # min_s (ends padded with their own values, so a stop at either end is kept whole).
    window = max(int(round(min_s / step)), 1)
    slow = np.pad(np.abs(v) < below_mps, window, mode="edge")
    slow = binary_closing(slow, structure=np.ones(window, dtype=bool))[window:-window]
    edges = np.diff(np.concatenate([[0], slow.astype(np.int8), [0]]))
    firsts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(int(a), int(b)) for a, b in zip(firsts, ends, strict=True)
            if (b - a) * step >= min_s - 1e-9]


def mark_standstill(meas: Any, *, below_mps: float = BELOW_MPS, min_s: float = MIN_S
                    ) -> tuple[Any, dict[str, Any]]:
    """A copy of ``meas`` that records its standstill stretches, and the record of them.

    The signals stay as they are (module doc); the estimates mark the recorded rows not
    valid (:func:`standstill_rows`).

    Parameters
    ----------
    meas : Measurement
    below_mps, min_s : see :func:`standstill_intervals`.

    Returns
    -------
    Measurement
        The channels, truth, time, speed and distance as they are; ``metadata["standstill"]``
        is the record. The same object when nothing stands.
    record : dict
        ``below_mps``, ``min_s``, ``intervals`` (list of ``{"first", "end"`` samples,
        ``"start_s"`` (first sample), ``"last_s"`` (last sample), ``"end_s"`` (the sample
        after, or the last), ``"start_m", "end_m"}``), ``samples`` (how many stand) and
        ``share`` (of the drive).

    Raises
    ------
    DataError
        If the vehicle stands for the whole drive (nothing left to estimate).
    """
    spans = standstill_intervals(meas.time, meas.speed, below_mps=below_mps, min_s=min_s)
    n = len(meas.time)
    cut = np.zeros(n, dtype=bool)
    for a, b in spans:
        cut[a:b] = True
    t, d = np.asarray(meas.time, float), np.asarray(meas.distance, float)
    last = n - 1
    record = {"below_mps": below_mps, "min_s": min_s, "samples": int(cut.sum()),
              "share": round(float(cut.mean()), 6),
              "intervals": [{"first": a, "end": b, "start_s": round(float(t[a]), 9),
                             "last_s": round(float(t[b - 1]), 9),
                             "end_s": round(float(t[min(b, last)]), 9),
                             "start_m": round(float(d[a]), 6),
                             "end_m": round(float(d[min(b, last)]), 6)} for a, b in spans]}
    if not spans:
        return meas, record
    if cut.all():
        raise DataError(f"the vehicle stands (speed below {below_mps:g} m/s) for the whole "
                        "drive: there is no road to estimate; check the speed channel and "
                        "its unit")
    return replace(meas, metadata={**meas.metadata, "standstill": record}), record


def standstill_rows(meas: Any) -> NDArray[np.bool_] | None:
    """(N,) bool: the samples of ``meas`` inside its recorded standstill stretches
    (``metadata["standstill"]``, :func:`mark_standstill`), found by time, so that a piece of
    the drive (a streamed chunk) finds its own; None when nothing is recorded.

    A stretch covers the samples from its ``start_s`` to its ``last_s`` (within half a step);
    a record without ``last_s`` ends before its ``end_s``.
    """
    record = (getattr(meas, "metadata", None) or {}).get("standstill")
    spans = record.get("intervals") if isinstance(record, dict) else None
    if not spans:
        return None
    t = np.asarray(meas.time, dtype=np.float64)
    half = 0.5 * float(meas.dt) if t.size > 1 else 0.0
    rows = np.zeros(t.size, dtype=bool)
    for span in spans:
        start = float(span["start_s"]) - half
        if "last_s" in span:
            rows |= (t >= start) & (t <= float(span["last_s"]) + half)
        else:
            rows |= (t >= start) & (t < float(span["end_s"]) - half)
    return rows
