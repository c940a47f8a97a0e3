"""Speed over a drive: constant, a ramp, or stop-and-go traffic.

A profile is piecewise linear in time (knots of time and speed), repeated when ``cycle`` is set;
the drive lasts until the front axle has covered the scenario's length. Speeds are in km/h at
the interface, m/s inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SpeedProfile:
    """Speed as a piecewise-linear function of time.

    Attributes
    ----------
    name : str
        How reports name it (``ramp 36->108 km/h``).
    knots_s : tuple of float
        Knot times (s), increasing from 0.
    knots_kmh : tuple of float
        Speed at each knot (km/h, > 0: the observers' gains scale with speed, a standstill
        has no road to estimate).
    cycle : bool
        Repeat the pattern (its last knot's speed must equal its first's).
    """

    name: str
    knots_s: tuple[float, ...]
    knots_kmh: tuple[float, ...]
    cycle: bool = False

    def __post_init__(self) -> None:
        if len(self.knots_s) != len(self.knots_kmh) or not self.knots_s:
            raise SpecError(f"speed profile {self.name!r}: give as many knot times as speeds")
        if self.knots_s[0] != 0 or any(np.diff(self.knots_s) <= 0):
            raise SpecError(f"speed profile {self.name!r}: knot times must start at 0 s and "
                            f"increase, got {self.knots_s}")
        if not all(math.isfinite(v) and v > 0 for v in self.knots_kmh):
            raise SpecError(f"speed profile {self.name!r}: speeds must be finite and > 0 km/h, "
                            f"got {self.knots_kmh}")
        if self.cycle and (len(self.knots_s) < 2 or self.knots_kmh[0] != self.knots_kmh[-1]):
            raise SpecError(f"speed profile {self.name!r}: a cycle needs two or more knots and "
                            f"ends at its starting speed")

    def at(self, t: Array) -> Array:
        """Speed (m/s) at times ``t`` (s)."""
        t = np.asarray(t, dtype=np.float64)
        if self.cycle:
            t = np.mod(t, self.knots_s[-1])
        return np.interp(t, self.knots_s, self.knots_kmh) / 3.6


def constant(speed_kmh: float) -> SpeedProfile:
    """A steady speed."""
    return SpeedProfile(f"{speed_kmh:g} km/h", (0.0,), (float(speed_kmh),))


def ramp(start_kmh: float, end_kmh: float, length_m: float) -> SpeedProfile:
    """A uniform acceleration from ``start_kmh`` to ``end_kmh`` over ``length_m`` metres."""
    if not (length_m > 0 and start_kmh > 0 and end_kmh > 0):
        raise SpecError(f"ramp: speeds and length must be > 0, got {start_kmh!r} -> "
                        f"{end_kmh!r} km/h over {length_m!r} m")
    duration = 2.0 * length_m / ((start_kmh + end_kmh) / 3.6)
    return SpeedProfile(f"ramp {start_kmh:g}->{end_kmh:g} km/h", (0.0, duration),
                        (float(start_kmh), float(end_kmh)))


def stop_and_go(cruise_kmh: float, crawl_kmh: float = 5.0, cruise_s: float = 20.0,
                crawl_s: float = 5.0, accel_mps2: float = 1.5) -> SpeedProfile:
    """Traffic: cruise, brake at ``accel_mps2`` to a crawl, crawl, accelerate back; repeated."""
    if not (cruise_kmh > crawl_kmh > 0 and cruise_s > 0 and crawl_s > 0 and accel_mps2 > 0):
        raise SpecError("stop_and_go: need cruise_kmh > crawl_kmh > 0 and positive durations "
                        "and acceleration")
    ramp_s = (cruise_kmh - crawl_kmh) / 3.6 / accel_mps2
    knots = np.cumsum([0.0, cruise_s, ramp_s, crawl_s, ramp_s])
    return SpeedProfile(f"stop-and-go {cruise_kmh:g}/{crawl_kmh:g} km/h", tuple(knots),
                        (cruise_kmh, cruise_kmh, crawl_kmh, crawl_kmh, cruise_kmh), cycle=True)


def drive_samples(profile: SpeedProfile, length_m: float, rate_hz: float
                  ) -> tuple[Array, Array]:
    """Sample times (s) and speeds (m/s) of a drive covering ``length_m`` metres.

    The last sample is the first at which the front axle (trapezoid-integrated speed, exact for
    the piecewise-linear profile sampled at its knots' resolution) has covered the length.
    """
    dt = 1.0 / rate_hz
    # How long the drive lasts, from the distance over the knots (a slowest-speed bound would
    # ask for millions of samples of a profile that crawls or nearly stops for a while).
    knots_mps = np.asarray(profile.knots_kmh) / 3.6
    over_knots = float(np.sum(0.5 * np.diff(profile.knots_s) * (knots_mps[1:] + knots_mps[:-1])))
    if profile.cycle:
        duration = math.ceil(length_m / over_knots) * profile.knots_s[-1]
    else:
        duration = profile.knots_s[-1] + max(length_m - over_knots, 0.0) / knots_mps[-1]
    n_max = int(math.ceil((1.01 * duration + 1.0) * rate_hz)) + 2  # margin: sampled trapezoid
    time = np.arange(n_max) * dt
    speed = profile.at(time)
    x = np.concatenate([[0.0], np.cumsum(0.5 * dt * (speed[1:] + speed[:-1]))])
    n = int(np.searchsorted(x, length_m)) + 1
    return time[:n], speed[:n]
