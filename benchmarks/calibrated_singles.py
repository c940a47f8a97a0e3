"""Model-error cells with the vehicle identified once on another drive (docs/robustness.md).

The deployment an ECU allows: the vehicle is identified on one earlier drive of its own (the
same sensors, an unknown road: the track fit of ``estimate --self-identify``), then every
later drive is estimated causally with those values. For each model-error cell of
``modelgen bench robustness`` and each seed, the truth with the cell's perturbation is driven
twice (seed, and seed + 100 for the identification) and the best of smo1-implicit and
sta-implicit is scored on the first drive; the cost is against the nominal vehicle told its
data sheet.

    python benchmarks/calibrated_singles.py [--seeds 1,2,3] [--sensors paper]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from modelgen.analysis.bench.accuracy import run_estimator
from modelgen.analysis.bench.robustness import cell_scenario, cells, told_identified
from modelgen.analysis.evaluation import accuracy
from modelgen.world.scenarios import scenario

MODEL_CELLS = ("mass+20%", "mass-20%", "stiffness+20%", "stiffness-20%", "damping+30%",
               "damping-30%", "tyre+10%", "tyre-10%", "combined")
OBSERVERS = ("smo1-implicit", "sta-implicit")


def best_rms(measurement: object) -> float:
    """The best causal observer's band-passed RMS (mm) on a drive."""
    return min(accuracy(run_estimator(name, measurement), measurement).rms_mm
               for name in OBSERVERS)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--sensors", default="paper")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    nominal = np.mean([best_rms(scenario("lcpc-plates", seed=s, sensors=args.sensors).simulate())
                       for s in seeds])
    print(f"nominal, told the data sheet: {nominal:.4f} mm (mean over seeds {args.seeds})")
    for cell in (c for c in cells() if c.name in MODEL_CELLS):
        rms = []
        for seed in seeds:
            sc = cell_scenario(scenario("lcpc-plates", seed=seed, sensors=args.sensors), cell)
            drive = sc.simulate()
            earlier = replace(sc, seed=seed + 100).simulate()
            rms.append(best_rms(told_identified(drive, earlier, "unknown-road")))
        cost = 100.0 * (np.mean(rms) / nominal - 1.0)
        print(f"{cell.name:14s} " + " ".join(f"{v:.4f}" for v in rms)
              + f"   mean {np.mean(rms):.4f} mm  {cost:+.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
