"""Deterministic road features: obstacles added on top of a road, and sampled (measured) profiles.

Obstacles (:class:`Plate`, :class:`CosineBump`, :class:`Pothole`, :class:`Step`) are small frozen
dataclasses with ``profile(x) -> (z, dz/dx)`` in m and m/m, applied to the ``'left'``, ``'right'``
or ``'both'`` wheel tracks. Rectangular edges are smoothed by a raised-cosine ramp of length
``ramp`` (default :data:`DEFAULT_RAMP`) centred on the nominal edge: a tyre envelopes a sharp edge
over part of its contact patch anyway, and the truth simulator needs a continuous height with a
bounded rate u' = v du/dx. Centring keeps the half-height point on the nominal edge and the area
under a plate equal to height * length; the plateau keeps the exact height.

:class:`SampledProfile` holds a profile given at distances (an array, or a text file read by
:meth:`SampledProfile.from_file`) and interpolates it linearly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from typing import Literal

import numpy as np

from modelgen.errors import DataError, SpecError
from modelgen.io.profile_text import read_tracks

TRACKS: tuple[str, str] = ("left", "right")
DEFAULT_RAMP = 0.05  # m; a few cm, short against a ~0.15 m tyre contact patch

Track = Literal["left", "right"]
TrackSpec = Literal["left", "right", "both"]


def check_track(track: object, *, allow_both: bool = False) -> str:
    """Return ``track`` if it names a wheel track, else raise :class:`SpecError`."""
    valid = (*TRACKS, "both") if allow_both else TRACKS
    if not isinstance(track, str) or track not in valid:
        raise SpecError(f"unknown track {track!r}; valid: {', '.join(map(repr, valid))}")
    return track


def check_number(label: str, value: object, *, positive: bool = False) -> float:
    """``value`` as a finite float (> 0 if ``positive``), else :class:`SpecError` naming it."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SpecError(f"{label} must be a number, got {value!r}") from None
    if not math.isfinite(v) or (positive and v <= 0.0):
        need = "a finite number > 0" if positive else "a finite number"
        raise SpecError(f"{label} must be {need}, got {value!r}")
    return v


def _smooth_step(x: np.ndarray, edge: float, ramp: float) -> tuple[np.ndarray, np.ndarray]:
    """Raised-cosine step from 0 to 1 over [edge - ramp/2, edge + ramp/2], and its slope (1/m).

    Outside the ramp the values are exactly 0 or 1 and the slope exactly 0 (``np.where``, not
    ``cos(pi)``'s rounding), so a plateau has exactly its nominal height.
    """
    s = (x - edge) / ramp + 0.5
    inside = (s > 0.0) & (s < 1.0)
    z = np.where(s >= 1.0, 1.0, np.where(inside, 0.5 - 0.5 * np.cos(np.pi * s), 0.0))
    dz = np.where(inside, 0.5 * np.pi / ramp * np.sin(np.pi * s), 0.0)
    return z, dz


