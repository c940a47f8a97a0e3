"""The gain schedule of an exported observer: the designed gains as a table over speed.

The gains are designed in Python (:meth:`modelgen.estimation.observer.Observer.design`: a
simulation of the vehicle on a representative road at each speed), which no controller can
run, so the export designs them at nodes across the speed range and the package interpolates
linearly between nodes: s(v) = [v, gains(v)]. Outside the range the gains are those of the
nearest end and the speed the model sees is clamped to the range too (it enters the full car's
yaw damping as 1 / v, unbounded at standstill); the step then reports ``SPEED_CLAMPED``.

The package recomputes its coefficients when the speed has moved by at least
:data:`SPEED_QUANTUM` since the last recomputation (a held speed, so the per-sample cost stays
that of the step; a change of 0.1 m/s moves the gains by well under 1 %). The Python mirror
(:func:`held_speeds`, :func:`schedule_vector`) follows the same rule, in the same float
arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError

Array = NDArray[np.float64]
#: m/s: the speed change that triggers a recomputation of the coefficients.
SPEED_QUANTUM = 0.1
#: km/h: the default speed range and node spacing.
DEFAULT_RANGE_KMH = (20.0, 130.0)
DEFAULT_STEP_KMH = 10.0


@dataclass(frozen=True)
class GainSchedule:
    """Gains at speed nodes.

    Attributes
    ----------
    speeds : ndarray (n_nodes,)
        Node speeds (m/s), increasing.
    gains : ndarray (n_nodes, n_gains)
        The observer's parameters at each node, layout order (SI units).
    names : tuple of str
        The gains' layout names.
    """

    speeds: Array
    gains: Array
    names: tuple[str, ...]

    @property
    def table32(self) -> NDArray[np.float32]:
        """The table as the package stores it (float32)."""
        return self.gains.astype(np.float32)


def parse_speed_range(text: str) -> tuple[float, float]:
    """``"20..130"`` (km/h) as (low, high); SpecError unless 0 < low < high."""
    parts = str(text).split("..")
    try:
        low, high = (float(p) for p in parts)
    except ValueError:
        raise SpecError(f"speed range must be LOW..HIGH in km/h (e.g. 20..130), got "
                        f"{text!r}") from None
    if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high):
        raise SpecError(f"speed range needs 0 < LOW < HIGH km/h, got {text!r}")
    return low, high


def node_speeds(range_kmh: tuple[float, float], step_kmh: float = DEFAULT_STEP_KMH) -> Array:
    """Node speeds (m/s): from low to high km/h every ``step_kmh`` (the high end included)."""
    low, high = range_kmh
    if not (np.isfinite(step_kmh) and step_kmh > 0):
        raise SpecError(f"speed step must be > 0 km/h, got {step_kmh!r}")
    n = max(2, int(np.ceil((high - low) / step_kmh - 1e-9)) + 1)
    return np.linspace(low, high, n) / 3.6


def design_schedule(observer: object, dt: float, speeds: Array) -> GainSchedule:
    """Design ``observer``'s gains (an :class:`~modelgen.estimation.observer.Observer`) at
    each node speed (m/s) for sample time ``dt`` (s)."""
    rows = [observer.design(dt, float(v))["gains"] for v in speeds]  # type: ignore[attr-defined]
    names = tuple(rows[0])
    return GainSchedule(np.asarray(speeds, float), np.array([[r[n] for n in names]
                                                              for r in rows]), names)


def schedule_vector(schedule: GainSchedule, speed: float) -> tuple[NDArray[np.float32], bool]:
    """s = [speed, gains] (float32) at a held speed, and whether the speed was clamped: the
    package's interpolation, operation for operation in float32."""
    nodes = schedule.speeds.astype(np.float32)
    table = schedule.table32
    v = np.float32(speed)
    clamped = bool(v < nodes[0] or v > nodes[-1])
    vc = min(max(v, nodes[0]), nodes[-1])
    k = 0
    while k < len(nodes) - 2 and vc > nodes[k + 1]:
        k += 1
    frac = np.float32((vc - nodes[k]) / (nodes[k + 1] - nodes[k]))
    gains = table[k] + frac * (table[k + 1] - table[k])
    return np.concatenate([[vc], gains]).astype(np.float32), clamped


def held_speeds(speed: Array) -> Array:
    """The speed the package's coefficients are computed at, per sample: the first sample's,
    then renewed whenever the measured speed has moved by at least :data:`SPEED_QUANTUM`
    (float32 comparisons, as in the package)."""
    v = np.asarray(speed, dtype=np.float32)
    out = np.empty(len(v), dtype=np.float32)
    quantum = np.float32(SPEED_QUANTUM)
    held = v[0] if len(v) else np.float32(0)
    for k, value in enumerate(v):
        if abs(value - held) >= quantum:
            held = value
        out[k] = held
    return out
