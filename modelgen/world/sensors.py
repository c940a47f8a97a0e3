"""Sensors as data: channel descriptions, the suites a vehicle carries, and their signals.

A channel is one measured signal, described by

``kind``       ``displacement``, ``rate`` or ``acceleration`` of a coordinate (``of`` = its name);
               ``acceleration`` of the body point above a tyre (``at`` = the input's name: a body
               accelerometer); ``deflection`` of the suspension above a tyre (``of`` = the
               input's name or its 0-based index; extension positive); ``laser``: the body-to-road
               distance above a tyre minus its static value (``at`` = the input's name).
``name``       the column in measurement files (defaults below);
``sigma``      the white-noise standard deviation in the channel's SI unit (defaults below);
``quantum``    an optional quantization step, applied after the noise.

Default names: ``<coordinate>_<unit>`` (``z1_m``, ``theta_rad``), ``<coordinate>_d_<unit>``
(``z_d_mps``), ``<coordinate>_dd_<unit>`` (``z_dd_mps2``), ``acc_body_<input>_mps2``,
``defl_<input>_m``, ``laser_<input>_m``. Default sigmas: displacements 0.05 mm, angles
0.05 mrad, velocities 0.5 mm/s and 0.5 mrad/s, accelerations 0.02 m/s^2 (0.02 rad/s^2),
deflections 0.05 mm, laser 0.1 mm.

Suites: ``paper`` (the seed papers' assumption: every coordinate's displacement) and
``instrumented`` (what a test vehicle carries, per tyre ``<w>``: ``acc_body_<w>_mps2`` a body
accelerometer above the wheel, ``acc_wheel_<w>_mps2`` a hub accelerometer, ``defl_<w>_m`` a
suspension-deflection sensor, ``laser_<w>_m`` a laser height sensor). A vehicle file may declare
its own suites, or replace these, in ``SENSOR_SUITES`` (a dict of suite name to channel
descriptions as dicts with the keys above): the 2008 tractor's ``paper`` suite is its paper's
q1, q2, roll and body acceleration.

Noise is white, Gaussian, drawn from ``numpy.random.default_rng(seed)`` channel by channel in
the suite's order.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError
from modelgen.model.vehicle import VehicleModel
from modelgen.runtime.core import wheel_rows
from modelgen.world.measurement import coordinate_channel, rate_channel

Array = NDArray[np.float64]
KINDS = ("displacement", "rate", "acceleration", "deflection", "laser")
SUITES = ("paper", "instrumented")
#: Default sigma by the channel's unit suffix.
DEFAULT_SIGMA = {"m": 5e-5, "rad": 5e-5, "mps": 5e-4, "radps": 5e-4, "mps2": 0.02,
                 "radps2": 0.02}
DEFL_SIGMA = 5e-5
LASER_SIGMA = 1e-4
_ACC_SUFFIX = {"m": "mps2", "rad": "radps2"}
_KEYS = ("name", "kind", "of", "at", "sigma", "quantum")


@dataclass(frozen=True)
class Channel:
    """One sensor channel (module doc).

    Attributes
    ----------
    name : str
    kind : str
    of : str or None
        The coordinate (displacement, rate, acceleration) or the input (deflection).
    at : str or None
        The input above whose tyre the body point is (acceleration, laser).
    sigma : float
        Noise standard deviation (SI units of the channel).
    quantum : float
        Quantization step (0: none).
    """

    name: str
    kind: str
    of: str | None
    at: str | None
    sigma: float
    quantum: float = 0.0


def _suffix(model: VehicleModel, ch: dict[str, Any]) -> str:
    kind = ch["kind"]
    if kind in ("deflection", "laser"):
        return "m"
    if kind == "acceleration" and ch.get("at") is not None:
        return "mps2"
    unit = model.coordinate_units[model.coordinates.index(ch["of"])]
    return {"displacement": unit, "rate": {"m": "mps", "rad": "radps"}[unit],
            "acceleration": _ACC_SUFFIX[unit]}[kind]


def _default_name(model: VehicleModel, ch: dict[str, Any]) -> str:
    kind, of, at = ch["kind"], ch.get("of"), ch.get("at")
    if kind == "deflection":
        return f"defl_{of}_m"
    if kind == "laser":
        return f"laser_{at}_m"
    if kind == "acceleration" and at is not None:
        return f"acc_body_{at}_mps2"
    unit = model.coordinate_units[model.coordinates.index(of)]
    if kind == "displacement":
        return coordinate_channel(of, unit)
    if kind == "rate":
        return rate_channel(of, unit)
    return f"{of}_dd_{_ACC_SUFFIX[unit]}"


def _default_sigma(kind: str, suffix: str) -> float:
    return {"deflection": DEFL_SIGMA, "laser": LASER_SIGMA}.get(kind, DEFAULT_SIGMA[suffix])


def make_channel(model: VehicleModel, description: Mapping[str, Any], where: str = "") -> Channel:
    """A checked :class:`Channel` from a description dict (SpecError naming the key)."""
    where = where or f"{model.name} sensor channel {dict(description)}"
    ch = dict(description)
    unknown = sorted(set(ch) - set(_KEYS))
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {unknown}; valid: {', '.join(_KEYS)}")
    kind = ch.get("kind")
    if kind not in KINDS:
        raise SpecError(f"{where}: kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if kind == "deflection":
        of = ch.get("of")
        if isinstance(of, int) and not isinstance(of, bool) and 0 <= of < len(model.inputs):
            ch["of"] = model.inputs[of]
        elif of not in model.inputs:
            raise SpecError(f"{where}: a deflection is 'of' an input ({', '.join(model.inputs)}"
                            f") or its index 0..{len(model.inputs) - 1}, got {of!r}")
    elif kind == "laser" or (kind == "acceleration" and "at" in ch):
        if ch.get("at") not in model.inputs:
            raise SpecError(f"{where}: 'at' must name the input above whose tyre the sensor "
                            f"sits ({', '.join(model.inputs)}), got {ch.get('at')!r}")
    elif ch.get("of") not in model.coordinates:
        raise SpecError(f"{where}: a {kind} is 'of' a coordinate ({', '.join(model.coordinates)}"
                        f"), got {ch.get('of')!r}")
    suffix = _suffix(model, ch)
    name = ch.get("name") or _default_name(model, ch)
    sigma = ch.get("sigma", _default_sigma(kind, suffix))
    quantum = ch.get("quantum", 0.0)
    for key, value in (("sigma", sigma), ("quantum", quantum)):
        if isinstance(value, bool) or not isinstance(value, int | float) or \
                not (np.isfinite(value) and value >= 0):
            raise SpecError(f"{where}: {key} must be a number >= 0, got {value!r}")
    return Channel(str(name), kind, ch.get("of") if kind != "laser" else None, ch.get("at"),
                   float(sigma), float(quantum))


def _builtin_suite(model: VehicleModel, suite: str) -> list[dict[str, Any]]:
    if suite == "paper":
        return [{"kind": "displacement", "of": c} for c in model.coordinates]
    rows = dict(zip(model.inputs, wheel_coordinates(model), strict=True))
    out: list[dict[str, Any]] = []
    for w in model.inputs:
        out += [{"kind": "acceleration", "at": w},
                {"kind": "acceleration", "of": rows[w], "name": f"acc_wheel_{w}_mps2"},
                {"kind": "deflection", "of": w}, {"kind": "laser", "at": w}]
    return out


def wheel_coordinates(model: VehicleModel) -> tuple[str, ...]:
    """The wheel coordinate above each tyre, in input order (from the compiled model)."""
    return tuple(model.coordinates[r] for r in wheel_rows(model))


def suite_names(model: VehicleModel) -> tuple[str, ...]:
    """The suites a vehicle carries: the built-in ones and those its file declares."""
    return tuple(dict.fromkeys((*SUITES, *model.sensor_suites)))


def sensor_suite(model: VehicleModel, suite: str) -> tuple[Channel, ...]:
    """The channels of a suite: the vehicle file's declaration, else the built-in one."""
    if suite in model.sensor_suites:
        descriptions: Sequence[Mapping[str, Any]] = model.sensor_suites[suite]
    elif suite in SUITES:
        descriptions = _builtin_suite(model, suite)
    else:
        raise SpecError(f"unknown sensor suite {suite!r} for {model.name}; valid: "
                        f"{', '.join(suite_names(model))}")
    channels = tuple(make_channel(model, d, f"{model.name} suite {suite!r} channel {i}")
                     for i, d in enumerate(descriptions))
    names = [c.name for c in channels]
    if len(set(names)) != len(names):
        raise SpecError(f"{model.name} suite {suite!r} repeats a channel name: {names}")
    return channels


