"""``modelgen check VEHICLE``: which road inputs a sensor set can recover."""

from __future__ import annotations

import argparse
import json


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``check`` sub-command."""
    p = subparsers.add_parser(
        "check", help="which road inputs a sensor set can recover (invariant zeros)",
        description="From the vehicle's linear model and a sensor set, the invariant zeros of "
        "the system with the tyre forces as unknown inputs (Rosenbrock system matrix) and a "
        "verdict per road input: exact (no zero: finite-time reconstruction), asymptotic "
        "(zeros in the open left half plane), band-limited (zeros at s = 0: only above a "
        "cut-off, as from accelerometers) or no (zeros in the right half plane, or forces the "
        "sensors cannot tell apart), with suggestions. Lasers are left out (they see the "
        "road itself). Exit 0 whatever the verdict; 1 on a bad vehicle or sensor file.")
    p.add_argument("vehicle", metavar="VEHICLE", help="built-in vehicle or vehicle file (.py)")
    p.add_argument("--params", help="parameter set name or TOML file (default: the default)")
    p.add_argument("--sensors", default="paper", help="sensor suite (paper, instrumented, one "
                   "the vehicle declares) or a sensor file (.toml); default paper")
    p.add_argument("--json", action="store_true", help='print {"verdict", "invariant_zeros", '
                   '"inputs", "suggest", "channels"} as JSON')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the verdict; returns 0."""
    from modelgen.estimation.reconstructability import check
    from modelgen.model.vehicle import load_model
    from modelgen.runtime.core import compiled_model
    from modelgen.world.sensors import sensor_suite

    model = load_model(args.vehicle)
    params = model.load_parameters(args.params)
    suite = sensor_suite(model, args.sensors)
    linear, _, geometry = compiled_model(model, params)
    verdict = check(model, linear, geometry, list(suite), params.values)
    if args.json:
        print(json.dumps(verdict.as_json(), indent=2))
        return 0
    print(f"{model.name} with the {suite.name} sensors ({', '.join(verdict.channels)}): "
          f"{verdict.verdict}")
    for name, v in verdict.inputs.items():
        print(f"  {name}: {v}")
    zeros = ", ".join(f"{z.real:.6g}{z.imag:+.6g}j" if z.imag else f"{z.real:.6g}"
                      for z in verdict.zeros)
    print(f"invariant zeros (1/s): {zeros or 'none'}")
    for line in verdict.suggest:
        print(f"suggest: {line}")
    return 0
