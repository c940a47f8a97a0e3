"""Sensors as data: channel descriptions, sensor suites and files, and their signals.

A channel is one measured signal, a table of

``kind``       ``displacement``, ``rate`` or ``acceleration`` of a coordinate (``of`` = its name);
               ``acceleration`` of a body point (``at`` = an input's name: the point above that
               tyre, or ``[x, y]``: x m ahead of and y m left of the body's reference point,
               numbers or expressions of the vehicle's parameters such as ``"r1 - 0.2"``);
               ``deflection`` of the suspension above a tyre (``of`` = the input's name or its
               0-based index; extension positive); ``laser``: the body-to-road distance above a
               tyre minus its static value (``at`` = the input's name).
``name``       the column in measurement files (defaults below);
``sigma``      the white-noise standard deviation in the channel's SI unit (defaults below);
``quantum``    an optional quantization step, applied last;
``prefilter``  an optional filter the logger applied before sampling: one stage or a list of
               stages (:mod:`modelgen.world.logger_filters`), e.g.
               ``{type = "butterworth", order = N, cutoff_hz = F}``,
               ``{type = "elliptic", order = 4, cutoff_hz = 20, ripple_db = 0.5,
               attenuation_db = 60}``, ``{type = "first-order", btype = "highpass",
               cutoff_hz = 0.1}`` (an AC coupling) or ``{sos = [[...]], rate_hz = R}``.

Default names: ``<coordinate>_<unit>`` (``z1_m``, ``theta_rad``), ``<coordinate>_d_<unit>``
(``z_d_mps``), ``<coordinate>_dd_<unit>`` (``z_dd_mps2``), ``acc_body_<input>_mps2``,
``acc_body_x<x>_y<y>_mps2`` at a body point, ``defl_<input>_m``, ``laser_<input>_m``. Default
sigmas: displacements 0.05 mm, angles 0.05 mrad, velocities 0.5 mm/s and 0.5 mrad/s,
accelerations 0.02 m/s^2 (0.02 rad/s^2), deflections 0.05 mm, laser 0.1 mm.

A suite is a list of channels: a sensor file (TOML, ``[[channel]]`` tables, optional top-level
``name`` and ``description``), a vehicle file's ``SENSOR_SUITES`` entry (the same tables as
dicts), or one of the built-in files ``paper`` (every coordinate's displacement: the seed
papers' assumption) and ``instrumented`` (per tyre a body accelerometer above the wheel, a hub
accelerometer, a suspension-deflection sensor and a laser), in ``modelgen/world/suites/``. A
table with ``for_each = "coordinate"`` or ``"input"`` stands for one channel per coordinate
(input), with ``{coordinate}``, ``{unit}``, ``{input}`` and ``{wheel}`` (the input's wheel
coordinate) replaced in its values; consecutive tables with the same ``for_each`` expand
together, one coordinate (input) at a time. A vehicle's own suite of a built-in name replaces
the built-in one (the 2008 tractor's ``paper`` suite is its paper's q1, q2, roll and body
acceleration).

Signals: the truth's channel plus white Gaussian noise, drawn from
``numpy.random.default_rng(seed)`` channel by channel in the suite's order, then the
pre-filter (causal, from rest at the first sample), then the quantization.
"""

from __future__ import annotations

import ast
import operator
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError
from modelgen.io.toml_file import read_toml
from modelgen.model.vehicle import VehicleModel
from modelgen.runtime.core import has_body_point, wheel_rows
from modelgen.world.logger_filters import TYPES, Prefilter
from modelgen.world.logger_filters import apply as apply_stages
from modelgen.world.logger_filters import describe as describe_prefilter
from modelgen.world.logger_filters import design as design_prefilter
from modelgen.world.logger_filters import parse as parse_prefilter
from modelgen.world.logger_map import CHANNEL_KEYS as LOGGER_KEYS
from modelgen.world.logger_map import TABLES as LOGGER_TABLES
from modelgen.world.logger_map import LoggerMap, parse_logger_map
from modelgen.world.measurement import coordinate_channel, rate_channel

Array = NDArray[np.float64]
KINDS = ("displacement", "rate", "acceleration", "deflection", "laser")
SUITES_DIR = Path(__file__).parent / "suites"
SUITES = ("paper", "instrumented")
#: Default sigma by the channel's unit suffix.
DEFAULT_SIGMA = {"m": 5e-5, "rad": 5e-5, "mps": 5e-4, "radps": 5e-4, "mps2": 0.02,
                 "radps2": 0.02}