def channel_catalog(model: VehicleModel) -> dict[str, Channel]:
    """Every channel a measurement of the vehicle may carry, by name: those of every suite,
    then every kind under its default name."""
    out: dict[str, Channel] = {}
    for suite in suite_names(model):
        for ch in sensor_suite(model, suite):
            out.setdefault(ch.name, ch)
    generic = [{"kind": k, "of": c} for c in model.coordinates
               for k in ("displacement", "rate", "acceleration")]
    generic += [{"kind": "acceleration", "at": w} for w in model.inputs]
    generic += [{"kind": "deflection", "of": w} for w in model.inputs]
    generic += [{"kind": "laser", "at": w} for w in model.inputs]
    for d in generic:
        ch = make_channel(model, d)
        out.setdefault(ch.name, ch)
    return out


def clean_signal(model: VehicleModel, channel: Channel, truth: Any) -> Array:
    """The noise-free signal (N,) of one channel from a
    :class:`~modelgen.world.simulation.Truth`."""
    if channel.kind == "deflection":
        return truth.deflections[:, model.inputs.index(channel.of)]
    if channel.kind == "laser":
        j = model.inputs.index(channel.at)
        return truth.body_heights[:, j] - truth.u[:, j]
    if channel.kind == "acceleration" and channel.at is not None:
        return truth.corner_accelerations[:, model.inputs.index(channel.at)]
    i = model.coordinates.index(channel.of)
    return {"displacement": truth.q, "rate": truth.qd, "acceleration": truth.qdd}[
        channel.kind][:, i]


