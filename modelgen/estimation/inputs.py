"""What an estimate of a measurement starts from: the vehicle and the parameters it names.

A measurement file records its vehicle (the built-in name, or the vehicle file with its
sha256) and the parameter set it was made with (name, file, values). Estimating it with another
vehicle file is refused; its parameters are used unless others are given, and a parameter set
the file names but that cannot be found is refused rather than replaced by a default.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from modelgen.errors import DataError
from modelgen.model.library import is_vehicle_path
from modelgen.model.parameters import ParameterSet, check_value
from modelgen.model.vehicle import VehicleModel, load_model

log = logging.getLogger("modelgen")


def recorded_vehicle(meta: Mapping[str, Any], where: str,
                     vehicle: str | Path | None = None) -> VehicleModel:
    """The vehicle a file's metadata name, or ``vehicle`` checked against them.

    Raises
    ------
    DataError
        When ``vehicle`` is another vehicle than the file's, or the recorded vehicle file is
        missing or has changed.
    """
    name, file, sha = meta.get("vehicle"), meta.get("vehicle_file"), meta.get("vehicle_sha256")
    user_file = bool(file) and file != "builtin"
    if vehicle is not None:
        model = load_model(vehicle)
        if name and model.name != name:
            raise DataError(f"{where} is a measurement of vehicle {name!r}, not of "
                            f"{model.name!r} ({vehicle})")
        if user_file and sha and model.source.sha256 != sha:
            raise DataError(f"{where} was simulated from the vehicle file {file} (sha256 "
                            f"{str(sha)[:12]}); {vehicle} is a different file (sha256 "
                            f"{model.source.sha256[:12]}): pass the same file")
        return model
    if user_file:
        if not Path(str(file)).is_file():
            raise DataError(f"{where} names the vehicle file {file}, which is not there; pass "
                            "--vehicle PATH.py")
        model = load_model(Path(str(file)))
        if sha and model.source.sha256 != sha:
            raise DataError(f"{where}: the vehicle file {file} has changed since the file was "
                            f"written (sha256 {model.source.sha256[:12]}, recorded "
                            f"{str(sha)[:12]})")
        return model
    if not name:
        raise DataError(f"{where}: no vehicle in the file's metadata; pass --vehicle")
    if is_vehicle_path(str(name)):
        return load_model(Path(str(name)))
    return load_model(str(name))


def recorded_parameters(meta: Mapping[str, Any], model: VehicleModel, where: str,
                        params: str | Path | ParameterSet | None = None) -> ParameterSet:
    """The parameter set to estimate with: ``params`` if given, else the one the file names
    (its file, else its name among the vehicle's sets), else the vehicle's default (logged at
    DEBUG; ``modelgen estimate`` says which it used).

    Raises
    ------
    DataError
        When the file names a parameter set that cannot be found.
    """
    if isinstance(params, ParameterSet):
        return params
    if params is not None:
        chosen = model.load_parameters(params)
        log.debug("parameters: %s (%s), as given", chosen.name, chosen.path)
        return chosen
    file, name = meta.get("params_file"), meta.get("params")
    values = meta.get("estimator_param_values")
    if file and Path(str(file)).is_file():
        chosen = model.load_parameters(Path(str(file)))
    elif isinstance(values, Mapping):
        chosen = recorded_values(values, model, str(name or "recorded"), where)
    elif name and str(name) in model.parameter_sets():
        chosen = model.load_parameters(str(name))
    elif name or file:
        raise DataError(f"{where} was made with the parameter set {name!r} ({file}), which is "
                        f"not found for {model.name}; pass --params SET_OR_FILE "
                        f"(sets: {', '.join(model.parameter_sets()) or 'none'})")
    else:
        chosen = model.load_parameters()
        log.debug("parameters: %s (%s), the vehicle's default: the file names none",
                  chosen.name, chosen.path)
        return chosen
    log.debug("parameters: %s (%s), as the file names", chosen.name, chosen.path)
    return chosen


def recorded_values(values: Mapping[str, Any], model: VehicleModel, name: str, where: str
                    ) -> ParameterSet:
    """A parameter set from values a file recorded (``estimator_param_values``), checked
    against the vehicle's parameters like a parameter file."""
    declared = {p.name: p for p in model.parameters}
    if set(values) != set(declared):
        raise DataError(f"{where}: estimator_param_values has {sorted(values)}, but "
                        f"{model.name} has {sorted(declared)}; pass --params SET_OR_FILE")
    checked = {k: check_value(f"{where}: estimator_param_values.{k}", declared[k], values[k])
               for k in declared}
    return ParameterSet(model.name, name, checked, dict.fromkeys(checked, f"recorded in {where}"),
                        "<recorded>")


def source_of(measurement: Any) -> str:
    """How messages name a measurement: its file, else its scenario."""
    meta = measurement.metadata
    return str(meta.get("source") or f"the {meta.get('scenario', 'simulated')} measurement")


def vehicle_of(measurement: Any, vehicle: str | Path | None = None) -> VehicleModel:
    """:func:`recorded_vehicle` of a :class:`~modelgen.world.measurement.Measurement`."""
    meta = {"vehicle": measurement.vehicle, **measurement.metadata}
    return recorded_vehicle(meta, source_of(measurement), vehicle)


def parameters_of(measurement: Any, model: VehicleModel,
                  params: str | Path | ParameterSet | None = None) -> ParameterSet:
    """:func:`recorded_parameters` of a :class:`~modelgen.world.measurement.Measurement`."""
    return recorded_parameters(measurement.metadata, model, source_of(measurement), params)
