"""``modelgen simulate``: drive a vehicle over a road and write the sensor measurement."""

from __future__ import annotations

import argparse
import logging
from dataclasses import replace
from pathlib import Path

from modelgen.errors import SpecError

log = logging.getLogger("modelgen")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` sub-command."""
    p = subparsers.add_parser(
        "simulate", help="simulate a drive and write the measurement (csv or mf4)",
        description="Integrate the vehicle's nonlinear equations over a road and write the "
        "sensor channels with seeded noise, plus the true road under each tyre "
        "(true_road_<input>_m). Either a named --scenario, or --vehicle with --class or "
        "--road. Units: speed km/h, length m, rate Hz.")
    p.add_argument("--scenario", help="lcpc-plates, tractor-roll, quarter-car or "
                   "semitrailer-roll")
    p.add_argument("--vehicle", help="built-in vehicle (see `modelgen models`) or a vehicle "
                   "file (.py)")
    p.add_argument("--params", help="parameter set name or TOML file")
    p.add_argument("--class", dest="road_class", help="ISO 8608 class A-H of a random road")
    p.add_argument("--road", type=Path, help="two-column profile file (distance m, "
                   "elevation m; a third column is the right track), or an OpenCRG surface "
                   "(.crg: the tracks are cut at +-half the vehicle's track width)")
    p.add_argument("--speed", type=float, help="speed, km/h")
    p.add_argument("--length", type=float, help="distance driven, m")
    p.add_argument("--rate", type=float, help="sample rate, Hz")
    p.add_argument("--sensors", default="paper", help="sensor suite: paper, instrumented, one "
                   "the vehicle file declares, or a sensor file (.toml)")
    p.add_argument("--seed", type=int, default=1, help="seed of road and noise")
    p.add_argument("--noise", type=float, default=1.0,
                   help="scale factor on the default noise sigmas (0: noise-free)")
    p.add_argument("--truth-params", metavar="SET_OR_TOML",
                   help="the vehicle that drives, when it differs from --params (which the "
                   "file names for the estimators)")
    p.add_argument("--perturb", metavar="KEY=FACTOR,...",
                   help="scale the truth's parameters: a group (body_mass, body_inertia, "
                   "unsprung_mass, suspension_stiffness, suspension_damping, tyre_stiffness, "
                   "tyre_damping) or a name pattern, e.g. body_mass=1.2,suspension_damping=0.7")
    p.add_argument("--bias", type=float, default=0.0,
                   help="offset every channel by a factor times its noise sigma")
    p.add_argument("--drift", type=float, default=0.0,
                   help="drift every channel by a factor times its noise sigma per s")
    p.add_argument("--dropouts", metavar="SECONDS/EVERY",
                   help="NaN runs SECONDS long, one every EVERY seconds on average, e.g. "
                   "0.05/10")
    p.add_argument("--gps", metavar="LAT,LON[,HEADING]",
                   help="attach a synthetic GPS track (lat_deg, lon_deg channels) starting at "
                   "LAT,LON degrees along HEADING degrees from north (the road is straight)")
    p.add_argument("--out", type=Path, required=True, help="measurement file (.csv or .mf4)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(func=run)


def _factors(text: str) -> dict[str, float]:
    out = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        key, sep, value = item.partition("=")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not key.strip():
            raise SpecError(f"--perturb: expected KEY=FACTOR (e.g. body_mass=1.2), got "
                            f"{item!r}")
    return out


def _world_changes(args: argparse.Namespace) -> dict[str, object]:
    """Scenario fields from --truth-params, --perturb, --bias, --drift and --dropouts."""
    from modelgen.world.faults import SensorFaults

    changes: dict[str, object] = {}
    if args.truth_params:
        changes["truth_params"] = args.truth_params
    if args.perturb:
        changes["perturb"] = _factors(args.perturb)
    dropout_s, every_s = 0.0, 10.0
    if args.dropouts:
        length, sep, every = args.dropouts.partition("/")
        try:
            dropout_s, every_s = float(length), float(every)
        except ValueError:
            sep = ""
        if not sep:
            raise SpecError(f"--dropouts: expected SECONDS/EVERY (e.g. 0.05/10), got "
                            f"{args.dropouts!r}")
    if args.bias or args.drift or dropout_s:
        changes["faults"] = SensorFaults(bias=args.bias, drift=args.drift, dropout_s=dropout_s,
                                         dropout_every_s=every_s)
    return changes


def run(args: argparse.Namespace) -> int:
    """Simulate and write; returns the exit code."""
    from modelgen.io.atomic import check_writable
    from modelgen.model.vehicle import load_model
    from modelgen.world.measurement_files import save_measurement
    from modelgen.world.scenarios import SCENARIOS, Scenario, scenario, simulate_drive

    check_writable(args.out, args.force)
    if args.scenario:
        sc = scenario(args.scenario, seed=args.seed, sensors=args.sensors, noise=args.noise)
    elif args.vehicle:
        model = load_model(args.vehicle)
        base = next((s for s in SCENARIOS.values() if s.vehicle == args.vehicle), None)
        sc = Scenario("custom", args.vehicle, args.params or model.default_parameter_set(),
                      72.0, 1000.0, 1000.0, "C", seed=args.seed, sensors=args.sensors,
                      noise=args.noise)
        if base is not None and not args.params:
            sc = replace(sc, params=base.params)
    else:
        raise SpecError("give --scenario NAME, or --vehicle V with --class C or --road FILE")
    changes = {k: v for k, v in (("speed_kmh", args.speed), ("length_m", args.length),
                                 ("rate_hz", args.rate), ("road_class", args.road_class),
                                 ("params", args.params)) if v is not None}
    sc = replace(sc, **changes, **_world_changes(args))
    load_model(sc.vehicle).load_parameters(sc.params)  # a bad --params fails before any output
    road = _road(args.road, sc) if args.road else None
    logger = _logger_map(sc)  # a bad sensor file fails before any output, too
    if logger is not None and logger.lat_column and not args.gps:  # type: ignore[attr-defined]
        raise SpecError("the sensor file maps [position] columns: give the drive a GPS track "
                        "(--gps LAT,LON)")
    log.info("simulating %s: %s, %.1f km/h, %.0f m at %.0f Hz", sc.name, sc.vehicle,
             sc.speed_kmh, sc.length_m, sc.rate_hz)
    meas = simulate_drive(sc, road=road)
    if args.gps:
        from modelgen.world.gps import parse_start, track

        start = parse_start(args.gps)
        meas.channels.update(track(meas.distance, start))
        meas.metadata["gps_start"] = ",".join(f"{v:g}" for v in start)
    if road is not None:
        meas.metadata["road_file"] = str(args.road)
    if logger is not None:  # the sensor file maps a logger's file: write it in that layout
        from modelgen.world.logger_files import save_logger_file

        save_logger_file(args.out, meas, logger, force=args.force)
    else:
        save_measurement(args.out, meas, force=args.force)
    log.info("wrote %s (%d samples, channels %s)", args.out, len(meas), ", ".join(meas.channels))
    return 0


def _logger_map(sc: object) -> object:
    """The logger mapping of the scenario's sensor file, or None (modelgen's own layout)."""
    from modelgen.model.vehicle import load_model
    from modelgen.world.sensors import is_sensor_file, sensor_suite

    sensors = sc.sensors  # type: ignore[attr-defined]
    if not isinstance(sensors, str | Path) or not is_sensor_file(sensors):
        return None
    logger = sensor_suite(load_model(sc.vehicle), sensors).logger  # type: ignore[attr-defined]
    return logger if logger is not None and logger.explicit else None


def _road(path: Path, sc: object) -> object:
    """The Road of a profile file, or of an OpenCRG surface's two wheel tracks.

    A CRG surface is cut at +-half the vehicle's track width (no-data cells filled along the
    track), both tracks taken relative to their mean start height; beyond the file's ends the
    road holds its end values.
    """
    import numpy as np

    from modelgen.model.vehicle import load_model
    from modelgen.runtime.core import compiled_geometry
    from modelgen.world.obstacles import SampledProfile
    from modelgen.world.roads import Road

    if path.suffix.lower() != ".crg":
        return Road(SampledProfile.from_file(path, outside="hold"))
    from modelgen.io.crg import read_crg, track

    surface = read_crg(path)
    model = load_model(sc.vehicle)  # type: ignore[attr-defined]
    params = model.load_parameters(sc.params)  # type: ignore[attr-defined]
    half = compiled_geometry(model, params).track_width / 2
    (d, left), (_, right) = (track(surface, v, nan_policy="interpolate") for v in (half, -half))
    z = np.column_stack([left, right])
    return Road(SampledProfile(d, z - z[0].mean(), outside="hold"))
