"""``modelgen bench identification``: identify perturbed vehicles and compare with their truth.

Per seed the full car's suspension stiffness and damping (with ``--known-road`` also the
unsprung masses and tyre stiffness) are perturbed by factors drawn uniformly in
[1 - spread, 1 + spread]; the vehicle drives an ISO 8608 road with the ``instrumented`` suite
(``--sensors``: another suite, e.g. ``paper``'s displacement sensors);
:func:`modelgen.identification.identify.identify_drives` starts from the nominal set. Reported:
each seed's largest relative error over the perturbed parameters, how many of them fall inside
their 95 % interval, and the validation score. Figures are one run's benchmark results.

``--body-accelerometer`` runs instead the quartercar package's own setting: its car1 (the
values of its ``cars.py``: m_s 240 kg, m_u 36 kg, k_s 16 kN/m, c_s 980 N s/m, k_u 160 kN/m, no
tyre damping), a body accelerometer alone at 10 m/s and 100 Hz on an ISO 8608 road, and the
spectral fit (:mod:`modelgen.identification.spectral`) from the passenger set; reported are
the errors of the four quantities its EM estimates (mass ratio, body and wheel frequency,
damping ratio).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from typing import Any

PERTURBED = ("suspension_stiffness", "suspension_damping")
#: quartercar (github.com/gislas3/quartercar) cars.py, car1; its model has no tyre damping.
CAR1 = {"m_s": 240.0, "m_u": 36.0, "k_s": 16000.0, "c_s": 980.0, "k_t": 160000.0, "c_t": 0.0}
BODY_ACCELEROMETER = '[[channel]]\nkind = "acceleration"\nat = "wheel"\n'


def car1_ratios(v: dict[str, float]) -> dict[str, float]:
    """quartercar's parameters: mass ratio, body and wheel frequency (rad/s), damping ratio."""
    from math import sqrt

    return {"epsilon": v["m_s"] / v["m_u"], "omega_s": sqrt(v["k_s"] / v["m_s"]),
            "omega_u": sqrt(v["k_t"] / v["m_u"]),
            "xi": v["c_s"] / (2.0 * sqrt(v["k_s"] * v["m_s"]))}


def run_car1(seed: int, road_class: str, length_m: float) -> dict[str, Any]:
    """One seed of the body-accelerometer setting (module doc)."""
    import tempfile
    from pathlib import Path

    from modelgen.identification.spectral import identify_spectrum
    from modelgen.model.vehicle import load_model
    from modelgen.world.scenarios import scenario

    model = load_model("quarter_car")
    passenger = model.load_parameters("passenger")
    truth = replace(passenger, name="quartercar-car1", values=dict(CAR1))
    # the model structure of quartercar's EM (no tyre damping), the values the passenger car's
    start = replace(passenger, values={**passenger.values, "c_t": 0.0})
    with tempfile.TemporaryDirectory() as tmp:
        sensors = Path(tmp) / "body.toml"
        sensors.write_text(BODY_ACCELEROMETER, encoding="utf-8")
        meas = scenario("quarter-car", seed=seed, sensors=sensors, speed_kmh=36.0,
                        rate_hz=100.0, length_m=length_m, truth_params=truth,
                        road_class=road_class).simulate()
    fit = identify_spectrum(meas, model, start)
    want, got = car1_ratios(CAR1), car1_ratios(fit.params.values)
    errors = {n: 100.0 * (got[n] / want[n] - 1.0) for n in want}
    return {"seed": seed, "road_class": road_class, "errors_pct": errors,
            "max_error_pct": max(abs(e) for e in errors.values()),
            "rms_log_error": fit.rms_log_error}
PERTURBED_KNOWN_ROAD = PERTURBED + ("unsprung_mass", "tyre_stiffness")


def run_seed(seed: int, length_m: float, spread: float, known_road: bool, road_class: str,
             sensors: str = "instrumented") -> dict[str, Any]:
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
    sc = scenario("lcpc-plates", seed=seed, sensors=sensors, perturb=factors)
    if not known_road:
        sc = replace(sc, length_m=length_m, road_class=road_class, obstacles=())
    meas = sc.simulate()
    truth = meas.metadata["param_values"]
    res = identify_drives([meas], model, start, roads=[meas.truth.u] if known_road else None,
                          bootstrap=100)
    errors = {n: res.params.values[n] / truth[n] - 1.0 for n in names if n in res.free}
    inside = [n for n in errors if res.ci95[n][0] <= truth[n] <= res.ci95[n][1]]
    return {"seed": seed, "band": res.method.rsplit("band ", 1)[-1],
            "max_error_pct": 100 * max(abs(e) for e in errors.values()),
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
    p.add_argument("--sensors", default="instrumented",
                   help="sensor suite of the drives (default instrumented)")
    p.add_argument("--known-road", action="store_true",
                   help="drive over lcpc-plates and give the fit the road")
    p.add_argument("--body-accelerometer", action="store_true",
                   help="quartercar's car1 from a body accelerometer alone (10 m/s, 100 Hz, "
                   "spectral fit); --class takes a comma-separated list")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the seeds; print a line each (or the JSON)."""
    from modelgen.analysis.progress import progress

    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    if args.body_accelerometer:
        return _run_car1(args, seeds)
    rows = [run_seed(s, args.length, args.spread, args.known_road, args.road_class,
                     args.sensors) for s in progress(seeds, "seeds")]
    covered = sum(r["inside"] == r["of"] for r in rows)
    if args.json:
        print(json.dumps({"known_road": args.known_road, "sensors": args.sensors, "seeds": rows,
                          "seeds_all_inside": covered}, indent=2))
        return 0
    road = "known road (lcpc-plates)" if args.known_road else \
        f"unknown class {args.road_class} road, {args.length:g} m"
    print(f"# identification: full car, {args.sensors}, {road}, perturbation "
          f"+-{100 * args.spread:g} %")
    for r in rows:
        print(f"seed {r['seed']:>3}  max error {r['max_error_pct']:6.3f} %  truth inside 95 % "
              f"interval {r['inside']}/{r['of']}  validation {r['validation']:.6f}  "
              f"band {r['band']}"
              + (f"  not identified: {', '.join(r['not_identified'])}"
                 if r["not_identified"] else ""))
    print(f"# seeds with every truth inside its interval: {covered}/{len(rows)}")
    return 0


def _run_car1(args: argparse.Namespace, seeds: list[int]) -> int:
    from modelgen.analysis.progress import progress

    cases = [(c.strip(), s) for c in args.road_class.split(",") if c.strip() for s in seeds]
    rows = [run_car1(s, c, args.length) for c, s in progress(cases, "drives")]
    if args.json:
        print(json.dumps({"setting": "quartercar car1, body accelerometer, 10 m/s, 100 Hz",
                          "drives": rows}, indent=2))
        return 0
    print("# quartercar car1 from its body accelerometer alone: 10 m/s, 100 Hz, "
          f"{args.length:g} m, spectral fit from the passenger set (errors %; quartercar's EM "
          "published: epsilon +312, omega_s +84)")
    for r in rows:
        e = r["errors_pct"]
        print(f"class {r['road_class']} seed {r['seed']:>3}  epsilon {e['epsilon']:+6.2f}  "
              f"omega_s {e['omega_s']:+6.2f}  omega_u {e['omega_u']:+6.2f}  xi {e['xi']:+6.2f}")
    return 0
