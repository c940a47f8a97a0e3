"""Sensor suites: channel names and meanings as documented, seeded noise, quantization.

The truth here is synthetic (seeded random arrays in a
:class:`~modelgen.world.simulation.Truth`), so each channel can be checked against the quantity
its documentation names without a simulation.
"""

from __future__ import annotations

import numpy as np
import pytest

from modelgen.errors import SpecError
from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model
from modelgen.world.sensors import measure
from modelgen.world.simulation import Truth

N_LONG = 100_000  # samples: the sample std of N normal draws has relative sd 1/sqrt(2N) = 0.22 %

FULL_COORDS = ("z1_m", "z2_m", "z3_m", "z4_m", "z_m", "theta_rad", "phi_rad")
FULL_RATES = ("z_d_mps", "theta_d_radps", "phi_d_radps")
PAPER = {
    "quarter_car": ("z_u_m", "z_s_m"),
    "half_tractor": ("q1_m", "q2_m", "theta_rad", "acc_z_mps2"),
    "full_car": (*FULL_COORDS, "psi_rad", *FULL_RATES, "psi_d_radps"),
    "full_car_7dof": (*FULL_COORDS, *FULL_RATES),
}
WHEELS = {
    "quarter_car": ("wheel",),
    "half_tractor": ("left", "right"),
    "full_car": ("rear_left", "rear_right", "front_left", "front_right"),
    "full_car_7dof": ("rear_left", "rear_right", "front_left", "front_right"),
}


def instrumented(vehicle: str) -> tuple[str, ...]:
    """The documented instrumented channels, tyre by tyre."""
    return tuple(f"{kind}_{w}_{unit}" for w in WHEELS[vehicle]
                 for kind, unit in (("acc_body", "mps2"), ("acc_wheel", "mps2"),
                                    ("defl", "m"), ("laser", "m")))


def documented_sigma(name: str) -> float:
    """The documented default 1-sigma noise of a channel, from its name."""
    if name.startswith("laser_"):
        return 1e-4  # 0.1 mm
    if name.startswith("defl_") or name in ("q1_m", "q2_m"):
        return 5e-5  # 0.05 mm
    unit = name.rsplit("_", 1)[1]
    return {"m": 5e-5, "rad": 5e-5, "mps": 5e-4, "radps": 5e-4, "mps2": 0.02}[unit]


def fake_truth(vehicle: str, n: int, seed: int = 0) -> Truth:
    """Seeded random arrays with the shapes of a Truth of ``vehicle``; the body heights are,
    as documented, the wheel heights plus the deflections."""
    model = load_model(vehicle)
    n_q, n_u = len(model.coordinates), len(model.inputs)
    rng = np.random.default_rng(seed)

    def r(m: int) -> np.ndarray:
        return rng.normal(0.0, 0.01, (n, m))

    q, qd, qdd, u, ud, forces, deflections, corner = (
        r(n_q), r(n_q), r(n_q), r(n_u), r(n_u), r(n_u), r(n_u), r(n_u))
    body = q[:, list(model.wheel_rows)] + deflections
    return Truth(np.arange(n) * 1e-3, q, qd, qdd, u, ud, forces, deflections, corner, body,
                 model.inputs, r(3))


@pytest.fixture(scope="module", params=VEHICLES)
def long_truth(request):
    return request.param, fake_truth(request.param, N_LONG)


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("suite", ["paper", "instrumented"])
def test_channel_names_are_as_documented(vehicle, suite):
    channels, sigmas = measure(load_model(vehicle), suite, fake_truth(vehicle, 10), seed=1)
    expected = PAPER[vehicle] if suite == "paper" else instrumented(vehicle)
    assert tuple(channels) == expected
    assert tuple(sigmas) == expected


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_noise_free_channels_are_the_documented_quantities(vehicle):
    model = load_model(vehicle)
    truth = fake_truth(vehicle, 50)
    coords = model.coordinates
    paper, _ = measure(model, "paper", truth, seed=1, noise=0)
    inst, sig = measure(model, "instrumented", truth, seed=1, noise=0.0)
    assert set(sig.values()) == {0.0}
    if vehicle == "half_tractor":
        expected = {"q1_m": truth.deflections[:, 0], "q2_m": truth.deflections[:, 1],
                    "theta_rad": truth.q[:, 3], "acc_z_mps2": truth.qdd[:, 2]}
    else:
        expected = {f"{c}_{u}": truth.q[:, i]
                    for i, (c, u) in enumerate(zip(coords, model.coordinate_units, strict=True))}
        if vehicle.startswith("full_car"):
            for i in range(4, len(coords)):  # body heave and angle rates
                unit = "mps" if model.coordinate_units[i] == "m" else "radps"
                expected[f"{coords[i]}_d_{unit}"] = truth.qd[:, i]
    assert set(paper) == set(expected)
    for name, values in expected.items():
        np.testing.assert_array_equal(paper[name], values, err_msg=name)
    for j, w in enumerate(model.inputs):
        row = model.wheel_rows[j]
        np.testing.assert_array_equal(inst[f"acc_body_{w}_mps2"], truth.corner_accelerations[:, j])
        np.testing.assert_array_equal(inst[f"acc_wheel_{w}_mps2"], truth.qdd[:, row])
        np.testing.assert_array_equal(inst[f"defl_{w}_m"], truth.deflections[:, j])
        # Body above the wheel (wheel height + deflection) minus the road: exact in floats
        # when computed in the same order.
        np.testing.assert_array_equal(inst[f"laser_{w}_m"],
                                      truth.q[:, row] + truth.deflections[:, j] - truth.u[:, j])


