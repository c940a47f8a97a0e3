"""``modelgen identify MEAS... --params START --out IDENTIFIED.toml``: the vehicle's parameters
from its own drives (docs/identification.md)."""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

from modelgen.errors import SpecError

log = logging.getLogger("modelgen")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``identify``."""
    p = subparsers.add_parser(
        "identify", help="identify the vehicle's parameters from its drives",
        description="Fit the vehicle's parameters to one or more measurement files of it by "
        "the equation-error method (IPOPT): on an unknown road from the rows of the equations "
        "no road drives (suspension stiffness and damping, anti-roll stiffness, body inertias, "
        "with the body mass as the reference), on a known road (--road) from every row "
        "(masses and tyres too). Writes a parameter TOML with 95 %% intervals (SI units) and a "
        "validation score. docs/identification.md.")
    p.add_argument("measurements", nargs="+", type=Path, help="measurement files (.csv, .mf4)")
    p.add_argument("--vehicle", help="vehicle (default: the one the files name)")
    p.add_argument("--params", required=True, help="start parameter set (name or TOML)")
    p.add_argument("--free", metavar="NAMES", help="comma-separated parameters to identify "
                   "(default: the physical ones the sensors can identify)")
    p.add_argument("--road", type=Path, help="the known road: a profile file (distance m, "
                   "elevation m[, right track m]) under every drive, distance from its start")
    p.add_argument("--method", choices=("equation-error", "spectral"),
                   default="equation-error",
                   help="equation-error (default: needs the coordinates, e.g. deflection "
                   "sensors or displacements), or spectral: one acceleration channel's spectrum "
                   "on an unknown ISO 8608 road (a quarter car with a body accelerometer)")
    p.add_argument("--band", metavar="LOW,HIGH",
                   help="frequency band of the fit in Hz (default: from 0.5 Hz to the highest of "
                   "20, 14, 10, 7, 5, 3.5, 2.5 Hz at which the sensor noise differentiated into "
                   "the body's accelerations stays below 0.1 %% of them; spectral 0.5,30)")
    p.add_argument("--bootstrap", type=int, default=200,
                   help="bootstrap replicates for the 95 %% intervals (default 200)")
    p.add_argument("--out", type=Path, required=True, help="the identified parameter TOML")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--ipopt", action="store_true",
                   help="show IPOPT's iterations (objective, step) on stdout")
    p.set_defaults(func=run)


def _band(text: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in text.split(","))
    except ValueError:
        raise SpecError(f"--band: expected LOW,HIGH in Hz (e.g. 0.5,20), got {text!r}") \
            from None
    return low, high


def run(args: argparse.Namespace) -> int:
    """Identify and write; returns the exit code."""
    import numpy as np

    from modelgen.estimation.inputs import recorded_vehicle
    from modelgen.identification.identify import identify_drives
    from modelgen.identification.parameter_file import write_parameter_toml
    from modelgen.io.atomic import check_writable
    from modelgen.world.recording import load_recording

    check_writable(args.out, args.force)
    sensors = getattr(args, "sensors", None)  # a logger's file needs its sensor file
    drives = [load_recording(p, vehicle=args.vehicle if sensors else None, sensors=sensors,
                             speed_kmh=getattr(args, "speed", None)) for p in args.measurements]
    model = recorded_vehicle(drives[0].metadata, str(args.measurements[0]), args.vehicle)
    for path, m in zip(args.measurements, drives, strict=True):
        if m.vehicle != model.name:
            raise SpecError(f"{path}: a drive of {m.vehicle!r}, the others are of {model.name!r}")
    start = model.load_parameters(args.params)
    free = None if args.free is None else [n.strip() for n in args.free.split(",") if n.strip()]
    if args.method == "spectral":
        return _spectral(args, drives, model, start, free)
    roads = None
    if args.road is not None:
        roads = [_known_road(args.road, m, model, start) for m in drives]
    result = identify_drives(drives, model, start, free, roads,
                             _band(args.band) if args.band else None,
                             bootstrap=args.bootstrap, verbose=args.ipopt, progress=log.info)
    write_parameter_toml(args.out, result, model, args.force)
    if args.json:
        print(json.dumps({
            "vehicle": model.name, "method": result.method, "validation": result.validation,
            "identified": {n: {"value": result.params.values[n], "ci95": list(result.ci95[n])}
                           for n in result.free},
            "not_identifiable": result.not_identifiable, "out": str(args.out),
            "solver": result.solver}, indent=2))
        return 0
    print(f"# identified {len(result.free)} parameters of {model.name} ({result.method}); "
          f"validation on held-back data: {100 * result.validation:.3f} % of the force "
          "explained")
    for n in result.free:
        lo, hi = result.ci95[n]
        value = result.params.values[n]
        print(f"{n:<10}{value:>14.6g}  95 % [{lo:.6g}, {hi:.6g}]  "
              f"({100 * (value / start.values[n] - 1):+.1f} % from the start)")
    for n, why in result.not_identifiable.items():
        print(f"{n:<10}{'not identifiable':>14}  {why}; kept at {start.values[n]:g}")
    print(f"wrote {args.out}")
    return 0 if np.isfinite(result.validation) else 1


def _spectral(args: argparse.Namespace, drives: list, model: object, start: object,
              free: list[str] | None) -> int:
    """The spectral fit of the first drive (no intervals: a point estimate)."""
    from modelgen.identification.parameter_file import write_parameter_toml
    from modelgen.identification.spectral import DEFAULT_BAND_HZ, identify_spectrum

    if len(drives) != 1 or args.road is not None:
        raise SpecError("--method spectral takes one drive on an unknown road")
    band = _band(args.band) if args.band else DEFAULT_BAND_HZ
    fit = identify_spectrum(drives[0], model, start, free, band=band)  # type: ignore[arg-type]
    result = fit.as_identified(str(args.measurements[0]))
    write_parameter_toml(args.out, result, model, args.force)  # type: ignore[arg-type]
    if args.json:
        print(json.dumps({"vehicle": model.name, "method": result.method,  # type: ignore
                          "identified": {n: {"value": result.params.values[n]}
                                         for n in result.free},
                          "rms_log_error": fit.rms_log_error, "out": str(args.out)}, indent=2))
        return 0
    print(f"# identified {len(result.free)} parameters from the spectrum of {fit.channel} "
          f"(rms log error {fit.rms_log_error:.3f})")
    for n in result.free:
        print(f"{n:<10}{result.params.values[n]:>14.6g}  "
              f"({100 * (result.params.values[n] / start.values[n] - 1):+.1f} % from the start)")  # type: ignore
    print(f"wrote {args.out}")
    return 0


def _known_road(path: Path, meas: object, model: object, start: object) -> object:
    """The road under each tyre of a drive over a profile file (both tracks alike unless the
    file has a right track)."""
    from modelgen.runtime.core import compiled_geometry
    from modelgen.world.obstacles import SampledProfile
    from modelgen.world.roads import Road
    from modelgen.world.wheels import vehicle_wheels, wheel_inputs

    road = Road(SampledProfile.from_file(path, outside="hold"))
    wheels = vehicle_wheels(compiled_geometry(model, start))  # type: ignore[arg-type]
    d = meas.distance  # type: ignore[attr-defined]
    return wheel_inputs(road, wheels, d - d[0], meas.speed, domain="distance").u  # type: ignore[attr-defined]
