"""The full car without yaw: 7 DOF, q = [z1, z2, z3, z4, z, theta, phi].

Identical to :mod:`modelgen.model.vehicles.full_car` (see there for the energies) with psi removed.
"""

from __future__ import annotations

from modelgen.model.mechanics import VehicleDefinition
from modelgen.model.vehicles import full_car

NAME = "full_car_7dof"
COORDINATES = full_car.COORDINATES[:-1]
COORDINATE_UNITS = full_car.COORDINATE_UNITS[:-1]
INPUTS = full_car.INPUTS
PARAMETERS = tuple(p for p in full_car.PARAMETERS if p.name not in ("I_z", "C_yf", "C_yr", "v"))
SENSOR_SUITES = {"paper": full_car.paper_suite(COORDINATES)}


def define() -> VehicleDefinition:
    """Return the 7-DOF full car's coordinates, parameters and energies."""
    return full_car.define(with_yaw=False)
PARAMETER_SETS_FROM = "full_car"
