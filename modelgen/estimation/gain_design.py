"""Observer gains from physics: the bounds each method's theory requires, in SI units.

``auto``. Drive the vehicle's linear model (exact zero-order-hold discretization) over a
representative ISO 8608 road of the given class (400 m, seed 0, class-mean level) at the given
speed; take, per coordinate, the observed maximum of what the theory bounds; add what the
discrete observer sees on top of the physics (below); multiply by ``margin`` (default 1.5):

  smo1        L1 > |q' - q'_hat|:        max |q'|             + k sigma sqrt(2) / dt
              L2 > |G zeta| + mismatch:  max |G zeta| (floor) + k sigma sqrt(2) / (dt tau_eq)
  sta         f+ > |G zeta| + mismatch:  max |G zeta| (floor) + k sigma sqrt(6) / dt^2,
              alpha = 1.1 f+, lambda = 1.5 sqrt(f+)                        (Levant's rule)
  hosm        L = max |q'''|                               (f+ of the 2008 paper)
  hosm-model  L = max |d/dt G zeta|

G zeta = M^-1 (C u + D u') is the unknown-input acceleration, the tyre damper's u' term
included (it grows with frequency: c_t w / k_t = 0.18 at 57 Hz, the shortest ISO wave at
72 km/h).

Model mismatch and floors: coordinates without a road input (the body) still see the
linearization's mismatch and the coupling through estimated rates; their bound is floored at
``MISMATCH_FRACTION`` (5 %) of the largest wheel bound, and every bound at 1e-3 SI units.

Sensor noise (first-order methods only): the sliding variable is formed on the sampled,
noisy y = q + n. To keep sliding on it the switching gains must also cover the noise's apparent
rate and acceleration from one sample to the next (k = ``NOISE_K`` = 3 standard deviations of
the differences of white noise of std sigma): the rate k sigma sqrt(2) / dt for smo1's first
stage; for the super-twisting injection, which acts on y directly, the acceleration
k sigma sqrt(6) / dt^2; for smo1's second stage, which sees the first stage's output through
the equivalent-value filter, the rate jumps divided by tau_eq. Without the term the
super-twisting injection saturates on noise and its average compresses the road (-0.12 dB in
the GO band on a class A road at 72 km/h). smo1's choice keeps L2 dt < L1, which the
step-by-step scheme needs: the first stage must keep sliding while the second corrects (with
the acceleration term on L2 instead, the explicit scheme diverges). The differentiators (hosm,
hosm-model) get no noise term: their error scales as L^(2/3) sigma^(1/3) and their theory
needs only the bound of the signal's derivative. sigma is the design noise ``noise_sigma``
(default the paper suite's 0.05 mm / 0.05 mrad, :mod:`modelgen.world.sensors`);
:meth:`modelgen.estimation.observer.Observer.run` replaces it in the gains by the noise it
estimates from the drive (:mod:`modelgen.estimation.noise`), tau_eq keeping the design noise.

Equivalent-value filter (smo1, sta): tau_eq minimizes the predicted mean-square road error
of the equivalent-value low-pass H(f) = 1 / (1 + j 2 pi f tau)^2 over all frequencies up to
Nyquist,

    E(tau) = int G_u(f) |1 - H|^2 + N_u(f) |H|^2 df,
    G_u(f) = G_d(n0) n0^2 v / f^2        (the ISO 8608 class at speed v, 0.011 v <= f <= 2.83 v),
    N_u(f) = 2 sigma^2 dt (w^2 m_w / k_t)^2 / (1 + (w c_t / k_t)^2)     (w = 2 pi f),

the lag error on the road's spectrum plus the sensor noise differentiated twice and seen
through the wheel's inertia and the tyre (m_w, k_t, c_t the mean over the wheels). The error
spectrum of the noise rises as f^4 while the road's falls as f^-2: on a class A road at
72 km/h with 0.05 mm noise they cross near 47 Hz and the optimum is tau = 4.6 ms; class C
(quarter car, 72 km/h) gives 2.6 ms, the tractor on class C at 60 km/h 3.6 ms. It is a model,
not a fit: its predicted raw (unfiltered) RMS road errors, 0.63 mm on lcpc-plates and 1.76 mm
on quarter-car, compare with 0.72 mm and 1.73 mm measured for smo1-implicit (seed 1). Both
methods use this second-order criterion: the noise is differentiated twice, and with a
first-order roll-off its residual spectrum still grows as f^2, so an optimum would be set by the
sampling rate and not by the road. Floored at 2 dt (the filter must be resolved by the
sampling).

Differentiator coefficients (hosm, hosm-model): lambda = (2, 1.5, 1.1) for
(|.|^(2/3), |.|^(1/2), sign) of the recursive form, Levant's recommended list for the
second-order differentiator (lambda_i = 1.1, 1.5, 2, 3, 5, 8 from the last term up; Levant,
Int. J. Control 76(9/10), 2003). The non-recursive form used by the implicit scheme converts
them (k1 = lambda1 sqrt(lambda0)).

``paper``: the seed papers' literal f+ = 2 (IJVD 2008) with their coefficient values
lambda0 = 1.33, lambda1 = 1.5, lambda2 = 2.2 for the differentiator, and Levant's rule on
f+ = 2 for the other methods, so that the benchmark shows what those numbers give in SI units.

Runtime-safe: NumPy and SciPy only (no SymPy, CasADi or the truth simulator).
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import Geometry, LinearModel, VehicleModel
from modelgen.runtime.core import compiled_model
from modelgen.world.roads import DEFAULT_BAND, N0, iso8608_gd0, iso8608_road
from modelgen.world.sensors import DEFAULT_SIGMA
from modelgen.world.wheels import vehicle_wheels, wheel_inputs

Array = NDArray[np.float64]
TAU_RANGE = (2.0, 100.0)  # tau_eq search range in samples


def linear_response(lin: LinearModel, u: Array, ud: Array, dt: float) -> tuple[Array, Array, Array]:
    """q, q', q'' (N, n_q) of the linear model from rest under road inputs held over each dt.

    Exact zero-order-hold discretization of x' = A x + E [u; u'] (``scipy.linalg.expm`` of the
    augmented matrix).
    """
    from scipy.linalg import expm

    A, E = lin.state_space()
    n, m = A.shape[0], E.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A * dt, E * dt
    phi = expm(aug)
    Ad, Ed = phi[:n, :n], phi[:n, n:]
    drive = np.hstack([u, ud]) @ Ed.T
    x = np.zeros(n)
    states = np.empty((u.shape[0], n))
    for k in range(u.shape[0]):
        states[k] = x
        x = Ad @ x + drive[k]
    acc = states @ A[n // 2:].T + np.hstack([u, ud]) @ E[n // 2:].T
    return states[:, : n // 2], states[:, n // 2:], acc


def _sigmas(coordinate_units: tuple[str, ...],
            noise_sigma: float | Mapping[str, float] | None) -> Array:
    if isinstance(noise_sigma, int | float):
        return np.full(len(coordinate_units), float(noise_sigma))
    table = dict(DEFAULT_SIGMA) if noise_sigma is None else dict(noise_sigma)
    return np.array([float(table.get(u, table.get("m", 0.0))) for u in coordinate_units])


def observed_bounds(lin: LinearModel, geometry: Geometry, coordinate_units: tuple[str, ...],
                    dt: float, speed: float, road_class: str, length: float = 400.0,
                    seed: int = 0, *, noise_sigma: float | Mapping[str, float] | None = None
                    ) -> dict[str, Array]:
    """Per-coordinate maxima over a representative road, and the design noise.

    Parameters
    ----------
    lin : LinearModel
    geometry : Geometry
        Where the wheels run (tracks, offsets, track width).
    coordinate_units : tuple of str
        "m" or "rad" per coordinate (the design noise's unit).
    dt, speed : float
        Sample time (s) and forward speed (m/s).
    road_class : str
        ISO 8608 class A-H of the representative road.
    length : float
        Length (m) of the representative road.
    seed : int
        Its phases.
    noise_sigma : float or mapping of unit to sigma, optional
        The design measurement noise per coordinate (default
        :data:`modelgen.world.sensors.DEFAULT_SIGMA` by unit).

    Returns
    -------
    dict of str to ndarray
        ``"qd"``, ``"qddd"``, ``"g_zeta"``, ``"g_zeta_rate"``, ``"noise"``: (n_q,) in SI
        units; ``"tau_eq"``: (1,), the designed equivalent-value time constant (s).
    """
    if not (speed > 0 and np.isfinite(speed)):
        raise SpecError(f"speed must be > 0 m/s for automatic gains, got {speed!r}")
    if not (dt > 0 and np.isfinite(dt)):
        raise SpecError(f"sample time dt must be > 0 s for automatic gains, got {dt!r}")
    road = iso8608_road(road_class, length + 50.0, seed=seed, track_width=geometry.track_width)
    time = np.arange(int(length / speed / dt)) * dt
    u, ud = wheel_inputs(road, vehicle_wheels(geometry), time, speed)
    q, qd, qdd = linear_response(lin, u, ud, dt)
    Minv = np.linalg.inv(lin.M)
    g_zeta = (u @ lin.C.T + ud @ lin.D.T) @ Minv.T
    skip = int(2.0 / dt)  # the start-up transient from rest is not representative
    qddd = np.diff(qdd, axis=0) / dt
    rate = np.diff(g_zeta, axis=0) / dt
    sig = _sigmas(coordinate_units, noise_sigma)
    rows = list(lin.wheel_rows)
    kt, ct = lin.tyres()
    mw = np.array([lin.M[r, r] for r in rows])
    tau = equivalent_time_constant(dt, speed, road_class, float(np.mean(mw / kt)),
                                   float(np.mean(ct / kt)), float(np.mean(sig[rows])))
    return {"qd": np.abs(qd[skip:]).max(0), "qddd": np.abs(qddd[skip:]).max(0),
            "g_zeta": np.abs(g_zeta[skip:]).max(0), "g_zeta_rate": np.abs(rate[skip:]).max(0),
            "noise": sig, "tau_eq": np.array([tau])}


def design_bounds(model: VehicleModel, values: Mapping[str, float], dt: float, speed: float,
                  road_class: str) -> dict[str, Array]:
    """:func:`observed_bounds` of a vehicle at parameter values, computed once per vehicle,
    values, sample time, speed and road class: every observer of a drive shares them (the
    arrays are read-only)."""
    return _design_bounds(model, tuple(values.items()), float(dt), float(speed), road_class)


@lru_cache(maxsize=32)
def _design_bounds(model: VehicleModel, values: tuple[tuple[str, float], ...], dt: float,
                   speed: float, road_class: str) -> dict[str, Array]:
    params = ParameterSet(model.name, "<design>", dict(values), {}, "<design>")
    lin, _, geometry = compiled_model(model, params)
    bounds = observed_bounds(lin, geometry, model.coordinate_units, dt, speed, road_class)
    for value in bounds.values():
        value.setflags(write=False)
    return bounds


def equivalent_time_constant(dt: float, speed: float, road_class: str,
                             mass_over_stiffness: float, tyre_time_constant: float,
                             sigma: float) -> float:
    """tau_eq (s) minimizing the predicted mean-square road error (module doc).

    Parameters
    ----------
    dt, speed : float
        Sample time (s), forward speed (m/s).
    road_class : str
        ISO 8608 class (its mean G_d(n0)).
    mass_over_stiffness : float
        m_w / k_t of the wheels (s^2).
    tyre_time_constant : float
        c_t / k_t (s).
    sigma : float
        Design noise std of the wheel heights (m).
    """
    if not (speed > 0 and np.isfinite(speed)):
        raise SpecError(f"speed must be > 0 m/s for automatic gains, got {speed!r}")
    if sigma <= 0:
        return 2.0 * dt
    f = np.geomspace(1e-2, 0.5 / dt, 4000)
    w = 2 * np.pi * f
    inside = (f >= DEFAULT_BAND[0] * speed) & (f <= DEFAULT_BAND[1] * speed)
    road = iso8608_gd0(road_class) * N0**2 * speed / f**2 * inside
    noise = 2 * sigma**2 * dt * (w**2 * mass_over_stiffness) ** 2 / \
        (1 + (w * tyre_time_constant) ** 2)
    taus = dt * np.geomspace(*TAU_RANGE, 400)
    H = 1.0 / (1.0 + 1j * np.outer(taus, w)) ** 2
    err = np.trapezoid(road * np.abs(1 - H) ** 2 + noise * np.abs(H) ** 2, f, axis=1)
    return float(taus[int(np.argmin(err))])
