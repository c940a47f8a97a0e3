"""Parameter sets: TOML files holding each value with its unit and its source.

A parameter file looks like::

    vehicle = "quarter_car"
    description = "..."

    [parameters]
    m_s = { value = 375.0, unit = "kg", source = "Gillespie 1992, ch. 5" }

Every parameter of the vehicle must appear once, with the unit the vehicle declares and a
non-empty source; values must be finite and respect the parameter's bound. Anything else raises
:class:`~modelgen.errors.SpecError` naming the file and the key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modelgen.errors import SpecError
from modelgen.io.toml_file import read_toml
from modelgen.model.mechanics import Parameter


@dataclass(frozen=True)
class ParameterSet:
    """Validated parameter values of one vehicle.

    Attributes
    ----------
    vehicle : str
    name : str
        The set's name (the file's stem).
    values : dict of str to float
        SI values, in the vehicle's parameter order.
    sources : dict of str to str
    path : str
        Where the values came from (a file path, or ``"<override>"`` after :meth:`replace`).
    """

    vehicle: str
    name: str
    values: dict[str, float]
    sources: dict[str, str]
    path: str

    def vector(self) -> np.ndarray:
        """The values as a flat float64 array in the vehicle's parameter order, shape (n_p,)."""
        return np.array(list(self.values.values()), dtype=np.float64)

    def replace(self, **overrides: float) -> ParameterSet:
        """A copy with some values replaced (e.g. the speed ``v``); unknown names raise."""
        unknown = sorted(set(overrides) - set(self.values))
        if unknown:
            raise SpecError(
                f"unknown parameter(s) {unknown} for {self.vehicle}; valid: {list(self.values)}"
            )
        values = {**self.values, **{k: float(v) for k, v in overrides.items()}}
        sources = {**self.sources, **{k: "override" for k in overrides}}
        return ParameterSet(self.vehicle, self.name, values, sources, "<override>")


def check_value(where: str, par: Parameter, value: object) -> float:
    """Return ``value`` as a float after checking it is a finite number within the bound."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SpecError(f"{where}: value must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise SpecError(f"{where}: value must be finite, got {value!r}")
    if par.bound == "positive" and value <= 0:
        raise SpecError(f"{where}: {par.description} must be > 0 {par.unit}, got {value!r}")
    if par.bound == "nonnegative" and value < 0:
        raise SpecError(f"{where}: {par.description} must be >= 0 {par.unit}, got {value!r}")
    return value


def load_parameter_file(
    path: str | Path,
    vehicle: str,
    parameters: Sequence[Parameter],
    ignore: Sequence[str] = (),
    accept_vehicles: Sequence[str] = (),
) -> ParameterSet:
    """Read and validate a parameter file.

    Parameters
    ----------
    path : str or Path
        The TOML file.
    vehicle : str
        The vehicle the set is for; the file's ``vehicle`` key must name it or one of
        ``accept_vehicles`` (a vehicle whose sets it borrows).
    parameters : sequence of Parameter
        The vehicle's declared parameters, in layout order.
    ignore : sequence of str
        Keys the file may hold that this vehicle does not use (a 7-DOF car reading a set written
        for the 8-DOF car).

    Raises
    ------
    SpecError
        Naming the file and the key at fault.
    """
    path = Path(path)
    data = read_toml(path, "parameter file")
    named = data.get("vehicle")
    if named not in (vehicle, *accept_vehicles):
        raise SpecError(
            f"{path}: key 'vehicle' is {named!r}, but this set is loaded for {vehicle!r}"
        )
    table = data.get("parameters")
    if not isinstance(table, Mapping):
        raise SpecError(f"{path}: missing the [parameters] table")
    declared = {p.name: p for p in parameters}
    unknown = sorted(set(table) - set(declared) - set(ignore))
    if unknown:
        raise SpecError(
            f"{path}: unknown parameter(s) {unknown} for {vehicle}; valid: {list(declared)}"
        )
    missing = [name for name in declared if name not in table]
    if missing:
        raise SpecError(f"{path}: missing parameter(s) {missing} for {vehicle}")
    values: dict[str, float] = {}
    sources: dict[str, str] = {}
    for name, par in declared.items():
        where = f"{path}: parameters.{name}"
        entry = table[name]
        if not isinstance(entry, Mapping) or "value" not in entry:
            raise SpecError(f"{where}: expected {{ value = ..., unit = ..., source = ... }}")
        if entry.get("unit") != par.unit:
            raise SpecError(f"{where}: unit must be {par.unit!r}, got {entry.get('unit')!r}")
        source = entry.get("source")
        if not isinstance(source, str) or not source.strip():
            raise SpecError(f"{where}: a non-empty 'source' (book, paper, data sheet) is required")
        values[name] = check_value(where, par, entry["value"])
        sources[name] = source
    return ParameterSet(vehicle, path.stem, values, sources, str(path.resolve()))
