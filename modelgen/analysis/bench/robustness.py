"""``modelgen bench robustness``: every estimator against model error, sensor faults and speed.

Each *cell* is the scenario with one change to the world, while the estimators keep being told
the nominal parameter set and the nominal sensor noise: the vehicle's parameters perturbed in
the truth only (``Scenario.perturb``), the noise scaled, the channels quantized, biased,
drifting or dropping out (:mod:`modelgen.world.faults`), another speed or a speed ramp
(:mod:`modelgen.world.speed_profiles`). Every estimator the sensors allow runs in every cell,
and the Kalman filter and smoother also with a model-error allowance (``model_noise``
:data:`MODEL_ALLOWANCE`, the ``+model`` rows). Scores per cell: band-passed RMS error and
correlation, worst plate error, and the absolute error (unfiltered, mean removed per 100 m), which
is what sees bias and drift. An estimator that diverges or refuses the data is reported with
its message, never raised.

Figures are one seeded run's benchmark results, not test assertions.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

MODEL_ALLOWANCE = 0.01  # m/s^2 per sqrt(Hz): what akf-rts needs under the combined mismatch
COMBINED = {"body_mass": 1.2, "suspension_stiffness": 0.8, "suspension_damping": 0.7,
            "tyre_stiffness": 1.1}
ALLOWANCE_SUFFIX = "+model"


@dataclass(frozen=True)
class Cell:
    """One change to the nominal scenario.

    Attributes
    ----------
    name : str
    changes : dict
        Scenario fields to replace (``perturb``, ``noise``, ``faults``, ``speed_kmh``,
        ``speed_profile``); ``faults`` and ``speed_profile`` may be callables of the scenario.
    what : str
        The change in words.
    identified : {"", "unknown-road", "calibration", "self"}
        The estimators are told the parameters identified (:mod:`modelgen.identification`) on
        another drive of the same vehicle (seed + 100, the ``instrumented`` suite) instead of
        the data sheet: on an unknown road as ``estimate --self-identify`` identifies, or as a
        calibration (the vehicle weighed: its body mass given; the drive's road known); or
        (``self``) on the drive itself, with its own sensors, on its unknown road.
    """

    name: str
    changes: dict[str, Any] = field(default_factory=dict)
    what: str = ""
    identified: str = ""


def cells() -> list[Cell]:
    """The robustness matrix's columns, nominal first."""
    from modelgen.world.faults import SensorFaults
    from modelgen.world.speed_profiles import ramp

    out = [Cell("nominal", {}, "the data sheet's vehicle, nominal sensors")]
    for group, label, steps in (("body_mass", "mass", (1.2, 0.8)),
                                ("suspension_stiffness", "stiffness", (1.2, 0.8)),
                                ("suspension_damping", "damping", (1.3, 0.7)),
                                ("tyre_stiffness", "tyre", (1.1, 0.9))):
        out += [Cell(f"{label}{100 * (f - 1):+.0f}%", {"perturb": {group: f}},
                     f"{group.replace('_', ' ')} x{f:g} in the truth") for f in steps]
    out += [
        Cell("combined", {"perturb": dict(COMBINED)},
             "mass +20 %, stiffness -20 %, damping -30 %, tyre stiffness +10 %"),
        Cell("combined+id", {"perturb": dict(COMBINED)},
             "the combined mismatch, estimators told the parameters identified on another "
             "drive of the vehicle (instrumented, unknown road, as --self-identify does)",
             identified="unknown-road"),
        Cell("combined+self", {"perturb": dict(COMBINED)},
             "the combined mismatch, estimators told the parameters identified on the drive "
             "itself (its own sensors, its unknown road)",
             identified="self"),
        Cell("combined+cal", {"perturb": dict(COMBINED)},
             "the combined mismatch, estimators told the parameters of a calibration: the "
             "vehicle weighed, one instrumented drive over a known road", identified="calibration"),
        Cell("noise-x5", {"noise": 5.0}, "5 x every channel's noise sigma"),
        Cell("quant-0.5mm", {"faults": SensorFaults(quantization={"*_m": 0.0005})},
             "displacement channels quantized to 0.5 mm"),
        Cell("bias", {"faults": SensorFaults(bias=3.0)}, "every channel offset by 3 sigma"),
        Cell("drift", {"faults": SensorFaults(drift=0.1)},
             "every channel drifting by 0.1 sigma per second"),
        Cell("dropouts", {"faults": SensorFaults(dropout_s=0.05, dropout_every_s=10.0)},
             "a 50 ms NaN run in one channel every 10 s on average"),
        Cell("36km/h", {"speed_kmh": 36.0}, "36 km/h"),
        Cell("108km/h", {"speed_kmh": 108.0}, "108 km/h"),
        Cell("ramp", {"speed_profile": lambda sc: ramp(36.0, 108.0, sc.length_m)},
             "a uniform ramp 36 -> 108 km/h"),
    ]
    return out


def cell_scenario(base: Any, cell: Cell) -> Any:
    """The scenario of a cell (callables among the changes get the base scenario)."""
    changes = {k: (v(base) if callable(v) else v) for k, v in cell.changes.items()}
    return replace(base, **changes)


def told_identified(meas: Any, learn: Any, how: str = "unknown-road") -> Any:
    """``meas`` with the estimators told the parameters identified on the drive ``learn``:
    ``unknown-road`` (as ``estimate --self-identify`` identifies: with two axles the track
    fit, its scale the data sheet's unsprung masses; else the road-free fit, its scale the
    data sheet's body mass) or ``calibration`` (the body mass weighed, i.e. the truth's; the
    road of ``learn`` known)."""
    from modelgen.estimation.inputs import parameters_of, vehicle_of
    from modelgen.identification.identify import identify_drives
    from modelgen.identification.self_identify import self_identified
    from modelgen.model.perturbation import matching

    model = vehicle_of(meas)
    start = parameters_of(meas, model)
    if how == "calibration":
        truth = learn.metadata["param_values"]
        start = start.replace(**{n: truth[n] for n in matching(model.parameters, "body_mass")})
        res = identify_drives([learn], model, start, roads=[learn.truth.u], bootstrap=0)
        params, free, validation = res.params, list(res.free), res.validation
    else:
        params, record = self_identified(learn, model, start)
        free, validation = list(record["values"]), record["validation"]
    meta = {**meas.metadata, "params": "identified", "params_file": "",
            "estimator_param_values": dict(params.values),
            "identified": {"free": free, "validation": validation}}
    return replace(meas, metadata=meta)


def run_named(name: str, measurement: Any, gains: str = "auto") -> Any:
    """An estimate by name: the accuracy benchmark's names, plus ``akf+model`` and
    ``akf-rts+model`` (the Kalman filter and smoother with the model-error allowance)."""
    from modelgen.analysis.bench.accuracy import run_estimator
    from modelgen.estimation.baselines import run_baseline

    if name.endswith(ALLOWANCE_SUFFIX):
        return run_baseline(name[:-len(ALLOWANCE_SUFFIX)], measurement,
                            model_noise=MODEL_ALLOWANCE)
    # the observers' switching gains cover the drive's own noise (the 5x-noise cells)
    return run_estimator(name, measurement, gains, noise="measured")


def score(name: str, measurement: Any, gains: str = "auto") -> dict[str, Any]:
    """One estimator's figures in one cell, or ``{"failed": message}``."""
    from modelgen.analysis.evaluation import accuracy
    from modelgen.errors import DataError, DivergenceError

    try:
        res = accuracy(run_named(name, measurement, gains), measurement)
    except (DivergenceError, DataError) as exc:
        return {"failed": f"{type(exc).__name__}: {exc}"}
    return {"rms_mm": res.rms_mm, "corr": res.corr, "absolute_mm": res.absolute_mm,
            "worst_plate_mm": max(res.plates_err_mm, default=float("nan")),
            "worst_plate_raw_mm": max(res.plates_raw_err_mm, default=float("nan"))}


def estimator_names(measurement: Any, wanted: Sequence[str] | None = None) -> list[str]:
    """The estimators of the matrix: those the sensors allow, plus the allowance variants."""
    from modelgen.analysis.bench.accuracy import available_estimators
    from modelgen.errors import SpecError

    allowed = available_estimators(measurement)
    allowed += [n + ALLOWANCE_SUFFIX for n in ("akf", "akf-rts") if n in allowed]
    if wanted is None:
        return allowed
    bad = [n for n in wanted if n not in allowed]
    if bad:
        raise SpecError(f"estimator(s) {bad} not available here; valid: {', '.join(allowed)}")
    return list(wanted)


def is_causal(name: str) -> bool:
    """Runs sample by sample (an ECU could run it): everything but the smoother."""
    return not name.startswith("akf-rts")


def run_matrix(base: Any, seeds: Sequence[int], chosen: Sequence[Cell],
               estimators: Sequence[str] | None = None, gains: str = "auto",
               self_identify: bool = False) -> dict[str, Any]:
    """Every estimator in every cell for every seed; with ``self_identify`` every cell's
    estimators are told the parameters identified on the cell's drive itself (a cell with its
    own identification keeps it).

    Returns
    -------
    dict with ``cells`` (name -> what), ``estimators`` (names), ``seeds`` and ``results``:
    cell -> estimator -> list over seeds of :func:`score`'s dict (``{"skipped": why}`` for a
    cell the scenario cannot have, e.g. quantized displacements without displacement channels).
    """
    from modelgen.analysis.progress import progress
    from modelgen.errors import SpecError

    results: dict[str, dict[str, list[dict[str, Any]]]] = {c.name: {} for c in chosen}
    names: list[str] | None = None
    for seed in seeds:
        for cell in progress(chosen, f"cells, seed {seed}"):
            try:
                meas = cell_scenario(replace(base, seed=seed), cell).simulate()
                if cell.identified == "self" or (self_identify and not cell.identified):
                    meas = told_identified(meas, meas)
                elif cell.identified:
                    learn = replace(base, seed=seed + 100, sensors="instrumented")
                    meas = told_identified(meas, cell_scenario(learn, cell).simulate(),
                                           cell.identified)
            except SpecError as exc:
                if cell.name == "nominal":
                    raise
                for n in names or []:
                    results[cell.name].setdefault(n, []).append({"skipped": str(exc)})
                continue
            if names is None:
                names = estimator_names(meas, estimators)
            for n in names:
                results[cell.name].setdefault(n, []).append(score(n, meas, gains))
    return {"scenario": base.name, "sensors": str(base.sensors), "seeds": list(seeds),
            "gains": gains, "self_identify": self_identify,
            "cells": {c.name: c.what for c in chosen}, "estimators": names or [],
            "results": results}


def mean_of(entries: list[dict[str, Any]], key: str) -> float:
    """The mean over seeds of one figure (NaN when any seed failed or was skipped)."""
    values = [e.get(key, float("nan")) for e in entries]
    return float(sum(values) / len(values)) if values else float("nan")


def summary(doc: dict[str, Any]) -> dict[str, Any]:
    """Per cell: the best causal observer and its cost over nominal, akf's best allowance."""
    from modelgen.analysis.bench.accuracy import OBSERVER_NAMES

    res, out = doc["results"], {}
    nominal_best = None
    for cell, by_name in res.items():
        rms = {n: mean_of(v, "rms_mm") for n, v in by_name.items()}
        observers = {n: r for n, r in rms.items() if n in OBSERVER_NAMES and math.isfinite(r)}
        best = min(observers, key=observers.get) if observers else None
        akfs = {n: r for n, r in rms.items() if n in ("akf", "akf" + ALLOWANCE_SUFFIX)
                and math.isfinite(r)}
        entry = {"best_observer": best, "best_observer_rms_mm": observers.get(best),
                 "best_akf_rms_mm": min(akfs.values()) if akfs else None}
        if cell == "nominal":
            nominal_best = entry["best_observer_rms_mm"]
        if nominal_best and entry["best_observer_rms_mm"] is not None:
            entry["cost_over_nominal_pct"] = 100.0 * (entry["best_observer_rms_mm"] /
                                                      nominal_best - 1.0)
        out[cell] = entry
    return out


def table(doc: dict[str, Any]) -> str:
    """Fixed-width RMS (mm, mean over seeds) per estimator and cell, then the summary lines."""
    cells_ = list(doc["results"])
    width = max(9, *(len(c) + 1 for c in cells_))
    lines = [f"{'estimator':<22}" + "".join(f"{c:>{width}}" for c in cells_)]
    for n in doc["estimators"]:
        row = ""
        for c in cells_:
            entries = doc["results"][c].get(n, [])
            if any("failed" in e for e in entries):
                row += f"{'fails':>{width}}"
            elif any("skipped" in e for e in entries) or not entries:
                row += f"{'n/a':>{width}}"
            else:
                row += f"{mean_of(entries, 'rms_mm'):{width}.3f}"
        lines.append(f"{n:<22}" + row)
    lines.append("# absolute error (unfiltered, mean removed per 100 m), mm")
    for n in doc["estimators"]:
        lines.append(f"{n:<22}" + "".join(
            f"{mean_of(doc['results'][c].get(n, []), 'absolute_mm'):{width}.3f}"
            for c in cells_))
    lines.append("# best causal observer per cell (RMS mm, cost over nominal, best akf)")
    for c, s in summary(doc).items():
        if s["best_observer"] is None:
            lines.append(f"{c:<14} no observer ran")
            continue
        cost = s.get("cost_over_nominal_pct")
        akf = s["best_akf_rms_mm"]
        lines.append(f"{c:<14} {s['best_observer']:<22} {s['best_observer_rms_mm']:.3f}"
                     + ("" if cost is None else f"  {cost:+6.1f} %")
                     + ("" if akf is None else f"  (best akf {akf:.3f})"))
    failures = sorted({(c, n, e["failed"]) for c, by in doc["results"].items()
                       for n, es in by.items() for e in es if "failed" in e})
    lines += [f"# {c}: {n} fails: {msg}" for c, n, msg in failures[:20]]
    return "\n".join(lines)


def heat_map(doc: dict[str, Any], path: str, force: bool = False) -> None:
    """A PNG: each estimator's RMS in each cell relative to the best nominal observer."""
    import numpy as np

    from modelgen.analysis.figures import new_figure
    from modelgen.io.atomic import atomic_path

    cells_, names = list(doc["results"]), doc["estimators"]
    grid = np.array([[mean_of(doc["results"][c].get(n, []), "rms_mm") for c in cells_]
                     for n in names])
    fig = new_figure(1.6 + 0.62 * len(cells_), 1.4 + 0.32 * len(names))
    fig.subplots_adjust(left=1.5 / fig.get_figwidth(), bottom=1.1 / fig.get_figheight(),
                        right=1.0 - 1.3 / fig.get_figwidth())
    ax = fig.axes[0] if fig.axes else fig.add_subplot(1, 1, 1)
    shown = np.ma.masked_invalid(np.log10(np.where(grid > 0, grid, np.nan)))
    image = ax.imshow(shown, aspect="auto", cmap="viridis_r")
    lo, hi = np.nanmin(shown), np.nanmax(shown)
    for i in range(len(names)):
        for j in range(len(cells_)):
            if not np.isfinite(grid[i, j]):
                ax.text(j, i, "fail", ha="center", va="center", fontsize=7, color="red")
                continue
            light = (shown[i, j] - lo) / max(hi - lo, 1e-12) < 0.5  # yellow end of viridis_r
            ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=7,
                    color="black" if light else "white")
    ax.set_xticks(range(len(cells_)), cells_, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.set_title(f"band-passed RMS error (mm), {doc['scenario']}, seeds "
                 f"{','.join(map(str, doc['seeds']))}", fontsize=9)
    fig.colorbar(image, ax=ax, label="log10 RMS (mm)")
    with atomic_path(path, force=force) as tmp:
        fig.savefig(tmp, format="png")


def register(suites: argparse._SubParsersAction) -> None:
    """Add the ``robustness`` suite to ``modelgen bench``."""
    from modelgen.world.scenarios import SCENARIOS

    p = suites.add_parser(
        "robustness", help="every estimator against model error, sensor faults and speed",
        description="Run every estimator on a scenario with one change at a time to the "
        "truth (perturbed vehicle parameters, 5x noise, quantization, bias, drift, dropouts, "
        "other speeds and a ramp) while the estimators keep the nominal parameters. Prints "
        "band-passed and absolute RMS errors (mm) per estimator and cell. docs/accuracy.md.")
    p.add_argument("--scenario", choices=tuple(SCENARIOS), default="lcpc-plates",
                   help="scenario (default lcpc-plates)")
    p.add_argument("--seeds", default="1", help="comma-separated seeds (default 1)")
    p.add_argument("--sensors", default="paper", help="sensor suite (default paper)")
    p.add_argument("--length", type=float, help="drive length in m (default the scenario's)")
    p.add_argument("--cells", metavar="NAMES",
                   help="comma-separated subset of: "
                   + ", ".join(c.name for c in cells()).replace("%", "%%"))
    p.add_argument("--estimators", metavar="NAMES", help="comma-separated subset")
    p.add_argument("--gains", choices=("auto", "paper"), default="auto")
    p.add_argument("--self-identify", action="store_true",
                   help="tell the estimators of every cell the parameters `estimate "
                   "--self-identify` finds on that drive itself (its own sensors, unknown "
                   "road) instead of the data sheet")
    p.add_argument("--figure", metavar="PNG", help="write the heat map there")
    p.add_argument("--force", action="store_true", help="replace an existing --figure file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _names(text: str | None, valid: Sequence[str], what: str) -> list[str] | None:
    from modelgen.errors import SpecError

    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in valid]
    if bad or not names:
        raise SpecError(f"--{what}: unknown {bad or text!r}; valid: {', '.join(valid)}")
    return names


def run(args: argparse.Namespace) -> int:
    """Run the matrix; print the table or the JSON; return the exit code."""
    from modelgen.errors import SpecError
    from modelgen.world.scenarios import scenario

    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        raise SpecError(f"--seeds must be comma-separated integers, got {args.seeds!r}") \
            from None
    if not seeds:
        raise SpecError("--seeds is empty")
    every = cells()
    wanted = _names(args.cells, [c.name for c in every], "cells")
    chosen = every if wanted is None else [c for c in every if c.name in wanted]
    base = scenario(args.scenario, sensors=args.sensors)
    if args.length is not None:
        base = replace(base, length_m=args.length)
    estimators = None if args.estimators is None else \
        [n.strip() for n in args.estimators.split(",") if n.strip()]
    doc = run_matrix(base, seeds, chosen, estimators, args.gains, args.self_identify)
    doc["summary"] = summary(doc)
    if args.figure:
        heat_map(doc, args.figure, args.force)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"# robustness: {doc['scenario']}, {doc['sensors']} sensors, seeds "
          f"{','.join(map(str, seeds))}, {args.gains} gains; band-passed RMS error (mm), "
          "the estimators told " + ("the vehicle identified on each drive itself"
                                    if args.self_identify else "the nominal vehicle"))
    print(table(doc))
    return 0
