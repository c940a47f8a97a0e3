"""The suspension, the body mass and the tyres from one drive on an unknown road: both axles
roll the same road.

The road-free fit (:mod:`modelgen.identification.identify`) sees the body's rows only: it
identifies springs and dampers relative to the body mass, which must be given (the scale), and
never the tyres, which only the wheel rows hold, where the unknown road enters. A vehicle with
two wheels on one track has one more equation: the road the rear wheel rolls over is the road
the front wheel rolled over a wheelbase earlier. Each wheel row i gives its road from the
motion, k_t,i u_i + c_t,i u_i' = zeta_i = (M q'' + B q' + K q)_i, so

    zeta_j(t') / k_t,j - zeta_i(t) / k_t,i = 0,   s(t') = s(t) + (offset_j - offset_i),

(i the wheel ahead, j the one behind on the same track, s the travelled distance; the tyre
dampers' terms cancel when both tyres have the same c_t / k_t and are left as a small residual
otherwise). These rows are not homogeneous in the body mass: with the body's rows they fix
the body mass, the body inertias, every spring and damper and the tyre stiffnesses,
relative to the unsprung masses, which stay at the start values (the scale: a wheel's mass
does not change with the load, the body's does). Anti-roll bars declared without a group
(the full car's ``k_arf``, ``k_arr``, in N/m) are not freed by default: pass ``free``.

The fit: least squares over log factors of the free parameters (SciPy's trust-region
reflective), each row's residual relative to its own size at the current values (the body
rows to their inertial force, the track rows to the road's RMS), on moment matrices of the
band-limited motion (:mod:`modelgen.identification.motion`) so that an evaluation costs a few
small matrix products whatever the drive's length. Band :data:`TRACK_BAND_HZ`: the wheel hop
(10-15 Hz) is what separates the tyre from the suspension.

Measured on lcpc-plates (`paper` suite, seed 1, 700 m; docs/robustness.md): every factor of
the truth's perturbation (body mass +-20 %, springs -20 %, dampers -30 %, tyres +10 %)
recovered within 3.5 %, with a common +3 % scale bias (the unsprung masses' share of the
wheel rows is small), and smo1-implicit on the combined mismatch 0.067 mm against 0.306 told
the sheet and 0.070 on the nominal vehicle.

Runtime-safe: NumPy and SciPy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError, SpecError
from modelgen.identification.fit import road_free_rows
from modelgen.identification.motion import EDGE_S, drive_motion
from modelgen.model.parameters import ParameterSet
from modelgen.model.perturbation import parameter_group
from modelgen.model.vehicle import VehicleModel
from modelgen.runtime.core import compiled_geometry, compiled_linear_model

Array = NDArray[np.float64]
TRACK_BAND_HZ = (0.5, 20.0)
#: What the fit frees by default (the unsprung masses are the scale; the tyre dampers are
#: barely seen and cancel between the axles).
FREE_GROUPS = ("body_mass", "body_inertia", "suspension_stiffness", "suspension_damping",
               "tyre_stiffness")
#: Anti-roll bars are declared without a group: freed by unit.
FREE_UNITS = ("N*m/rad",)
#: Wheels of one track closer than this (m) along the vehicle are one axle.
MIN_GAP_M = 0.1
#: Track rows are formed only while the vehicle moves (m/s): at a stand-still the distance
#: does not name a time.
MIN_SPEED_MPS = 1.0
#: A parameter whose residual sensitivity is below this share of the largest one is kept at
#: its start value (reported as not identifiable).
SENSITIVITY_RATIO = 1e-6


@dataclass(frozen=True)
class TrackPair:
    """Two tyres on one track: ``behind`` rolls the road ``ahead`` rolled ``gap_m`` earlier."""

    ahead: int
    behind: int
    gap_m: float


def track_pairs(model: VehicleModel, params: ParameterSet) -> list[TrackPair]:
    """The same-track tyre pairs of a vehicle (input indices), nearest axles paired."""
    geometry = compiled_geometry(model, params)
    pairs = []
    for i, (ti, oi) in enumerate(zip(geometry.tracks, geometry.offsets, strict=True)):
        behind = [(float(oj) - float(oi), j)
                  for j, (tj, oj) in enumerate(zip(geometry.tracks, geometry.offsets,
                                                   strict=True))
                  if tj == ti and float(oj) - float(oi) >= MIN_GAP_M]
        if behind:
            gap, j = min(behind)
            pairs.append(TrackPair(i, j, gap))
    return pairs


def default_free(model: VehicleModel) -> list[str]:
    """The parameters the track fit frees by default (declared order)."""
    return [p.name for p in model.parameters
            if parameter_group(p) in FREE_GROUPS or p.unit in FREE_UNITS]


def _chol(Z: Array) -> Array:
    """L with L L^T = Z (Z a moment matrix, positive semidefinite: a relative jitter)."""
    jitter = 1e-12 * float(np.trace(Z)) / Z.shape[0]
    return np.linalg.cholesky(Z + jitter * np.eye(Z.shape[0]))


def _moments(motion: Any, distance: Array, speed: Array, pairs: Sequence[TrackPair]
             ) -> tuple[Array, list[Array], list[int]]:
    """The body rows' moment matrix of z = [q''; q'; q] (3 n_q square), each pair's of
    [z(t); z(t')] (6 n_q square), and each pair's number of samples."""
    z = np.hstack([motion.qdd, motion.qd, motion.q])
    n = z.shape[0]
    index = np.arange(n, dtype=np.float64)
    moving = speed > MIN_SPEED_MPS
    # the distance as a function of the sample, strictly increasing where the vehicle moves
    s = np.maximum.accumulate(distance)
    Zs, counts = [], []
    for pair in pairs:
        target = s + pair.gap_m
        inside = moving & (target <= s[-1])
        at = np.interp(target[inside], s, index)
        k = np.clip(np.floor(at).astype(int), 0, n - 2)
        w = (at - k)[:, None]
        later = (1.0 - w) * z[k] + w * z[k + 1]
        keep = moving[k] & moving[k + 1]
        stacked = np.hstack([z[inside][keep], later[keep]])
        Zs.append(stacked.T @ stacked)
        counts.append(int(keep.sum()))
    return z.T @ z, Zs, counts


def track_identified(measurement: Any, model: VehicleModel, start: ParameterSet,
                     free: Sequence[str] | None = None,
                     band: tuple[float, float] = TRACK_BAND_HZ
                     ) -> tuple[ParameterSet, dict[str, Any]]:
    """The start set with the values the track and body rows of one drive identify.

    Parameters
    ----------
    measurement : Measurement
        One drive of the vehicle on an unknown road, at least 25 s long.
    model : VehicleModel
        A vehicle with two tyres on one track (:func:`track_pairs`).
    start : ParameterSet
        The start values; the unsprung masses, tyre dampers and geometry stay at them.
    free : sequence of str, optional
        Default :func:`default_free`.
    band : (low, high) Hz

    Returns
    -------
    params : ParameterSet
    record : dict
        ``method``, ``validation`` (share of the road the two axles agree on: 1 - RMS of the
        track rows' residual / RMS of the road), ``values`` (name -> SI value of every
        identified parameter), ``not_identifiable`` and ``pairs`` (input names).

    Raises
    ------
    SpecError
        A vehicle without two tyres on one track, or an unknown parameter name.
    DataError
        A drive shorter than the fit needs, or one that never moves a wheelbase.
    """
    from scipy.optimize import least_squares

    pairs = track_pairs(model, start)
    if not pairs:
        raise SpecError(f"{model.name}: the track fit needs two tyres on one track (a front "
                        "and a rear axle); this vehicle has none")
    names = default_free(model) if free is None else list(free)
    unknown = [n for n in names if n not in start.values]
    if unknown:
        raise SpecError(f"unknown parameter(s) {', '.join(unknown)}; valid: "
                        f"{', '.join(start.values)}")
    dt = float(measurement.dt)
    if len(measurement) * dt < 25.0:
        raise DataError(f"the track fit needs at least 25 s of drive, got "
                        f"{len(measurement) * dt:.1f} s")
    role = model.speed_parameter  # the linearization at the drive's own speed
    given = start
    if role is not None and start.sources.get(role) != "override":
        start = start.replace(**{role: float(np.mean(measurement.speed))})
    motion = drive_motion(measurement, start, band)
    edge = int(round(EDGE_S / dt))
    distance = np.asarray(measurement.distance, np.float64)[edge:-edge]
    speed = np.asarray(measurement.speed, np.float64)[edge:-edge]
    Zb, Zp, counts = _moments(motion, distance, speed, pairs)
    if min(counts) < int(5.0 / dt):
        raise DataError("the drive moves less than a wheelbase plus 5 s: the track fit has no "
                        "road both axles rolled over")
    n_q, nb = len(model.coordinates), motion.q.shape[0]
    Lb, Lp = _chol(Zb / nb), [_chol(Z / c) for Z, c in zip(Zp, counts, strict=True)]
    wheel_row = list(model.wheel_rows)
    # the body rows the wheels move: a road-free row with no spring or damper to a wheel
    # (the linear yaw of a car driving straight) sees nothing of the road, only noise
    lin0 = compiled_linear_model(model, start)[0]
    body = [r for r in road_free_rows(model)
            if np.any(lin0.K[r, wheel_row] != 0.0) or np.any(lin0.B[r, wheel_row] != 0.0)]
    base = np.array([start.values[n] for n in names])

    def at(x: Array) -> ParameterSet:
        return start.replace(**dict(zip(names, (base * np.exp(x)).tolist(), strict=True)))

    def pieces(x: Array) -> tuple[list[Array], list[Array]]:
        lin = compiled_linear_model(model, at(x))[0]
        A = np.hstack([lin.M, lin.B, lin.K])
        inertial = np.hstack([lin.M, np.zeros((n_q, 2 * n_q))])
        out_b = []
        for r in body:
            size = np.sqrt(inertial[r] @ Zb @ inertial[r] / nb)
            out_b.append(Lb.T @ (A[r] / size))
        out_p = []
        for pair, L in zip(pairs, Lp, strict=True):
            ri, rj = wheel_row[pair.ahead], wheel_row[pair.behind]
            ai = A[ri] / lin.C[ri, pair.ahead]
            aj = A[rj] / lin.C[rj, pair.behind]
            road = np.sqrt(ai @ L[:3 * n_q] @ L[:3 * n_q].T @ ai)
            out_p.append(L.T @ (np.concatenate([-ai, aj]) / road))
        return out_b, out_p

    def residual(x: Array) -> Array:
        out_b, out_p = pieces(x)
        return np.concatenate(out_b + out_p)

    x0 = np.zeros(len(names))
    J0 = np.empty((residual(x0).size, len(names)))
    for j in range(len(names)):
        step = np.zeros(len(names))
        step[j] = 1e-4
        J0[:, j] = (residual(step) - residual(-step)) / 2e-4
    sens = np.linalg.norm(J0, axis=0)
    seen = sens > SENSITIVITY_RATIO * sens.max()
    not_identifiable = {n: "no sensitivity in the body and track rows"
                        for n, ok in zip(names, seen, strict=True) if not ok}
    idx = np.flatnonzero(seen)

    def reduced(y: Array) -> Array:
        x = np.zeros(len(names))
        x[idx] = y
        return residual(x)

    fit = least_squares(reduced, np.zeros(idx.size), method="trf", x_scale=1.0)
    if not fit.success:
        raise DataError(f"the track fit did not converge: {fit.message}")
    x = np.zeros(len(names))
    x[idx] = fit.x
    params = at(x)
    if role is not None:
        params = params.replace(**{role: given.values[role]})
    _, out_p = pieces(x)
    validation = float(1.0 - np.sqrt(np.mean([v @ v for v in out_p])))
    inputs = model.inputs
    record = {"method": f"track consistency and body rows, band {band[0]:g}-{band[1]:g} Hz",
              "validation": validation, "start": given.name,
              "values": {n: params.values[n] for n, ok in zip(names, seen, strict=True) if ok},
              "not_identifiable": sorted(not_identifiable),
              "pairs": [[inputs[p.ahead], inputs[p.behind]] for p in pairs]}
    return params, record
