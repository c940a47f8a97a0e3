"""Tests of modelgen.metrics.iri: published matrices, closed forms, ISO roads, real profiles."""

from __future__ import annotations

import numpy as np
import pytest
from _shared import data_file
from numpy.testing import assert_allclose
from scipy.integrate import quad

from modelgen.errors import DataError, SpecError
from modelgen.io.profile_text import ProfileWarning
from modelgen.metrics import iri

V = 80.0 / 3.6
N0 = 0.1


def golden_gain(wavelength: float) -> float:
    """|H|: road elevation -> suspension velocity z_s' - z_u' of the golden car at V / wavelength.

    Solved here from the two equations of motion in the frequency domain, independently of the
    module's state-space code.
    """
    w = 2 * np.pi * V / wavelength
    k1, k2, c, mu = 653.0, 63.3, 6.0, 0.15
    m = np.array([[-w**2 + 1j * w * c + k2, -(1j * w * c + k2)],
                  [-(1j * w * c + k2), -mu * w**2 + 1j * w * c + k2 + k1]])
    zs, zu = np.linalg.solve(m, [0.0, k1])
    return float(abs(1j * w * (zs - zu)))


def assert_printed(value: float, text: str) -> None:
    """``value`` equals the printed number ``text`` to every printed digit (half a last unit)."""
    decimals = len(text.split(".")[1])
    assert abs(value - float(text)) <= 0.5 * 10.0**-decimals * (1 + 1e-9), (value, text)


def iso_road(seed: int, gd_n0: float, length: float = 1000.0, dx: float = 0.05):
    """ISO 8608 road: cosines at n_k = k / length in 0.011..2.83 cycles/m, random phases.

    Amplitudes sqrt(2 Gd(n_k) dn) with Gd(n) = gd_n0 (n / 0.1)^-2, summed by an inverse real FFT
    (each sample is exactly the sum of the cosines).
    """
    count = int(round(length / dx))
    n = np.arange(count // 2 + 1) / length
    band = (n >= 0.011) & (n <= 2.83)
    amp = np.zeros(n.size)
    amp[band] = np.sqrt(2.0 * gd_n0 * (n[band] / N0) ** -2 / length)
    phase = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, n.size)
    return np.arange(count) * dx, np.fft.irfft(amp * np.exp(1j * phase) * count / 2, n=count)


def random_profile(seed: int, n: int, spacing=0.25, irregular=False):
    rng = np.random.default_rng(seed)
    steps = rng.uniform(0.2, 1.0, n - 1) * spacing if irregular else np.full(n - 1, spacing)
    x = np.concatenate([[0.0], np.cumsum(steps)])
    return x, np.cumsum(rng.normal(0.0, 1e-3, n))


#: ST row 4 and PR at dx = 0.25 m from the exact matrix exponential in 30-digit arithmetic (mpmath).
EXACT_ST4 = [3.335012888510614, 0.3376467246474354, -39.12763491806536, 0.4347563972631704]
EXACT_PR = [0.005476205586607676, 1.388776591996592, 0.2275968780893942, 35.79262202955474]


def test_matrices_equal_the_matrix_exponential_in_30_digits():
    st, pr = iri.golden_car_matrices(0.25)
    assert_allclose(st[3], EXACT_ST4, rtol=1e-12)  # double-precision expm: 1e-12 is ample
    assert_allclose(pr, EXACT_PR, rtol=1e-12)


def test_published_matrices_at_quarter_metre():
    """The ASTM E1926 / Sayers table: ST row 4 and PR.

    Four entries agree to every printed digit. The other four differ from the exact matrix
    exponential (30 digits, above) in their last printed digits: ST[3,2] -39.12762 (exact
    -39.1276349), PR[0] 0.005476107 (0.0054762056), PR[1] 1.388776 (1.3887766), PR[2] 0.2275968
    (0.2275969); the table carries a relative error up to 1.8e-5 there, so those are checked to
    2e-5 relative.
    """
    st, pr = iri.golden_car_matrices(0.25)
    printed_st4 = ["3.335013", "0.3376467", "-39.12762", "0.4347564"]
    printed_pr = ["0.005476107", "1.388776", "0.2275968", "35.79262"]
    for value, text in [(st[3, 0], printed_st4[0]), (st[3, 1], printed_st4[1]),
                        (st[3, 3], printed_st4[3]), (pr[3], printed_pr[3])]:
        assert_printed(value, text)
    assert_allclose(st[3], [float(t) for t in printed_st4], rtol=2e-5)
    assert_allclose(pr, [float(t) for t in printed_pr], rtol=2e-5)


