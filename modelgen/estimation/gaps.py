"""Gaps in the measurement: samples where a coordinate of y is missing (NaN).

Real recordings drop samples. A *short* gap (a NaN run up to ``max_gap_s``, default
:data:`DEFAULT_MAX_GAP_S`) is bridged in one of two ways:

* ``interpolate`` (offline, the default of :meth:`~modelgen.estimation.observer.Observer.run`:
  the whole recording is there): the missing coordinate is interpolated linearly between the
  samples either side and the observer runs through it as through data; on a vehicle with
  two axles the road of the bridged samples is then taken from the wheel that rolls the same
  track (:mod:`modelgen.estimation.track_fill`). Measured on lcpc-plates (a 50 ms gap in one
  channel every 10 s, smo1-implicit, seeds 1-5): 0.0 to +6.6 % RMS interpolated, 0.0 to
  +2.0 % filled.
* ``predict`` (causal, sample by sample as on an ECU, and
  :meth:`~modelgen.estimation.observer.Observer.stream`): at each missing sample the observer
  is given, in place of the missing coordinate, its own one-step prediction of it -- the value
  that makes its output error zero -- so it runs open loop on its model, with no output
  injection from that coordinate, and resumes sliding when the data come back (about 0.1 s
  later: the road error there reaches mm; in the same case smo1-implicit +31 to +88 % RMS on
  the seeds whose gaps hit a wheel channel, docs/robustness.md).

A *long* gap is bridged the same way and the observer is then restarted from the first sample
after it (its start state, as at the start of a drive). The estimate marks as not valid every
sample where a coordinate was missing, with ``predict`` the :data:`RECOVER_S` seconds after each
gap (the observer re-entering its sliding mode), and the :data:`SETTLE_S` seconds after a
restart.

The prediction, for the state x_{k-1} after sample k-1 (blocks of the method's catalog entry,
:mod:`modelgen.observers.methods`):

* explicit schemes compare y_k with the position block at k: y = x1;
* implicit schemes compare y_k with the one-step prediction: y = x1 + dt x2 (smo1), with
  + dt^2 z2 for the differentiators (hosm, hosm-model), and for the model-based implicit steps
  (sta, hosm-model), whose prediction holds dt^2 f(p, x2) with f = -M^-1 (B x2 + K p) at the
  position p = y + c dt x2 (c = -1/2 for sta, whose step takes f at mid-step; 0 for
  hosm-model), the linear solve
  (I + dt^2 M^-1 K) y = x1 + dt x2 (+ dt^2 z2) - dt^2 M^-1 (B + c dt K) x2.

The same function drives the compiled core and the NumPy oracle, so both bridge a gap with the
same arithmetic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError, SpecError

Array = NDArray[np.float64]
DEFAULT_MAX_GAP_S = 0.05
SETTLE_S = 0.5
#: After a bridged gap the observer slides again within about 0.1 s (measured on lcpc-plates:
#: the road error is back below 0.01 mm 100-150 samples after a 50 ms gap at 1 kHz).
RECOVER_S = 0.15
BRIDGES = ("interpolate", "predict")
#: Implicit methods whose output error contains the model's acceleration f(p, rate), and the
#: c of its position p = y + c dt x2 (the mid-step position for sta).
MODEL_IN_PREDICTION = {"sta": -0.5, "hosm-model": 0.0}


@dataclass(frozen=True)
class GapPlan:
    """Where y is missing and what the run does about it.

    Attributes
    ----------
    missing : ndarray (N, n_q) bool
    restarts : tuple of int
        Samples at which the observer restarts (the first after each long gap).
    valid : ndarray (N,) bool
        False where a coordinate was missing and during the settling after a restart.
    longest_s : float
        The longest gap (s).
    """

    missing: NDArray[np.bool_]
    restarts: tuple[int, ...]
    valid: NDArray[np.bool_]
    longest_s: float

    @property
    def any(self) -> bool:
        return bool(self.missing.any())

    def record(self, dt: float) -> dict[str, object]:
        """Plain data for an estimate's metadata: the counts, the restarts, the number of
        gaps (runs of samples with a coordinate missing) and their total length (s), and the
        runs of samples not valid as ``[first, end)`` sample indices (``invalid_runs``, what
        :func:`valid_from_record` reads back from an estimate file)."""
        row = self.missing.any(axis=1)
        return {"missing_samples": int(row.sum()),
                "invalid_samples": int((~self.valid).sum()), "longest_gap_s": self.longest_s,
                "restarts_s": [round(k * dt, 9) for k in self.restarts],
                "gaps": len(_runs(row)), "gap_s": round(float(row.sum()) * dt, 9),
                "invalid_runs": [[int(a), int(b)] for a, b in _runs(~self.valid)]}


def missing_runs(row: NDArray[np.bool_], dt: float) -> dict[str, object]:
    """The ``gaps``, ``gap_s`` and ``invalid_runs`` of a record (:meth:`GapPlan.record`) for
    an estimator that only interpolates across its gaps (the baselines): the rows where a
    channel was missing (N,) are the rows not valid."""
    runs = _runs(np.asarray(row, dtype=bool))
    return {"gaps": len(runs), "gap_s": round(float(np.count_nonzero(row)) * dt, 9),
            "invalid_runs": [[int(a), int(b)] for a, b in runs]}


def with_invalid_runs(metadata: dict[str, Any], valid: Any) -> dict[str, Any]:
    """``metadata`` whose ``gaps`` record lists the runs of samples not valid
    (``invalid_runs``, as :meth:`GapPlan.record` writes them) and their number (``gaps``),
    from an estimate's ``valid`` (N,) when the record does not (a baseline's: its samples not
    valid are those a channel was missing at)."""
    gaps = metadata.get("gaps")
    if valid is None or not isinstance(gaps, dict) or "invalid_runs" in gaps:
        return metadata
    bad = ~np.asarray(valid, dtype=bool)
    runs = _runs(bad)
    return {**metadata, "gaps": {"gaps": len(runs), **gaps, "invalid_samples": int(bad.sum()),
                                 "invalid_runs": [[int(a), int(b)] for a, b in runs]}}


def standstill_marked(valid: Any, metadata: dict[str, Any], measurement: Any
                      ) -> tuple[NDArray[np.bool_] | None, dict[str, Any]]:
    """An estimate's ``valid`` (N,) and ``metadata`` with the measurement's standstill rows
    (:func:`modelgen.world.standstill.standstill_rows`) marked not valid: the signals run
    through a stop, the road under a standing wheel is not estimated. The ``gaps`` record
    then counts them (``standstill_samples``) and lists every run not valid
    (``invalid_runs``). Unchanged when the measurement records no standstill."""
    from modelgen.world.standstill import standstill_rows

    still = standstill_rows(measurement)
    if still is None or not still.any():
        return valid, metadata
    ok = np.ones(still.size, dtype=bool) if valid is None else np.array(valid, dtype=bool)
    ok &= ~still
    record = dict(metadata.get("gaps") or {})
    record.update(standstill_samples=int(still.sum()), invalid_samples=int((~ok).sum()),
                  invalid_runs=[[int(a), int(b)] for a, b in _runs(~ok)])
    return ok, {**metadata, "gaps": record}


def valid_from_record(record: Any, samples: int) -> NDArray[np.bool_] | None:
    """The per-sample validity (N,) of an estimate from its ``gaps`` metadata (its
    ``invalid_runs``), None when the record has none (no gaps, or a file written before the
    runs were recorded).

    Raises
    ------
    DataError
        When a run lies outside the N samples (the record is not this file's).
    """
    runs = record.get("invalid_runs") if isinstance(record, dict) else None
    if runs is None:
        return None
    valid = np.ones(samples, dtype=bool)
    for run in runs:
        a, b = (int(v) for v in run)
        if not 0 <= a < b <= samples:
            raise DataError(f"gaps: invalid run [{a}, {b}) lies outside the {samples} samples")
        valid[a:b] = False
    return valid


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """(first, end) of each run of True."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def gap_plan(Y: Array, dt: float, max_gap_s: float = DEFAULT_MAX_GAP_S,
             settle_s: float = SETTLE_S, recover_s: float = RECOVER_S) -> GapPlan:
    """The :class:`GapPlan` of a measurement y (N, n_q) with NaN where a value is missing.

    Raises
    ------
    DataError
        If a value is infinite, or a coordinate is missing at every sample.
    SpecError
        For a negative ``max_gap_s`` or ``settle_s``.
    """
    if not (max_gap_s >= 0 and settle_s >= 0 and recover_s >= 0):
        raise SpecError(f"max_gap_s, settle_s and recover_s must be >= 0 s, got "
                        f"{max_gap_s!r}, {settle_s!r}, {recover_s!r}")
    if np.isinf(Y).any():
        k, j = np.argwhere(np.isinf(Y))[0]
        raise DataError(f"y is infinite at sample {k}, coordinate {j}: a gap is NaN, an "
                        "infinity is a broken value")
    missing = np.isnan(Y)
    empty = np.flatnonzero(missing.all(axis=0))
    if empty.size:
        raise DataError(f"coordinate {int(empty[0])} of y is missing at every sample")
    row = missing.any(axis=1)
    valid = ~row
    restarts, longest = [], 0.0
    settle, recover = int(round(settle_s / dt)), int(round(recover_s / dt))
    for first, end in _runs(row):
        longest = max(longest, (end - first) * dt)
        valid[end:end + recover] = False
        if first == 0 or (end - first) * dt > max_gap_s + 1e-12:
            if end < Y.shape[0]:
                restarts.append(int(end))
                valid[end:end + settle] = False
    return GapPlan(missing, tuple(restarts), valid, longest)


