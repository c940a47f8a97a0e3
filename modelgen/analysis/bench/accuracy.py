"""``modelgen bench accuracy``: every estimator on one simulated scenario, against the truth.

Simulates the named scenario (seed, sensor suite), runs each estimator the suite allows --
the sliding-mode observers in both schemes (``<method>-<scheme>``), the inertial profiler
(``instrumented`` suite only), the augmented Kalman filter and its RTS smoother -- and scores
each with :func:`modelgen.analysis.evaluation.accuracy` (definitions: docs/accuracy.md). An observer
that diverges is reported as such, not raised.

Figures are benchmark results of one run, not test assertions; ``tests/test_accuracy.py``
asserts regression floors.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import cache
from typing import Any

from modelgen.errors import DivergenceError
from modelgen.observers.methods import METHODS, SCHEMES

OBSERVERS = tuple((m, s) for m in METHODS for s in SCHEMES)
OBSERVER_NAMES = tuple(f"{m}-{s}" for m, s in OBSERVERS)
BASELINE_NAMES = ("inertial", "akf", "akf-rts")
ESTIMATORS = OBSERVER_NAMES + BASELINE_NAMES


@cache
def simulate(name: str, seed: int = 1, sensors: str = "paper") -> Any:
    """The Measurement of a named scenario (cached per process: the tests share it)."""
    from modelgen.world.scenarios import scenario

    return scenario(name, seed=seed, sensors=sensors).simulate()


def _observer(measurement: Any, method: str, scheme: str, gains: str,
              noise: str = "design") -> Any:
    from modelgen.estimation.inputs import parameters_of, vehicle_of
    from modelgen.estimation.observer import Observer

    model = vehicle_of(measurement)
    params = parameters_of(measurement, model)
    road_class = measurement.metadata.get("road_class", "C")
    return Observer(model, method, scheme, gains=gains, params=params, road_class=road_class,
                    noise=noise)


def available_estimators(measurement: Any) -> list[str]:
    """The estimator names the measurement's sensors allow, in :data:`ESTIMATORS` order: the
    observers where the channels give every coordinate (the sensor check does not say ``no``
    and the preprocessing forms y), and the baselines :func:`~modelgen.estimation.baselines.
    available` lists."""
    from modelgen.errors import DataError
    from modelgen.estimation.baselines import available
    from modelgen.estimation.inputs import parameters_of, vehicle_of
    from modelgen.estimation.preprocess import sensor_check

    model = vehicle_of(measurement)
    params = parameters_of(measurement, model)
    try:
        sensor_check(measurement, model, params)  # the verdict and the plan of y
        observers = list(OBSERVER_NAMES)
    except DataError:
        observers = []
    return observers + available(measurement)


def run_estimator(name: str, measurement: Any, gains: str = "auto", noise: str = "design"
                  ) -> Any:
    """One estimator's estimate (``Estimate`` or ``BaselineEstimate``) on a measurement
    (``noise``: the observers' design noise, :class:`~modelgen.estimation.observer.Observer`).

    Raises
    ------
    DivergenceError
        If an observer diverges.
    SpecError
        For an unknown name.
    """
    from modelgen.errors import SpecError
    from modelgen.estimation.baselines import run_baseline

    if name in BASELINE_NAMES:
        return run_baseline(name, measurement)
    if name not in OBSERVER_NAMES:
        raise SpecError(f"unknown estimator {name!r}; valid: {', '.join(ESTIMATORS)}")
    method, scheme = name.rsplit("-", 1)
    return _observer(measurement, method, scheme, gains, noise).run(measurement)


def score_estimate(estimate: Any, measurement: Any) -> Any:
    """An estimate's :class:`~modelgen.analysis.evaluation.Accuracy` against the truth, with
    the load-transfer accuracy (``metadata['load_transfer']``) and the truth-free sensor gap
    (``metadata['sensor_gap']``, a :class:`~modelgen.analysis.sensor_gap.SensorGap`, None when
    no channel can be predicted)."""
    from modelgen.analysis.evaluation import accuracy
    from modelgen.analysis.load_transfer import load_transfer_accuracy
    from modelgen.analysis.sensor_gap import sensor_gap
    from modelgen.errors import DataError

    res = accuracy(estimate, measurement)
    res.metadata["load_transfer"] = load_transfer_accuracy(estimate, measurement)
    try:
        res.metadata["sensor_gap"] = sensor_gap(estimate, measurement)
    except DataError:
        res.metadata["sensor_gap"] = None
    return res


def run_estimators(measurement: Any, gains: str = "auto", estimators: list[str] | None = None
                   ) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run and score estimators on a measurement.

    Returns
    -------
    results : dict of name to Accuracy (:func:`score_estimate`; ``metadata['seconds']`` the
        estimator's run time, s), or to the divergence message (str) for an observer that
        diverged
    estimates : dict of name to the estimate, for those that did not diverge
    """
    from modelgen.analysis.progress import progress

    names = available_estimators(measurement) if estimators is None else estimators
    results: dict[str, Any] = {}
    estimates: dict[str, Any] = {}
    for name in progress(names, "estimators"):
        start = time.perf_counter()
        try:
            est = run_estimator(name, measurement, gains)
        except DivergenceError as exc:
            results[name] = str(exc)
            continue
        seconds = time.perf_counter() - start
        results[name] = score_estimate(est, measurement)
        results[name].metadata["seconds"] = seconds
        estimates[name] = est
    return results, estimates


def run_accuracy(measurement: Any, gains: str = "auto",
                 estimators: list[str] | None = None) -> dict[str, Any]:
    """Score estimators on a measurement: the ``results`` of :func:`run_estimators`."""
    return run_estimators(measurement, gains, estimators)[0]


def best_observer(results: dict[str, Any]) -> str | None:
    """The sliding-mode observer with the lowest ``rms_mm`` (None if all diverged)."""
    scored = [(r.rms_mm, n) for n, r in results.items()
              if n in OBSERVER_NAMES and not isinstance(r, str)]
    return min(scored)[1] if scored else None


def as_json(name: str, seed: int, sensors: str, gains: str,
            results: dict[str, Any]) -> dict[str, Any]:
    """The JSON document of the benchmark (layout in docs/accuracy.md)."""
    estimators: dict[str, Any] = {}
    for n, r in results.items():
        if isinstance(r, str):
            estimators[n] = {"diverged": r}
        else:
            gap = r.metadata.get("sensor_gap")
            estimators[n] = {**r.as_dict(), "seconds": round(r.metadata.get("seconds", 0.0), 4),
                             "load_transfer": r.metadata.get("load_transfer", {}),
                             "sensor_gap": None if gap is None else gap.as_dict()}
    return {"scenario": name, "seed": seed, "sensors": sensors, "gains": gains,
            "best_observer": best_observer(results), "estimators": estimators}


def table(results: dict[str, Any]) -> str:
    """The fixed-width table, in estimator order; a diverged observer shows its message."""
    from modelgen.analysis.evaluation import summarize

    text = summarize({n: r if not isinstance(r, str) else f"diverged: {r}"
                      for n, r in results.items()})
    gaps = {n: r.metadata["sensor_gap"] for n, r in results.items()
            if not isinstance(r, str) and r.metadata.get("sensor_gap") is not None}
    if gaps:
        text += ("\n# sensor gap (truth-free): the vehicle model over the estimated road vs the "
                 "sensors, median of std(gap)/std(measured) over the excited channels\n"
                 + "\n".join(f"{n:<22}{100 * g.score:8.2f} %" for n, g in gaps.items()))
    scored = {n: r.metadata["load_transfer"] for n, r in results.items()
              if not isinstance(r, str) and r.metadata.get("load_transfer")}
    if not scored:
        return text
    axles = list(next(iter(scored.values())))
    first = next(iter(scored.values()))
    lines = ["# load transfer ratio per axle (the rollover indicator): RMS error of the "
             "estimate's LTR; true peak " + ", ".join(f"{a} {first[a]['true_peak']:+.3f}"
                                                     for a in axles),
             f"{'estimator':<22}" + "".join(f"{a:>16}" for a in axles)]
    lines += [f"{n:<22}" + "".join(f"{lt[a]['rms_error']:16.4f}" for a in axles)
              for n, lt in scored.items()]
    return text + "\n" + "\n".join(lines)


def register(suites: argparse._SubParsersAction) -> None:
    """Add the ``accuracy`` suite to ``modelgen bench``."""
    from modelgen.world.scenarios import SCENARIOS

    p = suites.add_parser(
        "accuracy", help="road-estimate accuracy of every estimator on a scenario",
        description="Simulate a scenario (a named one, or a vehicle on an ISO 8608 road) and "
        "score every estimator its sensors allow (sliding-mode observers, inertial profiler, "
        "Kalman filter and RTS smoother) against the truth: band-passed RMS error (mm) and "
        "correlation, waveband energy ratios (dB), plate-height errors (mm). Definitions: "
        "docs/accuracy.md.")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--scenario", choices=tuple(SCENARIOS), metavar="NAME",
                       help=f"scenario ({', '.join(SCENARIOS)})")
    where.add_argument("--vehicle", help="a built-in vehicle or a vehicle file (.py) on an "
                       "ISO 8608 road (with --params, --class, --speed, --length)")
    p.add_argument("--params", help="parameter set or TOML file (with --vehicle)")
    p.add_argument("--class", dest="road_class", default="C", help="ISO 8608 class (default C)")
    p.add_argument("--speed", type=float, default=72.0, help="km/h (default 72)")
    p.add_argument("--length", type=float, default=1000.0, help="m (default 1000)")
    p.add_argument("--seed", type=int, default=1, help="road and noise seed (default 1)")
    p.add_argument("--sensors", default="paper",
                   help="sensor suite: paper (default), instrumented, one the vehicle declares, "
                   "or a sensor file (.toml)")
    p.add_argument("--gains", choices=("auto", "paper"), default="auto",
                   help="observer gains: designed from physics (auto) or the papers' values")
    p.add_argument("--estimators", metavar="NAMES",
                   help=f"comma-separated subset of: {', '.join(ESTIMATORS)}")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the suite; print the table or the JSON; return the exit code."""
    from modelgen.errors import SpecError
    from modelgen.world.scenarios import Scenario

    if args.scenario:
        name = args.scenario
        measurement = simulate(name, args.seed, args.sensors)
    else:
        sc = Scenario("custom", args.vehicle, args.params, args.speed, 1000.0, args.length,
                      args.road_class, seed=args.seed, sensors=args.sensors)
        name = f"{args.vehicle}, class {args.road_class}, {args.speed:g} km/h"
        measurement = sc.simulate()
    names = None
    if args.estimators:
        names = [n.strip() for n in args.estimators.split(",") if n.strip()]
        allowed = available_estimators(measurement)
        bad = [n for n in names if n not in allowed]
        if bad:
            raise SpecError(f"estimator(s) {bad} not available on the {args.sensors} suite; "
                            f"valid: {', '.join(allowed)}")
    results = run_accuracy(measurement, args.gains, names)
    if args.json:
        print(json.dumps(as_json(name, args.seed, args.sensors, args.gains, results),
                         indent=2))
        return 0
    print(f"# accuracy: {name}, seed {args.seed}, {args.sensors} sensors, "
          f"{args.gains} gains; band-passed 0.5-50 m, first 100 m skipped")
    print(table(results))
    best = best_observer(results)
    if best:
        print(f"# best observer: {best} ({results[best].rms_mm:.3f} mm)")
    return 0