def test_states_match_step_by_step_expm():
    """Samples rule on a regular profile == the ASTM loop X <- ST X + PR s (same arithmetic)."""
    x, z = random_profile(1, 2001)
    st, pr = iri.golden_car_matrices(0.25)
    s0 = (np.interp(11.0, x, z) - z[0]) / 11.0
    state, acc = np.array([s0, 0.0, s0, 0.0]), []
    for s in np.diff(z) / 0.25:
        state = st @ state + pr * s
        acc.append(abs(state[0] - state[2]))
    expected = 1000 * np.asarray(acc).reshape(5, 400).mean(axis=1)
    res = iri.iri_segments(x, z, 100.0, integration="samples")
    assert_allclose(res.iri_m_per_km, expected, rtol=1e-10)  # rounding of 2000 steps


def test_irregular_states_match_expm_per_interval():
    x, z = random_profile(2, 400, irregular=True)
    a, b = iri.golden_car_system()
    from scipy.linalg import expm

    s0 = (np.interp(x[0] + 11.0, x, z) - z[0]) / 11.0
    state, total = np.array([s0, 0.0, s0, 0.0]), 0.0
    for dx, s in zip(np.diff(x), np.diff(z) / np.diff(x), strict=True):
        st = expm(a * dx / V)
        state = st @ state + np.linalg.solve(a, (st - np.eye(4)) @ b) * s
        total += abs(state[0] - state[2]) * dx
    value = iri.international_roughness_index(x, z, integration="samples", moving_average=False)
    assert value == pytest.approx(1000 * total / (x[-1] - x[0]), rel=1e-10)


def test_exact_integral_does_not_depend_on_the_grid():
    """Inserting samples on the same interpolant changes neither the input nor the exact IRI."""
    x, z = random_profile(3, 300, irregular=True)
    fine = np.sort(np.concatenate([x, np.random.default_rng(4).uniform(x[0], x[-1], 3000)]))
    for ma in (False, True):
        a = iri.iri_segments(x, z, 20.0, moving_average=ma)
        b = iri.iri_segments(fine, np.interp(fine, x, z), 20.0, moving_average=ma)
        assert_allclose(b.iri_m_per_km, a.iri_m_per_km, rtol=1e-9)  # rounding only


def test_samples_rule_converges_to_exact_integral():
    x, z = random_profile(5, 200, irregular=True)
    fine = np.linspace(x[0], x[-1], 200 * (x.size - 1) + 1)
    exact = iri.international_roughness_index(x, z, moving_average=False)
    dense = iri.international_roughness_index(fine, np.interp(fine, x, z), moving_average=False,
                                              integration="samples")
    assert dense == pytest.approx(exact, rel=1e-3)  # right-endpoint rule, spacing 1.25 mm


@pytest.mark.parametrize("wavelength, printed_ma, printed_raw",
                         [(2.0, "2.98885", "3.06708"), (10.0, "0.50336", "0.50387"),
                          (15.4, "0.39855", "0.39872")])
@pytest.mark.parametrize("moving_average", [True, False])
def test_sinusoid_steady_state(wavelength, printed_ma, printed_raw, moving_average):
    amplitude = 1e-3
    expected = 2 / np.pi * golden_gain(wavelength) * amplitude * 1000 / V
    if moving_average:
        expected *= abs(np.sinc(0.25 / wavelength))
    assert_printed(expected, printed_ma if moving_average else printed_raw)
    length = round(1000 / (wavelength / 2)) * wavelength / 2  # whole half-periods of |sin|
    x = np.arange(int(round((200 + length) / 0.05)) + 1) * 0.05
    res = iri.iri_segments(x, amplitude * np.sin(2 * np.pi * x / wavelength), length, start=200.0,
                           moving_average=moving_average)
    # 0.3 %: linear interpolation between 0.05 m samples costs 0.2 % at 2 m wavelength
    assert res.iri_m_per_km[0] == pytest.approx(expected, rel=3e-3)


def test_moving_average_by_default_below_quarter_metre():
    x, z = random_profile(6, 500, spacing=0.05)
    assert iri.iri_segments(x, z, 20.0).moving_average
    x, z = random_profile(6, 500, spacing=0.25)
    assert not iri.iri_segments(x, z, 20.0).moving_average