def prediction(method: str, scheme: str, x: Array, n: int, dt: float, M: Array, B: Array,
               K: Array) -> Array:
    """The y (n_q,) that zeroes a method's output error at the next sample (module doc).

    Parameters
    ----------
    method, scheme : str
    x : (n_x,) the state after the previous sample (the first blocks: position, rate, ...)
    n : int, n_q
    dt : float, s
    M, B, K : (n_q, n_q) the model's matrices
    """
    x1, x2 = x[:n], x[n:2 * n]
    if scheme == "explicit":
        return x1.copy()
    a = x1 + dt * x2
    if method in ("hosm", "hosm-model"):
        a = a + dt * dt * x[2 * n:3 * n]
    if method not in MODEL_IN_PREDICTION:
        return a
    lead = MODEL_IN_PREDICTION[method] * dt
    Minv = np.linalg.inv(M)
    rhs = a - dt * dt * (Minv @ (B @ x2 + lead * (K @ x2)))
    return np.linalg.solve(np.eye(n) + dt * dt * (Minv @ K), rhs)


def interpolated(Y: Array) -> Array:
    """Y with each column's NaN runs replaced by linear interpolation between the samples
    either side (held at the ends)."""
    out = np.array(Y, dtype=np.float64)
    idx = np.arange(out.shape[0])
    for j in range(out.shape[1]):
        gap = np.isnan(out[:, j])
        if gap.any():
            out[gap, j] = np.interp(idx[gap], idx[~gap], out[~gap, j])
    return out


