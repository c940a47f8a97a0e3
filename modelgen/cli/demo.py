"""``modelgen demo``: the main job on a built-in scenario, end to end with the compiled core."""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

log = logging.getLogger("modelgen")
#: Observers drawn in the report's figures (all estimators are in the metrics table).
FIGURE_OBSERVERS = 3


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` sub-command."""
    p = subparsers.add_parser(
        "demo", help="simulate a scenario, run every estimator, write metrics and a report",
        description="The main job on a built-in scenario: simulate the drive (truth and "
        "sensors), run every estimator the sensors allow with the compiled core, score them "
        "(RMS error in mm after a 0.5-50 m wavelength band-pass, correlation, PO/MO/GO band "
        "energies in dB, plate heights in mm) and write DIR/report.html, the figures (PNG), "
        "DIR/metrics.json and DIR/estimate.csv (the best observer's road per tyre, in m, "
        "against time in s and distance in m). Needs no network and no file from outside.")
    p.add_argument("--out", type=Path, default=Path("modelgen-demo"),
                   help="output directory (default ./modelgen-demo)")
    p.add_argument("--scenario", default="lcpc-plates",
                   help="lcpc-plates (default), tractor-roll, quarter-car or semitrailer-roll "
                   "(the example tractor-semitrailer: built on first use, about a minute)")
    p.add_argument("--seed", type=int, default=1, help="seed of road and noise")
    p.add_argument("--sensors", default="paper", help="paper, instrumented or a sensor file "
                   "(.toml)")
    p.add_argument("--segment", type=float, default=100.0, metavar="M",
                   help="IRI segment length in the report, m (default 100)")
    p.add_argument("--force", action="store_true", help="replace an earlier demo's files")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the demo; returns the exit code."""
    from modelgen.analysis.bench.accuracy import as_json, best_observer, run_estimators, table
    from modelgen.analysis.report import write_report
    from modelgen.estimation.estimate_files import save_estimate
    from modelgen.io.atomic import atomic_open, check_writable
    from modelgen.model.vehicle import load_model
    from modelgen.world.scenarios import scenario

    out = Path(args.out)
    for name in ("metrics.json", "estimate.csv", "report.html"):
        check_writable(out / name, args.force)
    sc = scenario(args.scenario, seed=args.seed, sensors=args.sensors)
    start = time.perf_counter()
    meas = sc.simulate()
    log.info("simulated %s: %s, %.0f m at %.0f km/h, %d samples (%.1f s)", sc.name,
             sc.vehicle, sc.length_m, sc.speed_kmh, len(meas), time.perf_counter() - start)
    results, estimates = run_estimators(meas)
    best = best_observer(results)
    if best is None:
        log.error("every observer diverged")
        return 1
    metrics = as_json(sc.name, sc.seed, sc.sensors, "auto", results)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_open(out / "metrics.json", force=args.force) as f:
        json.dump(metrics, f, indent=2)
    units = load_model(sc.vehicle).coordinate_units
    save_estimate(out / "estimate.csv", estimates[best], units,
                  {"scenario": sc.name, "seed": sc.seed}, force=args.force)
    ranked = sorted((r.rms_mm, n) for n, r in results.items()
                    if n in estimates and hasattr(estimates[n], "layout"))
    shown = {n: estimates[n] for _, n in ranked[:FIGURE_OBSERVERS]}
    write_report(out, meas, shown, metrics, description=sc.description, force=args.force,
                 segment_m=args.segment)
    print(table(results))
    print(f"best observer: {best}; wrote {out}/report.html, metrics.json, estimate.csv "
          f"({time.perf_counter() - start:.1f} s)")
    return 0
