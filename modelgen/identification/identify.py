"""Identify a vehicle's parameters from its drives, with 95 % intervals and a validation score.

Method (docs/identification.md): the equation-error fit of :mod:`modelgen.identification.fit`
on the band-limited motion of :mod:`modelgen.identification.motion`.

The equations are homogeneous in the parameters (scaling every mass, spring and damper alike
leaves them true, the tyre's C u + D u' included), so one scale must be given: the body mass
stays at its start value (the mass reference: weigh the vehicle), and a fit that frees every
parameter of the used rows is refused.

* **Unknown road** (the normal case): only the rows no road input drives -- the body's heave,
  roll, pitch (and a trailer's) -- which hold the suspension forces and the body's inertia and
  not the road. Identifiable: suspension stiffness and damping, anti-roll stiffness, body
  inertias. Not identifiable: what only the wheel rows hold (unsprung masses, tyre stiffness
  and damping), which the unknown road enters.
* **Known road**: every row, with C u + D u' on the wheel rows: unsprung masses and tyres too.

Identifiability is checked on the fit's Hessian: a parameter with no sensitivity, or one whose
direction carries a relative eigenvalue below :data:`IDENTIFIABLE_RATIO`, is reported and kept
at its start value rather than returned arbitrary. The 95 % intervals come from a moving-block
bootstrap over consecutive blocks of the drives (the residuals are correlated in time, so the
sample-wise Fisher information would be far too narrow); the validation score is the share of
the rows' inertial force the equations explain on the held-back last fifth of the blocks,
with the parameters fitted on the rest.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError, SpecError
from modelgen.identification.fit import (
    RHO_BOUNDS,
    FitProblem,
    build_problem,
    road_free_rows,
    row_weights,
    solve,
)
from modelgen.identification.motion import Motion, drive_motion, noise_limited_band
from modelgen.model.parameters import ParameterSet
from modelgen.model.perturbation import parameter_group
from modelgen.model.vehicle import VehicleModel

Array = NDArray[np.float64]
#: The lower edge of the known-road wheel stage's band, Hz (:func:`identify_drives`).
WHEEL_LOW_HZ = 2.0
#: Units of the parameters a fit may free by default (geometry and speed stay given).
PHYSICAL_UNITS = ("kg", "kg*m^2", "N/m", "N*s/m", "N*m/rad", "N*m*s/rad")
IDENTIFIABLE_RATIO = 1e-8
BLOCK_S = 5.0
BOOTSTRAP = 200
AT_BOUND = 0.01
#: How much more of the held-back data a fit may leave unexplained than its start values before
#: it counts as worse (relative). The held-back fifth is short, so a fit of a vehicle whose
#: start values are already right scores a little below them by chance: measured on quarter
#: cars at their data-sheet values, equation error 1 - 0.9999746 vs 1 - 0.9999739 and
#: 1 - 0.99997 vs 1 - 0.99997 (seeds 1, 2), the spectral fit's rms log error 0.751 vs 0.748.
#: Fits that made the model worse left 3-5 times as much unexplained (a known road at half its
#: height: 2.45 vs 0.50).
WORSE_MARGIN = 0.1


@dataclass
class Identified:
    """The result of :func:`identify`.

    Attributes
    ----------
    params : ParameterSet
        The start set with the identified values (sources naming method and drives).
    free : tuple of str
        The identified parameters.
    ci95 : dict of name to (low, high)
        Bootstrap 95 % intervals (SI units).
    validation : float
        Share (0..1) of the rows' inertial force explained on held-back data.
    not_identifiable : dict of name to reason
    method : str
    sources : list of str
        The drives.
    solver : dict
        IPOPT's statistics of the final fit.
    start_validation : float
        The same score of the start values on the same held-back data (the fit must beat it).
    undetermined : dict of name to reason
        Free parameters that were fitted but that the data cannot determine (e.g. the
        coordinates of their rows were reconstructed through those rows themselves).
    accepted : str
        Non-empty when the result was kept although :func:`refusals` named reasons
        (``modelgen identify --accept``): those reasons.
    """

    params: ParameterSet
    free: tuple[str, ...]
    ci95: dict[str, tuple[float, float]]
    validation: float
    not_identifiable: dict[str, str]
    method: str
    sources: list[str]
    solver: dict[str, Any] = field(default_factory=dict)
    start_validation: float = float("nan")
    undetermined: dict[str, str] = field(default_factory=dict)
    accepted: str = ""


def refusals(result: Identified) -> list[str]:
    """Why a result must not be used as it is (empty: nothing against it).

    A result is refused when its held-back validation is not finite, or worse than the start
    values' on the same data (the fit made the model worse: what it leaves unexplained exceeds
    the start values' by more than :data:`WORSE_MARGIN`), or when some of its free
    parameters the data cannot determine (:attr:`Identified.undetermined`).
    """
    out = []
    if not np.isfinite(result.validation):
        out.append(f"the validation score is {result.validation!r}")
    elif np.isfinite(result.start_validation) and (
            1.0 - result.validation > (1.0 + WORSE_MARGIN) * (1.0 - result.start_validation)):
        out.append(f"the validation on held-back data, {_score(result.validation)}, is worse "
                   f"than the start values' {_score(result.start_validation)}")
    by_reason: dict[str, list[str]] = {}
    for name, why in result.undetermined.items():
        by_reason.setdefault(why, []).append(name)
    out += [f"the data cannot determine {', '.join(names)}: {why}"
            for why, names in by_reason.items()]
    return out


def _score(value: float) -> str:
    return f"{100 * value:.3f} %"


def circular_rows(measurements: Sequence[Any], model: VehicleModel, start: ParameterSet
                  ) -> dict[int, str]:
    """The model rows through which some drive's coordinates are reconstructed (its zero
    dynamics, :class:`~modelgen.estimation.preprocess.ZeroDynamics`), each with the
    coordinates so reconstructed: an equation-error fit of those rows fits the start values'
    own reconstruction and returns them, whatever the vehicle."""
    from modelgen.estimation.preprocess import reconstruction

    out: dict[int, str] = {}
    for meas in measurements:
        try:
            plan = reconstruction(meas, model, start)
        except DataError:
            continue  # drive_motion refuses it with the reason
        if plan.dynamic is not None:
            coords = ", ".join(model.coordinates[i] for i in plan.dynamic.unknown)
            out.update(dict.fromkeys(plan.dynamic.rows, coords))
    return out


def _undetermined(problem: FitProblem, circular: dict[int, str]) -> dict[str, str]:
    """Free parameters entering a fitted row that the reconstruction used (circular_rows)."""
    if not circular:
        return {}
    used = [i for i, r in enumerate(problem.rows) if r in circular]
    if not used:
        return {}
    base = np.array(problem.matrix(np.ones(len(problem.free))))[used]
    out = {}
    for j, name in enumerate(problem.free):
        rho = np.ones(len(problem.free))
        rho[j] = 2.0
        if not np.array_equal(np.array(problem.matrix(rho))[used], base):
            coords = sorted({circular[problem.rows[i]] for i in used})
            out[name] = (f"the channels do not measure {', '.join(coords)}: it is reconstructed "
                         "through the same equations at the start values, so the fit can "
                         "only confirm them (add a deflection or hub sensor, or use --method "
                         "spectral)")
    return out


def default_free(model: VehicleModel, known_road: bool) -> list[str]:
    """The candidates: physical parameters (masses, inertias, springs, dampers) without the
    body mass (the scale reference); with an unknown road only those of the road-free rows
    survive the identifiability check anyway."""
    return [p.name for p in model.parameters if p.unit in PHYSICAL_UNITS and not p.role
            and parameter_group(p) != "body_mass"]


def _blocks(motions: Sequence[Motion], n_cols: int) -> list[Array]:
    """Moment matrices of consecutive blocks of :data:`BLOCK_S` seconds, drive after drive."""
    out = []
    for m in motions:
        z = m.stacked()
        if z.shape[1] != n_cols:
            raise DataError(f"{m.source}: the road is known for some drives only; give it for "
                            "every drive or for none")
        size = max(1, int(round(BLOCK_S / m.dt)))
        out += [z[k:k + size].T @ z[k:k + size] for k in range(0, len(z) - size + 1, size)]
    return out


def _unidentifiable(H: Array, free: Sequence[str], problem: FitProblem) -> dict[str, str]:
    diag = np.abs(np.diag(H))
    out = {}
    base = np.array(problem.matrix(np.ones(len(free))))
    for j, (name, d) in enumerate(zip(free, diag, strict=True)):
        if d > 1e-14 * max(diag.max(), 1e-300):
            continue
        rho = np.ones(len(free))
        rho[j] = 2.0
        if np.array_equal(np.array(problem.matrix(rho)), base):
            out[name] = ("it enters only the wheel rows, which the unknown road drives (give "
                         "the road to identify it)" if not problem.known_road else
                         "the fitted rows do not contain it")
        else:
            out[name] = "its rows see no motion: no sensor measures their coordinates"
    keep = [j for j, n in enumerate(free) if n not in out]
    if keep:
        sub = H[np.ix_(keep, keep)]
        scale = np.sqrt(np.abs(np.diag(sub)))
        vals, vecs = np.linalg.eigh(sub / np.outer(scale, scale))
        for k in np.flatnonzero(vals < IDENTIFIABLE_RATIO * vals.max()):
            involved = [free[keep[j]] for j in np.flatnonzero(np.abs(vecs[:, k]) > 0.3)]
            for n in involved:
                out[n] = ("only a combination with " + ", ".join(x for x in involved if x != n)
                          + " is identifiable" if len(involved) > 1 else "not excited")
    return out


def identify(motions: Sequence[Motion], model: VehicleModel, start: ParameterSet,
             free: Sequence[str] | None = None, *, bootstrap: int = BOOTSTRAP, seed: int = 0,
             verbose: bool = False, progress: Callable[[str], None] | None = None,
             rows: Sequence[int] | None = None, circular: dict[int, str] | None = None
             ) -> Identified:
    """Fit the free parameters to the drives (module doc).

    Parameters
    ----------
    motions : sequence of Motion
        The drives' band-limited motion (:func:`modelgen.identification.motion.drive_motion`),
        all with or all without the known road.
    model : VehicleModel
    start : ParameterSet
        Start values; the parameters not freed keep them.
    free : names, optional
        Default :func:`default_free`; those found not identifiable are dropped and reported.
    bootstrap : int
        Bootstrap replicates for the intervals (0: no intervals).
    verbose : bool
        IPOPT's per-iteration output (objective, step) on stdout.
    progress : callable, optional
        Called with a line of text per stage.
    rows : sequence of int, optional
        The equations' rows to fit (default: every row with a known road, the road-free
        rows without).
    circular : dict of row to coordinates, optional
        Rows the drives' coordinates were reconstructed through (:func:`circular_rows`): the
        free parameters in them are reported in :attr:`Identified.undetermined`.

    Raises
    ------
    SpecError
        For an unknown or non-physical free parameter.
    DataError
        When the fit does not converge or a parameter runs to its bound.
    """
    say = progress or (lambda _text: None)
    known = motions[0].u is not None
    chosen = free is not None
    free = list(default_free(model, known) if free is None else free)
    unknown = [n for n in free if n not in model.parameter_names]
    if unknown:
        raise SpecError(f"--free: unknown parameter(s) {unknown}; {model.name} has "
                        f"{', '.join(model.parameter_names)}")
    if not free:
        raise SpecError("no parameter to identify")
    n_q = len(model.coordinates)
    probe = build_problem(model, start, free, known, rows=rows)
    if not np.any(np.array(probe.matrix(np.zeros(len(free))))):
        raise SpecError("every parameter of the used equations is free: they are homogeneous "
                        "(all masses, springs and dampers scaled alike fit as well), so one "
                        "must stay given as the scale; leave the body mass out of --free")
    blocks = _blocks(motions, probe.n_columns)
    if len(blocks) < 5:
        raise DataError(f"{len(blocks)} blocks of {BLOCK_S:g} s: too little data (give at "
                        f"least {5 * BLOCK_S:g} s of driving)")
    Z = sum(blocks)
    weights = row_weights(probe, Z, n_q)
    H = np.array(build_problem(model, start, free, known, weights, rows=rows)
                 .hessian(np.ones(len(free)), Z))
    dropped = _unidentifiable(H, free, probe)
    free = [n for n in free if n not in dropped]
    if not free:  # before any progress line: an error is the only line the user sees
        raise DataError("none of the free parameters is identifiable from these drives: "
                        + "; ".join(f"{n}: {w}" for n, w in dropped.items()))
    for name, why in dropped.items():
        say(f"not identifiable: {name} ({why}); kept at {start.values[name]:g}")
    while True:
        problem = build_problem(model, start, free, known, weights, verbose, rows)
        rho, stats = solve(problem, Z)
        near = _at_bound(rho, free)
        if chosen or not near or not stats["success"] or len(near) == len(free):
            break
        # a default candidate the data do not pin down: report it rather than fail
        for name in near:
            dropped[name] = "ran to the fit's bound: the drives do not determine it"
            say(f"not identifiable: {name} (ran to the fit's bound); kept at "
                f"{start.values[name]:g}")
        free = [n for n in free if n not in near]
    _check(rho, stats, free)
    say(f"fit: {stats['iter_count']} IPOPT iterations, objective {stats['objective']:.4g}")
    ci = _bootstrap(problem, blocks, rho, free, start, bootstrap, seed, say)
    # What the equations cannot explain bounds what a systematic error can move: a residual
    # wholly along parameter j's sensitivity shifts rho_j by sqrt(2 J_min / H_jj).
    H_opt = np.array(problem.hessian(rho, Z))
    for j, name in enumerate(free):
        shift = start.values[name] * np.sqrt(2.0 * max(stats["objective"], 0.0) / H_opt[j, j])
        lo, hi = ci.get(name, (start.values[name] * rho[j],) * 2)
        ci[name] = (lo - shift, hi + shift)
    validation, start_validation = _validation(problem, blocks, n_q)
    values = {n: start.values[n] * rho[j] for j, n in enumerate(free)}
    method = (f"equation error, {'all rows, known road' if known else 'road-free rows'}, "
              f"IPOPT; 95 % moving-block bootstrap ({bootstrap} x {BLOCK_S:g} s blocks)")
    sources_text = ", ".join(m.source for m in motions)
    params = ParameterSet(model.name, "identified", {**start.values, **values},
                          {**start.sources, **{n: f"identified from {sources_text} ({method})"
                                               for n in values}}, "<identified>")
    return Identified(params, tuple(free), ci, validation, dropped, method,
                      [m.source for m in motions], stats, start_validation,
                      _undetermined(problem, circular or {}))


def _at_bound(rho: Array, free: Sequence[str]) -> list[str]:
    lo, hi = np.log10(RHO_BOUNDS[0]), np.log10(RHO_BOUNDS[1])
    return [n for n, r in zip(free, rho, strict=True)
            if min(np.log10(r) - lo, hi - np.log10(r)) < AT_BOUND * (hi - lo)]


def _check(rho: Array, stats: dict, free: Sequence[str]) -> None:
    if not stats["success"]:
        raise DataError(f"the fit did not converge: IPOPT says {stats['return_status']} after "
                        f"{stats['iter_count']} iterations")
    near = _at_bound(rho, free)
    if near:
        raise DataError(f"parameter(s) {near} ran to the fit's bound (x1e-3 or x1e3 of the "
                        "start): the drives do not determine them; fix them (leave them out of "
                        "--free) or give a drive that excites them")


def _bootstrap(problem: FitProblem, blocks: list[Array], rho: Array, free: Sequence[str],
               start: ParameterSet, replicates: int, seed: int,
               say: Callable[[str], None]) -> dict[str, tuple[float, float]]:
    if replicates <= 0:
        return {}
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(replicates):
        Z = sum(blocks[i] for i in rng.integers(0, len(blocks), len(blocks)))
        r, stats = solve(problem, Z, rho)
        if stats["success"]:
            draws.append(r)
    if len(draws) < 0.9 * replicates:
        say(f"bootstrap: only {len(draws)} of {replicates} refits converged")
    draws_a = np.array(draws)
    lo, hi = np.percentile(draws_a, [2.5, 97.5], axis=0)
    return {n: (float(start.values[n] * lo[j]), float(start.values[n] * hi[j]))
            for j, n in enumerate(free)}


def _validation(problem: FitProblem, blocks: list[Array], n_q: int) -> tuple[float, float]:
    """(the fit's, the start values') share of the inertial force explained on the held-back
    last fifth of the blocks, the fit made on the rest."""
    cut = max(1, int(round(0.8 * len(blocks))))
    fit_Z, held = sum(blocks[:cut]), sum(blocks[cut:]) if cut < len(blocks) else blocks[-1]
    rho, _ = solve(problem, fit_Z)

    def score(r: Array) -> float:
        A = np.array(problem.matrix(r))
        residual = np.einsum("ij,jk,ik->i", A, held, A)
        inertial = np.einsum("ij,jk,ik->i", A[:, :n_q], held[:n_q, :n_q], A[:, :n_q])
        return float(1.0 - residual.sum() / inertial.sum())

    return score(rho), score(np.ones(len(problem.free)))


def identify_drives(measurements: Sequence[Any], model: VehicleModel, start: ParameterSet,
                    free: Sequence[str] | None = None, roads: Sequence[Array] | None = None,
                    band: tuple[float, float] | None = None,
                    wheel_band: tuple[float, float] | None = None, **options: Any
                    ) -> Identified:
    """:func:`identify` on measurements, in stages, with the intervals widened by the band
    sensitivity.

    With a known road the fit runs in two stages: first the road-free rows (what they
    identify, they identify best: the wheel rows' tyre forces are differences of large
    signals), then the wheel rows with the road for what only they hold (unsprung masses,
    tyres), the first stage's values fixed, over ``wheel_band`` (default: from
    :data:`WHEEL_LOW_HZ` to the wheels' noise-limited edge). The tyre force k_t (u - z_w)
    multiplies every error of the reconstructed wheel height by the tyre's stiffness, and the
    integrated accelerometer noise in it grows as 1/f^2; the wheel hop that sets the wheel's
    parameters lives near 10-15 Hz. Measured on the known-road benchmark: a 0.5 Hz edge
    leaves the unsprung masses and tyre stiffness up to 3.2 % off, a 2 Hz edge 0.43 %.

    The bootstrap sees the random error only. What the linear equations leave out (the
    nonlinear kinematics, errors in the regressors from sensor noise) depends on the band, so
    each stage is repeated with the band's upper edge halved and each interval is widened on
    both sides by the change of that parameter's value.

    Parameters
    ----------
    measurements : sequence of Measurement, of one vehicle
    roads : sequence of (N_i, n_u) arrays (m), optional
        The known road under each tyre of every drive.
    band : (low, high) Hz, optional
        Default: from 0.5 Hz to the highest edge at which the sensor noise differentiated
        into the body's q'' stays negligible (:func:`~modelgen.identification.motion.
        noise_limited_band`): 20 Hz for integrated accelerometers, 5 Hz for the `paper`
        suite's displacement sensors on lcpc-plates.
    options : passed to :func:`identify`
    """
    if roads is not None and len(roads) != len(measurements):
        raise SpecError(f"{len(roads)} known roads for {len(measurements)} drives")
    if band is None:
        band = noise_limited_band(measurements, start, road_free_rows(model))
    motions = {b: [drive_motion(m, start, b) for m in measurements]
               for b in (band, (band[0], band[1] / 2.0))}
    circular = circular_rows(measurements, model, start)
    first = identify(motions[band], model, start, free, circular=circular, **options)
    _widen(first, model, start, motions[(band[0], band[1] / 2.0)], None)
    first = replace(first, method=f"{first.method}; band {band[0]:g}-{band[1]:g} Hz")
    if roads is None:
        return first
    wanted = default_free(model, True) if free is None else list(free)
    rest = [n for n in wanted if n not in first.free]
    if not rest:
        return first
    wheel_rows = tuple(model.wheel_rows)
    wb = noise_limited_band(measurements, start, wheel_rows, WHEEL_LOW_HZ) \
        if wheel_band is None else wheel_band
    bands = (wb, (wb[0], wb[1] / 2.0))
    with_road = {b: [drive_motion(m, first.params, b, r)
                     for m, r in zip(measurements, roads, strict=True)] for b in bands}
    second = identify(with_road[wb], model, first.params, rest, rows=wheel_rows,
                      circular=circular, **options)
    _widen(second, model, first.params, with_road[bands[1]], wheel_rows)
    return Identified(second.params, first.free + second.free, {**first.ci95, **second.ci95},
                      min(first.validation, second.validation),
                      {n: w for n, w in second.not_identifiable.items()},
                      f"{first.method}; then the wheel rows with the known road, "
                      f"{wb[0]:g}-{wb[1]:g} Hz",
                      second.sources, {"road-free rows": first.solver,
                                       "wheel rows": second.solver},
                      min(first.start_validation, second.start_validation),
                      {**first.undetermined, **second.undetermined})


def _widen(result: Identified, model: VehicleModel, start: ParameterSet,
           check: Sequence[Motion], rows: Sequence[int] | None) -> None:
    """Widen ``result``'s intervals by its parameters' change on the ``check`` motions."""
    known = check[0].u is not None
    probe = build_problem(model, start, result.free, known, rows=rows)
    Z = sum(_blocks(check, probe.n_columns))
    problem = build_problem(model, start, result.free, known,
                            row_weights(probe, Z, len(model.coordinates)), rows=rows)
    rho, stats = solve(problem, Z)
    if not stats["success"]:
        return
    for j, name in enumerate(result.free):
        shift = abs(start.values[name] * rho[j] - result.params.values[name])
        lo, hi = result.ci95.get(name, (result.params.values[name],) * 2)
        result.ci95[name] = (lo - shift, hi + shift)
