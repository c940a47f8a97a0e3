"""Layouts, the oracle's shared pieces (tyre inversion, projections, matrices), the run-loop
policy and input checks."""

from __future__ import annotations

import numpy as np
import pytest

from modelgen.errors import DataError, DivergenceError, SpecError
from modelgen.model.vehicle import load_model
from modelgen.observers.layout import observer_layout
from modelgen.observers.methods import HOSM_NEWTON_ITERATIONS, METHODS
from modelgen.observers.oracle import run_oracle, step
from modelgen.observers.oracle.common import (
    differentiator_linear_terms,
    hosm_projection,
    model_matrices,
    sat,
    tyre_coefficient,
    tyre_step,
)
from modelgen.observers.oracle.sta import sta_projection

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def quarter():
    model = load_model("quarter_car")
    return model, model.parameter_vector(model.load_parameters("passenger"))


def sta_p(pv, lam=(3.0, 3.0), alpha=(9.0, 9.0), tau=0.01):
    return np.concatenate([pv, lam, alpha, [tau]])


# ------------------------------------------------------------------------------------ layout
@pytest.mark.parametrize("vehicle", ["quarter_car", "half_tractor", "full_car", "full_car_7dof"])
@pytest.mark.parametrize("method", METHODS)
def test_layout_names_unique_and_vehicle_first(vehicle, method):
    model = load_model(vehicle)
    lay = observer_layout(model, method)
    n_q, n_u = len(model.coordinates), len(model.inputs)
    for names in (lay.state, lay.parameters, lay.measurement,
                  tuple(n for _, group in lay.outputs for n in group)):
        assert len(set(names)) == len(names)
    assert lay.parameters[:lay.n_vehicle_parameters] == model.parameter_names
    assert lay.measurement == model.coordinates and lay.ny == n_q
    assert lay.state[-n_u:] == tuple(f"u_{i}" for i in model.inputs)
    assert lay.nx == sum(size for _, size in lay.state_groups) == len(lay.state)
    assert lay.np == sum(size for _, size in lay.parameter_groups)
    assert lay.diagnostics[:n_q] == tuple(f"residual_{c}" for c in model.coordinates)
    for name in lay.parameters:
        assert lay.parameters[lay.index(name)] == name


def test_layout_gain_names_and_slices(quarter):
    model, _ = quarter
    lay = observer_layout(model, "sta")
    assert lay.parameters[6:] == ("lambda_z_u", "lambda_z_s", "alpha_z_u", "alpha_z_s", "tau_eq")
    assert lay.state == ("x1_z_u", "x1_z_s", "x2_z_u", "x2_z_s", "w_f_z_u", "w_f_z_s", "u_wheel")
    assert lay.slices("p")["alpha"] == slice(8, 10)
    assert lay.index("w_f_z_s", "x") == 5
    assert lay.index("zeta_wheel", "zeta") == 0
    assert observer_layout(load_model("full_car"), "smo1").index("L2_z3") == 33 + 8 + 2
    with pytest.raises(SpecError, match="'alpha_z9'.*valid"):
        lay.index("alpha_z9")
    with pytest.raises(SpecError, match="unknown observer method 'smo2'"):
        observer_layout(model, "smo2")


def test_layout_hash_is_stable(quarter):
    model, _ = quarter
    lay = observer_layout(model, "sta")
    # Pinned: changing any name or order must be a deliberate, visible change.
    assert lay.layout_hash() == "9dd298cff4345d5a3254c5de638ec7be399a73b497b900b3ca0624236ffb3ccf"
    hashes = {observer_layout(model, m).layout_hash() for m in METHODS}
    assert len(hashes) == len(METHODS)


# ------------------------------------------------------------------------------------ matrices
def test_model_matrices_match_the_vehicle_model_and_are_memoized(quarter):
    model, pv = quarter
    p = sta_p(pv)
    mats = model_matrices(model, p)
    lin = model.linear(model.load_parameters("passenger"))
    np.testing.assert_array_equal(mats.M, lin.M)
    np.testing.assert_array_equal(mats.K, lin.K)
    np.testing.assert_allclose(mats.Minv @ mats.M, np.eye(2), rtol=0, atol=1e-15)
    assert mats.kt.tolist() == [200000.0] and mats.ct.tolist() == [100.0]
    assert model_matrices(model, p.copy()) is mats  # memoized by the bytes of p


