"""One uniform time base from the stamps loggers write.

Every channel arrives as its own series (stamps (n_c,) s, values (n_c,), NaN in a gap). The
fastest series (those whose median step is within 1.5x the smallest) define the base:

* sharing one set of stamps that lie within the tolerance of a uniform grid (default 0.5 us +
  0.1 % of the step: microsecond-rounded stamps of any rate pass), the base is that grid,
  ``t0 + k * dt`` with ``t0`` and ``dt`` from a least-squares fit (stamps that already pass
  :meth:`Measurement.validate`'s 1e-6 relative rule are kept bit for bit), and their values
  are taken as they are;
* otherwise (larger jitter, lost rows, fast series on different stamps) the base is the
  uniform grid at the median step over the fast stamps, and every fast series is linearly
  interpolated onto it; grid samples inside a source step longer than twice the base step
  are NaN (a gap the estimators bridge), never a straight line across.

A slower series (a 10 Hz CAN speed, a slow MDF4 group) is linearly interpolated onto the base
from its own samples (empty cells dropped), holding its end values for up to one of its own
steps beyond its first and last sample; the base is cut to the interval every slower series
covers so (``trimmed_s``), never holding a value longer. GPS fixes are placed at their
nearest base sample, NaN between. The method and rates go to the measurement's metadata
(``recording``).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

Series = tuple[np.ndarray, np.ndarray]
#: A series is "fast" when its median step is within this factor of the smallest one.
FAST_FACTOR = 1.5
#: A source step longer than this many base steps is a gap (grid samples in it are NaN).
GAP_FACTOR = 2.0


@dataclass
class TimeBase:
    """The uniform base and every series on it.

    Attributes
    ----------
    time : ndarray (N,)  s
    values : dict of name to ndarray (N,)
    record : dict
        What was done: ``rate_hz``, ``jitter_max_s``, ``jitter_rms_s``, ``tolerance_s``,
        ``uniform`` (the stamps were within the tolerance), ``resampled`` (name -> method and
        source rate).
    """

    time: np.ndarray
    values: dict[str, np.ndarray]
    record: dict[str, Any] = field(default_factory=dict)


def default_tolerance(dt: float) -> float:
    """The stated default tolerance (s) of a time base of step ``dt`` (s)."""
    return 0.5e-6 + 1e-3 * dt


def uniform_fit(t: np.ndarray) -> tuple[float, float, np.ndarray]:
    """``t0``, ``dt`` of the least-squares line through the stamps (n,) and the residuals."""
    k = np.arange(t.size, dtype=np.float64)
    kc = k - k.mean()
    tm = t.mean()
    dt = float(np.dot(kc, t - tm) / np.dot(kc, kc))
    t0 = float(tm - dt * k.mean())
    return t0, dt, t - (t0 + dt * k)


def median_step(t: np.ndarray) -> float:
    """The median step (s) of stamps (n,), n >= 2."""
    return float(np.median(np.diff(t)))


def _strictly_uniform(t: np.ndarray) -> bool:
    steps = np.diff(t)
    return bool(np.all(np.abs(steps - steps[0]) <= 1e-6 * steps[0] + 1e-12))


def _interp(grid: np.ndarray, t: np.ndarray, x: np.ndarray, dt: float, gaps: bool
            ) -> np.ndarray:
    """Linear interpolation of (t, x) onto grid; ``gaps``: NaN inside long source steps."""
    keep = ~np.isnan(x)
    if not gaps:
        t, x = t[keep], x[keep]
    out = np.interp(grid, t, x)  # a NaN neighbour makes the sample NaN (a gap stays one)
    if gaps:
        j = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, t.size - 2)
        long = (t[j + 1] - t[j]) > GAP_FACTOR * dt
        exact = np.isclose(grid, t[j], rtol=0, atol=1e-9 * dt) & keep[j]
        out[long & ~exact] = np.nan
        out[(grid < t[0]) | (grid > t[-1])] = np.nan
    return out


def unify(series: Mapping[str, Series], tolerance_s: float | None = None,
          where: str = "", sparse: Collection[str] = ()) -> TimeBase:
    """Every series on one uniform time base (module doc).

    Parameters
    ----------
    series : mapping of name to (stamps (n_c,) s, values (n_c,))
        Stamps strictly increasing; values NaN where a sample is missing.
    tolerance_s : float, optional
        Stamps within this (s) of the fitted grid count as uniform (default
        :func:`default_tolerance`).
    where : str
        For messages.
    sparse : collection of str
        Slow series placed at their nearest base sample, NaN between (GPS fixes, which
        :func:`~modelgen.world.gps_speed.speed_from_positions` smooths itself), rather than
        interpolated.
    """
    from modelgen.errors import DataError

    steps = {}
    for name, (t, x) in series.items():
        valid = t[~np.isnan(x)]
        if valid.size < 2:
            raise DataError(f"{where}channel {name!r} has {valid.size} sample(s) with a value; "
                            "it needs at least 2")
        steps[name] = median_step(valid)
    smallest = min(steps.values())
    fast = [n for n, s in steps.items() if s <= FAST_FACTOR * smallest]
    base = series[fast[0]][0]
    shared = all(series[n][0] is base or np.array_equal(series[n][0], base) for n in fast)
    t0, dt, residual = uniform_fit(base)
    tol = default_tolerance(dt) if tolerance_s is None else float(tolerance_s)
    jitter = float(np.max(np.abs(residual)))
    record: dict[str, Any] = {
        "jitter_max_s": jitter, "jitter_rms_s": float(np.sqrt(np.mean(residual ** 2))),
        "tolerance_s": tol}
    uniform = shared and jitter <= tol
    values: dict[str, np.ndarray] = {}
    resampled: dict[str, Any] = {}
    if uniform:
        grid = base if _strictly_uniform(base) else t0 + dt * np.arange(base.size)
        for n in fast:
            values[n] = series[n][1]
    else:
        dt = median_step(base)
        start = min(series[n][0][0] for n in fast)
        stop = max(series[n][0][-1] for n in fast)
        grid = start + dt * np.arange(int(np.floor((stop - start) / dt + 1e-9)) + 1)
        why = (f"jitter {jitter:.3g} s above the tolerance {tol:.3g} s" if shared
               else "fast channels on different time stamps")
        for n in fast:
            t, x = series[n]
            values[n] = _interp(grid, t, x, dt, gaps=True)
            resampled[n] = {"method": f"linear interpolation ({why})",
                            "source_rate_hz": 1.0 / steps[n]}
    lo, hi = -np.inf, np.inf  # the interval every slow channel covers
    for n, (t, x) in series.items():
        if n in values:
            continue
        if n in sparse:
            keep = ~np.isnan(x)
            at = np.clip(np.round((t[keep] - grid[0]) / dt).astype(np.int64), 0, grid.size - 1)
            values[n] = np.full(grid.size, np.nan)
            values[n][at] = x[keep]
            resampled[n] = {"method": "each sample at its nearest base sample, NaN between",
                            "source_rate_hz": 1.0 / steps[n]}
            continue
        values[n] = _interp(grid, t, x, dt, gaps=False)
        resampled[n] = {"method": "linear interpolation between its samples, end values held "
                        "up to one of its steps", "source_rate_hz": 1.0 / steps[n]}
        valid = t[~np.isnan(x)]
        lo = max(lo, valid[0] - steps[n])
        hi = min(hi, valid[-1] + steps[n])
    record.update(rate_hz=1.0 / dt, uniform=bool(uniform), resampled=resampled)
    keep = (grid >= lo - 1e-9 * dt) & (grid <= hi + 1e-9 * dt)
    if not keep.all():
        # A slow channel that starts late or ends early would be held for longer than one of
        # its own steps: a made-up value. The base keeps only what every channel covers.
        if keep.sum() < 2:
            raise DataError(f"{where}the slow channel(s) cover less than two samples of the "
                            f"fast ones ({lo:g} s to {hi:g} s)")
        first, last = int(np.argmax(keep)), int(keep.size - np.argmax(keep[::-1]))
        grid = grid[first:last]
        values = {n: v[first:last] for n, v in values.items()}
        record["trimmed_s"] = [float(grid[0]), float(grid[-1])]
    return TimeBase(np.ascontiguousarray(grid, dtype=np.float64), values, record)