def interpolated_measurement(meas: Any) -> Any:
    """A copy of a Measurement whose channels' NaN runs are interpolated (:func:`interpolated`);
    the truth and metadata are shared."""
    channels = {n: interpolated(np.asarray(v, np.float64)[:, None])[:, 0]
                for n, v in meas.channels.items()}
    return replace(meas, channels=channels)


def run_bridged(run: Callable[[Array, Array | None], tuple[Array, Array]],
                start: Callable[[Array], Array], predict: Callable[[Array], Array],
                Y: Array, plan: GapPlan, x0: Array | None = None,
                bridge: str = "interpolate") -> tuple[Array, Array]:
    """States (N, n_x) and outputs (N, n_out) of a run over y with gaps.

    Parameters
    ----------
    run : callable (Y_chunk, x0 or None) -> (X, OUT)
        The observer over consecutive samples (the compiled core or the oracle).
    start : callable y0 -> x0, the start state at a sample.
    predict : callable x_prev -> y (n_q,), :func:`prediction` bound to the observer.
    Y : (N, n_q) with NaN at the missing values.
    plan : GapPlan
    x0 : the state to continue from (None: start at the first sample).
    bridge : {"interpolate", "predict"}
        Offline, the whole recording is known: a missing value is interpolated between the
        samples either side. Causal (sample by sample, as on an ECU): the observer's own
        prediction.
    """
    if bridge not in BRIDGES:
        raise SpecError(f"bridge must be one of {', '.join(BRIDGES)}, got {bridge!r}")
    Y = interpolated(Y) if bridge == "interpolate" else np.array(Y, dtype=np.float64)
    if bridge == "predict":
        # Before the first full sample there is nothing to predict from: hold the first value
        # each coordinate has (those samples are marked not valid).
        for j in range(Y.shape[1]):
            col = Y[:, j]
            first = int(np.flatnonzero(~np.isnan(col))[0])
            col[:first] = col[first]
    predicted = plan.missing.any(axis=1) if bridge == "predict" else \
        np.zeros(Y.shape[0], dtype=bool)
    restarts = set(plan.restarts)
    states, outs = [], []
    k, n = 0, Y.shape[0]
    state = x0
    while k < n:
        if k in restarts:
            state = start(Y[k])
        end = k + 1
        if predicted[k] and k > 0:
            y = Y[k].copy()
            gap = plan.missing[k]
            y[gap] = predict(state)[gap]
            X, OUT = run(y[None, :], state)
        else:
            while end < n and not predicted[end] and end not in restarts:
                end += 1
            X, OUT = run(Y[k:end], state)
        states.append(X)
        outs.append(OUT)
        state = X[-1]
        k = end
    return np.vstack(states), np.vstack(outs)


