"""Wheel inputs: each wheel's road height and rate, sampled where that wheel is.

A wheel sits on a track ('left' or 'right') at an offset behind the front axle, so the rear
wheels see the front tracks later by wheelbase / speed. Speed may be constant, one value per
sample, or a function of time (integrated to distance exactly for piecewise-linear speed).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from modelgen.errors import SpecError
from modelgen.model.vehicle import Geometry
from modelgen.world.obstacles import Track, check_number, check_track
from modelgen.world.roads import Road

Speed = float | ArrayLike | Callable[[np.ndarray], ArrayLike]


@dataclass(frozen=True)
class Wheel:
    """A wheel on ``track`` ('left'/'right'), ``offset`` m behind the front axle (>= 0)."""

    track: Track
    offset: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        check_track(self.track)
        if check_number("Wheel.offset [m]", self.offset) < 0.0:
            raise SpecError(f"Wheel.offset={self.offset} m is ahead of the front axle; "
                            "valid: >= 0 (m behind the front axle)")


def vehicle_wheels(geometry: Geometry) -> list[Wheel]:
    """The wheels of a vehicle, in its input order, from its geometry (each tyre's track and
    offset behind the front axle)."""
    return [Wheel(track, float(offset), name) for name, track, offset in
            zip(geometry.inputs, geometry.tracks, geometry.offsets, strict=True)]


def four_wheels(wheelbase: float) -> tuple[Wheel, Wheel, Wheel, Wheel]:
    """Front-left, front-right, rear-left, rear-right wheels of a two-axle vehicle (wheelbase m)."""
    lb = check_number("wheelbase [m]", wheelbase, positive=True)
    return (Wheel("left", 0.0, "FL"), Wheel("right", 0.0, "FR"),
            Wheel("left", lb, "RL"), Wheel("right", lb, "RR"))


class WheelInputs(NamedTuple):
    """Road inputs per wheel: heights ``u`` (N, n_wheels) m and rates ``du`` (N, n_wheels) m/s."""

    u: np.ndarray
    du: np.ndarray


def _samples(samples: ArrayLike, name: str) -> np.ndarray:
    s = np.asarray(samples, dtype=float)
    if s.ndim != 1 or s.size == 0 or not np.isfinite(s).all():
        raise SpecError(f"{name} samples must be a non-empty finite 1-D array, shape {s.shape}")
    bad = np.flatnonzero(np.diff(s) <= 0.0)
    if bad.size:
        i = bad[0] + 1
        raise SpecError(f"{name} sample spacing must be > 0: {name}[{i}]={s[i]} follows "
                        f"{name}[{i - 1}]={s[i - 1]}")
    return s


def _speed_at(speed: Speed, at: np.ndarray, name: str) -> np.ndarray:
    v = np.asarray(speed(at) if callable(speed) else speed, dtype=float)
    if v.ndim != 0 and v.shape != at.shape:
        raise SpecError(f"speed has shape {v.shape}; valid: a scalar or one value per {name} "
                        f"sample, shape {at.shape}, or a callable of {name}")
    v = np.broadcast_to(v, at.shape)
    bad = np.flatnonzero(~(np.isfinite(v) & (v > 0.0)))
    if bad.size:
        i = bad[0]
        raise SpecError(f"speed must be finite and > 0 m/s; got {v[i]} at {name}={at[i]}")
    return v


def travelled_distance(t: ArrayLike, speed: Speed, *, start: float = 0.0
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Front-axle position x(t) (N,) m and speed v(t) (N,) m/s at times ``t`` (N,) s.

    x(t[0]) = start. A constant speed gives x = start + v (t - t[0]) exactly; an array (one
    speed per sample) is integrated by the trapezoid rule, exact for speed piecewise linear
    between samples; a callable v(t) by Simpson's rule with the interval midpoints, exact for a
    piecewise quadratic speed.
    """
    ts = _samples(t, "t")
    x0 = check_number("start [m]", start)
    v = _speed_at(speed, ts, "t")
    if not callable(speed) and np.ndim(speed) == 0:
        return x0 + v * (ts - ts[0]), v
    dt = np.diff(ts)
    if callable(speed):
        vm = _speed_at(speed, 0.5 * (ts[1:] + ts[:-1]), "t")
        steps = dt / 6.0 * (v[:-1] + 4.0 * vm + v[1:])
    else:
        steps = 0.5 * dt * (v[:-1] + v[1:])
    return x0 + np.concatenate([[0.0], np.cumsum(steps)]), v


def wheel_inputs(road: Road, wheels: Sequence[Wheel | tuple[str, float]], samples: ArrayLike,
                 speed: Speed, *, domain: Literal["time", "distance"] = "time",
                 start: float = 0.0) -> WheelInputs:
    """Each wheel's road height u and rate u' = v du/dx at the samples.

    Wheel w sits at x_front - offset_w, so a rear wheel sees the front wheels' track later, by
    wheelbase / speed at constant speed.

    Parameters
    ----------
    road : the road.
    wheels : (n_wheels,) :class:`Wheel` or (track, offset m) pairs.
    samples : (N,) strictly increasing; times in s (``domain='time'``) or front-axle distances
        in m (``domain='distance'``).
    speed : m/s, > 0: a scalar, one value per sample (N,), or a callable of the samples.
        In the time domain it is integrated to distance, see :func:`travelled_distance`.
    start : m, the front axle's position at the first time sample (time domain only).

    Returns
    -------
    WheelInputs(u (N, n_wheels) m, du (N, n_wheels) m/s)
    """
    ws = [w if isinstance(w, Wheel) else Wheel(*w) for w in wheels]
    if not ws:
        raise SpecError("wheels is empty; give at least one Wheel(track, offset)")
    if domain == "time":
        x, v = travelled_distance(samples, speed, start=start)
    elif domain == "distance":
        x = _samples(samples, "x")
        v = _speed_at(speed, x, "x")
    else:
        raise SpecError(f"domain={domain!r} unknown; valid: 'time', 'distance'")
    u = np.empty((x.size, len(ws)))
    du = np.empty_like(u)
    for offset in sorted({w.offset for w in ws}):  # one evaluation per axle, both tracks at once
        cols = [j for j, w in enumerate(ws) if w.offset == offset]
        z, dz = road.evaluate(x - offset, tuple(ws[j].track for j in cols))
        u[:, cols] = z
        du[:, cols] = v[:, None] * dz
    return WheelInputs(u, du)
