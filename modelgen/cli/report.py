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
        description="Draw the estimated road per tyre (m, against distance in m), its PSD "
        "(cycles/m) with the PO/MO/GO wavebands and ISO 8608 classes, the states and the "
        "wheel loads (N), and write one self-contained report.html. Compare with the true "
        "road of a simulated measurement (--measurement) or a reference profile (--reference: "
        "distance m, then one elevation column in m per tyre, or one for all).")
    p.add_argument("estimate", type=Path, help="estimate CSV written by `modelgen estimate`")
    p.add_argument("--measurement", type=Path,
                   help="the simulated measurement CSV (its true_road_<input>_m columns)")
    p.add_argument("--reference", type=Path, help="reference profile file (m)")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--force", action="store_true", help="replace an existing report")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the report; returns the exit code."""
    from modelgen.analysis.report import write_report
    from modelgen.errors import DataError
    from modelgen.estimation.estimate_files import load_estimate
    from modelgen.world.measurement_files import true_road

    est, meas = load_estimate(args.estimate)
    reference = None
    if args.measurement:
        road = true_road(args.measurement, est.inputs)
        if road is None or road.shape[0] != len(meas):
            raise DataError(f"{args.measurement}: no true_road_<input>_m columns matching the "
                            f"estimate's {len(meas)} samples")
        reference = _in_road_position(meas, est.inputs, road)
    elif args.reference:
        from modelgen.io.profile_text import read_profile

        prof = read_profile(args.reference)
        reference = (np.asarray(prof.distance), np.tile(np.asarray(prof.elevation)[:, None],
                                                        (1, len(est.inputs))))
    label = f"{est.method}-{est.scheme}"
    path = write_report(args.out, meas, {label: est}, reference=reference,
                        description=f"estimate {args.estimate}", force=args.force)
    log.info("wrote %s", path)
    return 0


def _in_road_position(meas: object, inputs: tuple[str, ...], road: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The true road per tyre on one road-position grid (each wheel's own offset removed)."""
    from modelgen.analysis.report import _vehicle

    veh = _vehicle(meas, inputs, None)  # type: ignore[arg-type]
    grid = np.asarray(meas.distance)  # type: ignore[attr-defined]
    out = np.column_stack([np.interp(grid, grid - off, road[:, j])
                           for j, off in enumerate(veh.offsets)])
    return grid, out
