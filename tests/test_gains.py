"""Physics-based observer gains (modelgen.observers.gains, modelgen.estimation.gain_design):
sign, scaling, overrides and errors.

References: the road generator scales one realization by sqrt(G_d(n0)) (ISO 8608 classes are
a factor 4 apart in G_d), and the response of the linear model is linear, so bounds scale
exactly; scipy.signal's ZOH discretization and dlsim check the linear response; scipy's quad
and a bounded scalar minimizer check the tau_eq optimum.
"""

from __future__ import annotations

import json
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, optimize, signal

from modelgen.errors import SpecError
from modelgen.estimation import gain_design as design
from modelgen.estimation.observer import Observer
from modelgen.model.vehicle import load_model
from modelgen.observers import gains as rules
from modelgen.runtime.core import compiled_model
from modelgen.world.roads import DEFAULT_BAND, iso8608_gd0

DT = 1e-3
ROOT = Path(__file__).resolve().parents[1]


@cache
def linear(vehicle: str):
    model = load_model(vehicle)
    lin, _, geometry = compiled_model(model, model.load_parameters())
    return lin, geometry


@cache
def bounds(vehicle: str, road_class: str, speed: float):
    lin, geometry = linear(vehicle)
    return design.observed_bounds(lin, geometry, load_model(vehicle).coordinate_units, DT,
                                  speed, road_class)


def gains(obs: Observer, dt: float = DT, speed: float = 20.0) -> dict[str, float]:
    return obs.design(dt, speed)["gains"]


@pytest.mark.parametrize("vehicle", ["quarter_car", "half_tractor", "full_car"])
@pytest.mark.parametrize("method", ["smo1", "sta", "hosm", "hosm-model"])
def test_auto_gains_are_positive_and_laid_out(vehicle, method):
    obs = Observer(vehicle, method, "implicit")
    g = gains(obs)
    names = obs.layout.parameters[obs.layout.n_vehicle_parameters:]
    assert list(g) == list(names)
    assert all(np.isfinite(v) and v > 0 for v in g.values())
    p = obs.parameter_vector(g, 20.0)
    assert p.shape == (obs.layout.np,)
    assert list(p[obs.layout.n_vehicle_parameters:]) == [g[n] for n in names]


def test_bounds_scale_exactly_with_road_class():
    """Two classes apart is 16 x G_d(n0): every road-driven maximum is 4 x (same phases)."""
    a, c = bounds("quarter_car", "A", 20.0), bounds("quarter_car", "C", 20.0)
    for key in ("qd", "qddd", "g_zeta", "g_zeta_rate"):
        np.testing.assert_allclose(c[key], 4.0 * a[key], rtol=1e-9)


def test_alpha_grows_with_class_roughness():
    alphas = []
    for road_class in "ACE":
        g = gains(Observer("quarter_car", "sta", road_class=road_class))
        alphas.append(g["alpha_z_u"])
    assert alphas[0] < alphas[1] < alphas[2]
    # The road part of f+ = alpha / 1.1 / margin - noise term grows 4x per two classes.
    noise = rules.NOISE_K * np.sqrt(6.0) * 5e-5 / DT**2
    road = [a / 1.1 / rules.DEFAULT_MARGIN - noise for a in alphas]
    assert road[1] / road[0] == pytest.approx(4.0, rel=1e-9)
    assert road[2] / road[1] == pytest.approx(4.0, rel=1e-9)


def test_bounds_scale_with_speed():
    slow, mid, fast = (bounds("quarter_car", "C", v) for v in (10.0, 20.0, 30.0))
    for key in ("qd", "qddd", "g_zeta_rate"):  # rates: the same road is met faster
        assert slow[key][0] < mid[key][0] < fast[key][0]
    # G zeta = (k_t u + c_t u') / m_w is dominated by the road height term k_t u / m_w, which
    # does not depend on speed (the damper's u' term does, but c_t w / k_t << 1). Measured:
    # 288, 288, 264 m/s^2; the drop at 30 m/s is where the maximum lies: the first 2 s skipped
    # as start-up transient cover 60 m of road there, 20 m at 10 m/s.
    assert fast["g_zeta"][0] == pytest.approx(slow["g_zeta"][0], rel=0.15)


