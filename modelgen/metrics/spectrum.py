"""Displacement spectra, ISO 8608 classes, wavebands and distance-domain filtering of profiles.

Spectra are one-sided displacement PSDs in the distance domain: spatial frequency n [cycles/m],
density G(n) [m^2 / (cycles/m) = m^3], so that the elevation variance is the integral of G dn.

ISO 8608 fit: G_d(n) = G_d(n0) (n / n0)^-w with n0 = 0.1 cycles/m and w = 2, fitted in log-log by
least squares over 0.011 <= n <= 2.83 cycles/m. The points of the fit are octave bands (centres
sqrt(2) 2^k, k = -7..1: 0.0110 ... 2.83 cycles/m, limits centre / sqrt(2) .. centre sqrt(2),
clipped to the fit range), each the mean of G(n) (n / n0)^w over the Welch bins in the band; the
logarithm is taken after this averaging, which keeps the fit free of the bias of log-averaging
noisy periodogram bins and weights every octave equally. The class letter follows the ISO 8608
limits on G_d(n0): A below 32e-6 m^3, then a factor 4 per class, H from 131072e-6 m^3 (geometric
class means 16e-6, 64e-6, ..., 262144e-6 m^3).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal
from scipy.integrate import cumulative_trapezoid

from modelgen.errors import DataError, SpecError
from modelgen.io.profile_text import as_profile
from modelgen.metrics.iso8608 import ISO_BAND, N0, iso8608_class

OCTAVE_CENTRES = np.sqrt(2.0) * 2.0 ** np.arange(-7, 2)  #: cycles/m, 0.0110 ... 2.83

#: Waveband presets, (name, shortest wavelength m, longest wavelength m): short/medium/long waves.
WAVEBANDS: dict[str, tuple[tuple[str, float, float], ...]] = {
    "po-mo-go": (("PO", 0.7, 2.8), ("MO", 2.8, 11.3), ("GO", 11.3, 45.0)),
    "lcpc": (("PO", 1.0, 3.3), ("MO", 3.3, 13.0), ("GO", 13.0, 40.0)),
}


@dataclass(frozen=True)
class Psd:
    """One-sided displacement PSD: ``n`` (K,) [cycles/m] and ``g`` (K,) [m^3]."""

    n: np.ndarray
    g: np.ndarray


@dataclass(frozen=True)
class Iso8608Fit:
    """ISO 8608 fit of a displacement PSD.

    ``gd_n0`` G_d(n0) [m^3]; ``iso_class`` the letter A..H; ``waviness`` the fixed exponent w;
    ``band`` the fit range [cycles/m]; ``octave_centres`` (9,) [cycles/m] and ``octave_psd`` (9,)
    the mean PSD in each ISO octave band [m^3] (NaN when a band holds no bin).
    """

    gd_n0: float
    iso_class: str
    waviness: float
    band: tuple[float, float]
    octave_centres: np.ndarray
    octave_psd: np.ndarray


def regular_spacing(distance, what: str = "profile") -> float:
    """The sample spacing [m] of a regularly sampled distance array (N,), else DataError."""
    x = np.asarray(distance, dtype=float)
    dx = np.diff(x)
    step = (x[-1] - x[0]) / dx.size
    if np.max(np.abs(dx - step)) > 1e-6 * step:
        raise DataError(f"{what}: sampling is irregular (spacing {dx.min():.6g} to "
                        f"{dx.max():.6g} m); resample it first (resample_regular)")
    return float(step)


def resample_regular(distance, elevation, spacing: float | None = None):
    """Linear interpolation on a regular grid from the first sample (default: mean spacing) [m]."""
    x, z = as_profile(distance, elevation)
    step = (x[-1] - x[0]) / (x.size - 1) if spacing is None else float(spacing)
    if not step > 0:
        raise SpecError(f"spacing must be positive, got {spacing} m")
    grid = x[0] + step * np.arange(int(np.floor((x[-1] - x[0]) / step + 1e-9)) + 1)
    return grid, np.interp(grid, x, z)


def displacement_psd(distance, elevation, *, segment_m: float | None = None,
                     overlap: float = 0.5) -> Psd:
    """Welch estimate of the one-sided displacement PSD (Hann window, linear detrend).

    Parameters
    ----------
    distance, elevation : array_like, shape (N,)
        Regularly sampled profile [m].
    segment_m : float, optional
        Welch segment length [m]; default the power of two of samples reaching 4 / 0.011 m
        (364 m), or the whole profile when shorter.
    overlap : float
        Segment overlap fraction.

    Returns
    -------
    Psd
        ``n`` [cycles/m] from 0 to the Nyquist frequency, ``g`` [m^3].
    """
    x, z = as_profile(distance, elevation)
    dx = regular_spacing(x)
    if segment_m is None:
        nper = int(2 ** np.ceil(np.log2(4.0 / ISO_BAND[0] / dx)))
    else:
        nper = int(round(float(segment_m) / dx))
    nper = max(2, min(nper, x.size))
    n, g = signal.welch(z, fs=1.0 / dx, window="hann", nperseg=nper,
                        noverlap=int(overlap * nper), detrend="linear", scaling="density")
    return Psd(n, g)


def octave_bands(psd: Psd, centres=OCTAVE_CENTRES, band: tuple[float, float] | None = None,
                 waviness: float = 0.0) -> np.ndarray:
    """Mean of ``G(n) (n / N0)^waviness`` over the bins of each octave band (clipped to ``band``).

    With ``waviness=0`` these are the ISO 8608 octave-band PSD values [m^3]; NaN for empty bands.
    """
    centres = np.asarray(centres, dtype=float)
    lo, hi = centres / np.sqrt(2.0), centres * np.sqrt(2.0)
    if band is not None:
        lo, hi = np.maximum(lo, band[0]), np.minimum(hi, band[1])
    out = np.full(centres.size, np.nan)
    weighted = psd.g * (np.where(psd.n > 0, psd.n, np.inf) / N0) ** waviness
    for i, (a, b) in enumerate(zip(lo, hi, strict=True)):
        sel = (psd.n >= a) & (psd.n < b)
        if sel.any():
            out[i] = weighted[sel].mean()
    return out


def fit_iso8608(psd: Psd, *, band: tuple[float, float] = ISO_BAND,
                waviness: float = 2.0) -> Iso8608Fit:
    """Fit G_d(n0) with fixed waviness over ``band`` [cycles/m] and classify (see module doc)."""
    inside = (OCTAVE_CENTRES >= band[0] * (1 - 1e-3)) & (OCTAVE_CENTRES <= band[1] * (1 + 1e-3))
    levels = octave_bands(psd, OCTAVE_CENTRES[inside], band, waviness)
    levels = levels[np.isfinite(levels) & (levels > 0)]
    if levels.size == 0:
        raise DataError(f"no PSD bins between {band[0]} and {band[1]} cycles/m; the profile is "
                        f"too short or too coarse for an ISO 8608 fit")
    gd = float(np.exp(np.mean(np.log(levels))))
    return Iso8608Fit(gd, iso8608_class(gd), waviness, band, OCTAVE_CENTRES.copy(),
                      octave_bands(psd))


def _bands(bands) -> tuple[tuple[str, float, float], ...]:
    if isinstance(bands, str):
        if bands not in WAVEBANDS:
            raise SpecError(f"unknown waveband preset {bands!r}; choose one of {list(WAVEBANDS)}")
        return WAVEBANDS[bands]
    out = tuple((str(name), float(a), float(b)) for name, a, b in bands)
    for name, a, b in out:
        if not 0 < a < b:
            raise SpecError(f"waveband {name}: need 0 < shortest < longest wavelength, got "
                            f"{a}, {b} m")
    return out


def waveband_energies(distance, elevation,
                      bands: str | Sequence[tuple[str, float, float]] = "po-mo-go"
                      ) -> dict[str, float]:
    """Elevation variance [m^2] in each waveband (wavelength limits in m).

    The integral of the Hann-windowed, linearly detrended periodogram of the whole profile over
    1 / longest <= n < 1 / shortest: by Parseval the variance of the band's content (a sinusoid
    of amplitude A inside a band contributes A^2 / 2).
    """
    x, z = as_profile(distance, elevation)
    dx = regular_spacing(x)
    n, g = signal.periodogram(z, fs=1.0 / dx, window="hann", detrend="linear", scaling="density")
    dn = n[1] - n[0]
    return {name: float(g[(n >= 1.0 / b) & (n < 1.0 / a)].sum() * dn)
            for name, a, b in _bands(bands)}


def band_difference_db(estimate: Mapping[str, float],
                       reference: Mapping[str, float]) -> dict[str, float]:
    """Per band 10 log10(estimate / reference) [dB] for the bands of ``reference``."""
    out = {}
    for name, ref in reference.items():
        if name not in estimate:
            raise DataError(f"band {name!r} is missing from the estimate ({list(estimate)})")
        if not (ref > 0 and estimate[name] > 0):
            raise DataError(f"band {name!r}: energies must be positive, got {estimate[name]} and "
                            f"{ref} m^2")
        out[name] = float(10.0 * np.log10(estimate[name] / ref))
    return out


def bandpass(distance, elevation, wavelength_min: float | None = None,
             wavelength_max: float | None = None, *, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth filter in the distance domain, shape (N,) [m].

    Keeps wavelengths between ``wavelength_min`` and ``wavelength_max`` [m] (either may be None
    for a high- or low-pass). Forward-backward filtering (``sosfiltfilt``): no phase shift, gain
    squared, so the cut-offs are the -6 dB points of the result.
    """
    x, z = as_profile(distance, elevation)
    dx = regular_spacing(x)
    lo = None if wavelength_max is None else 1.0 / float(wavelength_max)
    hi = None if wavelength_min is None else 1.0 / float(wavelength_min)
    if hi is not None and not hi < 0.5 / dx:
        raise SpecError(f"shortest wavelength {wavelength_min} m must exceed twice the spacing "
                        f"({2 * dx:g} m)")
    if lo is not None and hi is not None and not lo < hi:
        raise SpecError(f"need wavelength_min < wavelength_max, got {wavelength_min}, "
                        f"{wavelength_max} m")
    if lo is None and hi is None:
        return z.copy()
    kind, cut = ("bandpass", [lo, hi]) if lo and hi else ("highpass", lo) if lo else ("lowpass", hi)
    sos = signal.butter(order, cut, btype=kind, fs=1.0 / dx, output="sos")
    return signal.sosfiltfilt(sos, z)