def gaussian_coefficient(moving_average: bool) -> float:
    """IRI / sqrt(Gd(n0)) of a Gaussian road with w = 2 over 0.011..2.83: 1000 sqrt(2/pi) sigma."""
    def integrand(n):
        ma = np.sinc(0.25 * n) ** 2 if moving_average else 1.0
        return (golden_gain(1 / n) / V) ** 2 * (n / N0) ** -2 * ma
    return 1000 * np.sqrt(2 / np.pi) * np.sqrt(quad(integrand, 0.011, 2.83, limit=400)[0])


@pytest.mark.parametrize("moving_average, coefficient", [(True, 543.0), (False, 555.0)])
def test_iso_roads_mean_iri(moving_average, coefficient):
    assert gaussian_coefficient(moving_average) == pytest.approx(coefficient, abs=0.5)
    gd = 256e-6  # class C
    values = [iri.international_roughness_index(*iso_road(seed, gd), moving_average=moving_average)
              for seed in range(16)]
    # the 1 km IRI varies by 0.6 % between seeds: 1 % on the mean of 16 is about 7 standard errors
    assert np.mean(values) == pytest.approx(coefficient * np.sqrt(gd), rel=0.01)


PUBLISHED_P1 = [3.29852, 2.44211, 3.55511, 4.08554, 2.70789]


def load(name):
    data = np.loadtxt(data_file(f"iri/{name}"))
    return data[:, 0], data[:, 1]


def test_profile_1_as_published():
    x, z = load("profile_1.txt")
    res = iri.iri_segments(x, z, 100.0, start=478.0, integration="samples")
    assert_allclose(res.start_m, [478, 578, 678, 778, 878])
    assert_allclose(res.end_m, [578, 678, 778, 878, 978])
    assert not res.moving_average
    # the published code starts from the slope over 0.5 s (11.1 m) rather than 11 m: 4e-5 m/km
    assert_allclose(res.iri_m_per_km, PUBLISHED_P1, rtol=0, atol=1e-4)


def exact_p1():
    x, z = load("profile_1.txt")
    return iri.iri_segments(x, z, 100.0, start=478.0, integration="exact")


def test_profile_1_exact_integral():
    x, z = load("profile_1.txt")
    res = exact_p1()
    # Independent check: the sample sum converges to the integral as the spacing shrinks (the
    # piecewise-linear profile refined 64 times, 3.9 mm; first-order rule, error ~ 1e-4).
    fine = np.linspace(x[0], x[-1], 64 * (x.size - 1) + 1)
    dense = iri.iri_segments(fine, np.interp(fine, x, z), 100.0, start=478.0,
                             moving_average=False, integration="samples")
    assert_allclose(res.iri_m_per_km, dense.iri_m_per_km, rtol=1e-3)
    assert_allclose(res.iri_m_per_km, PUBLISHED_P1, rtol=5e-3)  # the sum over 0.25 m samples
    assert res.overall_m_per_km == pytest.approx(np.mean(PUBLISHED_P1), rel=5e-4)


def test_profile_2_irregular_without_resampling():
    x1, z1 = load("profile_1.txt")
    x2, z2 = load("profile_2.txt")
    with pytest.warns(ProfileWarning, match="exceed 0.25 m"):
        res = iri.iri_segments(x2, z2, 100.0, start=478.0)
    assert not res.moving_average  # mean spacing 0.25 m, like profile_1
    # profile_2 is profile_1's interpolant at other positions, rounded to 0.1 mm: same IRI
    with pytest.warns(ProfileWarning):
        remade = iri.iri_segments(x2, np.round(np.interp(x2, x1, z1), 4), 100.0)
    assert_allclose(res.iri_m_per_km, remade.iri_m_per_km, atol=2e-3)
    # ... but it has lost profile_1's vertices, the short waves: 4-6 % lower
    exact1 = exact_p1().iri_m_per_km
    ratio = res.iri_m_per_km / exact1
    assert np.all((ratio > 0.93) & (ratio < 0.97))
    # and profile_1 on the union of both grids is profile_1: the irregular solution is exact
    # (the irregular path on the union grid against the regular path on profile_1's own grid)
    both = np.union1d(x1, x2)
    union = iri.iri_segments(both, np.interp(both, x1, z1), 100.0, start=478.0,
                             moving_average=False)
    assert union.integration == "exact"
    assert_allclose(union.iri_m_per_km, exact1, atol=1e-6)


