"""``modelgen batch INPUTS... --out DIR``: many drives, in parallel, resumable."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

log = logging.getLogger("modelgen")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``batch`` sub-command."""
    from modelgen.estimation.baselines import BASELINES
    from modelgen.observers.methods import METHODS, PRECISIONS, SCHEMES

    p = subparsers.add_parser(
        "batch", help="estimate many drives (files, globs, folders) locally or on Dask",
        description="Estimate every drive (measurement .csv/.mf4 files, glob patterns or "
        "folders) with the options of `modelgen estimate`, in parallel, and write per drive "
        "its estimate (DIR/estimates, as `estimate` writes it) and for the batch a summary, "
        "one row per drive x tyre x segment and per drive x wheel track x segment: IRI "
        "(m/km), ISO 8608 class and G_d(n0) (m^3), PO/MO/GO waveband energies (m^2), peak "
        "|LTR| of the tyre's axle, the residual's RMS (m), samples, the share the estimate "
        "marks valid, mean speed (m/s), vehicle, drive start, status (ok, partial below 0.9 "
        "valid, failed) and message (DIR/summary.parquet and .csv). A rerun skips the drives "
        "already done (by content and options); a failed drive is a row, not the end of the "
        "batch. CSV drives on direct channels without gaps are streamed in bounded memory; "
        "a drive with gaps, restarts or standstill gets one warning line. Exit 0 when "
        "every drive succeeded, 1 when some failed.")
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="measurement files, glob patterns (quote them) or folders")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--vehicle", help="built-in vehicle or vehicle file (default: each file's)")
    p.add_argument("--params", help="parameter set name or TOML file (default: each file's)")
    p.add_argument("--estimator", default="sta", choices=(*METHODS, *BASELINES))
    p.add_argument("--observer", dest="estimator", choices=METHODS)
    p.add_argument("--scheme", default="implicit", choices=SCHEMES)
    p.add_argument("--gains", default="auto", choices=("auto", "paper"))
    p.add_argument("--road-class", default="C", help="ISO 8608 class the auto gains assume")
    p.add_argument("--precision", default="f64", choices=PRECISIONS)
    p.add_argument("--sensors", help="sensor file or suite describing the channels")
    p.add_argument("--speed", type=float, metavar="KMH",
                   help="constant speed in km/h for recordings without speed_mps/distance_m")
    p.add_argument("--self-identify", action="store_true",
                   help="as `estimate --self-identify`: each drive estimated with the "
                   "vehicle identified on that drive (drives are then loaded whole)")
    p.add_argument("--segment", type=float, default=100.0, metavar="M",
                   help="segment length of the summary in m (default 100)")
    p.add_argument("--chunk", type=float, default=10.0, metavar="S",
                   help="seconds per piece when a drive is streamed, in s (default 10)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local processes (default: the cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running dask.distributed scheduler (tcp://host:8786) to run on")
    p.add_argument("--geojson", type=Path, metavar="FILE",
                   help="also write a GeoJSON map: one line per segment of the drives with "
                   "lat_deg/lon_deg channels, its IRI per wheel track as properties")
    p.add_argument("--force", action="store_true", help="redo drives already done")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the batch; returns 0, or 1 when a drive failed."""
    from modelgen.errors import SpecError
    from modelgen.fleet.batch import default_workers, run_batch
    from modelgen.fleet.config import BatchConfig
    from modelgen.fleet.inputs import expand_inputs

    if not (args.segment > 0 and args.chunk > 0):
        raise SpecError("--segment (m) and --chunk (s) must be > 0")
    if args.workers is not None and args.workers < 1:
        raise SpecError(f"--workers must be >= 1, got {args.workers}")
    inputs = expand_inputs(args.inputs)
    config = BatchConfig(args.vehicle, args.params, args.sensors, args.estimator, args.scheme,
                         args.gains, args.road_class, args.precision, args.speed,
                         float(args.segment), float(args.chunk), args.self_identify)
    workers = args.workers or min(default_workers(), len(inputs))
    bar = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(inputs), unit="drive", file=sys.stderr)

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.update(done - bar.n)

    report = run_batch(inputs, config, args.out, workers=workers, scheduler=args.scheduler,
                       force=args.force, progress=progress, geojson=args.geojson)
    if bar is not None:
        bar.close()
    log.info("batch %s: %d drives run (%d streamed), %d skipped as done, %d failed; %d summary "
             "rows in %s", args.out, report.done, report.streamed, report.skipped,
             len(report.failed), report.rows, args.out / "summary.parquet")
    for _, message in report.warnings:  # the message names the drive
        log.warning("modelgen batch: warning: %s", message)
    for name, message in report.failed:
        print(f"modelgen batch: {name}: failed: {message}", file=sys.stderr)
    return 1 if report.failed else 0