# ------------------------------------------------------------------------------------ tyre
def test_tyre_inversion_exact_for_constant_zeta():
    kt, ct, dt, zeta = np.array([2e5, 3e5]), np.array([100.0, 0.0]), 1e-3, np.array([900.0, -60.0])
    with np.errstate(all="raise"):  # ct = 0 must not divide by zero
        a = tyre_coefficient(dt, kt, ct)
    assert a[1] == 0.0 and a[0] == pytest.approx(np.exp(-2.0))
    u = zeta / kt
    for _ in range(1000):  # the fixed point u = zeta / kt is kept to rounding
        u = tyre_step(u, zeta, a, kt)
    np.testing.assert_allclose(u, zeta / kt, rtol=4 * EPS, atol=0)
    u = np.zeros(2)
    for k in range(1, 20):  # from rest: u_k = (1 - a^k) zeta / kt exactly
        u = tyre_step(u, zeta, a, kt)
        np.testing.assert_allclose(u, (1 - a**k) * zeta / kt, rtol=1e-14, atol=0)


@pytest.mark.parametrize("dt", [1e-3, 1e-4, 1e-5])
def test_tyre_inversion_recovers_u_within_the_zoh_bound(dt):
    kt, ct = np.array([2e5]), np.array([100.0])
    tau, A, w = ct / kt, 0.01, 2 * np.pi * 15.0
    t = np.arange(int(0.2 / dt)) * dt
    u_true = A * np.sin(w * t)
    zeta = kt * u_true + ct * A * w * np.cos(w * t)       # zeta = C u + D u'
    a = tyre_coefficient(dt, kt, ct)
    u = np.empty_like(t)
    u[0] = u_true[0]
    for k in range(1, t.size):
        u[k] = tyre_step(u[k - 1:k], zeta[k:k + 1], a, kt)[0]
    # Holding zeta_k over (t_{k-1}, t_k] errs by at most max|zeta'| (t_k - s) inside the
    # convolution with exp(-(t_k - s)/tau) / ct; summed over the stable recursion:
    # |e| <= max|zeta'| tau (1 - (1 + h) a) / (kt (1 - a)), h = dt / tau.
    dzeta = kt * A * w + ct * A * w**2
    h = dt / tau
    bound = (dzeta * tau * (1 - (1 + h) * a) / (kt * (1 - a)))[0]
    err = np.abs(u - u_true).max()
    assert err <= bound
    assert err >= 0.3 * bound  # the bound is tight, not vacuous


# ------------------------------------------------------------------------------------ projections
def test_sat_and_sta_projection_solve_the_inclusion():
    assert sat(np.array([-3.0, -1.0, 0.2, 1.0, 7.0])).tolist() == [-1.0, -1.0, 0.2, 1.0, 1.0]
    dt, lam, alpha = 1e-3, np.full(7, 4.0), np.full(7, 50.0)
    w = np.array([-1e-2, -3e-5, -5e-5, 0.0, 2e-5, 5.0000001e-5, 1.0])
    e, s = sta_projection(w, dt, lam, alpha)
    residual = e + (dt * dt * alpha + dt * lam * np.sqrt(np.abs(e))) * s - w
    np.testing.assert_allclose(residual, 0.0, rtol=0, atol=8 * EPS * np.abs(w).max())
    assert np.all(np.abs(s) <= 1.0)
    sliding = np.abs(w) <= dt * dt * alpha
    assert np.all(e[sliding] == 0.0)
    assert np.all((np.sign(e) == s)[~sliding])


def newton_iterations_to_fixed_point(W, k0, k1, k2, a=1.0):
    """How many Newton steps the projection's iteration takes to stop decreasing."""
    c, rho, steps = min(k2 - W, 0.0), np.cbrt(W / a), 0
    while True:
        new = rho - (((a * rho + k0) * rho + k1) * rho + c) / ((3.0 * a * rho + 2.0 * k0) * rho
                                                                + k1)
        if not new < rho:
            return steps
        rho, steps = new, steps + 1