def measure(
    model: VehicleModel,
    suite: str,
    truth: Any,
    seed: int,
    noise: Mapping[str, float] | float | None = None,
    quantization: Mapping[str, float] | None = None,
) -> tuple[dict[str, Array], dict[str, float]]:
    """Sensor channels with seeded white noise and optional quantization.

    Parameters
    ----------
    model : VehicleModel
    suite : str
        A suite of :func:`suite_names`.
    truth : Truth
    seed : int
    noise : mapping of channel to sigma, a scale factor on every channel's sigma, or None
        (the channels' own). ``0`` gives noise-free channels.
    quantization : mapping of channel to step (channel units), optional
        Overrides the channels' own ``quantum``.

    Returns
    -------
    channels : dict of name to (N,) array
    sigmas : dict of name to the sigma used
    """
    channels_spec = sensor_suite(model, suite)
    overrides = dict(noise) if isinstance(noise, Mapping) else {}
    scale = float(noise) if isinstance(noise, int | float) else 1.0
    names = [c.name for c in channels_spec]
    unknown = sorted((set(overrides) | set(quantization or {})) - set(names))
    if unknown:
        raise SpecError(f"noise/quantization for unknown channel(s) {unknown}; "
                        f"the {suite} suite of {model.name} has: {', '.join(names)}")
    rng = np.random.default_rng(seed)
    channels, sigmas = {}, {}
    for ch in channels_spec:
        signal = clean_signal(model, ch, truth)
        sigma = float(overrides.get(ch.name, ch.sigma * scale))
        if not (sigma >= 0 and np.isfinite(sigma)):
            raise SpecError(f"noise sigma for {ch.name} must be >= 0, got {sigma!r}")
        values = signal + sigma * rng.standard_normal(signal.shape)
        step = (quantization or {}).get(ch.name, ch.quantum)
        if step:
            values = np.round(values / step) * step
        channels[ch.name], sigmas[ch.name] = values, sigma
    return channels, sigmas
