"""Sensor faults of real recordings, applied to simulated channels: bias, drift, saturation,
quantization and dropouts.

Every field takes either one number for all channels or a mapping of channel-name shell
patterns to numbers (``{"*_m": 0.0005}``: every displacement channel); a pattern that matches no
channel raises. Bias and drift given as one number are in units of each channel's noise sigma (so
one setting means the same on displacements and accelerations); given per pattern they are in
the channel's own unit (per second for drift). The order is the sensor chain's: the clean signal
with noise (:func:`modelgen.world.sensors.measure`), then bias and drift, saturation at the
sensor's range, quantization by its converter, and dropouts last (NaN runs: the logger lost
the samples).

Dropouts: runs of ``dropout_s`` seconds start on average every ``dropout_every_s`` seconds
(exponential spacing, seeded), each in one matching channel drawn at random
(``dropout_scope="one"``) or in all of them (``"all"``, a logger frame lost).
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError

Array = NDArray[np.float64]
PerChannel = float | Mapping[str, float]


@dataclass(frozen=True)
class SensorFaults:
    """What goes wrong between the sensor and the file.

    Attributes
    ----------
    bias : float or mapping
        Constant offset (sigmas, or channel units per pattern).
    drift : float or mapping
        Linear drift rate (sigmas per second, or channel units per second per pattern).
    saturation : float or mapping
        Range: values are clipped to +-saturation (channel units; 0 = none).
    quantization : float or mapping
        Converter step (channel units; 0 = none).
    dropout_s : float
        Length of each NaN run (s; 0 = no dropouts).
    dropout_every_s : float
        Mean spacing of the runs' starts (s).
    dropout_channels : str
        Shell pattern of the channels that drop out.
    dropout_scope : {"one", "all"}
    """

    bias: PerChannel = 0.0
    drift: PerChannel = 0.0
    saturation: PerChannel = 0.0
    quantization: PerChannel = 0.0
    dropout_s: float = 0.0
    dropout_every_s: float = 10.0
    dropout_channels: str = "*"
    dropout_scope: str = "one"

    def __post_init__(self) -> None:
        for name in ("dropout_s", "dropout_every_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value) or value < 0:
                raise SpecError(f"faults.{name} must be a number >= 0 s, got {value!r}")
        if self.dropout_s > 0 and self.dropout_every_s <= self.dropout_s:
            raise SpecError(f"faults.dropout_every_s ({self.dropout_every_s!r} s) must exceed "
                            f"faults.dropout_s ({self.dropout_s!r} s)")
        if self.dropout_scope not in ("one", "all"):
            raise SpecError(f"faults.dropout_scope must be 'one' or 'all', got "
                            f"{self.dropout_scope!r}")

    def as_dict(self) -> dict[str, Any]:
        """Plain data for a measurement's metadata."""
        return {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in asdict(self).items()}


def _per_channel(field: str, value: PerChannel, names: list[str], scale: Mapping[str, float]
                 ) -> dict[str, float]:
    """The field's value for each channel (scalar values times ``scale``)."""
    if isinstance(value, Mapping):
        out = dict.fromkeys(names, 0.0)
        for pattern, v in value.items():
            hits = [n for n in names if fnmatch.fnmatchcase(n, pattern)]
            if not hits:
                raise SpecError(f"faults.{field}: pattern {pattern!r} matches no channel; "
                                f"channels: {', '.join(names)}")
            for n in hits:
                out[n] = _number(f"faults.{field}[{pattern!r}]", v)
        return out
    v = _number(f"faults.{field}", value)
    return {n: v * scale.get(n, 1.0) for n in names}


def _number(where: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SpecError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def dropout_runs(n: int, dt: float, faults: SensorFaults, names: list[str],
                 rng: np.random.Generator) -> list[tuple[str, int, int]]:
    """The NaN runs as (channel, first sample, number of samples)."""
    if faults.dropout_s <= 0:
        return []
    eligible = [c for c in names if fnmatch.fnmatchcase(c, faults.dropout_channels)]
    if not eligible:
        raise SpecError(f"faults.dropout_channels {faults.dropout_channels!r} matches no "
                        f"channel; channels: {', '.join(names)}")
    length = max(1, int(round(faults.dropout_s / dt)))
    runs: list[tuple[str, int, int]] = []
    t = rng.exponential(faults.dropout_every_s)
    while True:
        start = int(round(t / dt))
        if start + length >= n:
            return runs
        hit = eligible if faults.dropout_scope == "all" else [str(rng.choice(eligible))]
        runs += [(c, start, length) for c in hit]
        # the next run starts after this one ends: runs never merge into a longer gap
        t = (start + length) * dt + rng.exponential(faults.dropout_every_s)


def apply_faults(channels: Mapping[str, Array], sigmas: Mapping[str, float], time: Array,
                 faults: SensorFaults, seed: int) -> tuple[dict[str, Array], dict[str, Any]]:
    """The channels as the faulty sensors and logger deliver them.

    Parameters
    ----------
    channels : mapping of name to (N,) array, the noisy channels
    sigmas : mapping of name to the noise sigma used (units of the channel)
    time : (N,) s
    faults : SensorFaults
    seed : int
        Seeds where the dropouts fall.

    Returns
    -------
    channels : dict of name to (N,) array (new arrays; NaN where dropped)
    record : dict
        ``faults`` (the settings) and ``dropouts`` (list of [channel, first sample, samples]).
    """
    names = list(channels)
    bias = _per_channel("bias", faults.bias, names, sigmas)
    drift = _per_channel("drift", faults.drift, names, sigmas)
    limit = _per_channel("saturation", faults.saturation, names, {})
    step = _per_channel("quantization", faults.quantization, names, {})
    t = time - time[0]
    out: dict[str, Array] = {}
    for name in names:
        values = np.asarray(channels[name], dtype=np.float64) + bias[name] + drift[name] * t
        if limit[name] > 0:
            values = np.clip(values, -limit[name], limit[name])
        if step[name] > 0:
            values = step[name] * np.round(values / step[name])
        out[name] = values
    runs = dropout_runs(time.size, float(time[1] - time[0]), faults, names,
                        np.random.default_rng(seed))
    for name, first, count in runs:
        out[name][first:first + count] = np.nan
    return out, {"faults": faults.as_dict(), "dropouts": [list(r) for r in runs]}