@pytest.mark.parametrize("suite", ["paper", "instrumented"])
def test_noise_sigma_matches_the_documented_default(long_truth, suite):
    # 3 % is ~13 standard deviations of the sample std over 1e5 samples: a wrong sigma fails,
    # sampling luck does not. The mean is within 5 sigma / sqrt(N) of zero; two channels'
    # noises are uncorrelated within 5 / sqrt(N).
    vehicle, truth = long_truth
    clean, _ = measure(load_model(vehicle), suite, truth, seed=7, noise=0)
    noisy, sigmas = measure(load_model(vehicle), suite, truth, seed=7)
    noises = []
    for name, values in noisy.items():
        sigma = documented_sigma(name)
        assert sigmas[name] == sigma, name
        noise = values - clean[name]
        assert np.std(noise) == pytest.approx(sigma, rel=0.03), name
        assert abs(np.mean(noise)) < 5 * sigma / np.sqrt(N_LONG), name
        noises.append(noise / sigma)
    corr = np.corrcoef(np.array(noises))
    off = corr[~np.eye(len(noises), dtype=bool)]
    assert np.abs(off).max() < 5 / np.sqrt(N_LONG)


def test_noise_scale_and_per_channel_sigma(long_truth):
    vehicle, truth = long_truth
    clean, _ = measure(load_model(vehicle), "instrumented", truth, seed=3, noise=0)
    name = f"laser_{WHEELS[vehicle][0]}_m"
    scaled, s2 = measure(load_model(vehicle), "instrumented", truth, seed=3, noise=2.5)
    custom, s3 = measure(load_model(vehicle), "instrumented", truth, seed=3, noise={name: 1e-3})
    for ch in clean:
        assert s2[ch] == 2.5 * documented_sigma(ch)
        assert np.std(scaled[ch] - clean[ch]) == pytest.approx(s2[ch], rel=0.03)
        assert s3[ch] == (1e-3 if ch == name else documented_sigma(ch))
        assert np.std(custom[ch] - clean[ch]) == pytest.approx(s3[ch], rel=0.03)


def test_same_seed_is_bit_identical_other_seed_differs():
    truth = fake_truth("full_car", 2000)
    a, _ = measure(load_model("full_car"), "instrumented", truth, seed=11)
    b, _ = measure(load_model("full_car"), "instrumented", truth, seed=11)
    c, _ = measure(load_model("full_car"), "instrumented", truth, seed=12)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])
        assert not np.any(a[name] == c[name]), name


def test_quantization_puts_values_on_the_grid():
    truth = fake_truth("quarter_car", 5000)
    steps = {"z_u_m": 1e-4, "z_s_m": 2.5e-5}
    raw, _ = measure(load_model("quarter_car"), "paper", truth, seed=5)
    q, _ = measure(load_model("quarter_car"), "paper", truth, seed=5, quantization=steps)
    for name, step in steps.items():
        k = q[name] / step
        # Values are integers x step, up to the one rounding of the product (1e-12 of k).
        np.testing.assert_allclose(k, np.round(k), rtol=0, atol=1e-12 * np.abs(k).max())
        # Rounding happens after the noise: within half a step of the unquantized value.
        assert np.abs(q[name] - raw[name]).max() <= step / 2 * (1 + 1e-12)
        assert len(np.unique(np.round(k))) > 10
    only, _ = measure(load_model("quarter_car"), "paper", truth, seed=5,
                      quantization={"z_u_m": 1e-4})
    np.testing.assert_array_equal(only["z_s_m"], raw["z_s_m"])


def test_noise_zero_gives_the_exact_truth():
    truth = fake_truth("half_tractor", 100)
    channels, sigmas = measure(load_model("half_tractor"), "instrumented", truth, seed=9, noise=0)
    np.testing.assert_array_equal(channels["defl_left_m"], truth.deflections[:, 0])
    np.testing.assert_array_equal(channels["acc_body_right_mps2"],
                                  truth.corner_accelerations[:, 1])
    zero_map, _ = measure(load_model("half_tractor"), "paper", truth, seed=9,
                          noise={"q1_m": 0.0, "q2_m": 0.0, "theta_rad": 0.0, "acc_z_mps2": 0.0})
    np.testing.assert_array_equal(zero_map["q1_m"], truth.deflections[:, 0])
    np.testing.assert_array_equal(zero_map["acc_z_mps2"], truth.qdd[:, 2])


def test_unknown_suite_raises():
    with pytest.raises(SpecError, match=r"unknown sensor suite 'lidar' for quarter_car; "
                                        r"valid: paper, instrumented"):
        measure(load_model("quarter_car"), "lidar", fake_truth("quarter_car", 10), seed=1)


@pytest.mark.parametrize("kwargs", [
    {"noise": {"z_w_m": 1e-3}},
    {"quantization": {"z_w_m": 1e-3}},
    {"noise": {"z_u_m": 1e-3, "z_w_m": 1e-3}},
])
def test_unknown_channel_raises_listing_the_valid_ones(kwargs):
    with pytest.raises(SpecError, match=r"unknown channel\(s\) \['z_w_m'\].*has: z_u_m, z_s_m"):
        measure(load_model("quarter_car"), "paper", fake_truth("quarter_car", 10), seed=1, **kwargs)


@pytest.mark.parametrize("noise", [-1.0, {"z_s_m": -1e-4}, {"z_s_m": float("nan")}])
def test_bad_sigma_raises(noise):
    with pytest.raises(SpecError, match=r"noise sigma for z_[us]_m must be >= 0"):
        measure(load_model("quarter_car"), "paper", fake_truth("quarter_car", 10), seed=1,
                noise=noise)