def drive_warning(where: str, metadata: Any, distance: Any, dt: float,
                  valid: Any = None) -> str | None:
    """The one line a user reads about a drive's gaps, restarts and standstill, or None.

    Parameters
    ----------
    where : str
        The drive (its file), first in the line.
    metadata : dict
        The estimate's metadata: its ``gaps`` record (:meth:`GapPlan.record`) and the
        ``recording``'s ``standstill`` record (a logger's file), if any.
    distance : array_like, shape (N,)
        The estimate's distance (m): samples where it does not advance are a standstill.
    dt : float
        The sample time (s).
    valid : array_like of bool, shape (N,), optional
        The estimate's validity, for a record that does not list it (:func:`with_invalid_runs`).
    """
    parts = []
    if isinstance(metadata, dict):
        metadata = with_invalid_runs(metadata, valid)
    gaps = (metadata or {}).get("gaps") if isinstance(metadata, dict) else None
    if isinstance(gaps, dict) and gaps.get("missing_samples"):
        count = gaps.get("gaps")
        total = gaps.get("gap_s", gaps["missing_samples"] * dt)
        longest = gaps.get("longest_gap_s")
        parts.append(f"{count if count is not None else 'some'} gap(s) in the channels, "
                     f"{total:.3f} s in all" +
                     (f" (longest {longest:.3f} s)" if longest is not None else "") +
                     f", bridged by {gaps.get('bridge', 'interpolation')}")
        restarts = gaps.get("restarts_s")
        if restarts is not None:  # an observer's record (a baseline does not restart)
            shown = ", ".join(f"{t:g}" for t in restarts[:5]) + \
                (", ..." if len(restarts) > 5 else "")
            parts.append(f"{len(restarts)} restart(s) of the estimator" +
                         (f" at {shown} s from the start" if restarts else ""))
        if gaps.get("held_samples"):
            parts.append(f"{gaps['held_samples']} samples held across long gaps")
        if gaps.get("invalid_samples") is not None:
            parts.append(f"{gaps['invalid_samples']} samples marked not valid")
    sensors = (metadata or {}).get("sensors") if isinstance(metadata, dict) else None
    if isinstance(sensors, dict):  # what the preprocessing did about long gaps
        for name, fill in (sensors.get("gap_fill") or {}).items():
            parts.append(f"{name}: {fill['samples']} samples of a gap filled from the other "
                         f"channels ({100 * fill['explained']:.2f} % of it explained)")
        for name, cut in (sensors.get("split_margin") or {}).items():
            parts.append(f"{name}: integration split at a gap, {cut['samples']} samples next "
                         f"to it not valid ({cut['margin_m']:g} m each side)")
    recording = (metadata or {}).get("recording") if isinstance(metadata, dict) else None
    stood = recording.get("standstill") if isinstance(recording, dict) else None
    if isinstance(stood, dict) and stood.get("intervals"):
        spans = stood["intervals"]
        parts.append(f"{len(spans)} standstill stretch(es) marked not valid, "
                     f"{stood.get('samples', 0)} samples ("
                     + ", ".join(f"{s['start_s']:g}-{s['end_s']:g} s" for s in spans[:5])
                     + (", ..." if len(spans) > 5 else "") + ")")
    d = np.asarray(distance, dtype=float)
    still = int(np.count_nonzero(np.diff(d) <= 0)) if d.size > 1 else 0
    if still:
        parts.append(f"{still} samples ({still * dt:.3f} s) at standstill (distance not "
                     "advancing)")
    return f"{where}: " + "; ".join(parts) if parts else None
