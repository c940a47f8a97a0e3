"""Scan the implicit differentiators' linear-term pole (omega dt): accuracy and contraction.

For each omega dt, each implicit differentiator (hosm, hosm-model) on a scenario: the
band-passed RMS road error (mm), the largest Lyapunov exponent of its map (per sample) and the
unfiltered, mean-removed RMS road error (mm). docs/accuracy.md has the table this printed.

    python benchmarks/differentiator_scan.py [--scenario lcpc-plates] [--seed 1]
        [--noise 1] [--omega-dt 1e-6,0.5,1,1.5,2,3]
"""

from __future__ import annotations

import argparse

import numpy as np

import modelgen.observers.gains as gain_rules
from modelgen.analysis.evaluation import accuracy
from modelgen.analysis.lyapunov import largest_exponent
from modelgen.estimation.observer import Observer
from modelgen.world.scenarios import scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="lcpc-plates")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--noise", type=float, default=1.0, help="sensor noise scale")
    parser.add_argument("--omega-dt", default="1e-6,0.5,1,1.5,2,3")
    args = parser.parse_args()
    sc = scenario(args.scenario, seed=args.seed, noise=args.noise)
    meas = sc.simulate()
    vehicle = sc.vehicle  # a name, or the path of a vehicle file
    road_class = meas.metadata.get("road_class", "C")  # as `modelgen bench accuracy` designs
    default = gain_rules.OMEGA_DT
    try:
        for omega_dt in (float(v) for v in args.omega_dt.split(",")):
            gain_rules.OMEGA_DT = omega_dt  # the automatic design reads it at each call
            for method in ("hosm", "hosm-model"):
                obs = Observer(vehicle, method, "implicit", road_class=road_class)
                est = obs.run(meas)
                err_mm = (est.u - meas.truth.u) * 1e3
                raw = float(np.sqrt(np.mean((err_mm - err_mm.mean(axis=0)) ** 2)))
                print(f"{args.scenario} seed {args.seed} noise x{args.noise:g} {method} "
                      f"omega dt {omega_dt:g}: rms {accuracy(est, meas).rms_mm:.3f} mm, "
                      f"exponent {largest_exponent(obs, meas):+.4f}, unfiltered {raw:.2f} mm",
                      flush=True)
    finally:
        gain_rules.OMEGA_DT = default


if __name__ == "__main__":
    main()
