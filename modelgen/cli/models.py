"""``modelgen models``: list the vehicles, their degrees of freedom, inputs and parameter sets.

Reads only the vehicle modules' metadata, so it imports neither SymPy nor CasADi.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model


def describe(name: str) -> str:
    """One line describing vehicle ``name``: its module's ``DESCRIPTION`` or docstring title."""
    module = load_model(name).module
    text = getattr(module, "DESCRIPTION", None) or (module.__doc__ or name).strip()
    return text.splitlines()[0].strip()


def vehicle_summary(name: str) -> dict[str, Any]:
    """The metadata of one vehicle as a JSON-ready dict."""
    model = load_model(name)
    return {
        "name": name,
        "description": describe(name),
        "dof": len(model.coordinates),
        "coordinates": list(model.coordinates),
        "coordinate_units": list(model.coordinate_units),
        "inputs": list(model.inputs),
        "parameter_sets": model.parameter_sets(),
        "default_parameter_set": model.default_parameter_set(),
        "n_parameters": len(model.parameter_names),
    }


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``models`` sub-command."""
    parser = subparsers.add_parser(
        "models",
        help="list the vehicles and their parameter sets",
        description="List the vehicle models: description, degrees of freedom, coordinates, "
        "road inputs (road heights in m under each tyre) and built-in parameter sets.",
    )
    parser.add_argument("--json", action="store_true",
                        help='print {"vehicles": [...]} as JSON instead of a table')
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the vehicle list; return 0."""
    vehicles = [vehicle_summary(name) for name in VEHICLES]
    if args.json:
        print(json.dumps({"vehicles": vehicles}, indent=2))
        return 0
    for v in vehicles:
        sets = ", ".join(
            f"{s} (default)" if s == v["default_parameter_set"] else s for s in v["parameter_sets"]
        )
        print(f"{v['name']}: {v['description']}")
        print(f"  {v['dof']} DOF: {', '.join(v['coordinates'])}")
        print(f"  inputs ({len(v['inputs'])}): {', '.join(v['inputs'])}")
        print(f"  parameter sets: {sets}")
    return 0