def _travel(time, speed, start):
    t = np.asarray(time, dtype=float)
    v = np.asarray(speed, dtype=float)
    if t.ndim != 1 or v.shape != t.shape or t.size < 2:
        raise DataError(f"time and speed must be 1-D of equal length >= 2, got {t.shape}, "
                        f"{v.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise DataError("time and speed must be finite")
    if np.any(np.diff(t) <= 0):
        raise DataError("time must increase strictly")
    if np.any(v < 0):
        raise DataError(f"speed must be >= 0 (forward travel), got {v.min()} m/s")
    return start + cumulative_trapezoid(v, t, initial=0.0)


def time_to_distance(time, values, speed, spacing: float, *, start: float = 0.0):
    """Resample signals sampled in time at speed v(t) onto a regular distance grid.

    Parameters
    ----------
    time, speed : array_like, shape (N,)
        Strictly increasing sample times [s]; forward speed [m/s] >= 0, giving the position
        s(t) = start + integral v dt (trapezoidal) [m].
    values : array_like, shape (N,) or (N, k)
        Signals at those times (a profile under the wheel, elevations in m, ...).
    spacing : float
        Distance step of the output [m].

    Returns
    -------
    distance : ndarray, shape (M,)
        ``start + spacing * k`` up to the distance travelled [m].
    values : ndarray, shape (M,) or (M, k)
        Linear interpolation in distance (standing still: the first sample at a position).
    """
    s = _travel(time, speed, start)
    y = np.asarray(values, dtype=float)
    if y.shape[0] != s.size:
        raise DataError(f"values have {y.shape[0]} rows for {s.size} times")
    if not spacing > 0:
        raise SpecError(f"spacing must be positive, got {spacing} m")
    keep = np.concatenate([[True], np.diff(s) > 0])
    s, y = s[keep], y[keep]
    if s.size < 2:
        raise DataError("the vehicle does not move (speed is zero throughout)")
    grid = start + spacing * np.arange(int(np.floor((s[-1] - start) / spacing + 1e-9)) + 1)
    if y.ndim == 1:
        return grid, np.interp(grid, s, y)
    return grid, np.column_stack([np.interp(grid, s, col) for col in y.T])


def distance_to_time(distance, values, time, speed, *, start: float = 0.0) -> np.ndarray:
    """Sample signals given in distance (N,) or (N, k) at times (T,) for speed v(t) (T,) [m/s]."""
    x = np.asarray(distance, dtype=float)
    y = np.asarray(values, dtype=float)
    if x.ndim != 1 or y.shape[0] != x.size or np.any(np.diff(x) <= 0):
        raise DataError(f"distance must be 1-D, strictly increasing and match values "
                        f"{y.shape}, got {x.shape}")
    s = _travel(time, speed, start)
    if s[0] < x[0] - 1e-9 or s[-1] > x[-1] + 1e-9:
        raise DataError(f"travel {s[0]:.3f}..{s[-1]:.3f} m leaves the profile "
                        f"{x[0]:.3f}..{x[-1]:.3f} m")
    if y.ndim == 1:
        return np.interp(s, x, y)
    return np.column_stack([np.interp(s, x, col) for col in y.T])
