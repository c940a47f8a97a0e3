"""The truth simulator against independent references: exact linear solutions, physics, itself.

References: the linear ODE's exact solution (steady state from ``LinearModel.frequency_response``
plus the transient from ``scipy.linalg.expm``), Newton's second law for the vertical forces, the
static equilibrium, finite differences, and RK4's own convergence when the sub-step is halved.
Road inputs are sums of sinusoids written here (not :mod:`modelgen.world.roads`), so u and u' are
exact.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from modelgen.errors import SpecError
from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model
from modelgen.world.simulation import Truth, integrate

#: (mass parameter, coordinate) of every body moving vertically, for the momentum balance.
MASSES = {
    "quarter_car": [("m_u", "z_u"), ("m_s", "z_s")],
    "half_tractor": [("m_w1", "z_l"), ("m_w2", "z_r"), ("m", "z")],
    "full_car": [("m_w1", "z1"), ("m_w2", "z2"), ("m_w3", "z3"), ("m_w4", "z4"), ("m", "z")],
}
MASSES["full_car_7dof"] = MASSES["full_car"]
G = 9.80665  # m/s^2, standard gravity (CGPM 1901)
DT = 1e-3  # s, the scenarios' 1 kHz


@pytest.fixture(scope="module", params=VEHICLES)
def vehicle(request):
    """(name, model, parameter set) of each vehicle with its default built-in parameters."""
    model = load_model(request.param)
    return request.param, model, model.load_parameters(model.default_parameter_set())


def sinusoids(n_u: int, n: int, seed: int, f_lo: float, f_hi: float, peak: float,
              lines: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """A road-like input: per tyre, ``lines`` sinusoids log-spaced in [f_lo, f_hi] Hz.

    Amplitudes fall as f^-1/2 per log-spaced line (a displacement PSD ~ f^-2, as ISO 8608),
    phases are seeded; each column is scaled to the peak ``peak`` (m). Returns u (n, n_u) m
    and its exact rate u' (n, n_u) m/s on t = k DT.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    f = np.geomspace(f_lo, f_hi, lines)
    u, ud = np.zeros((n, n_u)), np.zeros((n, n_u))
    for j in range(n_u):
        phase = rng.uniform(0.0, 2 * np.pi, lines)
        arg = 2 * np.pi * f[None, :] * t[:, None] + phase
        amp = f**-0.5
        u[:, j], ud[:, j] = np.sin(arg) @ amp, np.cos(arg) @ (2 * np.pi * f * amp)
        scale = peak / np.abs(u[:, j]).max()
        u[:, j] *= scale
        ud[:, j] *= scale
    return u, ud


def relative_difference(a: np.ndarray, b: np.ndarray, units: tuple[str, ...]) -> float:
    """max |a - b| per coordinate over the peak |b| of all coordinates of the same unit."""
    out = 0.0
    for unit in set(units):
        cols = [j for j, un in enumerate(units) if un == unit]
        scale = np.abs(b[:, cols]).max()
        out = max(out, float(np.abs(a[:, cols] - b[:, cols]).max() / scale))
    return out


def test_linear_and_nonlinear_agree_for_small_amplitudes(vehicle):
    # At 10 um road amplitude the angles are ~1e-5 rad: the neglected terms are quadratic in
    # the motion, so relative to it they are of order 1e-5 x (their coefficient ratio); 1e-6
    # is the bound the linearization must meet (measured: 3e-7 for full_car, whose yaw is
    # driven by quadratic roll-pitch coupling; 1e-11 or less for the others). The difference
    # must also at least halve with the amplitude: a residue quadratic (full car) or cubic
    # (half tractor: sin theta) in the motion, not a discrepancy between the two models.
    name, model, params = vehicle
    u, ud = sinusoids(len(model.inputs), 3001, seed=1, f_lo=0.5, f_hi=57.0, peak=1e-5)
    units = model.coordinate_units
    diffs = []
    for scale in (1.0, 0.5):
        nl = integrate(name, params, scale * u, scale * ud, DT, nonlinear=True)
        lin = integrate(name, params, scale * u, scale * ud, DT, nonlinear=False)
        diffs.append(max(relative_difference(nl.q, lin.q, units),
                         relative_difference(nl.qd, lin.qd, units)))
    assert diffs[0] < 1e-6, (name, diffs)
    assert diffs[1] < 0.6 * diffs[0] + 1e-14, (name, diffs)  # 1e-14: round-off floor