def test_equivalent_time_constant_follows_roughness_and_noise():
    lin, _ = linear("quarter_car")
    mk, tt = 40.0 / 2e5, 100.0 / 2e5
    taus = [design.equivalent_time_constant(DT, 20.0, c, mk, tt, 5e-5) for c in "ACE"]
    assert taus[0] > taus[1] > taus[2] >= 2 * DT  # rougher road: less filtering lag allowed
    quiet = design.equivalent_time_constant(DT, 20.0, "C", mk, tt, 5e-6)
    assert quiet < taus[1]
    assert design.equivalent_time_constant(DT, 20.0, "C", mk, tt, 0.0) == 2 * DT
    # lcpc-plates (class A, 72 km/h): the benchmark's useful range for smo1 is 3-7 ms.
    assert 3e-3 <= taus[0] <= 7e-3


def test_equivalent_time_constant_is_the_minimum_of_the_error_model():
    """The grid search against an independent quadrature + bounded minimization."""
    speed, road_class, mk, tt, sigma = 20.0, "B", 40.0 / 2e5, 5e-4, 5e-5
    gd = iso8608_gd0(road_class)
    f_road = DEFAULT_BAND[1] * speed

    def error(tau: float) -> float:
        def lag(f):
            h = 1.0 / (1.0 + 2j * np.pi * f * tau) ** 2
            return gd * 0.01 * speed / f**2 * abs(1 - h) ** 2

        def noise(f):
            w = 2 * np.pi * f
            h = 1.0 / (1.0 + 1j * w * tau) ** 2
            return 2 * sigma**2 * DT * (w**2 * mk) ** 2 / (1 + (w * tt) ** 2) * abs(h) ** 2

        return (integrate.quad(lag, DEFAULT_BAND[0] * speed, f_road, limit=400)[0]
                + integrate.quad(noise, 1e-2, 0.5 / DT, limit=400)[0])

    best = optimize.minimize_scalar(error, bounds=(2 * DT, 50 * DT), method="bounded",
                                    options={"xatol": 1e-7}).x
    tau = design.equivalent_time_constant(DT, speed, road_class, mk, tt, sigma)
    # Grid: 400 log-spaced points over a factor 50 (1 % apart); trapezoid on 4000 log points.
    assert tau == pytest.approx(best, rel=0.02)


def test_smo1_second_stage_step_stays_below_first_stage_bound():
    for vehicle in ("quarter_car", "half_tractor", "full_car"):
        obs = Observer(vehicle, "smo1")
        g = gains(obs)
        for c in obs.model.coordinates:
            assert g[f"L2_{c}"] * DT < g[f"L1_{c}"], (vehicle, c)


def test_manual_gains_override_auto():
    auto = gains(Observer("quarter_car", "sta"))
    partial = Observer("quarter_car", "sta", gains={"alpha_z_u": 123.0}).design(DT, 20.0)
    assert partial["gains"]["alpha_z_u"] == 123.0 and partial["source"] == "auto+manual"
    assert {k: v for k, v in partial["gains"].items() if k != "alpha_z_u"} == \
        {k: v for k, v in auto.items() if k != "alpha_z_u"}


def test_complete_manual_gains_skip_the_automatic_design(monkeypatch):
    auto = gains(Observer("quarter_car", "sta"))
    monkeypatch.setattr("modelgen.estimation.observer.design_bounds",
                        lambda *a, **k: pytest.fail("the automatic design ran"))
    manual = Observer("quarter_car", "sta", gains={k: 2 * v for k, v in auto.items()})
    design_ = manual.design(DT, 20.0)
    assert design_["source"] == "manual"
    assert design_["gains"] == {k: 2 * v for k, v in auto.items()}


@pytest.mark.parametrize("value", [-1.0, 0.0, float("nan"), float("inf")])
def test_non_positive_gain_raises_naming_it(value):
    with pytest.raises(SpecError, match="alpha_z_u"):
        Observer("quarter_car", "sta", gains={"alpha_z_u": value})
    with pytest.raises(SpecError, match="alpha_z_u"):
        rules.check_gains({"lambda_z_u": 1.0, "alpha_z_u": value})


