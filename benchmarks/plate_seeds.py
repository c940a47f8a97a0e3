"""Worst plate error per seed, smoothed and unsmoothed (docs/accuracy.md, plates_err_mm).

For each seed, lcpc-plates with the ``paper`` suite is simulated and estimated by each named
estimator; per estimator the worst of its four plate crossings is printed as the metric reads
it (the profiles smoothed by the IRI's 250 mm moving average) and on the raw profiles
(``plates_raw_err_mm``). The goal of issue 13: the best observer's worst crossing at most
0.5 mm on seeds 1-5.

    python benchmarks/plate_seeds.py [--seeds 1,2,3,4,5] [--estimators smo1-implicit,akf]
"""

from __future__ import annotations

import argparse

from modelgen.analysis.bench.accuracy import run_estimator, simulate
from modelgen.analysis.evaluation import accuracy

GOAL_MM = 0.5


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1,2,3,4,5")
    ap.add_argument("--estimators", default="smo1-implicit,sta-implicit,akf,akf-rts")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    names = args.estimators.split(",")
    worst: dict[str, list[tuple[float, float]]] = {n: [] for n in names}
    for seed in seeds:
        m = simulate("lcpc-plates", seed, "paper")
        for name in names:
            res = accuracy(run_estimator(name, m), m)
            worst[name].append((max(res.plates_err_mm), max(res.plates_raw_err_mm)))
    print(f"worst plate error (mm), smoothed (unsmoothed), seeds {args.seeds}; goal <= {GOAL_MM}")
    for name, rows in worst.items():
        cells = "  ".join(f"{s:.2f} ({r:.2f})" for s, r in rows)
        verdict = "met" if max(s for s, _ in rows) <= GOAL_MM else "not met"
        print(f"{name:20s} {cells}   {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