def test_halving_the_substep_changes_little(vehicle):
    # A class-C-like road at 20 m/s has content up to 57 Hz (omega h = 0.09 at h = 0.25 ms):
    # RK4's global error there is ~1e-9 of the response. Halving h must shrink the change by
    # the fourth-order factor (16; > 8 asserted), so the default's own error is ~16/15 of the
    # 4-vs-8 change, and that change must be below 2e-9 (measured: 1.2e-9 on the wheels).
    name, model, params = vehicle
    u, ud = sinusoids(len(model.inputs), 2001, seed=2, f_lo=0.2, f_hi=57.0, peak=0.02)
    runs = {s: integrate(name, params, u, ud, DT, substeps=s) for s in (4, 8, 16)}
    units = model.coordinate_units
    d48 = max(relative_difference(runs[4].q, runs[8].q, units),
              relative_difference(runs[4].qd, runs[8].qd, units) / 4)
    d816 = max(relative_difference(runs[8].q, runs[16].q, units),
               relative_difference(runs[8].qd, runs[16].qd, units) / 4)
    assert d48 < 2e-9, (name, d48)
    assert d816 < d48 / 8, (name, d48, d816)


@pytest.mark.parametrize("frequency", [1.3, 11.0])
def test_linear_simulation_is_the_exact_solution(vehicle, frequency):
    # u_j = a cos(w t) on one tyre at a time, from rest. Exact solution of the linear ODE:
    # x(t) = x_ss(t) - expm(A t) x_ss(0), x_ss = Re([H; i w H] a e^{i w t}). Errors of the
    # simulator: the cubic Hermite road between samples, (w dt)^4 / 384 = 6e-8 at 11 Hz, and
    # RK4 (~1e-10), so 1e-6 of each coordinate group's amplitude holds with margin.
    name, model, params = vehicle
    lin = model.linear(params)
    A, _ = lin.state_space()
    n_q, n_u = lin.C.shape
    w, amp, n = 2 * np.pi * frequency, 0.01, 1501
    t = np.arange(n) * DT
    H = lin.frequency_response(np.array([frequency]))[0]
    step = expm(A * DT)
    units = model.coordinate_units
    for j in range(n_u):
        u, ud = np.zeros((n, n_u)), np.zeros((n, n_u))
        u[:, j], ud[:, j] = amp * np.cos(w * t), -amp * w * np.sin(w * t)
        truth = integrate(name, params, u, ud, DT, nonlinear=False)
        gain = np.concatenate([H[:, j], 1j * w * H[:, j]]) * amp
        steady = (gain[None, :] * np.exp(1j * w * t)[:, None]).real
        transient = np.empty_like(steady)
        transient[0] = -steady[0]
        for k in range(1, n):
            transient[k] = step @ transient[k - 1]
        exact = steady + transient
        assert relative_difference(truth.q, exact[:, :n_q], units) < 1e-6, (name, j)
        assert relative_difference(truth.qd, exact[:, n_q:], units) < 1e-6, (name, j)
        # Amplitude and phase at steady state: fit Re(c e^{iwt}) to q minus the exact
        # transient; |c/a - H| bounds both the amplitude error and |H| x the phase error.
        basis = np.column_stack([np.cos(w * t), -np.sin(w * t)])
        coef, *_ = np.linalg.lstsq(basis, truth.q - transient[:, :n_q], rcond=None)
        fitted = (coef[0] + 1j * coef[1]) / amp
        for unit in set(units):
            rows = [i for i, un in enumerate(units) if un == unit]
            scale = np.abs(H[rows, j]).max()
            np.testing.assert_allclose(fitted[rows], H[rows, j], rtol=0, atol=1e-6 * scale,
                                       err_msg=f"{name} input {j} at {frequency} Hz")
            big = [i for i in rows if abs(H[i, j]) > 0.1 * scale]
            np.testing.assert_allclose(np.abs(fitted[big]), np.abs(H[big, j]), rtol=1e-5)
            np.testing.assert_allclose(np.angle(fitted[big] / H[big, j]), 0.0, atol=1e-5)