def test_unknown_gain_names_raise():
    with pytest.raises(SpecError, match="bogus"):
        Observer("quarter_car", "sta", gains={"bogus": 1.0})
    with pytest.raises(SpecError, match="bogus"):
        rules.check_gains({"bogus": 1.0}, valid=("alpha_z_u",))
    with pytest.raises(SpecError, match="gains must be"):
        Observer("quarter_car", "sta", gains="fast")
    with pytest.raises(SpecError, match="L_z_u"):
        rules.check_gains({"L_z_u": "abc"})


@pytest.mark.parametrize(("option", "match"), [
    ({"margin": "x"}, "margin must be a number >= 1, got 'x'"),
    ({"margin": 0.5}, "margin must be a number >= 1"),
    ({"params": 3}, "params must be a parameter set name"),
    ({"road_class": "Z"}, "road_class must be an ISO 8608 class"),
    ({"precision": "fixed"}, "precision='fixed' is no longer a precision.*baked=True"),
    ({"precision": "f16"}, "unknown precision 'f16'; valid: f64, f32"),
    ({"dt": 1e-3}, "give both dt"),
])
def test_bad_options_fail_at_construction(option, match):
    with pytest.raises(SpecError, match=match):
        Observer("quarter_car", "sta", **option)


def test_design_inputs_are_validated():
    coords = ("z_u", "z_s")
    with pytest.raises(SpecError, match="margin"):
        rules.auto_gains("sta", coords, {"g_zeta": np.ones(2)}, DT, margin=0.5)
    with pytest.raises(SpecError, match="unknown observer"):
        rules.auto_gains("pid", coords, {}, DT)
    with pytest.raises(SpecError, match="one value per coordinate"):
        rules.auto_gains("sta", coords, {"g_zeta": np.ones(3)}, DT)
    lin, geometry = linear("quarter_car")
    with pytest.raises(SpecError, match="speed"):
        design.observed_bounds(lin, geometry, ("m", "m"), DT, 0.0, "C")


def test_paper_gains_are_the_literal_values():
    coords = ("z_u", "z_s")
    sta = rules.paper_gains("sta", coords, DT)
    assert sta["alpha_z_u"] == pytest.approx(1.1 * 2.0, rel=1e-15)
    assert sta["lambda_z_s"] == pytest.approx(1.5 * np.sqrt(2.0), rel=1e-15)
    assert sta["tau_eq"] == 2 * DT
    hosm = rules.paper_gains("hosm", coords, DT)
    L = hosm["L_z_u"]
    assert hosm["lam0"] * L ** (1 / 3) == pytest.approx(1.33, rel=1e-14)
    assert hosm["lam1"] * L**0.5 == pytest.approx(1.5, rel=1e-14)
    assert hosm["lam2"] * L == pytest.approx(2.2, rel=1e-14)
    assert gains(Observer("quarter_car", "hosm", gains="paper")) == hosm


def test_linear_response_matches_scipy_zoh():
    lin, _ = linear("quarter_car")
    A, E = lin.state_space()
    rng = np.random.default_rng(3)
    u, ud = rng.normal(0, 1e-3, (500, 1)), rng.normal(0, 1e-2, (500, 1))
    q, qd, qdd = design.linear_response(lin, u, ud, DT)
    n = A.shape[0]
    sysd = signal.cont2discrete((A, E, np.eye(n), np.zeros((n, 2))), DT, method="zoh")
    _, _, x = signal.dlsim(sysd[:4] + (DT,), np.hstack([u, ud]))
    scale = np.abs(x).max(0)
    np.testing.assert_allclose(np.hstack([q, qd]) / scale, x / scale, rtol=0, atol=1e-10)
    np.testing.assert_allclose(qdd, x @ A[n // 2:].T + np.hstack([u, ud]) @ E[n // 2:].T,
                               rtol=1e-12, atol=1e-12)


def test_auto_gains_need_neither_sympy_nor_casadi():
    code = ("from modelgen.estimation.observer import Observer\n"
            "Observer('quarter_car', 'sta').design(1e-3, 20.0)\n"
            "import sys, json\n"
            "print(json.dumps(sorted(m for m in sys.modules "
            "if m.split('.')[0] in ('sympy', 'casadi'))))\n")
    out = subprocess.run([sys.executable, "-I", "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
