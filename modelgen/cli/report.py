"""``modelgen report``: figures and a self-contained HTML report for an estimate file."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

log = logging.getLogger("modelgen")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``report`` sub-command."""
    p = subparsers.add_parser(
        "report", help="figures (PNG) and report.html for an estimate",
        description="Write one self-contained report.html (and its figures as PNG) for an "
        "estimate: a summary first (IRI per wheel track in m/km and its ISO 8608 class, the "
        "roughest segment, peak dynamic wheel loads (N) and load transfer, how good the "
        "estimate is), the IRI per segment (ASTM E1926, as `modelgen iri`), the profiles (m, "
        "against distance in m), PSD (cycles/m), states and loads. "
        "With --measurement (the measurement the estimate was made from) the vehicle model is "
        "driven over the estimated road and compared with its sensor channels (the truth-free "
        "sensor gap), and a simulated measurement's true road is the reference; --reference "
        "is a reference profile file instead (distance m, then one elevation column in m per "
        "tyre, or one for all).")
    p.add_argument("estimate", type=Path, help="estimate CSV written by `modelgen estimate`")
    p.add_argument("--measurement", type=Path,
                   help="the measurement file the estimate was made from (its sensor channels; "
                   "a simulated one's true_road_<input>_m columns are the reference)")
    p.add_argument("--reference", type=Path, help="reference profile file (m)")
    p.add_argument("--segment", type=float, default=100.0, metavar="M",
                   help="IRI segment length, m (default 100)")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--force", action="store_true", help="replace an existing report")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the report; returns the exit code."""
    from modelgen.analysis.report import write_report
    from modelgen.analysis.sensor_gap import SensorGap
    from modelgen.estimation.estimate_files import load_estimate

    est, meas = load_estimate(args.estimate)
    reference = truth_u = None
    gaps = {}
    label = f"{est.method}-{est.scheme}"
    if args.measurement:
        meas, truth_u = _recording(args.measurement, args.estimate, est, meas,
                                   getattr(args, "sensors", None), getattr(args, "speed", None))
    elif isinstance(est.metadata.get("sensor_gap"), dict):  # `modelgen estimate --score`
        gaps[label] = SensorGap.from_dict(est.metadata["sensor_gap"])
    if args.reference:
        from modelgen.io.profile_text import read_profile

        prof = read_profile(args.reference)
        reference = (np.asarray(prof.distance), np.tile(np.asarray(prof.elevation)[:, None],
                                                        (1, len(est.inputs))))
    path = write_report(args.out, meas, {label: est}, reference=reference, truth_u=truth_u,
                        description=f"estimate {args.estimate}", force=args.force,
                        segment_m=args.segment, gaps=gaps, params=_parameters(est))
    log.info("wrote %s", path)
    return 0


def _recording(path: Path, estimate_path: Path, est: object, meas: object,
               sensors: object = None, speed_kmh: float | None = None
               ) -> tuple[object, np.ndarray | None]:
    """The measurement file on the estimate's time base, with the estimate's parameters, and
    its true road (None for a recording). A logger's file is read through the sensor file
    the estimate names (or ``sensors``)."""
    from dataclasses import replace

    from modelgen.errors import DataError
    from modelgen.world.recording import load_recording, recorded_true_road

    recorded = est.metadata.get("recording")  # type: ignore[attr-defined]
    named = recorded.get("sensor_file") if isinstance(recorded, dict) else None
    if sensors is None and isinstance(named, str) and Path(named).is_file():
        sensors = named  # a logger's file: read it through the sensor file that mapped it
    rec = load_recording(path, vehicle=est.vehicle,  # type: ignore[attr-defined]
                         sensors=sensors, speed_kmh=speed_kmh)
    time = meas.time  # type: ignore[attr-defined]
    if len(rec) != time.size or not np.allclose(rec.time, time, rtol=0, atol=1e-9 * max(
            1.0, float(np.abs(time).max()))):
        raise DataError(f"{path} has {len(rec)} samples from {rec.time[0]:g} s; the estimate "
                        f"{estimate_path} has {time.size} from {time[0]:g} s: give the "
                        "measurement the estimate was made from")
    keys = ("params", "params_file", "param_values")
    meta = {**rec.metadata, **{k: v for k, v in est.metadata.items()  # type: ignore[attr-defined]
                               if k in keys}}
    road = recorded_true_road(path, est.inputs, vehicle=est.vehicle,  # type: ignore
                              sensors=sensors)
    return replace(rec, metadata=meta), road


def _parameters(est: object) -> object:
    """The parameters the estimate was made with (its header's values), or None."""
    from modelgen.errors import SpecError
    from modelgen.estimation.inputs import recorded_vehicle

    meta = est.metadata  # type: ignore[attr-defined]
    values = meta.get("param_values")
    if not isinstance(values, dict):
        return None
    model = recorded_vehicle(meta, "the estimate")
    name = meta.get("params")
    try:
        base = model.load_parameters(name if name in model.parameter_sets() else None)
        return base.replace(**{k: float(v) for k, v in values.items()})
    except (SpecError, TypeError, ValueError):
        return None
