"""The public API of a vehicle file (docs/vehicles.md): frozen, so that files written against it
keep working. The implementation lives in :mod:`modelgen.model.mechanics`."""

from modelgen.model.mechanics import (
    STANDARD_GRAVITY,
    Equations,
    Parameter,
    Tyre,
    VehicleDefinition,
    derive,
    make_symbols,
)

__all__ = ["STANDARD_GRAVITY", "Equations", "Parameter", "Tyre", "VehicleDefinition", "derive",
           "make_symbols"]