@dataclass(frozen=True)
class Plate:
    """A rectangular plate of ``height`` (m) from ``start`` over ``length`` (m).

    The edges are raised-cosine ramps of length ``ramp`` (m, 0 < ramp <= length) centred on
    ``start`` and ``start + length``; the plateau [start + ramp/2, start + length - ramp/2] has
    exactly ``height``. A negative height is a recessed plate (see also :class:`Pothole`).
    """

    height: float
    length: float
    start: float
    track: TrackSpec = "both"
    ramp: float = DEFAULT_RAMP

    def __post_init__(self) -> None:
        check_number("Plate.height [m]", self.height)
        check_number("Plate.start [m]", self.start)
        length = check_number("Plate.length [m]", self.length, positive=True)
        ramp = check_number("Plate.ramp [m]", self.ramp, positive=True)
        check_track(self.track, allow_both=True)
        if ramp > length:
            raise SpecError(f"Plate.ramp={ramp} m is longer than Plate.length={length} m; "
                            "valid: 0 < ramp <= length")

    def profile(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Height (m) and slope (m/m) at distances ``x`` (m), each the shape of ``x``."""
        up, dup = _smooth_step(x, self.start, self.ramp)
        down, ddown = _smooth_step(x, self.start + self.length, self.ramp)
        return self.height * (up - down), self.height * (dup - ddown)


@dataclass(frozen=True)
class CosineBump:
    """A bump ``height/2 (1 - cos(2 pi (x - start) / length))`` on [start, start + length] (m).

    Smooth (continuous slope); a negative height is a cosine dip.
    """

    height: float
    length: float
    start: float
    track: TrackSpec = "both"

    def __post_init__(self) -> None:
        check_number("CosineBump.height [m]", self.height)
        check_number("CosineBump.start [m]", self.start)
        check_number("CosineBump.length [m]", self.length, positive=True)
        check_track(self.track, allow_both=True)

    def profile(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Height (m) and slope (m/m) at distances ``x`` (m), each the shape of ``x``."""
        phase = 2.0 * np.pi * (x - self.start) / self.length
        inside = (x > self.start) & (x < self.start + self.length)
        z = np.where(inside, 0.5 * self.height * (1.0 - np.cos(phase)), 0.0)
        dz = np.where(inside, np.pi * self.height / self.length * np.sin(phase), 0.0)
        return z, dz


@dataclass(frozen=True)
class Pothole:
    """A pothole of ``depth`` (m, > 0) over ``length`` (m) from ``start`` (m).

    ``shape='plate'`` is a recessed :class:`Plate` (flat bottom at exactly -depth, raised-cosine
    edges of length ``ramp``); ``shape='cosine'`` is a cosine dip (``ramp`` unused).
    """

    depth: float
    length: float
    start: float
    track: TrackSpec = "both"
    shape: Literal["plate", "cosine"] = "plate"
    ramp: float = DEFAULT_RAMP

    def __post_init__(self) -> None:
        check_number("Pothole.depth [m]", self.depth, positive=True)
        check_number("Pothole.start [m]", self.start)
        length = check_number("Pothole.length [m]", self.length, positive=True)
        ramp = check_number("Pothole.ramp [m]", self.ramp, positive=True)
        check_track(self.track, allow_both=True)
        if self.shape not in ("plate", "cosine"):
            raise SpecError(f"Pothole.shape={self.shape!r} unknown; valid: 'plate', 'cosine'")
        if self.shape == "plate" and ramp > length:
            raise SpecError(f"Pothole.ramp={ramp} m is longer than Pothole.length={length} m; "
                            "valid: 0 < ramp <= length")

    def _form(self) -> Plate | CosineBump:
        if self.shape == "plate":
            return Plate(-self.depth, self.length, self.start, self.track, self.ramp)
        return CosineBump(-self.depth, self.length, self.start, self.track)

    def profile(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Height (m, <= 0) and slope (m/m) at distances ``x`` (m), each the shape of ``x``."""
        return self._form().profile(x)


@dataclass(frozen=True)
class Step:
    """A step of ``height`` (m) at ``start`` (m), kept for every x beyond it.

    The edge is a raised-cosine ramp of length ``ramp`` (m) centred on ``start``.
    """

    height: float
    start: float
    track: TrackSpec = "both"
    ramp: float = DEFAULT_RAMP

    def __post_init__(self) -> None:
        check_number("Step.height [m]", self.height)
        check_number("Step.start [m]", self.start)
        check_number("Step.ramp [m]", self.ramp, positive=True)
        check_track(self.track, allow_both=True)

    def profile(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Height (m) and slope (m/m) at distances ``x`` (m), each the shape of ``x``."""
        z, dz = _smooth_step(x, self.start, self.ramp)
        return self.height * z, self.height * dz


Obstacle = Plate | CosineBump | Pothole | Step
OBSTACLE_TYPES = (Plate, CosineBump, Pothole, Step)


@dataclass(frozen=True, eq=False)
class SampledProfile:
    """A profile sampled at distances, interpolated linearly.

    Linear, because it never overshoots the data (cubic splines ring at steps and potholes in a
    measured profile), it is local, and its slope is exactly the derivative of the elevation it
    returns (the secant of each interval), so u and u' = v du/dx stay consistent. The slope is
    piecewise constant: the right-hand derivative at a sample, the left-hand one at the last.

    Parameters
    ----------
    distance : (M,) array, m, strictly increasing, M >= 2.
    elevation : (M,) array (same on both tracks) or (M, 2) array (left, right), m.
    outside : ``'error'`` raises :class:`SpecError` when evaluated outside
        [distance[0], distance[-1]]; ``'hold'`` holds the end elevations there (slope 0).
    """

    distance: np.ndarray
    elevation: np.ndarray
    outside: Literal["error", "hold"] = "error"

    def __post_init__(self) -> None:
        d = np.asarray(self.distance, dtype=float)
        z = np.asarray(self.elevation, dtype=float)
        if d.ndim != 1 or d.size < 2:
            raise DataError(f"profile distance must be a 1-D array of >= 2 values, got shape "
                            f"{d.shape}")
        if z.shape == d.shape:
            z = np.column_stack([z, z])
        if z.shape != (d.size, 2):
            raise DataError(f"profile elevation must have shape ({d.size},) or ({d.size}, 2), "
                            f"got {z.shape}")
        bad = np.flatnonzero(~np.isfinite(d) | ~np.isfinite(z).all(axis=1))
        if bad.size:
            raise DataError(f"profile sample {bad[0]} is not finite: distance={d[bad[0]]}, "
                            f"elevation={z[bad[0]]}")
        steps = np.flatnonzero(np.diff(d) <= 0.0)
        if steps.size:
            i = steps[0] + 1
            raise DataError(f"profile distance must increase strictly; sample {i} "
                            f"({d[i]} m) follows {d[i - 1]} m")
        if self.outside not in ("error", "hold"):
            raise SpecError(f"outside={self.outside!r} unknown; valid: 'error', 'hold'")
        object.__setattr__(self, "distance", d)
        object.__setattr__(self, "elevation", z)

    @classmethod
    def from_file(cls, path: str | PathLike[str], *,
                  outside: Literal["error", "hold"] = "error") -> SampledProfile:
        """Read a text profile: columns distance [m], elevation [m] (or left [m], right [m]).

        The syntax and the errors (DataError naming the file and line) are those of
        :func:`modelgen.io.profile_text.read_tracks`.
        """
        return cls(*read_tracks(path), outside)

    def evaluate(self, x: np.ndarray, tracks: tuple[str, ...], *, slope: bool = True
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Elevation (m) and slope (m/m), each (N, len(tracks)), at distances ``x`` (N,) m.

        ``slope`` is accepted for the surface protocol; the slope is always computed (cheap).
        """
        d = self.distance
        if self.outside == "error" and x.size and (x.min() < d[0] or x.max() > d[-1]):
            raise SpecError(f"profile evaluated at x in [{x.min()}, {x.max()}] m, outside its "
                            f"range [{d[0]}, {d[-1]}] m; pass outside='hold' to hold the end "
                            "elevations, or keep every wheel on the profile")
        cols = [TRACKS.index(t) for t in tracks]
        i = np.clip(np.searchsorted(d, x, side="right") - 1, 0, d.size - 2)
        z = self.elevation[:, cols]
        secant = (z[i + 1] - z[i]) / (d[i + 1] - d[i])[:, None]
        t = ((np.clip(x, d[0], d[-1]) - d[i]) / (d[i + 1] - d[i]))[:, None]
        held = ((x < d[0]) | (x > d[-1]))[:, None]
        return z[i] + t * (z[i + 1] - z[i]), np.where(held, 0.0, secant)