DEFL_SIGMA = 5e-5
LASER_SIGMA = 1e-4
PREFILTERS = TYPES
_ACC_SUFFIX = {"m": "mps2", "rad": "radps2"}
_KEYS = ("name", "kind", "of", "at", "sigma", "quantum", "prefilter", "for_each",
         *LOGGER_KEYS)
_OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
              ast.Div: operator.truediv, ast.USub: operator.neg, ast.UAdd: operator.pos}
Point = tuple[float | str, float | str]


@dataclass(frozen=True)
class Channel:
    """One sensor channel (module doc).

    Attributes
    ----------
    name : str
    kind : str
    of : str or None
        The coordinate (displacement, rate, acceleration) or the input (deflection).
    at : str, (x, y) or None
        The input above whose tyre the body point is, or the body point (x ahead, y left, m:
        numbers or parameter expressions) of an acceleration; the input of a laser.
    sigma : float
        Noise standard deviation (SI units of the channel).
    quantum : float
        Quantization step (0: none).
    prefilter : tuple of Stage or None
        The logger's filter stages, in order (:mod:`modelgen.world.logger_filters`).
    """

    name: str
    kind: str
    of: str | None
    at: str | Point | None
    sigma: float
    quantum: float = 0.0
    prefilter: Prefilter | None = None

    @property
    def at_point(self) -> bool:
        """Whether the channel sits at a body point given by coordinates (not above a tyre)."""
        return isinstance(self.at, tuple)

    def description(self) -> dict[str, Any]:
        """The channel as a table of the sensor-file schema (plain data)."""
        out: dict[str, Any] = {"name": self.name, "kind": self.kind}
        if self.of is not None:
            out["of"] = self.of
        if self.at is not None:
            out["at"] = list(self.at) if self.at_point else self.at
        out["sigma"] = self.sigma
        if self.quantum:
            out["quantum"] = self.quantum
        if self.prefilter:
            out["prefilter"] = describe_prefilter(self.prefilter)
        return out


