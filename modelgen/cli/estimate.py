"""``modelgen estimate``: run a compiled observer over a measurement file."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from modelgen.model.parameters import ParameterSet
    from modelgen.model.vehicle import VehicleModel
    from modelgen.world.measurement import Measurement

log = logging.getLogger("modelgen")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``estimate`` sub-command."""
    from modelgen.estimation.baselines import BASELINES
    from modelgen.observers.methods import METHODS, PRECISIONS, SCHEMES

    p = subparsers.add_parser(
        "estimate", help="estimate the road under each tyre from a measurement",
        description="Run an estimator over a measurement (.csv or .mf4): a compiled "
        "sliding-mode observer, the augmented Kalman filter (akf) or its RTS smoother "
        "(akf-rts), or the inertial profiler; write the estimate: .csv (time_s, distance_m, "
        "road_<input>_m in m, then an observer's zeta_<input>_N and the estimated states) or "
        ".erd (road profile per tyre vs distance, mm), with the vehicle, parameters, gains, "
        "their design and the sensor check's verdict in the file's header.")
    p.add_argument("measurement", type=Path, help="measurement file (.csv or .mf4)")
    p.add_argument("--vehicle", help="built-in vehicle or vehicle file (.py); default: the "
                   "file's (a different vehicle file than the one simulated is refused)")
    p.add_argument("--params", help="parameter set name or TOML file (default: the one the "
                   "measurement file names)")
    p.add_argument("--self-identify", action="store_true",
                   help="first identify the vehicle on this drive's unknown road and estimate "
                   "with those values, recorded in the estimate's header: with two axles the "
                   "body mass, inertias, springs, dampers and tyres (both axles roll one road; "
                   "the unsprung masses of --params are the scale), else what the road-free "
                   "equations hold (springs, dampers, inertias; the body mass is the scale)")
    p.add_argument("--estimator", default="sta", choices=(*METHODS, *BASELINES),
                   help="an observer (with --scheme) or a baseline (default: sta)")
    p.add_argument("--observer", dest="estimator", choices=METHODS,
                   help="the same as --estimator, for an observer")
    p.add_argument("--scheme", default="implicit", choices=SCHEMES)
    p.add_argument("--sensors", help="sensor file (.toml) or suite describing the file's "
                   "channels (default: the file's own description, else the default names)")
    p.add_argument("--speed", type=float, metavar="KMH",
                   help="constant speed (km/h) for a recording without speed_mps/distance_m "
                   "(replaces them when present)")
    p.add_argument("--gains", default="auto", choices=("auto", "paper"),
                   help="auto (from physics, at the drive's speed and rate) or paper")
    p.add_argument("--road-class", default="C", help="ISO 8608 class the auto gains assume")
    p.add_argument("--precision", default="f64", choices=PRECISIONS,
                   help="arithmetic of the generated variant: double (default) or float as on "
                   "an ECU")
    p.add_argument("--baked", action="store_true",
                   help="run the variant with the default parameter set compiled in")
    p.add_argument("--causal", action="store_true",
                   help="run the ECU's pipeline (modelgen export): causal preprocessing, the "
                   "gain schedule over --speed-range, the observer at --precision (f32 for "
                   "what the exported package computes)")
    p.add_argument("--keep-latency", action="store_true",
                   help="leave the road estimate as the observer outputs it sample by sample "
                   "(default: smo1 and sta advanced by their filter's tau_eq, the whole file "
                   "being known; --causal always keeps it)")
    p.add_argument("--speed-range", default="20..130", metavar="LOW..HIGH",
                   help="with --causal: the schedule's speed range in km/h (default 20..130)")
    p.add_argument("--score", action="store_true",
                   help="drive the vehicle model over the estimated road and compare it with the "
                   "measured channels: print the truth-free sensor gap per channel and record "
                   "it in the estimate's header (the only score a real recording has)")
    p.add_argument("--out", type=Path, required=True, help="estimate file (.csv or .erd)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Estimate and write; returns the exit code."""
    from modelgen.errors import DataError
    from modelgen.estimation.baselines import BASELINES, run_baseline
    from modelgen.estimation.estimate_files import save_estimate
    from modelgen.estimation.gaps import drive_warning
    from modelgen.estimation.inputs import recorded_parameters, recorded_vehicle
    from modelgen.estimation.observer import Observer
    from modelgen.io.atomic import check_writable
    from modelgen.world.recording import load_recording

    check_writable(args.out, args.force)
    where = str(args.measurement)
    meas = load_recording(args.measurement, vehicle=args.vehicle, sensors=args.sensors,
                          speed_kmh=args.speed)
    model = recorded_vehicle(meas.metadata, where, args.vehicle)
    meas.vehicle = model.name
    params = recorded_parameters(meas.metadata, model, where, args.params)
    identified = None
    if args.self_identify:
        params, identified = _self_identified(meas, model, params, where)
    baseline = args.estimator in BASELINES
    if args.causal and (baseline or args.baked or args.gains != "auto"):
        from modelgen.errors import SpecError

        raise SpecError("--causal runs an observer with scheduled auto gains: drop "
                        "--baked/--gains or choose an observer (--estimator)")
    try:
        if baseline:
            options = {} if args.estimator == "inertial" else {
                "params": params, "road_class": args.road_class}
            est = run_baseline(args.estimator, meas, **options)
            label = args.estimator
        else:
            obs = Observer(model, args.estimator, args.scheme, args.gains, params,
                           precision=args.precision, baked=args.baked,
                           road_class=args.road_class, align=not args.keep_latency)
            if args.causal:
                from modelgen.ecu.mirror import EcuConfig, causal_estimate
                from modelgen.ecu.schedule import parse_speed_range

                est = causal_estimate(obs, meas, EcuConfig(parse_speed_range(args.speed_range)))
            else:
                est = obs.run(meas, progress=_progress(len(meas),
                                                       getattr(args, "quiet", False)))
            label = f"{args.estimator}-{args.scheme}{' causal' if args.causal else ''}"
    except DataError as exc:  # e.g. channels the estimator needs are missing: name the file
        raise DataError(f"{where}: {exc}") from None
    if identified is not None:
        est.metadata["self_identified"] = identified
    if "recording" in meas.metadata:  # how a logger's file was read (time base, units, speed)
        est.metadata["recording"] = meas.metadata["recording"]
    if args.score:
        est.metadata["sensor_gap"] = _score(est, meas, params, where, label).as_dict()
    save_estimate(args.out, est, model.coordinate_units, force=args.force,
                  coordinates=model.coordinates)
    named = meas.metadata.get("params") or meas.metadata.get("params_file")
    if identified is not None:
        log.info("parameters: identified on the drive itself, starting from %s",
                 identified["start"])
    else:
        log.info("parameters: %s (%s)%s", params.name, params.path, "" if args.params else
                 ", as the measurement file names" if named else
                 ", the vehicle's default (the measurement names none; pass --params)")
    log.info("wrote %s: %s on %d samples", args.out, label, len(meas))
    note = drive_warning(where, est.metadata, est.distance, meas.dt, getattr(est, "valid", None))
    if note:
        log.warning("modelgen estimate: warning: %s", note)
    return 0


def _self_identified(meas: Measurement, model: VehicleModel, params: ParameterSet, where: str
                     ) -> tuple[ParameterSet, dict[str, Any]]:
    """:func:`~modelgen.identification.self_identify.self_identified`, its failures naming the
    file, each identified value logged against the start set."""
    from modelgen.errors import DataError, SpecError
    from modelgen.identification.self_identify import self_identified

    try:
        identified, record = self_identified(meas, model, params)
    except (DataError, SpecError) as exc:
        raise type(exc)(f"{where}: --self-identify: {exc}") from None
    for name, value in record["values"].items():
        log.info("self-identified %s = %.6g (%+.1f %% from %s)", name, value,
                 100.0 * (value / params.values[name] - 1.0), params.name)
    return identified, record


def _score(est: object, meas: object, params: object, where: str, label: str) -> object:
    """The sensor gap of the estimate, printed as a table (stdout)."""
    from modelgen.analysis.sensor_gap import sensor_gap
    from modelgen.errors import DataError

    try:
        gap = sensor_gap(est, meas, params)
    except DataError as exc:
        raise DataError(f"{where}: --score: {exc}") from None
    scored = sum(c.excited for c in gap.channels.values())
    print(f"# sensor gap of {label} (truth-free): {100 * gap.score:.2f} % = median of "
          f"std(measured - predicted) / std(measured) over {scored} excited channel(s), after "
          f"the first {gap.run_in_s:.2f} s")
    print(f"{'channel':<28}{'rms_gap':>12}{'std_gap':>12}{'noise':>12}{'relative_%':>12}"
          f"{'scored':>8}")
    for name, c in gap.channels.items():
        noise = f"{c.noise:12.4g}" if c.noise is not None else f"{'-':>12}"
        print(f"{name:<28}{c.rms:12.4g}{c.std:12.4g}{noise}{100 * c.relative:12.2f}"
              f"{'yes' if c.excited else 'no':>8}")
    return gap


def _progress(total: int, quiet: bool) -> object:
    """A progress callback drawing a tqdm bar on a terminal (None: no bar)."""
    from modelgen.estimation.observer import PROGRESS_CHUNK

    if quiet or not sys.stderr.isatty() or total <= PROGRESS_CHUNK:
        return None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="sample", file=sys.stderr)

    def update(done: int) -> None:
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update