# a = 1: Levant's differentiator alone; 8 and 64: its linear terms at omega dt = 1 and 3
@pytest.mark.parametrize("a", [1.0, 8.0, 64.0])
def test_hosm_projection_is_at_machine_precision(a):
    k0, k1, k2 = 3.0, 1.5 * np.sqrt(3.0), 1.1
    W = np.concatenate([k2 * (1 + np.logspace(-15, 0, 300)), np.logspace(0.4, 300, 3000),
                        np.linspace(0, k2, 50)])
    # Newton from rho0 = cbrt(W / a) decreases monotonically and stops within the unrolled
    # steps.
    steps = max(newton_iterations_to_fixed_point(x, k0, k1, k2, a) for x in W)
    assert steps <= HOSM_NEWTON_ITERATIONS - 2, steps
    for dt, L in [(1.0, 1.0), (1e-3, 2e4), (1e-4, 7.0)]:
        h = dt * dt * dt * L  # as the projection computes it
        w = np.concatenate([W, -W]) * h
        sigma, s = hosm_projection(w, dt, np.full(w.size, L), k0, k1, k2, a)
        c = np.cbrt(np.abs(sigma))
        gain = [dt * k0 * np.cbrt(L) * c * c, dt**2 * k1 * np.cbrt(L) ** 2 * c, dt**3 * k2 * L]
        residual = a * sigma + (gain[0] + gain[1] + gain[2]) * s - w
        scale = a * np.abs(sigma) + sum(gain) + np.abs(w)
        assert np.all(np.abs(residual) <= 8 * EPS * scale)
        assert np.all(np.abs(s) <= 1.0)
        assert np.all(sigma[np.abs(w) <= h * k2] == 0.0)
        # the sign of the solution is the sign of w outside the sliding set
        outside = np.abs(w) > h * k2
        assert np.all(np.sign(sigma[outside]) == np.sign(w[outside]))


def test_differentiator_linear_terms_are_a_triple_pole():
    """(1 + omega dt)^3 = 1 + dt l0 + dt^2 l1 + dt^3 l2 with s^3 + l0 s^2 + l1 s + l2 =
    (s + omega)^3: the coefficients numpy's poly gives for three roots at -omega."""
    omega, dt = 850.0, 1e-3
    a, l1, l2 = differentiator_linear_terms(omega, dt)
    _, l0_ref, l1_ref, l2_ref = np.poly([-omega] * 3)
    assert l1 == pytest.approx(l1_ref, rel=1e-14) and l2 == pytest.approx(l2_ref, rel=1e-14)
    assert a == pytest.approx(1 + dt * l0_ref + dt**2 * l1_ref + dt**3 * l2_ref, rel=1e-14)


# ------------------------------------------------------------------------------------ run
def test_run_matches_a_manual_loop_and_the_sample_convention(quarter):
    model, pv = quarter
    p = sta_p(pv)
    t = np.arange(50) * 1e-3
    Y = np.column_stack([0.01 * np.sin(20 * t), 0.002 * np.cos(9 * t)])
    layout = observer_layout(model, "sta")
    for scheme in ("explicit", "implicit"):
        R = run_oracle(model, "sta", scheme, Y, p, 1e-3)
        x = np.zeros(layout.nx)
        x[:2] = Y[0]  # the policy's initial state: positions at the first sample, rest 0
        for k in range(Y.shape[0]):
            x_next, out = step("sta", scheme, x, Y[k], p, 1e-3, model)
            # row k: the state after sample k's step, and sample k's outputs, read from the
            # state before the step (explicit) or after it (implicit)
            np.testing.assert_array_equal(R["states"][k], x_next)
            np.testing.assert_array_equal(R["zeta"][k], out.zeta)
            read = x if scheme == "explicit" else x_next
            np.testing.assert_array_equal(R["q_hat"][k], read[:2])
            x = x_next


