"""``modelgen export VEHICLE --observer M --out DIR``: a standalone C package for an ECU."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export`` sub-command."""
    p = subparsers.add_parser(
        "export", help="write a standalone C99 package of one observer for a controller",
        description="Export an observer as a self-contained C99 package (modelgen.ecu): the "
        "vehicle's parameters baked in, the gains scheduled over a speed range, the sensor "
        "suite's causal preprocessing, a Makefile for the host and a Cortex-M4F (QEMU "
        "mps2-an386), an example firmware loop, a golden test with the host run's outputs and "
        "a README with memory, timing and MISRA figures. Exit 0 on success, 1 on a bad "
        "argument or a failed build.")
    p.add_argument("vehicle", metavar="VEHICLE", help="built-in vehicle or vehicle file (.py)")
    p.add_argument("--observer", default="sta", help="observer method (default sta)")
    p.add_argument("--scheme", default="implicit", help="implicit or explicit (default implicit)")
    p.add_argument("--precision", default="f32", help="f32 (the only one)")
    p.add_argument("--params", help="parameter set name or TOML file baked in (default: the "
                   "vehicle's default set)")
    p.add_argument("--sensors", default="paper", help="sensor suite or sensor file the package "
                   "reads (default paper)")
    p.add_argument("--speed-range", default="20..130", metavar="LOW..HIGH",
                   help="speed range of the gain schedule in km/h (default 20..130)")
    p.add_argument("--speed-step", type=float, default=10.0, metavar="KMH",
                   help="spacing of the schedule's nodes in km/h (default 10)")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ",
                   help="sample rate the package runs at, in Hz (default 1000)")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    p.add_argument("--force", action="store_true",
                   help="replace a non-empty folder that holds no earlier export")
    p.add_argument("--no-measure", action="store_true",
                   help="skip the measurements on the emulated target (README without figures)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Export; returns 0."""
    from modelgen.ecu.mirror import EcuConfig
    from modelgen.ecu.package import export_package
    from modelgen.ecu.schedule import parse_speed_range

    config = EcuConfig(parse_speed_range(args.speed_range), float(args.speed_step))
    result = export_package(args.vehicle, args.observer, args.scheme, args.out,
                            params=args.params, sensors=args.sensors, rate_hz=args.rate,
                            config=config, precision=args.precision, force=args.force,
                            measure=not args.no_measure)
    print(f"exported {result.prefix} to {result.out_dir} ({len(result.files)} files; golden "
          f"test: {result.golden['samples']} samples of {result.golden['scenario']})")
    print(f"  make -C {result.out_dir} test-host    # and test-qemu on the emulated Cortex-M4F")
    return 0
