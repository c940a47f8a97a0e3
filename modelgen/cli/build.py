"""``modelgen build VEHICLE``: a vehicle file in, a verified compiled core out."""

from __future__ import annotations

import argparse
import json
import logging
import os
from pathlib import Path

log = logging.getLogger("modelgen")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``build`` sub-command."""
    p = subparsers.add_parser(
        "build", help="build a vehicle (file) into a verified compiled core",
        description="Derive the vehicle's equations (SymPy), generate every observer and its "
        "model and truth simulator as C (CasADi), compile them with the system C compiler into "
        "a module loadable at run time, and verify the compiled core against the NumPy oracle "
        "on a short drive, one line per stage. The result is cached per user (MODELGEN_CACHE, "
        "else the user cache folder), keyed by the vehicle file's content and the generator: "
        "an unchanged file is not rebuilt. Any command that needs a vehicle not built yet "
        "builds it first.")
    p.add_argument("vehicle", metavar="VEHICLE",
                   help="a vehicle file (.py, docs/vehicles.md) or a built-in vehicle's name")
    p.add_argument("--params", help="parameter set (name or TOML file) of the verification "
                   "drive (default: the vehicle's default set, the .toml beside its file)")
    p.add_argument("--out", type=Path, help="cache folder to build into (default: "
                   "$MODELGEN_CACHE, else the user cache folder)")
    p.add_argument("--force", action="store_true", help="rebuild even if cached")
    p.add_argument("--json", action="store_true", help="print the build record as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build; returns the exit code."""
    from modelgen.codegen.build import CACHE_ENV, build
    from modelgen.model.vehicle import load_model

    if args.out is not None:
        os.environ[CACHE_ENV] = str(args.out)
    model = load_model(args.vehicle)
    params = model.load_parameters(args.params) if args.params else None
    _, manifest = build(model, params, force=args.force)
    if args.json:
        print(json.dumps(manifest, indent=2))
    return 0
