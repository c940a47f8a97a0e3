"""``modelgen model NAME``: the linearized matrices of one vehicle at numeric parameters.

Prints M, B, K (n_q x n_q), C, D (n_q x n_u) of M q'' + B q' + K q = C u + D u' in SI units,
the parameter values used and the undamped natural frequencies. Deriving the equations imports
SymPy (a few seconds for the full car, once per process).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from modelgen.model.vehicle import load_model

MATRICES = ("M", "B", "K", "C", "D")
MATRIX_TITLES = {  # SI units; entries between a length and an angle carry both
    "M": "mass M (kg; kg m^2 on angles)",
    "B": "damping B (N s/m; N s between length and angle; N m s on angles)",
    "K": "stiffness K (N/m; N between length and angle; N m on angles)",
    "C": "road stiffness C (N/m)",
    "D": "road damping D (N s/m)",
}


def model_summary(name: str, params: str | None = None) -> dict[str, Any]:
    """The numeric linearization of vehicle ``name`` as a JSON-ready dict.

    Parameters
    ----------
    name : str
        A built-in vehicle's name or a vehicle file's path (SpecError for an unknown one).
    params : str, optional
        A built-in parameter set name or the path of a ``.toml`` parameter file; the vehicle's
        default set when omitted.
    """
    model = load_model(name)
    parameter_set = model.load_parameters(params)
    lin = model.linear(parameter_set)
    units = {p.name: p.unit for p in model.parameters}
    out: dict[str, Any] = {
        "vehicle": model.name,
        **model.identity(),
        "parameter_set": parameter_set.name,
        "parameter_file": parameter_set.path,
        "coordinates": list(lin.coordinates),
        "coordinate_units": list(model.coordinate_units),
        "inputs": list(lin.inputs),
        "wheel_rows": list(lin.wheel_rows),
        "parameters": dict(parameter_set.values),
        "parameter_units": {k: units[k] for k in parameter_set.values},
    }
    for key in MATRICES:
        out[key] = getattr(lin, key).tolist()
    out["natural_frequencies_hz"] = lin.natural_frequencies_hz().tolist()
    return out


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``model`` sub-command."""
    parser = subparsers.add_parser(
        "model",
        help="print one vehicle's linear matrices M, B, K, C, D",
        description="Print the linearization M q'' + B q' + K q = C u + D u' of one vehicle "
        "about its static equilibrium, at a parameter set's values (SI units), with the "
        "undamped natural frequencies.",
    )
    parser.add_argument("name", metavar="VEHICLE",
                        help="built-in vehicle (see 'modelgen models') or a vehicle file (.py)")
    parser.add_argument("--params", metavar="SET_OR_FILE", default=None,
                        help="built-in parameter set name or path to a .toml parameter file "
                        "(default: the vehicle's default set)")
    parser.add_argument("--json", action="store_true",
                        help="print the matrices (row-major nested lists) and values as JSON")
    parser.set_defaults(func=run)


def _format_matrix(matrix: list[list[float]]) -> str:
    return np.array2string(np.asarray(matrix), precision=5, suppress_small=False,
                           max_line_width=160, threshold=10_000, prefix="    ")


def run(args: argparse.Namespace) -> int:
    """Print the summary of one vehicle; return 0 (bad names raise SpecError -> exit 1)."""
    summary = model_summary(args.name, args.params)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    coords = ", ".join(f"{c} [{u}]" for c, u in zip(summary["coordinates"],
                                                     summary["coordinate_units"], strict=True))
    print(f"vehicle {summary['vehicle']}, parameter set {summary['parameter_set']} "
          f"({summary['parameter_file']})")
    print(f"coordinates ({len(summary['coordinates'])}): {coords}")
    print(f"inputs ({len(summary['inputs'])}, road heights in m): {', '.join(summary['inputs'])}")
    print("parameters:")
    for key, value in summary["parameters"].items():
        print(f"  {key:<6} = {value:.6g} {summary['parameter_units'][key]}")
    freqs = ", ".join(f"{f:.3f}" for f in summary["natural_frequencies_hz"])
    print(f"natural frequencies (Hz): {freqs}")
    for key in MATRICES:
        print(f"{MATRIX_TITLES[key]} =")
        print("    " + _format_matrix(summary[key]))
    return 0
