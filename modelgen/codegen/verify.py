"""Verify a compiled core against the NumPy oracle on a short drive of its own vehicle.

The drive: the core's own truth simulator (nonlinear equations, RK4) over a deterministic road
(four sines of 0.3-8 Hz per tyre, phase-shifted from tyre to tyre, plus a 10 mm cosine bump),
every coordinate measured with 0.05 mm (0.05 mrad) of seeded noise: the ``paper`` suite. The
gains: the theory's rules (:func:`modelgen.observers.gains.auto_gains`) on the bounds the
drive itself shows. Every observer runs in the compiled core and in the oracle from the same
state; per output and state channel the deviation is ``max|core - oracle| / max|oracle|``, held
to the tolerances below (the ones the test suite holds the built-in cores to, with the
reasons in tests/test_core_vs_oracle.py), or to ten times what the oracle itself changes when
y is nudged in its last bits (at most 1e-9), whichever is larger: the observers' maps amplify
round-off, the more so the larger the vehicle, and no implementation can agree closer than
that. The float variant is held against the double one
step by step: from each state of the double run, one float step, whose estimates (zeta, u,
q_hat, qd_hat) must agree with the double step's to :data:`FLOAT_RTOL` (float's epsilon is
1.2e-7; the implicit projections' predicted errors cancel to about 1e-2 of their terms:
measured at most 1.7e-5 on the built-in vehicles). Whole float trajectories are not compared:
the implicit HOSM maps amplify last-bit differences (tests/test_core_vs_oracle.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError
from modelgen.model.flat import model_output_length, split_model_output, truth_output_sizes
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel
from modelgen.observers.gains import auto_gains
from modelgen.observers.layout import observer_layout
from modelgen.observers.methods import METHODS, SCHEMES
from modelgen.observers.oracle import run_oracle
from modelgen.observers.policy import initial_state

Array = NDArray[np.float64]
DT, SPEED, SAMPLES, NOISE = 1e-3, 20.0, 2000, 5e-5
#: Tolerance of the compiled double variant against the oracle (default 1e-12).
TRAJECTORY_RTOL = {("smo1", "explicit"): 1e-11, ("sta", "explicit"): 1e-11,
                   ("hosm-model", "explicit"): 1e-9, ("hosm-model", "implicit"): 1e-9}
#: The tolerance is at least SPREAD_FACTOR times the oracle's own change when every y is
#: nudged by ULP_NUDGE (relative, a few units in the last place).
ULP_NUDGE, SPREAD_FACTOR = 4.4e-16, 10.0
#: ... but never looser than the loosest built-in tolerance: where the oracle's own spread is
#: larger (a sign that flips on a last-bit change), agreement to 1e-9 is still required.
SPREAD_CAP = 1e-9
#: Float against double, one step from the double run's states, on the estimates.
FLOAT_RTOL = 1e-4
ESTIMATES = ("zeta", "u", "q_hat", "qd_hat")


@dataclass(frozen=True)
class Check:
    """One comparison of the verification."""

    name: str
    deviation: float
    tolerance: float

    @property
    def ok(self) -> bool:
        """Whether the deviation is within the tolerance."""
        return bool(self.deviation <= self.tolerance)


def channel_errors(a: Array, b: Array) -> Array:
    """Per column: max|a - b| / max|b| (inf where b is all zero and a is not)."""
    scale = np.abs(b).max(axis=0)
    diff = np.abs(a - b).max(axis=0)
    safe = np.where(scale > 0, scale, 1.0)
    return np.where(scale > 0, diff / safe, np.where(diff > 0, np.inf, 0.0))


def _road(geometry: Any, n: int) -> tuple[Array, Array]:
    """Road heights and rates (n, n_u) under each tyre (module doc)."""
    t = np.arange(n) * DT
    freqs = np.array([0.3, 1.3, 3.1, 8.0])
    amps = np.array([4e-3, 2e-3, 8e-4, 2e-4])
    u = np.zeros((n, len(geometry.inputs)))
    ud = np.zeros_like(u)
    for j, offset in enumerate(geometry.offsets):
        tau = t - offset / SPEED
        phase = 0.7 * j
        u[:, j] = (amps * np.sin(2 * np.pi * freqs * tau[:, None] + phase)).sum(1)
        ud[:, j] = (amps * 2 * np.pi * freqs * np.cos(2 * np.pi * freqs * tau[:, None]
                                                       + phase)).sum(1)
        bump = (tau > 0.8) & (tau < 0.9)
        u[bump, j] += 5e-3 * (1 - np.cos(2 * np.pi * (tau[bump] - 0.8) / 0.1))
        ud[bump, j] += 5e-3 * 2 * np.pi / 0.1 * np.sin(2 * np.pi * (tau[bump] - 0.8) / 0.1)
    return u, ud


def _oracle_channels(model: VehicleModel, method: str, scheme: str, layout: Any, Y: Array,
                     p: Array, x0: Array) -> Array:
    """The oracle's outputs then states (N, n_out + n_x), in the core's column order."""
    ref = run_oracle(model, method, scheme, Y, p, DT, x0, residual_bound=np.inf)
    return np.hstack([np.hstack([ref[g] for g, _ in layout.outputs]), ref["states"]])


def verify_core(core: ModuleType, model: VehicleModel, params: ParameterSet) -> list[Check]:
    """Every check of the module doc; raises nothing (see :func:`require`)."""
    p_vehicle = model.parameter_vector(params)
    flat = np.empty(model_output_length(model))
    core.model(model.name, p_vehicle, flat)
    lin, _, geometry = split_model_output(model, flat)
    u, ud = _road(geometry, SAMPLES)
    nq = len(model.coordinates)
    X = np.empty((SAMPLES, 2 * nq))
    OUT = np.empty((SAMPLES, sum(truth_output_sizes(nq, len(model.inputs)).values())))
    core.truth(f"{model.name}/nonlinear", np.zeros(2 * nq), u, ud, p_vehicle, DT, X, OUT)
    q, qd, qdd = X[:, :nq], X[:, nq:], OUT[:, :nq]
    Y = np.ascontiguousarray(q + NOISE * np.random.default_rng(0).standard_normal(q.shape))
    Minv = np.linalg.inv(lin.M)
    g_zeta = (u @ lin.C.T + ud @ lin.D.T) @ Minv.T
    bounds = {"qd": np.abs(qd).max(0), "g_zeta": np.abs(g_zeta).max(0),
              "qddd": np.abs(np.diff(qdd, axis=0)).max(0) / DT,
              "g_zeta_rate": np.abs(np.diff(g_zeta, axis=0)).max(0) / DT,
              "noise": np.full(nq, NOISE)}
    checks = []
    rng = np.random.default_rng(1)
    for method in METHODS:
        layout = observer_layout(model, method)
        gains = auto_gains(method, model.coordinates, bounds, DT)
        p = np.concatenate([p_vehicle, [gains[n] for n in
                                        layout.parameters[layout.n_vehicle_parameters:]]])
        x0 = initial_state(layout, Y[0])
        n_out = sum(len(names) for _, names in layout.outputs)
        groups = [g for g, names in layout.outputs for _ in names]
        estimates = [i for i, g in enumerate(groups) if g in ESTIMATES]
        for scheme in SCHEMES:
            key = (method, scheme)
            X64, O64 = np.empty((SAMPLES, layout.nx)), np.empty((SAMPLES, n_out))
            core.run(f"{model.name}/{method}/{scheme}/f64", x0, Y, p, DT, X64, O64)
            oracle = _oracle_channels(model, method, scheme, layout, Y, p, x0)
            err = float(channel_errors(np.hstack([O64, X64]), oracle).max())
            # the map's own sensitivity: the oracle against itself on y changed in its last
            # bits; a larger vehicle's observer amplifies round-off more than the built-ins'
            nudged = Y * (1 + ULP_NUDGE * rng.choice([-1.0, 1.0], Y.shape))
            nudged[0] = Y[0]  # the first residual stays exactly 0 (its sign is a tie)
            spread = float(channel_errors(
                _oracle_channels(model, method, scheme, layout, nudged, p, x0), oracle).max())
            checks.append(Check(f"{method}-{scheme} f64 vs oracle", err,
                                max(TRAJECTORY_RTOL.get(key, 1e-12),
                                    min(SPREAD_FACTOR * spread, SPREAD_CAP))))
            O32 = _float_steps(core, f"{model.name}/{method}/{scheme}/f32", x0, X64, Y, p,
                               n_out)
            err = float(channel_errors(O32[:, estimates], O64[:, estimates]).max())
            checks.append(Check(f"{method}-{scheme} f32 vs f64 (one step)", err, FLOAT_RTOL))
    return checks


def _float_steps(core: ModuleType, name: str, x0: Array, X64: Array, Y: Array, p: Array,
                 n_out: int) -> Array:
    """Outputs of one float step from each state of the double run (N, n_out)."""
    X1, O1 = np.empty((1, X64.shape[1])), np.empty((1, n_out))
    out = np.empty((Y.shape[0], n_out))
    before = np.vstack([x0[None, :], X64[:-1]])
    for k in range(Y.shape[0]):
        core.run(name, before[k], Y[k:k + 1], p, DT, X1, O1)
        out[k] = O1[0]
    return out


def require(checks: list[Check], where: str) -> None:
    """SpecError naming every check outside its tolerance."""
    bad = [c for c in checks if not c.ok]
    if bad:
        shown = "; ".join(f"{c.name}: {c.deviation:.3g} > {c.tolerance:g}" for c in bad)
        raise SpecError(f"{where}: the compiled core disagrees with the NumPy oracle: {shown}")
