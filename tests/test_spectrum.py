"""Tests of modelgen.metrics.spectrum: PSD, ISO 8608 fit, wavebands, filters, resampling."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from modelgen.errors import DataError, SpecError
from modelgen.metrics import spectrum as sp
from modelgen.metrics.iso8608 import iso8608_class, iso8608_gd0


def iso_road(seed: int, gd_n0: float, length: float = 2000.0, dx: float = 0.05):
    """ISO 8608 road: cosines at n_k = k / length in 0.011..2.83 cycles/m with random phases,
    amplitude sqrt(2 Gd(n_k) dn), Gd(n) = gd_n0 (n / 0.1)^-2, summed by an inverse real FFT."""
    count = int(round(length / dx))
    n = np.arange(count // 2 + 1) / length
    band = (n >= 0.011) & (n <= 2.83)
    amp = np.zeros(n.size)
    amp[band] = np.sqrt(2.0 * gd_n0 * (n[band] / 0.1) ** -2 / length)
    phase = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, n.size)
    return np.arange(count) * dx, np.fft.irfft(amp * np.exp(1j * phase) * count / 2, n=count)


def test_psd_is_a_one_sided_density_in_cubic_metres():
    rng = np.random.default_rng(0)
    x = np.arange(100_000) * 0.1
    z = rng.normal(0.0, 2e-3, x.size)
    psd = sp.displacement_psd(x, z, segment_m=100.0)
    assert psd.n[-1] == pytest.approx(5.0)  # Nyquist of 0.1 m spacing, cycles/m
    inner = psd.g[1:-1]
    assert np.median(inner) == pytest.approx(2 * (2e-3) ** 2 * 0.1, rel=0.05)  # 2 sigma^2 dx
    assert np.trapezoid(psd.g, psd.n) == pytest.approx(z.var(), rel=0.02)


@pytest.mark.parametrize("index, letter", list(enumerate("ABCDEFGH")))
def test_iso_class_recovered(index, letter):
    gd = iso8608_gd0(letter)
    x, z = iso_road(index, gd)
    fit = sp.fit_iso8608(sp.displacement_psd(x, z))
    assert fit.iso_class == letter
    # deterministic amplitudes, random phases: the octave averages scatter by < 0.5 dB
    assert 10 * np.log10(fit.gd_n0 / gd) == pytest.approx(0.0, abs=0.5)
    assert fit.waviness == 2.0 and fit.band == (0.011, 2.83)
    ideal = gd * (fit.octave_centres / 0.1) ** -2
    inner = slice(1, -1)  # the end octaves are half outside the synthesized band
    assert_allclose(10 * np.log10(fit.octave_psd[inner] / ideal[inner]), 0.0, atol=1.0)


def test_class_limits_and_means():
    assert_allclose(sp.OCTAVE_CENTRES[[0, 4, 8]], [0.01104854, 0.1767767, 2.8284271], rtol=1e-6)
    assert [iso8608_class(v * 1e-6) for v in (1, 31.9, 32.1, 127, 129, 131071, 131073, 1e7)] \
        == list("AABBCGHH")
    assert iso8608_gd0("c") == pytest.approx(256e-6)
    with pytest.raises(SpecError, match="class"):
        iso8608_gd0("Z")
    with pytest.raises(DataError, match="positive"):
        iso8608_class(0.0)


@pytest.mark.parametrize("preset, wavelengths", [("po-mo-go", (1.4, 5.6, 22.5)),
                                                 ("lcpc", (1.8, 6.5, 23.0))])
def test_waveband_energy_of_sinusoids(preset, wavelengths):
    x = np.arange(20_000) * 0.05  # 1 km
    amps = (1e-3, 3e-3, 8e-3)
    names = [name for name, _, _ in sp.WAVEBANDS[preset]]
    for wavelength, amp, name in zip(wavelengths, amps, names, strict=True):
        energies = sp.waveband_energies(x, amp * np.sin(2 * np.pi * x / wavelength + 0.3), preset)
        # Parseval: a sinusoid of amplitude A carries A^2 / 2; Hann leakage outside < 0.1 %
        assert energies[name] == pytest.approx(amp**2 / 2, rel=1e-2)
        assert sum(e for k, e in energies.items() if k != name) < 1e-3 * energies[name]
    z = sum(a * np.sin(2 * np.pi * x / w) for w, a in zip(wavelengths, amps, strict=True))
    together = sp.waveband_energies(x, z, preset)
    assert_allclose([together[k] for k in names], np.square(amps) / 2, rtol=1e-2)


def test_custom_bands_and_db_comparison():
    x = np.arange(20_000) * 0.05
    z = 2e-3 * np.sin(2 * np.pi * x / 4.0)
    e = sp.waveband_energies(x, z, [("mine", 3.0, 5.0)])
    assert e["mine"] == pytest.approx(2e-6, rel=1e-2)
    diff = sp.band_difference_db({"PO": 2.0, "MO": 1.0}, {"PO": 1.0, "MO": 1.0})
    assert diff["PO"] == pytest.approx(10 * np.log10(2)) and diff["MO"] == 0.0
    with pytest.raises(DataError, match="missing"):
        sp.band_difference_db({"PO": 1.0}, {"GO": 1.0})
    with pytest.raises(SpecError, match="preset"):
        sp.waveband_energies(x, z, "nope")
    with pytest.raises(SpecError, match="shortest"):
        sp.waveband_energies(x, z, [("bad", 5.0, 3.0)])


def test_zero_phase_bandpass():
    x = np.arange(20_000) * 0.05
    mid = slice(4000, 16000)  # away from the ends
    inside = np.sin(2 * np.pi * x / 5.6)
    out = sp.bandpass(x, inside, 2.8, 11.3)
    assert_allclose(out[mid], inside[mid], atol=1e-6)  # gain 1 at the centre, no phase shift
    edge = sp.bandpass(x, np.sin(2 * np.pi * x / 2.8), 2.8, 11.3)
    assert np.abs(edge[mid]).max() == pytest.approx(0.5, rel=1e-3)  # -6 dB: forward-backward
    for wavelength in (0.7, 45.0):  # two octaves outside: below -60 dB
        far = sp.bandpass(x, np.sin(2 * np.pi * x / wavelength), 2.8, 11.3)
        assert np.abs(far[mid]).max() < 1e-3
    low = sp.bandpass(x, inside + np.sin(2 * np.pi * x / 0.5), wavelength_min=2.0)
    assert_allclose(low[mid], inside[mid], atol=1e-3)
    with pytest.raises(SpecError, match="twice the spacing"):
        sp.bandpass(x, inside, 0.08, 10.0)
    with pytest.raises(SpecError, match="wavelength_min < wavelength_max"):
        sp.bandpass(x, inside, 10.0, 3.0)


def test_spectra_need_regular_sampling():
    x = np.cumsum(np.random.default_rng(1).uniform(0.1, 0.3, 5000))
    z = np.sin(x)
    with pytest.raises(DataError, match="irregular"):
        sp.displacement_psd(x, z)
    grid, zr = sp.resample_regular(x, z, 0.2)
    assert sp.regular_spacing(grid) == pytest.approx(0.2)
    assert_allclose(zr, np.sin(grid), atol=0.3**2 / 8)  # linear interpolation error bound


def profile(x):
    return 5e-3 * np.sin(2 * np.pi * x / 7.0) + 2e-3 * np.sin(2 * np.pi * x / 1.3 + 1.0)


def test_time_distance_round_trip():
    t = np.arange(0.0, 30.0, 1e-3)
    v = 12.0 + 6.0 * np.sin(0.4 * t)  # variable speed, m/s
    s_exact = 12.0 * t + 15.0 * (1 - np.cos(0.4 * t))
    x = np.arange(0.0, 400.0, 0.01)
    in_time = sp.distance_to_time(x, profile(x), t, v)
    assert_allclose(in_time, profile(s_exact), atol=2e-6)  # trapezoid + interpolation errors
    grid, back = sp.time_to_distance(t, in_time, v, 0.01)
    assert grid[0] == 0.0 and grid[-1] <= s_exact[-1] + 1e-6
    assert_allclose(back, profile(grid), atol=5e-6)
    two = sp.time_to_distance(t, np.column_stack([in_time, 2 * in_time]), v, 0.01)[1]
    assert_allclose(two[:, 1], 2 * back)


def test_resampling_with_stops_and_bad_speed():
    t = np.linspace(0.0, 10.0, 1001)
    v = np.where((t > 4) & (t < 6), 0.0, 5.0)  # standing still for two seconds
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    grid, z = sp.time_to_distance(t, profile(s), v, 0.05)
    assert_allclose(z, profile(grid), atol=1e-4)
    with pytest.raises(DataError, match="speed must be >= 0"):
        sp.time_to_distance(t, t, -v, 0.05)
    with pytest.raises(DataError, match="does not move"):
        sp.time_to_distance(t, t, 0 * v, 0.05)
    with pytest.raises(DataError, match="leaves the profile"):
        sp.distance_to_time(np.arange(0.0, 10.0, 0.1), np.zeros(100), t, v)
