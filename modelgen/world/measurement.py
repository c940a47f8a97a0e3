"""Measurement: sensor channels sampled in time, with the truth kept alongside when simulated.

Channel names carry their unit as a suffix (``z1_m``, ``theta_rad``, ``acc_body_front_left_mps2``),
the same names the CSV and MDF4 files use. No SymPy or CasADi here: this is runtime data.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError

Array = NDArray[np.float64]
#: Channel-name suffix of a coordinate's unit and of its rate's unit.
UNIT_SUFFIX = {"m": "m", "rad": "rad"}
RATE_SUFFIX = {"m": "mps", "rad": "radps"}


def coordinate_channel(coordinate: str, unit: str) -> str:
    """The channel holding a coordinate itself, e.g. ``z1_m``, ``theta_rad``."""
    return f"{coordinate}_{UNIT_SUFFIX[unit]}"


def rate_channel(coordinate: str, unit: str) -> str:
    """The channel holding a coordinate's rate, e.g. ``z_d_mps``, ``theta_d_radps``."""
    return f"{coordinate}_d_{RATE_SUFFIX[unit]}"


@dataclass
class Measurement:
    """Sensor channels of one drive.

    Attributes
    ----------
    vehicle : str
        The vehicle the channels belong to.
    sensors : str
        The sensor suite (``"paper"``, ``"instrumented"``, or ``"file"``).
    time : ndarray, (N,)  s, strictly increasing, uniform.
    distance : ndarray, (N,)  m, the front axle's travelled distance.
    speed : ndarray, (N,)  m/s.
    channels : dict of str to ndarray (N,)
        Sensor signals, names with unit suffix.
    truth : Truth or None
        The simulator's true states and road inputs (None for real data).
    metadata : dict
        Scenario name, seed, parameter set, noise levels, ...
    """

    vehicle: str
    sensors: str
    time: Array
    distance: Array
    speed: Array
    channels: dict[str, Array]
    truth: Any = None
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def dt(self) -> float:
        """The sample interval (s)."""
        return float(self.time[1] - self.time[0])

    def __len__(self) -> int:
        return int(self.time.size)

    def channel(self, name: str) -> Array:
        """One channel by name; a missing one raises DataError listing those present."""
        if name not in self.channels:
            raise DataError(
                f"measurement has no channel {name!r}; present: {', '.join(self.channels)}"
            )
        return self.channels[name]

    def validate(self, rtol: float = 1e-6, gaps: bool = False) -> None:
        """Check shapes, finiteness and a uniform, increasing time base (DataError).

        ``gaps``: sensor channels may hold NaN runs (samples the logger lost; the observers
        bridge them, :mod:`modelgen.estimation.gaps`); time, distance and speed may not, and
        no value may be infinite or a channel entirely NaN.
        """
        n = self.time.size
        if n < 2:
            raise DataError(f"a measurement needs at least 2 samples, got {n}")
        steps = np.diff(self.time)
        bad = np.flatnonzero(~(steps > 0))
        if bad.size:
            i = int(bad[0]) + 1
            raise DataError(f"time is not increasing at sample {i}: "
                            f"{self.time[i]!r} after {self.time[i - 1]!r}")
        uneven = np.flatnonzero(np.abs(steps - steps[0]) > rtol * steps[0] + 1e-12)
        if uneven.size:
            i = int(uneven[0]) + 1
            raise DataError(f"time is not uniformly sampled at sample {i}: step "
                            f"{steps[i - 1]!r} s differs from the first step {steps[0]!r} s")
        for name, values in {"distance": self.distance, "speed": self.speed,
                             **self.channels}.items():
            if values.shape != (n,):
                raise DataError(f"channel {name!r} has shape {values.shape}, expected ({n},)")
            bad = ~np.isfinite(values)
            if gaps and name in self.channels:
                if np.isnan(values).all():
                    raise DataError(f"channel {name!r} is NaN at every sample")
                bad = np.isinf(values)
            nonfinite = np.flatnonzero(bad)
            if nonfinite.size:
                raise DataError(f"channel {name!r} is NaN or infinite at sample "
                                f"{int(nonfinite[0])} ({nonfinite.size} samples in all)")