def evaluate(value: float | str, values: Mapping[str, float], where: str) -> float:
    """A number, or an arithmetic expression of parameter names (``+ - * /``, parentheses)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)

    def walk(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id in values:
            return float(values[node.id])
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](walk(node.left), walk(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](walk(node.operand))
        raise SpecError(f"{where}: {value!r} is not a number or an expression of the "
                        f"parameters ({', '.join(values)}) with + - * /")

    try:
        tree = ast.parse(str(value), mode="eval")
    except SyntaxError:
        raise SpecError(f"{where}: {value!r} is not a number or a parameter expression"
                        ) from None
    return walk(tree.body)


def _point_label(at: Point) -> str:
    def fmt(v: float | str) -> str:
        text = f"{v:g}" if isinstance(v, int | float) else str(v)
        return text.replace("-", "m").replace(".", "p").replace(" ", "")
    return f"x{fmt(at[0])}_y{fmt(at[1])}"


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
        return f"acc_body_{at if isinstance(at, str) else _point_label(at)}_mps2"
    unit = model.coordinate_units[model.coordinates.index(of)]
    if kind == "displacement":
        return coordinate_channel(of, unit)
    if kind == "rate":
        return rate_channel(of, unit)
    return f"{of}_dd_{_ACC_SUFFIX[unit]}"


def _default_sigma(kind: str, suffix: str) -> float:
    return {"deflection": DEFL_SIGMA, "laser": LASER_SIGMA}.get(kind, DEFAULT_SIGMA[suffix])


def _number(value: object, key: str, where: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or \
            not (np.isfinite(value) and (value > 0 if positive else value >= 0)):
        bound = "> 0" if positive else ">= 0"
        raise SpecError(f"{where}: {key} must be a number {bound}, got {value!r}")
    return float(value)


def make_channel(model: VehicleModel, description: Mapping[str, Any], where: str = "") -> Channel:
    """A checked :class:`Channel` from a description table (SpecError naming the key)."""
    where = where or f"{model.name} sensor channel {dict(description)}"
    ch = dict(description)
    unknown = sorted(set(ch) - set(_KEYS) | ({"for_each"} & set(ch)))
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {unknown}; valid: "
                        f"{', '.join(k for k in _KEYS if k != 'for_each')}")
    kind = ch.get("kind")
    if kind == "acceleration3":  # a tilted three-axis unit: its vertical is an acceleration
        kind = ch["kind"] = "acceleration"
    if kind not in KINDS:
        raise SpecError(f"{where}: kind must be one of {', '.join(KINDS)} or acceleration3, "
                        f"got {kind!r}")
    at = ch.get("at")
    if kind == "deflection":
        of = ch.get("of")
        if isinstance(of, int) and not isinstance(of, bool) and 0 <= of < len(model.inputs):
            ch["of"] = model.inputs[of]
        elif of not in model.inputs:
            raise SpecError(f"{where}: a deflection is 'of' an input ({', '.join(model.inputs)}"
                            f") or its index 0..{len(model.inputs) - 1}, got {of!r}")
    elif kind == "acceleration" and isinstance(at, list | tuple):
        if len(at) != 2 or not all(isinstance(v, int | float | str) and not isinstance(v, bool)
                                   for v in at):
            raise SpecError(f"{where}: a body point is 'at = [x, y]' (m ahead, m left; numbers "
                            f"or parameter expressions), got {at!r}")
        ch["at"] = (at[0], at[1])
    elif kind == "laser" or (kind == "acceleration" and at is not None):
        if at not in model.inputs:
            raise SpecError(f"{where}: 'at' must name the input above whose tyre the sensor "
                            f"sits ({', '.join(model.inputs)})"
                            + (" or a body point [x, y]" if kind == "acceleration" else "")
                            + f", got {at!r}")
    elif ch.get("of") not in model.coordinates:
        raise SpecError(f"{where}: a {kind} is 'of' a coordinate ({', '.join(model.coordinates)}"
                        f"), got {ch.get('of')!r}")
    suffix = _suffix(model, ch)
    name = ch.get("name") or _default_name(model, ch)
    if not isinstance(name, str) or not name.strip():
        raise SpecError(f"{where}: name must be a column name, got {name!r}")
    sigma = _number(ch.get("sigma", _default_sigma(kind, suffix)), "sigma", where)
    quantum = _number(ch.get("quantum", 0.0), "quantum", where)
    return Channel(name, kind, ch.get("of") if kind != "laser" else None, ch.get("at"), sigma,
                   quantum, parse_prefilter(ch.get("prefilter"), where))


def expand(model: VehicleModel, tables: Sequence[Mapping[str, Any]], where: str
           ) -> list[dict[str, Any]]:
    """Channel tables with their ``for_each`` templates expanded (module doc)."""
    rows = wheel_rows(model)
    elements = {"coordinate": [{"coordinate": c, "unit": u} for c, u in
                               zip(model.coordinates, model.coordinate_units, strict=True)],
                "input": [{"input": w, "wheel": model.coordinates[r]} for w, r in
                          zip(model.inputs, rows, strict=True)]}
    out: list[dict[str, Any]] = []
    i = 0
    while i < len(tables):
        each = tables[i].get("for_each")
        if each is None:
            out.append(dict(tables[i]))
            i += 1
            continue
        if each not in elements:
            raise SpecError(f"{where} channel {i}: for_each must be 'coordinate' or 'input', "
                            f"got {each!r}")
        block = []
        while i < len(tables) and tables[i].get("for_each") == each:
            block.append(tables[i])
            i += 1
        for values in elements[each]:
            for table in block:
                out.append({k: (v.format(**values) if isinstance(v, str) else v)
                            for k, v in table.items() if k != "for_each"})
    return out


@dataclass(frozen=True)
class SensorSuite:
    """A named list of channels."""

    name: str
    channels: tuple[Channel, ...]
    description: str = ""
    source: str = ""
    #: How the sensor file maps a logger's file (:mod:`modelgen.world.logger_map`), or None.
    logger: LoggerMap | None = None

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(self.channels)

    def __len__(self) -> int:
        return len(self.channels)

    def descriptions(self) -> list[dict[str, Any]]:
        """Every channel as a sensor-file table (what a measurement records)."""
        return [c.description() for c in self.channels]


def _suite_from_tables(model: VehicleModel, name: str, tables: Sequence[Mapping[str, Any]],
                       where: str, description: str = "", source: str = "") -> SensorSuite:
    channels = tuple(make_channel(model, d, f"{where} channel {i}")
                     for i, d in enumerate(expand(model, tables, where)))
    names = [c.name for c in channels]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise SpecError(f"{where} names the channel(s) {repeated} more than once")
    if not channels:
        raise SpecError(f"{where} has no channel")
    return SensorSuite(name, channels, description, source)


def load_sensor_file(model: VehicleModel, path: str | Path) -> SensorSuite:
    """A sensor file (TOML, module doc) for a vehicle (SpecError naming the file and key)."""
    path = Path(path)
    data = read_toml(path, "sensor file")
    valid = ("name", "description", "channel", *LOGGER_TABLES)
    unknown = sorted(set(data) - set(valid))
    if unknown:
        raise SpecError(f"{path}: unknown key(s) {unknown}; valid: {', '.join(valid)}")
    tables = data.get("channel")
    if not isinstance(tables, list) or not all(isinstance(t, Mapping) for t in tables):
        raise SpecError(f"{path}: a sensor file lists its channels as [[channel]] tables")
    tables = expand(model, tables, str(path))
    suite = _suite_from_tables(model, str(data.get("name", path.stem)), tables, str(path),
                               str(data.get("description", "")), str(path.resolve()))
    units = dict(zip(model.coordinates, model.coordinate_units, strict=True))
    logger = parse_logger_map(data, tables, suite.channels, units, str(path))
    return replace(suite, logger=logger)


def is_sensor_file(suite: str | Path) -> bool:
    """Whether ``suite`` names a sensor file rather than a suite."""
    return Path(suite).suffix == ".toml"


def suite_names(model: VehicleModel) -> tuple[str, ...]:
    """The suites a vehicle carries by name: the built-in ones and those its file declares."""
    return tuple(dict.fromkeys((*SUITES, *model.sensor_suites)))


def sensor_suite(model: VehicleModel, suite: str | Path | SensorSuite) -> SensorSuite:
    """The channels of a suite: a sensor file, the vehicle file's declaration, or a built-in
    suite (module doc)."""
    if isinstance(suite, SensorSuite):
        return suite
    if is_sensor_file(suite):
        return load_sensor_file(model, suite)
    if suite in model.sensor_suites:
        return _suite_from_tables(model, str(suite), model.sensor_suites[str(suite)],
                                  f"{model.source.path} SENSOR_SUITES[{str(suite)!r}]")
    if suite in SUITES:
        loaded = load_sensor_file(model, SUITES_DIR / f"{suite}.toml")
        return SensorSuite(str(suite), loaded.channels, loaded.description)
    raise SpecError(f"unknown sensor suite {str(suite)!r} for {model.name}; valid: "
                    f"{', '.join(suite_names(model))} or a sensor file (.toml)")


def channel_catalog(model: VehicleModel,
                    described: Sequence[Mapping[str, Any]] = ()) -> dict[str, Channel]:
    """Every channel a measurement of the vehicle may carry, by name: the ``described`` ones
    (a measurement's own description) first, then those of every suite, then every kind
    under its default name."""
    out: dict[str, Channel] = {}
    for i, d in enumerate(described):
        ch = make_channel(model, d, f"the measurement's channel description {i}")
        out.setdefault(ch.name, ch)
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


def body_point(channel: Channel, values: Mapping[str, float]) -> tuple[float, float]:
    """The (x, y) position (m) of a channel at a body point, at parameter values."""
    assert isinstance(channel.at, tuple)
    where = f"channel {channel.name!r} at {list(channel.at)}"
    return evaluate(channel.at[0], values, where), evaluate(channel.at[1], values, where)


def clean_signal(model: VehicleModel, channel: Channel, truth: Any,
                 values: Mapping[str, float] | None = None) -> Array:
    """The noise-free signal (N,) of one channel from a
    :class:`~modelgen.world.simulation.Truth` (``values``: the parameters, for a body point)."""
    if channel.kind == "deflection":
        return truth.deflections[:, model.inputs.index(channel.of)]
    if channel.kind == "laser":
        j = model.inputs.index(channel.at)
        return truth.body_heights[:, j] - truth.u[:, j]
    if channel.kind == "acceleration" and channel.at_point:
        if not has_body_point(model):
            raise SpecError(f"channel {channel.name!r}: the vehicle file declares no "
                            "body_point; place the sensor above a tyre instead")
        x, y = body_point(channel, values or {})
        a = truth.body_point_accelerations
        return a[:, 0] + x * a[:, 1] + y * a[:, 2]
    if channel.kind == "acceleration" and channel.at is not None:
        return truth.corner_accelerations[:, model.inputs.index(channel.at)]
    i = model.coordinates.index(channel.of)
    return {"displacement": truth.q, "rate": truth.qd, "acceleration": truth.qdd}[
        channel.kind][:, i]


def prefilter_sos(prefilter: Prefilter, dt: float) -> Array:
    """The second-order sections (n, 6) of a channel's pre-filter stages at the sample time dt
    (:func:`modelgen.world.logger_filters.design`)."""
    return design_prefilter(prefilter, dt)


def apply_prefilter(signal: Array, prefilter: Prefilter, dt: float) -> Array:
    """The logger's pre-filter stages applied causally, in order, from rest at the first
    sample's value (:func:`modelgen.world.logger_filters.apply`)."""
    return apply_stages(signal, prefilter, dt)


def measure(
    model: VehicleModel,
    suite: str | Path | SensorSuite,
    truth: Any,
    seed: int,
    noise: Mapping[str, float] | float | None = None,
    quantization: Mapping[str, float] | None = None,
    params: Mapping[str, float] | None = None,
) -> tuple[dict[str, Array], dict[str, float]]:
    """Sensor channels with seeded white noise, pre-filters and quantization.

    Parameters
    ----------
    model : VehicleModel
    suite : str, path or SensorSuite
        A suite name (:func:`suite_names`), a sensor file, or a loaded suite.
    truth : Truth
    seed : int
    noise : mapping of channel to sigma, a scale factor on every channel's sigma, or None
        (the channels' own). ``0`` gives noise-free channels.
    quantization : mapping of channel to step (channel units), optional
        Overrides the channels' own ``quantum``.
    params : mapping, optional
        Parameter values (positions of channels at body points given as expressions).

    Returns
    -------
    channels : dict of name to (N,) array
    sigmas : dict of name to the sigma used
    """
    spec = sensor_suite(model, suite)
    overrides = dict(noise) if isinstance(noise, Mapping) else {}
    scale = float(noise) if isinstance(noise, int | float) else 1.0
    names = [c.name for c in spec]
    unknown = sorted((set(overrides) | set(quantization or {})) - set(names))
    if unknown:
        raise SpecError(f"noise/quantization for unknown channel(s) {unknown}; "
                        f"the {spec.name} suite of {model.name} has: {', '.join(names)}")
    dt = float(truth.time[1] - truth.time[0])
    rng = np.random.default_rng(seed)
    channels, sigmas = {}, {}
    for ch in spec:
        signal = clean_signal(model, ch, truth, params)
        sigma = float(overrides.get(ch.name, ch.sigma * scale))
        if not (sigma >= 0 and np.isfinite(sigma)):
            raise SpecError(f"noise sigma for {ch.name} must be >= 0, got {sigma!r}")
        values = signal + sigma * rng.standard_normal(signal.shape)
        if ch.prefilter:
            values = apply_prefilter(values, ch.prefilter, dt)
        step = (quantization or {}).get(ch.name, ch.quantum)
        if step:
            values = np.round(values / step) * step
        channels[ch.name], sigmas[ch.name] = values, sigma
    return channels, sigmas


def describe_channels(meas: Any, model: VehicleModel, sensors: str | Path | SensorSuite,
                      where: str = "the measurement") -> Any:
    """The measurement with its channels described by a sensor file or suite: what each column
    measures, where, its sigma and its logger's pre-filter (for a recording whose file does not
    say, or says otherwise).

    The suite's descriptions replace the measurement's own (``metadata['channels']``) and its
    sigmas replace the stated ``noise_sigma`` of those channels. Columns the suite does not
    describe keep their default meaning (``channel_catalog``).

    Raises
    ------
    DataError
        When none of the suite's channels is a column of the measurement (naming both lists).
    """
    from dataclasses import replace

    from modelgen.errors import DataError

    suite = sensor_suite(model, sensors)
    if not any(c.name in meas.channels for c in suite):
        raise DataError(f"{where}: none of the channels of sensor suite {suite.name!r} "
                        f"({', '.join(c.name for c in suite)}) is a column of the measurement "
                        f"(columns: {', '.join(meas.channels) or 'none'}); name each [[channel]]"
                        " after its column")
    for c in suite:
        if c.prefilter and c.name in meas.channels:
            # at the file's rate now, so that an error names the sensor file, not the metadata
            design_prefilter(c.prefilter, meas.dt)
    meta = dict(meas.metadata)
    stated = meta.get("noise_sigma")
    sigmas = dict(stated) if isinstance(stated, Mapping) else {}
    sigmas.update({c.name: c.sigma for c in suite if c.name in meas.channels})
    meta.update(channels=suite.descriptions(), sensors=suite.source or suite.name,
                noise_sigma=sigmas)
    return replace(meas, sensors=suite.name, metadata=meta)
