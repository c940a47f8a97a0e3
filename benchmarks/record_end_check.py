"""Does the accuracy metric's record end change the figure? (docs/accuracy.md, rms_mm edges)

Each scenario is simulated 150 m longer than its own length and estimated once. The
reference is the band-passed error of that long record, its RMS taken over the scenario's
own stretch (100 m .. length): the long record's end is 150 m away, out of the 50 m
high-pass's reach. The metric is ``accuracy`` on the record cut at the scenario's length,
whose end now lies where the stretch ends. The two agree when the metric's extension of the
record end adds nothing; the point reflection about the last sample did not (sta-implicit on
quarter-car 0.383 mm against 0.178).

    python benchmarks/record_end_check.py [--seed 1]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from modelgen.analysis.bench.accuracy import run_estimator
from modelgen.analysis.evaluation import DEFAULT_BAND, DEFAULT_SKIP_M, _bandpassed, accuracy
from modelgen.world.scenarios import scenario, simulate_drive

EXTRA_M = 150.0
WHEEL = [("first", "left", 0.0)]  # the first input's path is the front axle's distance


def long_record_rms(x: np.ndarray, err: np.ndarray, stop_m: float) -> float:
    """RMS (mm) over [skip, stop_m] of the long record's band-passed error, faded in as the
    metric does over the run-in before the skipped stretch."""
    runin = min(DEFAULT_SKIP_M - x[0], 2.0 * DEFAULT_BAND[1])
    fade = np.clip((x - (DEFAULT_SKIP_M - runin)) / runin, 0.0, 1.0)
    fade = 0.5 - 0.5 * np.cos(np.pi * fade)
    band = _bandpassed(x, fade * err, DEFAULT_BAND)
    keep = (x >= DEFAULT_SKIP_M) & (x <= stop_m)
    return float(np.sqrt(np.mean(band[keep] ** 2)) * 1e3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    print(f"{'scenario':14s} {'estimator':15s} {'long record':>12s} {'cut record':>11s}")
    for name in ("lcpc-plates", "quarter-car", "tractor-roll"):
        base = scenario(name)
        meas = simulate_drive(replace(base, seed=args.seed, length_m=base.length_m + EXTRA_M))
        x = meas.distance
        cut = x <= base.length_m
        fake = SimpleNamespace(vehicle=meas.vehicle, time=meas.time[cut],
                               speed=meas.speed[cut], distance=x[cut], metadata={},
                               truth=SimpleNamespace(u=meas.truth.u[cut, :1]))
        for estimator in ("smo1-implicit", "sta-implicit", "akf-rts"):
            u = run_estimator(estimator, meas).u[:, :1]
            reference = long_record_rms(x, u[:, 0] - meas.truth.u[:, 0], base.length_m)
            scored = accuracy(u[cut], fake, wheels=WHEEL, plates=[]).rms_mm
            print(f"{name:14s} {estimator:15s} {reference:12.4f} {scored:11.4f}")


if __name__ == "__main__":
    main()
