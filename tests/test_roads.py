"""Tests of modelgen.world.roads and modelgen.world.obstacles.

Spectral tests use one property of the synthesis: a road of ``length`` L is exactly periodic in
L with lines on n_k = k / L. Sampled over exactly one period, the rectangular-window periodogram
has no leakage and returns each line's power; and a Hann Welch estimate whose segment starts are
spread uniformly over the period (the road wraps, so we sample one period plus one segment) has
the interference between lines less than 16 Welch bins apart cancel exactly (J segment starts,
sum_j exp(2 pi i d j / J) = 0 for 0 < d < J lines), leaving Gd smoothed by the Hann kernel (the
residue, Hann side lobes 16 bins out, is ~1e-4). Deterministic amplitudes then make the
left track's estimate seed-independent; the right track's line powers are random by
construction, so its tests average many seeds with tolerances from the analytic scatter.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
import scipy.special

from modelgen.errors import DataError, SpecError
from modelgen.metrics.iso8608 import ROAD_CLASSES, iso8608_gd0
from modelgen.world.obstacles import CosineBump, Plate, Pothole, SampledProfile, Step
from modelgen.world.roads import (
    DEFAULT_BAND,
    Road,
    iso8608_psd,
    iso8608_rms,
    iso8608_road,
    track_coherence,
)
from modelgen.world.wheels import Wheel, four_wheels, travelled_distance, wheel_inputs

N_LO, N_HI = DEFAULT_BAND


def periodic_welch(road, period, dx, nperseg, tracks=("left", "right")):
    """Samples over one period plus a wrapped segment, and the Welch options that tile it."""
    n = round(period / dx)
    step = nperseg // 16
    assert n % step == 0, "segment starts must tile the period"
    x = np.arange(n + nperseg - step) * dx
    z = road.evaluate(x, tracks, slope=False)[0]
    options = dict(fs=1.0 / dx, window="hann", nperseg=nperseg, noverlap=nperseg - step,
                   detrend=False, axis=0)
    return z, n, options


def test_iso8608_table_and_bounds():
    means = [16e-6 * 4**i for i in range(8)]
    assert [iso8608_gd0(c) for c in ROAD_CLASSES] == pytest.approx(means, rel=1e-15)
    assert iso8608_gd0("c") == iso8608_gd0("C")
    assert iso8608_gd0("B", "lower") == pytest.approx(32e-6, rel=1e-15)
    assert iso8608_gd0("B", "upper") == pytest.approx(128e-6, rel=1e-15)
    assert iso8608_gd0("A", "lower") == 0.0  # ISO 8608's table: class A has no lower limit
    assert iso8608_gd0("H", "upper") == pytest.approx(524288e-6, rel=1e-15)
    # Neighbouring classes share a bound.
    for lo, hi in zip(ROAD_CLASSES[:-1], ROAD_CLASSES[1:], strict=True):
        assert iso8608_gd0(lo, "upper") == pytest.approx(iso8608_gd0(hi, "lower"), rel=1e-15)
    assert iso8608_psd(0.2, "C") == pytest.approx(256e-6 / 4, rel=1e-15)


@pytest.mark.parametrize("road_class", list(ROAD_CLASSES))
def test_psd_matches_iso8608(road_class):
    period, dx, nperseg = 2048.0, 0.05, 16384  # 2 km at 5 cm; Welch segments of 819 m
    gd = []
    for seed in (0, 1):
        z, n, options = periodic_welch(iso8608_road(road_class, period, seed=seed), period, dx,
                                       nperseg, ("left",))
        # One period, rectangular window: each line's power / line spacing. Interior lines
        # (the first and last bins are cut by the band limits) carry int_bin Gd / dn
        # = Gd(n_k) / (1 - (dn / 2 n_k)^2): within 4.4e-4 of Gd(n_k) at n_lo; rtol 1e-3.
        f, p = scipy.signal.periodogram(z[:n, 0], fs=1.0 / dx, window="boxcar", detrend=False)
        k = np.arange(np.ceil(N_LO * period), np.floor(N_HI * period) + 1).astype(int)
        np.testing.assert_allclose(p[k[1:-1]], iso8608_psd(f[k[1:-1]], road_class), rtol=1e-3)
        # Nothing outside the band (round-off only: 1e-20 of the in-band level).
        outside = np.r_[p[1 : k[0]], p[k[-1] + 1 :]]
        assert outside.max() < 1e-20 * p[k].max()
        f, p = scipy.signal.welch(z[:, 0], **{**options, "axis": -1})
        gd.append(p)
    bin_width = f[1]
    # Bins whose Hann main lobe (+-2 bins) lies inside the band: 0.0134 .. 2.8276 cycles/m.
    inside = (f >= N_LO + 2 * bin_width) & (f <= N_HI - 2 * bin_width)
    ratio = np.mean(gd, axis=0)[inside] / iso8608_psd(f[inside], road_class)
    # The criterion is 10 %. What remains here is the Hann kernel's smoothing of the
    # n^-2 curvature (0.7 % at the lowest bins), seed scatter is < 1e-3: we also assert 1.5 %.
    np.testing.assert_allclose(ratio, 1.0, rtol=0.10)
    np.testing.assert_allclose(ratio, 1.0, rtol=0.015)
    np.testing.assert_allclose(gd[0][inside], gd[1][inside], rtol=1e-3)


@pytest.mark.parametrize("road_class", list(ROAD_CLASSES))
def test_left_rms_is_exact(road_class):
    # Over one period on a grid finer than twice the top line, the cosines are orthogonal, so
    # the mean square equals sum a_k^2 / 2 = Gd(n0) n0^2 (1/n_lo - 1/n_hi) up to rounding of
    # ~1e4 summed lines: rtol 1e-9. The mean is zero to the same rounding.
    period, dx = 256.0, 0.05
    x = np.arange(round(period / dx)) * dx
    z = iso8608_road(road_class, period, seed=3).elevation(x, "left")
    sigma = iso8608_rms(road_class)
    assert np.sqrt(np.mean(z**2)) == pytest.approx(sigma, rel=1e-9)
    assert abs(np.mean(z)) < 1e-9 * sigma
    assert sigma**2 == pytest.approx(iso8608_gd0(road_class) * 0.1**2 * (1 / N_LO - 1 / N_HI))


ENSEMBLE = dict(period=512.0, dx=0.1, nperseg=4096, seeds=range(100, 164), width=1.5)


@pytest.fixture(scope="module")
def ensemble():
    """Class C two-track roads over 64 seeds: seed-averaged Welch spectra and per-seed RMS."""
    e = ENSEMBLE
    pxx, pyy, pxy, var = [], [], [], []
    for seed in e["seeds"]:
        road = iso8608_road("C", e["period"], seed=seed, track_width=e["width"])
        z, n, options = periodic_welch(road, e["period"], e["dx"], e["nperseg"])
        f, p = scipy.signal.welch(z, **options)
        _, c = scipy.signal.csd(z[:, 0], z[:, 1], **{**options, "axis": -1})
        pxx.append(p[:, 0])
        pyy.append(p[:, 1])
        pxy.append(c)
        var.append(np.mean(z[:n] ** 2, axis=0))
    lines = np.arange(np.ceil(N_LO * e["period"]), np.floor(N_HI * e["period"]) + 1) / e["period"]
    return dict(f=f, pxx=np.mean(pxx, 0), pyy=np.mean(pyy, 0), pxy=np.mean(pxy, 0),
                var=np.array(var), lines=lines, rho=track_coherence(lines, e["width"]))


def octave_bands(f):
    """Masks of Welch bins in octave bands from n_lo, keeping 2 bins off the band edges.

    Octaves, not thirds: a 512 m road has ~6 lines in the lowest octave, and 64 seeds of it
    give the statistical margins asserted below; third octaves would need ~3x the road.
    """
    inside = (f >= N_LO + 2 * f[1]) & (f <= N_HI - 2 * f[1])
    edges = np.append(N_LO * 2.0 ** np.arange(0, 8), N_HI)  # the last band: 1.408 .. 2.83
    masks = [inside & (f >= a) & (f < b) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    return [(m, (a, b)) for m, a, b in zip(masks, edges[:-1], edges[1:], strict=True) if m.any()]


def band_scatter(e, a, b, per_line_variance):
    """Std of a seed-averaged, Gd-weighted band mean whose per-line terms have that variance."""
    m = (e["lines"] >= a) & (e["lines"] < b)
    w = iso8608_psd(e["lines"][m], "C")
    return np.sqrt(np.sum(w**2 * per_line_variance[m]) / len(ENSEMBLE["seeds"])) / np.sum(w)


def test_right_track_psd_in_expectation(ensemble):
    # Right line powers are a_k^2 (1 + 2 rho s cos(psi - phi)), s = sqrt(1 - rho^2): per-line
    # variance 2 rho^2 s^2. The 10 % tolerance is asserted to be >= 4 sigma of every band.
    e = ensemble
    rho = e["rho"]
    worst = 0.0
    for m, (a, b) in octave_bands(e["f"]):
        sigma = band_scatter(e, a, b, 2 * rho**2 * (1 - rho**2))
        assert 0.10 >= 4 * sigma, (a, b, sigma)
        ratio = e["pyy"][m].sum() / iso8608_psd(e["f"][m], "C").sum()
        worst = max(worst, abs(ratio - 1))
        assert ratio == pytest.approx(1.0, abs=0.10), (a, b)
    assert worst > 0.0


def test_right_track_rms_in_expectation(ensemble):
    e = ensemble
    sigma2 = iso8608_rms("C") ** 2
    # Left: exact per seed (deterministic amplitudes).
    np.testing.assert_allclose(e["var"][:, 0], sigma2, rtol=1e-9)
    # Right: each seed's variance has relative std sqrt(sum p_k^2 2 rho^2 s^2) (p_k the lines'
    # shares of the variance); the seed mean is within 4 of its standard errors.
    lines, rho = e["lines"], e["rho"]
    share = iso8608_psd(lines, "C") / ENSEMBLE["period"] / sigma2
    rel_std = np.sqrt(np.sum(share**2 * 2 * rho**2 * (1 - rho**2)))
    tol = 4 * rel_std / np.sqrt(len(ENSEMBLE["seeds"]))
    assert np.mean(e["var"][:, 1]) == pytest.approx(sigma2, rel=tol)
    assert tol < 0.05  # the test resolves a 5 % variance error (per seed: ~8 % scatter)


def test_coherence_matches_model(ensemble):
    # Expected Welch cross-spectrum = rho(n) Gd(n), real, so the band co-coherence
    # Re(Pxy) / sqrt(Pxx Pyy) estimates the Gd-weighted band mean of rho, and the
    # magnitude-squared coherence |Pxy|^2 / (Pxx Pyy) estimates its square (Welch's MSC is rho^2,
    # not rho). Per line, Re(R L*) / a^2 = rho + s cos(psi - phi): variance s^2 / 2. atol 0.05
    # is asserted to be >= 4 sigma of every band; for the MSC, |d(rho^2)| <= 2 |d rho| + d^2 plus
    # the squared quadrature noise gives 0.11.
    e = ensemble
    rho = e["rho"]
    for m, (a, b) in octave_bands(e["f"]):
        sigma = band_scatter(e, a, b, (1 - rho**2) / 2)
        assert 0.05 >= 4 * sigma, (a, b, sigma)
        gd = iso8608_psd(e["f"][m], "C")
        model = np.sum(gd * track_coherence(e["f"][m], ENSEMBLE["width"])) / np.sum(gd)
        pxx, pyy, pxy = e["pxx"][m].sum(), e["pyy"][m].sum(), e["pxy"][m].sum()
        assert pxy.real / np.sqrt(pxx * pyy) == pytest.approx(model, abs=0.05), (a, b)
        assert abs(pxy) ** 2 / (pxx * pyy) == pytest.approx(model**2, abs=0.11), (a, b)
    # Long waves stay coherent: rho > 0.95 below 0.02 cycles/m (50 m waves) for a 1.5 m track.
    assert track_coherence(0.02, 1.5) > 0.95


def test_coherence_function():
    # x K1(x) at x = 1 from scipy directly, the n = 0 limit, and monotone decay.
    n = 1.0 / (2 * np.pi * 1.5)
    assert track_coherence(n, 1.5) == pytest.approx(scipy.special.k1(1.0), rel=1e-14)
    assert track_coherence(0.0, 1.5) == 1.0
    rho = track_coherence(np.linspace(0, 3, 200), 1.5)
    assert np.all(np.diff(rho) < 0) and rho[-1] < 1e-10


def test_seeds_are_reproducible():
    x = np.linspace(-50.0, 400.0, 2001)
    a, b = iso8608_road("D", 300, seed=7), iso8608_road("D", 300, seed=7)
    assert np.array_equal(a.surface.coefficients, b.surface.coefficients)
    assert np.array_equal(a.evaluate(x)[0], b.evaluate(x)[0])
    assert np.array_equal(a.evaluate(x)[1], b.evaluate(x)[1])
    c = iso8608_road("D", 300, seed=8)
    assert not np.allclose(a.evaluate(x)[0], c.evaluate(x)[0], atol=1e-3 * iso8608_rms("D"))


def test_periodic_and_slope_is_the_derivative():
    road = iso8608_road("C", 200, seed=2)
    x = np.linspace(0.0, 200.0, 4001)
    z, dz = road.evaluate(x)
    # Exactly periodic in its length; the phases differ only by rounding of x + 200 (~3e-14 m
    # times a slope of order 1): atol 1e-12 m.
    np.testing.assert_allclose(road.evaluate(x + 200.0)[0], z, rtol=0, atol=1e-12)
    np.testing.assert_allclose(road.evaluate(x - 1000.0)[0], z, rtol=0, atol=1e-12)
    # Central difference: truncation h^2/6 max|z'''| <= h^2/6 sum |c_k| theta_k^3, rounding
    # ~eps |z| / h; both bounded explicitly.
    h = 1e-5
    s = road.surface
    theta = 2 * np.pi * s.frequencies
    bound = h**2 / 6 * (np.abs(s.coefficients) @ theta**3) + 1e-9
    fd = (road.evaluate(x + h, slope=False)[0] - road.evaluate(x - h, slope=False)[0]) / (2 * h)
    assert np.all(np.abs(fd - dz) <= bound)  # bound is per track, (2,)
    np.testing.assert_array_equal(road.elevation(x, "right"), z[:, 1])
    np.testing.assert_array_equal(road.slope(x, "left"), dz[:, 0])


def test_wheels_are_delayed_by_wheelbase_over_speed():
    road = iso8608_road("C", 500, seed=4).with_obstacles(Plate(0.03, 0.4, 60.0, "right"))
    speed, wheelbase, dt = 20.0, 2.7, 1e-3
    t = np.arange(5000) * dt
    u, du = wheel_inputs(road, four_wheels(wheelbase), t, speed, start=50.0)
    lag = round(wheelbase / speed / dt)  # 135 samples, exactly
    assert lag * dt * speed == pytest.approx(wheelbase, rel=1e-12)
    # Same road points reached through different float sums (x ~ 150 m): atol 1e-12 m, and
    # 1e-12 * speed * (slope ~ 1) for the rates.
    for front, rear in ((0, 2), (1, 3)):
        np.testing.assert_allclose(u[lag:, rear], u[:-lag, front], rtol=0, atol=1e-12)
        np.testing.assert_allclose(du[lag:, rear], du[:-lag, front], rtol=0, atol=1e-10)
    np.testing.assert_allclose(u[:, 0], road.elevation(50.0 + speed * t, "left"), atol=1e-12)
    np.testing.assert_allclose(du[:, 1], speed * road.slope(50.0 + speed * t, "right"),
                               atol=1e-10)


def test_variable_speed():
    road = iso8608_road("B", 400, seed=5)
    t = np.linspace(0.0, 4.0, 4001)
    v = np.interp(t, [0.0, 1.0, 4.0], [10.0, 20.0, 5.0])  # piecewise linear, knots on samples
    x, vs = travelled_distance(t, v)
    # Exact integral of the piecewise-linear speed; trapezoid is exact: rtol 1e-12.
    exact = np.where(t <= 1, 10 * t + 5 * t**2, 15 + 20 * (t - 1) - 2.5 * (t - 1) ** 2)
    np.testing.assert_allclose(x, exact, rtol=1e-12, atol=1e-12)
    # A quadratic speed function is integrated exactly by Simpson's rule.
    x2, _ = travelled_distance(t, lambda tt: 10 + 2 * tt + 0.5 * tt**2, start=3.0)
    np.testing.assert_allclose(x2, 3.0 + 10 * t + t**2 + t**3 / 6, rtol=1e-12)
    wheels = [Wheel("left"), Wheel("left", 2.5)]
    u, du = wheel_inputs(road, wheels, t, v)
    # The rear wheel at time t is where the front wheel was at t - tau, x(t - tau) = x(t) - 2.5:
    # found on the exact x(t) by interpolating its inverse (x is strictly increasing).
    back = np.interp(exact - 2.5, exact, t)
    ok = exact >= 2.5
    front_then = road.elevation(np.interp(back[ok], t, exact), "left")
    np.testing.assert_allclose(u[ok, 1], front_then, rtol=0, atol=1e-9)
    np.testing.assert_allclose(du[:, 0], v * road.slope(exact, "left"), rtol=1e-9, atol=1e-12)
    # Distance domain: the same, with samples given as front-axle positions.
    ud, dud = wheel_inputs(road, wheels, exact, vs, domain="distance")
    np.testing.assert_allclose(ud, u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(dud, du, rtol=0, atol=1e-10)


def test_plate_has_exact_height_and_smooth_edges():
    plate = Plate(0.05, 0.5, 10.0, "left", ramp=0.04)
    road = Road(obstacles=(plate,))
    x = np.linspace(9.0, 11.5, 250001)  # dx = 1e-5 m
    z, dz = road.evaluate(x)
    plateau = (x > 10.0201) & (x < 10.4799)  # off the ramp ends by 1e-4 m, not by rounding
    assert np.all(z[plateau, 0] == 0.05)  # exact, not approximately
    assert np.all(dz[plateau, 0] == 0.0)
    assert np.all(z[:, 1] == 0.0)  # the right track has no plate
    assert np.all(z[(x <= 9.98) | (x >= 10.52), 0] == 0.0)
    # Continuous: steps between samples bounded by max slope * dx = 0.05 pi / (2 * 0.04) * 1e-5.
    assert np.max(np.abs(np.diff(z[:, 0]))) <= 0.05 * np.pi / 0.08 * 1e-5 * (1 + 1e-9)
    # Centred ramps: half height on the nominal edges, area height * length (trapezoid on a
    # 1e-5 m grid of a smooth profile: rtol 1e-8).
    assert road.elevation(np.array([10.0, 10.5]), "left") == pytest.approx([0.025, 0.025])
    assert np.trapezoid(z[:, 0], x) == pytest.approx(0.05 * 0.5, rel=1e-8)
    # On an ISO road the plate adds exactly its height up to one rounding of the sum.
    base = iso8608_road("C", 100, seed=1)
    xs = np.linspace(10.03, 10.47, 101)
    diff = base.with_obstacles(plate).elevation(xs, "left") - base.elevation(xs, "left")
    np.testing.assert_allclose(diff, 0.05, rtol=0, atol=1e-16)


def test_other_obstacles():
    x = np.linspace(0.0, 10.0, 100001)
    bump = CosineBump(0.1, 2.0, 3.0, "right")
    z, dz = Road(obstacles=(bump,)).evaluate(x)
    assert z[:, 1].max() == pytest.approx(0.1, rel=1e-12)
    assert x[np.argmax(z[:, 1])] == pytest.approx(4.0, abs=1e-4)
    assert np.all(z[:, 0] == 0.0)
    hole = Pothole(0.08, 1.0, 2.0, ramp=0.1)
    zh = Road(obstacles=(hole,)).elevation(x, "right")
    assert np.all(zh[(x >= 2.05) & (x <= 2.95)] == -0.08)
    dip = Road(obstacles=(Pothole(0.08, 1.0, 2.0, shape="cosine"),)).elevation(x, "left")
    assert dip.min() == pytest.approx(-0.08, rel=1e-9)
    step = Road(obstacles=(Step(0.02, 5.0, ramp=0.1),))
    zs = step.elevation(x, "left")
    assert np.all(zs[x >= 5.05] == 0.02) and np.all(zs[x <= 4.95] == 0.0)
    # Slopes are the derivatives: central differences with h = 1e-6 m err by O(h^2 z''') where
    # smooth, but by up to h max|z''| / 2 where z'' jumps (ramp ends):
    # 1e-6 * pi^2 * 0.08 / (2 * 0.1^2) / 2 = 2e-5 for the pothole; atol 2.5e-5.
    for road in (Road(obstacles=(bump,)), Road(obstacles=(hole,)), step):
        fd = (road.elevation(x + 1e-6, "right") - road.elevation(x - 1e-6, "right")) / 2e-6
        np.testing.assert_allclose(road.slope(x, "right"), fd, rtol=0, atol=2.5e-5)


def test_sampled_profile_array_and_file(tmp_path):
    prof = SampledProfile(np.array([0.0, 1.0, 3.0]), np.array([0.0, 0.1, -0.1]))
    road = Road(prof)
    z, dz = road.evaluate(np.array([0.5, 1.0, 2.0, 3.0]))
    np.testing.assert_allclose(z[:, 0], [0.05, 0.1, 0.0, -0.1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(dz[:, 1], [0.1, -0.1, -0.1, -0.1], rtol=0, atol=1e-15)
    with pytest.raises(SpecError, match=r"outside its range \[0.0, 3.0\] m"):
        road.elevation(np.array([-0.5]), "left")
    held = Road(SampledProfile(prof.distance, prof.elevation, outside="hold"))
    assert held.evaluate(np.array([-1.0, 4.0]))[0][:, 0].tolist() == [0.0, -0.1]
    assert held.slope(np.array([-1.0, 4.0]), "left").tolist() == [0.0, 0.0]
    path = tmp_path / "profile.csv"
    path.write_text("# measured 2024\ndistance_m, elevation_m\n0, 0.0\n0.5, 0.01  # kerb\n"
                    "\n1.0, 0.0\n")
    from_file = SampledProfile.from_file(path)
    assert from_file.elevation[:, 0].tolist() == [0.0, 0.01, 0.0]
    assert Road(from_file).elevation(0.25, "right") == pytest.approx(0.005, abs=1e-15)
    two = tmp_path / "two.txt"
    two.write_text("x left right\n0 0 1\n2 2 3\n")
    assert Road(SampledProfile.from_file(two)).elevation(1.0, "right") == pytest.approx(2.0)


@pytest.mark.parametrize(("text", "match"), [
    ("0 0\n1 abc\n", r"bad\.txt line 2: cannot read 'abc' as a number"),
    ("head\nhead2\n0 0\n", r"bad\.txt line 2: cannot read 'head2' as a number"),
    ("0 0\n1 1 1\n", r"bad\.txt line 2: expected 2 columns, found 3"),
    ("0 0\n0 1\n", r"bad\.txt line 2: distance 0 m repeats 0 m on line 1"),
    ("0 0\n1 nan\n", r"bad\.txt line 2: elevation is nan"),
    ("# nothing\n0 0\n", r"bad\.txt: only one data row"),
    ("0 0 0 0\n1 1 1 1\n", r"bad\.txt: 4 columns; a road file has"),
])
def test_bad_profile_files(tmp_path, text, match):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(DataError, match=match):
        SampledProfile.from_file(path)


@pytest.mark.parametrize(("call", "match"), [
    (lambda: iso8608_road("I", 100, seed=0), r"road class 'I' unknown; valid: A-H"),
    (lambda: iso8608_gd0("AB"), r"road class 'AB' unknown"),
    (lambda: iso8608_gd0("C", "median"), r"level 'median' unknown; valid: 'mean'"),
    (lambda: iso8608_road("a", 100, seed=0, level="lower"), r"class A has no lower bound"),
    (lambda: iso8608_road("C", 0.0, seed=0), r"length \[m\] must be a finite number > 0, got 0.0"),
    (lambda: iso8608_road("C", -5, seed=0), r"length \[m\] must be .* > 0, got -5"),
    (lambda: iso8608_road("C", 0.3, seed=0), r"holds no line .* valid: length >= "),
    (lambda: iso8608_road("C", 2e6, seed=0), r"needs 5638001 lines .* valid: at most 4194304"),
    (lambda: iso8608_road("C", 100, seed=-1), r"seed must be a non-negative int, got -1"),
    (lambda: iso8608_road("C", 100, seed=1.5), r"seed must be a non-negative int"),
    (lambda: iso8608_road("C", 100, seed=0, band=(0.0, 2.0)), r"band \(0.0, 2.0\) invalid"),
    (lambda: iso8608_road("C", 100, seed=0, band=(2.0, 1.0)), r"valid: 0 < n_lo < n_hi"),
    (lambda: iso8608_rms("C", band=(0.1,)), r"band \(0.1,\) must be two numbers"),
    (lambda: iso8608_road("C", 100, seed=0, track_width=0), r"track_width \[m\] must be .* > 0"),
    (lambda: Road().elevation(1.0, "middle"), r"unknown track 'middle'; valid: 'left', 'right'"),
    (lambda: Plate(0.1, 1.0, 0.0, track="center"), r"unknown track 'center'.*'both'"),
    (lambda: Plate(0.1, 0.01, 0.0), r"Plate.ramp=0.05 m is longer than Plate.length=0.01"),
    (lambda: Plate(0.1, 0.0, 0.0), r"Plate.length \[m\] must be a finite number > 0"),
    (lambda: Pothole(-0.1, 1.0, 0.0), r"Pothole.depth \[m\] must be a finite number > 0"),
    (lambda: Road(obstacles=("plate",)), r"not an obstacle: 'plate'"),
    (lambda: Road().sample(0.0, 10.0), r"dx \[m\] must be a finite number > 0, got 0.0"),
    (lambda: Road().sample(0.1, -1.0), r"length \[m\] must be a finite number > 0, got -1.0"),
    (lambda: Wheel("left", -1.0), r"Wheel.offset=-1.0 m is ahead of the front axle"),
    (lambda: four_wheels(0.0), r"wheelbase \[m\] must be a finite number > 0"),
    (lambda: wheel_inputs(Road(), four_wheels(2.5), [0, 1], 0.0), r"speed must be .* > 0 m/s; "
     r"got 0.0 at t=0.0"),
    (lambda: wheel_inputs(Road(), four_wheels(2.5), [0, 1], [5, -1]), r"got -1.0 at t=1.0"),
    (lambda: wheel_inputs(Road(), four_wheels(2.5), [0, 1], [5, 5, 5]), r"speed has shape"),
    (lambda: wheel_inputs(Road(), four_wheels(2.5), [0, 1, 1], 5.0),
     r"t sample spacing must be > 0: t\[2\]=1.0 follows t\[1\]=1.0"),
    (lambda: wheel_inputs(Road(), [("rear", 0.0)], [0, 1], 5.0), r"unknown track 'rear'"),
    (lambda: wheel_inputs(Road(), [], [0, 1], 5.0), r"wheels is empty"),
    (lambda: wheel_inputs(Road(), [Wheel("left")], [0, 1], 5.0, domain="space"),
     r"domain='space' unknown; valid: 'time', 'distance'"),
])
def test_bad_inputs_raise(call, match):
    with pytest.raises(SpecError, match=match):
        call()


def test_bad_profile_arrays():
    with pytest.raises(DataError, match=r"increase strictly; sample 1 \(0.0 m\) follows 0.0 m"):
        SampledProfile(np.array([0.0, 0.0]), np.zeros(2))
    with pytest.raises(DataError, match=r"elevation must have shape \(3,\) or \(3, 2\)"):
        SampledProfile(np.arange(3.0), np.zeros((3, 3)))
    with pytest.raises(DataError, match=r"sample 1 is not finite"):
        SampledProfile(np.arange(3.0), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(SpecError, match=r"outside='clamp' unknown; valid: 'error', 'hold'"):
        SampledProfile(np.arange(3.0), np.zeros(3), outside="clamp")


def test_spec_errors_are_value_errors():
    with pytest.raises(ValueError, match="road class 'z'"):
        iso8608_gd0("z")


def test_evaluation_is_chunked():
    # 50 000 points x 2 tracks span several evaluation chunks (speed is a benchmark matter).
    road = iso8608_road("C", 2000, seed=0)
    x = np.random.default_rng(1).uniform(0.0, 2000.0, 50_000)
    z, dz = road.evaluate(x)
    assert z.shape == dz.shape == (50_000, 2)
    # Chunking does not change results beyond rounding: one point at a time vs the batch.
    single = np.array([road.evaluate(xi)[0] for xi in x[:20]])
    np.testing.assert_allclose(single, z[:20], rtol=0, atol=1e-14)