def test_at_rest_tyres_carry_the_static_loads_which_sum_to_the_weight(vehicle):
    name, model, params = vehicle
    n_u = len(model.inputs)
    truth = integrate(name, params, np.zeros((501, n_u)), np.zeros((501, n_u)), DT)
    static = model.static_loads(params)
    v = params.values
    weight = G * sum(v[m] for m, _ in MASSES[name])
    # The weight is the hand-written sum of the masses: exact up to a few roundings.
    assert static.sum() == pytest.approx(weight, rel=1e-14)
    assert (static > 0).all()
    # q = 0 is the equilibrium: any residual force is rounding of the preloads (~eps x 1e4 N),
    # which moves the wheels by ~eps x 1e4 / 2e5 m; 1e-12 m and 1e-10 N are far above it.
    np.testing.assert_allclose(truth.q, 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(truth.tyre_forces, np.broadcast_to(static, truth.u.shape),
                               rtol=0, atol=1e-10)
    np.testing.assert_allclose(truth.deflections, 0.0, rtol=0, atol=1e-12)
    if name.startswith("full_car"):
        # Lever rule: the body's share of the front and rear loads balances about its CG.
        body = static - G * np.array([v["m_w1"], v["m_w2"], v["m_w3"], v["m_w4"]])
        assert body[2:].sum() * v["r1"] == pytest.approx(body[:2].sum() * v["r2"], rel=1e-14)
        assert body[2] == pytest.approx(body[3], rel=1e-14)


def test_vertical_forces_obey_newtons_second_law(vehicle):
    # Sum of tyre forces - weight = sum of m_i z_i'' (suspension forces are internal), at every
    # sample, on the nonlinear model with a 2 cm road. Both sides round at ~eps of the static
    # loads (1e4 N), i.e. ~1e-16 of the weight (measured 5e-16); 1e-13 leaves ~200x.
    name, model, params = vehicle
    u, ud = sinusoids(len(model.inputs), 1501, seed=3, f_lo=0.5, f_hi=40.0, peak=0.02)
    truth = integrate(name, params, u, ud, DT)
    v = params.values
    weight = G * sum(v[m] for m, _ in MASSES[name])
    inertial = sum(v[m] * truth.qdd[:, model.coordinates.index(c)] for m, c in MASSES[name])
    np.testing.assert_allclose(truth.tyre_forces.sum(axis=1) - weight, inertial,
                               rtol=0, atol=1e-13 * weight)
    assert np.abs(inertial).max() > 1e-3 * weight  # the check is not vacuous


def test_corner_accelerations_are_the_second_derivative_of_the_corner_height(vehicle):
    # Corner height = wheel height + suspension deflection. The central difference has error
    # dt^2/12 h''''(xi), |xi - t| < dt; h'''' is estimated by the central difference of the
    # corner acceleration itself (x2 margin; measured error/bound 0.50), plus the rounding of
    # the difference, 4 eps |h| / dt^2.
    name, model, params = vehicle
    n_u, n = len(model.inputs), 1501
    t = np.arange(n) * DT
    f = 1.0 + 0.5 * np.arange(n_u)
    amp = 0.01 * (1.0 + 0.3 * np.arange(n_u))
    u = amp * (1.0 - np.cos(2 * np.pi * f * t[:, None]))
    ud = amp * 2 * np.pi * f * np.sin(2 * np.pi * f * t[:, None])
    truth = integrate(name, params, u, ud, DT)
    height = truth.q[:, list(model.wheel_rows)] + truth.deflections
    fd = (height[2:] - 2 * height[1:-1] + height[:-2]) / DT**2
    acc = truth.corner_accelerations
    a2 = np.abs((acc[2:] - 2 * acc[1:-1] + acc[:-2]) / DT**2)
    a2_near = np.maximum(a2, np.maximum(np.roll(a2, 1, axis=0), np.roll(a2, -1, axis=0)))
    tol = 2 * DT**2 / 12 * a2_near[1:-1] + 4 * 2.2e-16 * np.abs(height).max() / DT**2
    err = np.abs(fd - acc[1:-1])[1:-1]
    assert (err <= tol).all(), (name, float((err / tol).max()))
    assert np.abs(acc).max() > 0.1  # m/s^2: a real motion is checked


def test_truth_layout(vehicle):
    name, model, params = vehicle
    n_q, n_u = len(model.coordinates), len(model.inputs)
    u, ud = sinusoids(n_u, 11, seed=4, f_lo=1.0, f_hi=10.0, peak=0.01)
    truth = integrate(name, params, u, ud, 0.002)
    assert isinstance(truth, Truth)
    np.testing.assert_array_equal(truth.time, 0.002 * np.arange(11))
    for field in ("q", "qd", "qdd"):
        assert getattr(truth, field).shape == (11, n_q)
    for field in ("u", "ud", "tyre_forces", "deflections", "corner_accelerations"):
        assert getattr(truth, field).shape == (11, n_u)
    np.testing.assert_array_equal(truth.u, u)
    np.testing.assert_array_equal(truth.q[0], 0.0)


def test_nonlinear_flag_matters_at_large_amplitude():
    model = load_model("full_car")
    params = model.load_parameters("passenger")
    u, ud = sinusoids(4, 1001, seed=5, f_lo=0.5, f_hi=10.0, peak=0.08)
    nl = integrate("full_car", params, u, ud, DT, nonlinear=True)
    lin = integrate("full_car", params, u, ud, DT, nonlinear=False)
    assert relative_difference(nl.q, lin.q, model.coordinate_units) > 1e-5


_N = 20
_OK = np.zeros((_N, 1))


def _with(value, index=(3, 0)):
    out = np.zeros((_N, 1))
    out[index] = value
    return out


@pytest.mark.parametrize("u, ud, dt, substeps, match", [
    (np.zeros(_N), np.zeros(_N), DT, 4, r"shape \(N, 1\)"),
    (np.zeros((_N, 2)), np.zeros((_N, 2)), DT, 4, r"shape \(N, 1\).*\(20, 2\)"),
    (_OK, np.zeros((_N - 1, 1)), DT, 4, r"shape \(N, 1\).*\(19, 1\)"),
    (np.zeros((1, 1)), np.zeros((1, 1)), DT, 4, r"N >= 2"),
    (_with(np.nan), _OK, DT, 4, r"NaN or infinite"),
    (_OK, _with(np.inf), DT, 4, r"NaN or infinite"),
    (_OK, _OK, 0.0, 4, r"dt must be a positive number.*0\.0"),
    (_OK, _OK, -1e-3, 4, r"dt must be a positive number.*-0\.001"),
    (_OK, _OK, float("nan"), 4, r"dt must be a positive number.*nan"),
    (_OK, _OK, float("inf"), 4, r"dt must be a positive number.*inf"),
    (_OK, _OK, DT, 0, r"substeps must be >= 1"),
])
def test_bad_inputs_raise_spec_error(u, ud, dt, substeps, match):
    params = load_model("quarter_car").load_parameters("passenger")
    with pytest.raises(SpecError, match=match):
        integrate("quarter_car", params, u, ud, dt, substeps=substeps)


def test_parameters_of_another_vehicle_raise():
    params = load_model("half_tractor").load_parameters("tractor")
    with pytest.raises(SpecError, match=r"not laid out for quarter_car"):
        integrate("quarter_car", params, _OK, _OK, DT)
