"""``modelgen bench identification``: identify perturbed vehicles and compare with their truth.

Per seed the full car's suspension stiffness and damping (with ``--known-road`` also the
unsprung masses and tyre stiffness) are perturbed by factors drawn uniformly in
[1 - spread, 1 + spread]; the vehicle drives an ISO 8608 road with the ``instrumented`` suite;
:func:`modelgen.identification.identify.identify_drives` starts from the nominal set. Reported:
each seed's largest relative error over the perturbed parameters, how many of them fall inside
their 95 % interval, and the validation score. Figures are one run's benchmark results.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from typing import Any

PERTURBED = ("suspension_stiffness", "suspension_damping")
PERTURBED_KNOWN_ROAD = PERTURBED + ("unsprung_mass", "tyre_stiffness")


def run_seed(seed: int, length_m: float, spread: float, known_road: bool, road_class: str
             ) -> dict[str, Any]:
    """One seed's figures."""
    import numpy as np

    from modelgen.identification.identify import identify_drives
    from modelgen.model.perturbation import matching
    from modelgen.model.vehicle import load_model
    from modelgen.world.scenarios import scenario

    model = load_model("full_car")
    start = model.load_parameters("passenger")
    rng = np.random.default_rng(1000 + seed)
    groups = PERTURBED_KNOWN_ROAD if known_road else PERTURBED
    names = [n for g in groups for n in matching(model.parameters, g)]
    factors = {n: float(rng.uniform(1 - spread, 1 + spread)) for n in names}
    sc = scenario("lcpc-plates", seed=seed, sensors="instrumented", perturb=factors)
    if not known_road:
        sc = replace(sc, length_m=length_m, road_class=road_class, obstacles=())
    meas = sc.simulate()
    truth = meas.metadata["param_values"]
    res = identify_drives([meas], model, start, roads=[meas.truth.u] if known_road else None,
                          bootstrap=100)
    errors = {n: res.params.values[n] / truth[n] - 1.0 for n in names if n in res.free}
    inside = [n for n in errors if res.ci95[n][0] <= truth[n] <= res.ci95[n][1]]
    return {"seed": seed, "max_error_pct": 100 * max(abs(e) for e in errors.values()),
            "errors_pct": {n: 100 * e for n, e in errors.items()},
            "inside": len(inside), "of": len(errors), "validation": res.validation,
            "not_identified": sorted(set(names) - set(res.free))}


def register(suites: argparse._SubParsersAction) -> None:
    """Add the ``identification`` suite to ``modelgen bench``."""
    p = suites.add_parser(
        "identification", help="identify perturbed vehicles against their truth",
        description="Perturb the full car's suspension (with --known-road also its wheels and "
        "tyres), drive it with the instrumented suite, identify its parameters from the "
        "nominal set, and compare with the truth. docs/identification.md.")
    p.add_argument("--seeds", default="1,2,3,4,5,6,7,8,9,10", help="comma-separated seeds")
    p.add_argument("--length", type=float, default=2000.0,
                   help="drive length in m (unknown road; default 2000)")
    p.add_argument("--spread", type=float, default=0.25,
                   help="perturbation factor range 1 +- spread (default 0.25)")
    p.add_argument("--class", dest="road_class", default="C", help="ISO 8608 class (default C)")
    p.add_argument("--known-road", action="store_true",
                   help="drive over lcpc-plates and give the fit the road")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the seeds; print a line each (or the JSON)."""
    from modelgen.analysis.progress import progress

    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    rows = [run_seed(s, args.length, args.spread, args.known_road, args.road_class)
            for s in progress(seeds, "seeds")]
    covered = sum(r["inside"] == r["of"] for r in rows)
    if args.json:
        print(json.dumps({"known_road": args.known_road, "seeds": rows,
                          "seeds_all_inside": covered}, indent=2))
        return 0
    road = "known road (lcpc-plates)" if args.known_road else \
        f"unknown class {args.road_class} road, {args.length:g} m"
    print(f"# identification: full car, instrumented, {road}, perturbation "
          f"+-{100 * args.spread:g} %")
    for r in rows:
        print(f"seed {r['seed']:>3}  max error {r['max_error_pct']:6.3f} %  truth inside 95 % "
              f"interval {r['inside']}/{r['of']}  validation {r['validation']:.6f}"
              + (f"  not identified: {', '.join(r['not_identified'])}"
                 if r["not_identified"] else ""))
    print(f"# seeds with every truth inside its interval: {covered}/{len(rows)}")
    return 0