def test_segments_are_windows_on_one_run():
    x, z = random_profile(7, 4001)
    whole = iri.iri_segments(x, z, 20.0)
    assert whole.iri_m_per_km.size == 50
    assert whole.overall_m_per_km == pytest.approx(whole.iri_m_per_km.mean(), rel=1e-12)
    later = iri.iri_segments(x, z, 20.0, start=100.0)
    assert_allclose(later.iri_m_per_km, whole.iri_m_per_km[5:], rtol=1e-12)
    halves = iri.iri_segments(x, z, 10.0).iri_m_per_km
    overlap = iri.iri_segments(x, z, 20.0, step=10.0)
    assert_allclose(overlap.start_m, np.arange(99) * 10.0)
    assert_allclose(overlap.iri_m_per_km, 0.5 * (halves[:-1] + halves[1:]), rtol=1e-12)
    odd = iri.iri_segments(x, z, 30.0, start=3.3)  # boundaries between samples, partial end
    assert odd.end_m[-1] <= x[-1] and odd.iri_m_per_km.size == 33


def test_half_car_and_mean_roughness_index():
    x, left = random_profile(8, 2001)
    _, right = random_profile(9, 2001)
    hri = iri.half_car_roughness_index(x, left, right, 100.0)
    mri = iri.mean_roughness_index(x, left, right, 100.0)
    assert_allclose(hri.iri_m_per_km, iri.iri_segments(x, (left + right) / 2, 100.0).iri_m_per_km)
    one, two = (iri.iri_segments(x, t, 100.0).iri_m_per_km for t in (left, right))
    assert_allclose(mri.iri_m_per_km, (one + two) / 2)
    assert np.all(hri.iri_m_per_km <= mri.iri_m_per_km)  # |a + b| / 2 <= (|a| + |b|) / 2
    same = iri.half_car_roughness_index(x, left, left, 100.0).iri_m_per_km
    assert_allclose(same, one, rtol=1e-12)


@pytest.mark.parametrize("change, match", [
    (lambda x, z: (x[::-1], z), "below"),
    (lambda x, z: (np.r_[x[:5], x[4:]], np.r_[z[:5], z[4:]]), "repeats"),
    (lambda x, z: (x, np.where(np.arange(x.size) == 7, np.nan, z)), "non-finite"),
    (lambda x, z: (x[:300], z[:300]), "shorter than one 100"),
    (lambda x, z: (x[:40], z[:40]), "11 m"),
    (lambda x, z: (x, z[:-1]), "equal length"),
])
def test_bad_profiles(change, match):
    x, z = random_profile(10, 1000)
    with pytest.raises(DataError, match=match):
        iri.iri_segments(*change(x, z), 100.0)


@pytest.mark.parametrize("options, match", [
    ({"segment_length": 0.0}, "positive"), ({"step": -1.0}, "positive"),
    ({"start": -5.0}, "outside"), ({"integration": "simpson"}, "integration"),
])
def test_bad_options(options, match):
    x, z = random_profile(11, 1000)
    with pytest.raises(SpecError, match=match):
        iri.iri_segments(x, z, **options)


def test_sparse_sampling_warns_and_computes():
    x, z = random_profile(12, 400, spacing=0.5)
    with pytest.warns(ProfileWarning, match="ASTM E1926"):
        value = iri.international_roughness_index(x, z)
    assert np.isfinite(value) and value > 0


def test_flat_sloped_and_gapped_profiles():
    x = np.arange(4001) * 0.25
    assert iri.international_roughness_index(x, np.zeros(x.size)) == 0.0
    assert iri.international_roughness_index(x, 5.0 + 0.03 * x) < 1e-9  # steady state on a grade
    _, z = random_profile(13, 4001)
    gapped = np.where(x <= 500.0, x, x + 5000.0)  # 5 km without samples: the car settles
    with pytest.warns(ProfileWarning):
        res = iri.iri_segments(gapped, z, 100.0)  # irregular: the default is the exact integral
    regular = iri.iri_segments(x[:2001], z[:2001], integration="exact")
    assert_allclose(res.iri_m_per_km[:5], regular.iri_m_per_km)
    assert res.iri_m_per_km.size == 60 and np.all(np.isfinite(res.iri_m_per_km))


def test_default_is_astm_on_regular_and_exact_on_irregular_spacing():
    x, z = load("profile_1.txt")
    default = iri.iri_segments(x, z, 100.0, start=478.0)
    assert default.integration == "samples"
    assert_allclose(default.iri_m_per_km,
                    iri.iri_segments(x, z, 100.0, start=478.0,
                                     integration="samples").iri_m_per_km, rtol=0, atol=0)
    x2, z2 = load("profile_2.txt")
    with pytest.warns(ProfileWarning, match="exceed 0.25 m"):
        assert iri.iri_segments(x2, z2, 100.0, start=478.0).integration == "exact"
