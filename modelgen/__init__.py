"""modelgen: road-profile estimation with sliding-mode observers, generated as C.

The public API, by the data flow (docs/architecture.md):

* vehicles: :func:`load_vehicle` (a built-in name or a vehicle file), :class:`VehicleModel`;
* the world: :class:`Scenario`, :func:`scenario`, :class:`Measurement`,
  :func:`load_measurement`, :func:`save_measurement`;
* estimation: :class:`Observer` (the compiled core), :class:`Estimate`,
  :func:`load_estimate`, :func:`save_estimate`;
* errors: :class:`ModelgenError` and its subclasses.

Importing this package is cheap: it imports neither SymPy nor CasADi; each name loads its module
on first use.
"""

from __future__ import annotations

from importlib import import_module

from modelgen.errors import CoreError, DataError, DivergenceError, ModelgenError, SpecError

__version__ = "0.1.0"

#: Public name -> the module defining it (imported on first use).
_LAZY = {
    "Observer": "modelgen.estimation.observer",
    "Estimate": "modelgen.estimation.estimate",
    "load_estimate": "modelgen.estimation.estimate_files",
    "save_estimate": "modelgen.estimation.estimate_files",
    "Measurement": "modelgen.world.measurement",
    "load_measurement": "modelgen.world.measurement_files",
    "save_measurement": "modelgen.world.measurement_files",
    "Scenario": "modelgen.world.scenarios",
    "scenario": "modelgen.world.scenarios",
    "VehicleModel": "modelgen.model.vehicle",
    "load_vehicle": "modelgen.model.vehicle",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'modelgen' has no attribute {name!r}")


__all__ = [
    "CoreError",
    "DataError",
    "DivergenceError",
    "Estimate",
    "Measurement",
    "ModelgenError",
    "Observer",
    "Scenario",
    "SpecError",
    "VehicleModel",
    "__version__",
    "load_estimate",
    "load_measurement",
    "load_vehicle",
    "save_estimate",
    "save_measurement",
    "scenario",
]