@pytest.mark.parametrize("vehicle", ["half_tractor", "full_car"])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_every_method_runs_on_bigger_vehicles(vehicle, method, scheme):
    model = load_model(vehicle)
    lay = observer_layout(model, method)
    n_q = len(model.coordinates)
    obs = {"sta": [2.0] * n_q + [5.0] * n_q + [0.01], "smo1": [0.5] * n_q + [20.0] * n_q + [0.005],
           "hosm": [100.0] * n_q + [3.0, 1.5, 1.1, 1000.0],
           "hosm-model": [100.0] * n_q + [3.0, 1.5, 1.1, 1000.0]}
    p = np.concatenate([model.parameter_vector(), obs[method]])
    t = np.arange(40)[:, None] * 1e-3
    Y = 0.01 * np.sin(2 * np.pi * (1 + np.arange(n_q)) * t)
    R = run_oracle(vehicle, method, scheme, Y, p, 1e-3)
    assert R["states"].shape == (40, lay.nx) and R["zeta"].shape == (40, len(model.inputs))
    assert np.all(np.isfinite(R["states"]))


def test_bad_inputs_raise_named_errors(quarter):
    model, pv = quarter
    p = sta_p(pv)
    Y = np.zeros((10, 2))
    bad = Y.copy()
    bad[4, 1] = np.nan
    with pytest.raises(DataError, match="'z_s' is nan at sample 4"):
        run_oracle(model, "sta", "explicit", bad, p, 1e-3)
    with pytest.raises(DataError, match=r"shape \(N >= 1, 2\).*z_u, z_s.*\(10, 3\)"):
        run_oracle(model, "sta", "explicit", np.zeros((10, 3)), p, 1e-3)
    with pytest.raises(DataError, match="shape"):
        run_oracle(model, "sta", "explicit", np.zeros(10), p, 1e-3)
    with pytest.raises(SpecError, match=r"shape \(11,\).*got \(10,\)"):
        run_oracle(model, "sta", "explicit", Y, p[:-1], 1e-3)
    with pytest.raises(SpecError, match="'alpha_z_s' of sta must be finite and > 0, got 0.0"):
        run_oracle(model, "sta", "explicit", Y, sta_p(pv, alpha=(9.0, 0.0)), 1e-3)
    with pytest.raises(SpecError, match="'tau_eq'.*-1.0"):
        run_oracle(model, "sta", "implicit", Y, sta_p(pv, tau=-1.0), 1e-3)
    with pytest.raises(SpecError, match="'lambda_z_u'.*nan"):
        run_oracle(model, "sta", "implicit", Y, sta_p(pv, lam=(np.nan, 1.0)), 1e-3)
    negative_mass = p.copy()
    negative_mass[1] = -40.0
    with pytest.raises(SpecError, match="'m_u'"):
        run_oracle(model, "sta", "explicit", Y, negative_mass, 1e-3)
    with pytest.raises(SpecError, match="dt must be finite and > 0"):
        run_oracle(model, "sta", "explicit", Y, p, 0.0)
    with pytest.raises(SpecError, match="unknown scheme 'rk4'"):
        run_oracle(model, "sta", "rk4", Y, p, 1e-3)
    with pytest.raises(SpecError, match="unknown observer method 'kalman'"):
        run_oracle(model, "kalman", "explicit", Y, p, 1e-3)
    with pytest.raises(SpecError, match=r"x0 must be a finite array of shape \(7,\)"):
        run_oracle(model, "sta", "explicit", Y, p, 1e-3, x0=np.zeros(6))


def test_divergence_names_sample_and_coordinate(quarter):
    model, pv = quarter
    t = np.arange(2000) * 1e-3
    Y = np.column_stack([np.zeros_like(t), 5.0 * t])  # body rises at 5 m/s: gains far too small
    with pytest.raises(DivergenceError, match=r"sta \(explicit\) diverged at sample \d+ .*'z_s'"):
        run_oracle(model, "sta", "explicit", Y, sta_p(pv, lam=(0.1, 0.1), alpha=(0.1, 0.1)),
                      1e-3)
    R = run_oracle(model, "sta", "explicit", Y[:150], sta_p(pv, lam=(0.1, 0.1),
                      alpha=(0.1, 0.1)), 1e-3)
    assert np.abs(R["residual"]).max() <= 1.0
