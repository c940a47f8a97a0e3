"""Road profiles: ISO 8608 synthesis, two-track coherence, and the Road that adds obstacles.

ISO 8608 gives the displacement PSD of a road class as Gd(n) = Gd(n0) (n / n0)^-w, w = 2,
n0 = 0.1 cycles/m. :func:`iso8608_road` synthesizes a two-track road as a sum of cosines on the
lines n_k = k / length (k integer) inside the band [n_lo, n_hi]: each line carries the exact
integral of Gd over its bin, so the variance is exactly Gd(n0) n0^2 (1/n_lo - 1/n_hi); the road
is exactly periodic with period ``length``, so it does not repeat within its length and wraps
without a seam. Linear spacing makes the line spacing 1 / length the spectral resolution of the
road itself, the finest any estimator over that length can resolve. Phases come from
``numpy.random.default_rng(seed)``. The right track mixes each left line with an independent one
by the isotropic coherence rho(n) = 2 pi n B K1(2 pi n B) of w = 2 (B the track width).

Obstacles and sampled profiles live in :mod:`modelgen.world.obstacles`; :class:`Road` adds them up.
:func:`modelgen.world.wheels.wheel_inputs` samples each wheel's track at its own longitudinal
position.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import scipy.special
from numpy.typing import ArrayLike

from modelgen.errors import SpecError
from modelgen.metrics.iso8608 import (
    ISO_BAND,
    N0,
    WAVINESS,
    Level,
    iso8608_gd0,
)
from modelgen.world.obstacles import (
    OBSTACLE_TYPES,
    TRACKS,
    Obstacle,
    Track,
    check_number,
    check_track,
)

DEFAULT_BAND = ISO_BAND  # cycles/m: the synthesized band (the coherence model needs w = 2)
DEFAULT_TRACK_WIDTH = 1.5  # m, a passenger car
MAX_LINES = 2**22  # 64 MB of coefficients per track; ~1500 km of road at the default band


def iso8608_psd(n: ArrayLike, road_class: str, level: Level = "mean") -> np.ndarray:
    """ISO 8608 displacement PSD Gd(n), m^3, at spatial frequencies ``n`` (any shape, cycles/m)."""
    return iso8608_gd0(road_class, level) * (np.asarray(n, dtype=float) / N0) ** -WAVINESS


def iso8608_rms(road_class: str, band: tuple[float, float] = DEFAULT_BAND,
                level: Level = "mean") -> float:
    """RMS elevation (m) in ``band`` (cycles/m): sqrt(Gd(n0) n0^2 (1/n_lo - 1/n_hi))."""
    lo, hi = _check_band(band)
    return math.sqrt(iso8608_gd0(road_class, level) * N0**2 * (1.0 / lo - 1.0 / hi))


def track_coherence(n: ArrayLike, track_width: float) -> np.ndarray:
    """Isotropic coherence rho(n) = 2 pi n B K1(2 pi n B) of two tracks B (m) apart, w = 2.

    rho is the correlation of the two tracks' components at n (cycles/m, any shape, >= 0), 1 at
    n = 0; the magnitude-squared coherence a Welch estimate converges to is rho^2.
    """
    b = check_number("track_width [m]", track_width, positive=True)
    arg = 2.0 * np.pi * np.abs(np.asarray(n, dtype=float)) * b
    safe = np.where(arg > 0.0, arg, 1.0)
    return np.where(arg > 0.0, safe * scipy.special.k1(safe), 1.0)[()]  # [()]: scalar in, out


def _check_band(band: object) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in band)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise SpecError(f"band {band!r} must be two numbers (n_lo, n_hi) in cycles/m") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise SpecError(f"band {band!r} invalid; valid: 0 < n_lo < n_hi, finite, cycles/m")
    return lo, hi


class Surface(Protocol):
    """A base surface: ``evaluate(x (N,) m, tracks) -> (z, dz/dx)``, each (N, len(tracks)).

    With ``slope=False`` the surface may skip the slope and return None in its place.
    """

    def evaluate(self, x: np.ndarray, tracks: tuple[str, ...], *, slope: bool = True
                 ) -> tuple[np.ndarray, np.ndarray | None]:
        ...


@dataclass(frozen=True, eq=False)
class CosineSurface:
    """Two tracks as sums of cosines on the lines n_k = (first_line + k) / period, cycles/m.

    z_track(x) = Re sum_k c[track, k] exp(i 2 pi n_k x), exactly periodic in ``period`` (m);
    ``coefficients`` is (2, K) complex, m (rows: left, right). Made by :func:`iso8608_road`;
    the remaining fields record provenance.
    """

    period: float
    first_line: int
    coefficients: np.ndarray = field(repr=False)
    road_class: str = ""
    gd0: float = float("nan")
    band: tuple[float, float] = DEFAULT_BAND
    track_width: float = DEFAULT_TRACK_WIDTH
    seed: int | None = None

    @property
    def frequencies(self) -> np.ndarray:
        """The line frequencies n_k, (K,) cycles/m."""
        return (self.first_line + np.arange(self.coefficients.shape[1])) / self.period

    def evaluate(self, x: np.ndarray, tracks: tuple[str, ...], *, slope: bool = True
                 ) -> tuple[np.ndarray, np.ndarray | None]:
        """Elevation (m) and slope (m/m, None if not ``slope``), each (N, len(tracks)), at x (N,) m.

        Without a sin/cos per point and line: with K <= m g lines (m, g ~ sqrt(K)) and line
        index first_line + a m + b, exp(i theta_k x) = giant_a(x) * baby_b(x), so the sum is one
        matrix product over b (BLAS) and a dot product over a. The baby and giant factors are
        running powers of three exponentials per point, so the relative error is about
        (m + g) eps, ~1e-13 (float64 rounding of theta_k x bounds any method near that anyway).
        Points go in chunks so memory stays bounded (about 2**21 complex values per array).
        """
        nk = self.coefficients.shape[1]
        m = math.isqrt(nk - 1) + 1 if nk > 1 else 1
        g = -(-nk // m)
        rows = self.coefficients[[TRACKS.index(t) for t in tracks]]
        k = self.first_line + np.arange(nk)
        if slope:
            rows = np.concatenate([rows, rows * (2j * np.pi * k / self.period)])
        coef = np.zeros((rows.shape[0], g * m), dtype=complex)
        coef[:, :nk] = rows
        mat = coef.reshape(-1, g, m).transpose(2, 1, 0).reshape(m, -1)  # [b, a * outputs + o]
        out = np.empty((x.size, coef.shape[0]))
        chunk = max(1, 2**21 // (mat.shape[1] + m + g))
        for s in range(0, x.size, chunk):
            # x mod period is exact in floating point and keeps the phase arguments small.
            phase = (2.0 * np.pi / self.period) * np.mod(x[s : s + chunk], self.period)
            baby = _powers(np.ones_like(phase), np.exp(1j * phase), m)
            giant = _powers(np.exp(1j * self.first_line * phase), np.exp(1j * m * phase), g)
            w = (baby @ mat).reshape(phase.size, g, -1)
            out[s : s + chunk] = np.einsum("na,nao->no", giant, w).real
        return out[:, : len(tracks)], (out[:, len(tracks) :] if slope else None)


def _powers(first: np.ndarray, ratio: np.ndarray, count: int) -> np.ndarray:
    """(n, count) array first * ratio**j, j = 0..count-1, by a running product (one per step)."""
    out = np.empty((first.size, count), dtype=complex)
    out[:, 0] = first
    out[:, 1:] = ratio[:, None]
    return np.cumprod(out, axis=1, out=out)


def iso8608_road(road_class: str, length: float, *, seed: int, level: Level = "mean",
                 band: tuple[float, float] = DEFAULT_BAND,
                 track_width: float = DEFAULT_TRACK_WIDTH,
                 obstacles: Iterable[Obstacle] = ()) -> Road:
    """Synthesize a two-track ISO 8608 road of class ``road_class``.

    Parameters
    ----------
    road_class : 'A'..'H', case-insensitive.
    length : m, > 0; the period of the road (it repeats exactly every ``length`` m) and the
        inverse line spacing: K ~ length * (n_hi - n_lo) lines, evaluation cost grows with it.
    seed : for ``numpy.random.default_rng``; the same seed gives a bit-identical road.
    level : Gd(n0) at the class's geometric mean or a bound, see :func:`iso8608_gd0`.
    band : (n_lo, n_hi), cycles/m.
    track_width : B, m, lateral distance between the left and right wheel tracks.
    obstacles : added on top, see :mod:`modelgen.world.obstacles`.

    Notes
    -----
    Line k (k = ceil(n_lo L) .. floor(n_hi L), L = length) owns the bin
    [(k - 1/2)/L, (k + 1/2)/L], except that the first bin starts at n_lo and the last ends at
    n_hi, so the bins tile the band exactly; it gets amplitude a_k = sqrt(2 int_bin Gd dn).
    Left: a_k cos(2 pi n_k x + phi_k). Right: rho_k a_k cos(2 pi n_k x + phi_k)
    + sqrt(1 - rho_k^2) a_k cos(2 pi n_k x + psi_k), phi and psi independent uniform phases,
    rho_k = rho(n_k). The left track has exactly the ISO amplitudes; the right has them in
    expectation only: its line powers are a_k^2 (1 + 2 rho_k sqrt(1 - rho_k^2) cos(psi_k - phi_k)).
    """
    gd0 = iso8608_gd0(road_class, level)
    if gd0 == 0.0:
        raise SpecError("class A has no lower bound (ISO 8608 lists 0); use level='mean'/'upper'")
    period = check_number("length [m]", length, positive=True)
    lo, hi = _check_band(band)
    b = check_number("track_width [m]", track_width, positive=True)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise SpecError(f"seed must be a non-negative int, got {seed!r}")
    k1, k2 = math.ceil(lo * period - 1e-9), math.floor(hi * period + 1e-9)
    if k2 < k1:
        raise SpecError(f"length={period} m holds no line k/length in band {band}; "
                        f"valid: length >= {1.0 / (hi - lo):.6g} m")
    if k2 - k1 >= MAX_LINES:
        raise SpecError(f"length={period} m needs {k2 - k1 + 1} lines in band {band}; valid: "
                        f"at most {MAX_LINES} (length <= {MAX_LINES / (hi - lo):.4g} m); the road "
                        "repeats every length m, so a shorter one can be driven in loops")
    k = np.arange(k1, k2 + 1)
    edges = np.concatenate([[lo], (k[:-1] + 0.5) / period, [hi]])
    power = gd0 * N0**2 * (1.0 / edges[:-1] - 1.0 / edges[1:])  # exact int of Gd over each bin
    amplitude = np.sqrt(2.0 * power)
    rng = np.random.default_rng(seed)
    left = np.exp(1j * rng.uniform(0.0, 2.0 * np.pi, k.size))
    independent = np.exp(1j * rng.uniform(0.0, 2.0 * np.pi, k.size))
    rho = track_coherence(k / period, b)
    right = rho * left + np.sqrt(1.0 - rho**2) * independent
    surface = CosineSurface(period, k1, amplitude * np.stack([left, right]),
                            road_class.upper(), gd0, (lo, hi), b, int(seed))
    return Road(surface, tuple(obstacles))


@dataclass(frozen=True)
class Road:
    """A road: a base surface (None: flat) plus obstacles, evaluated at any distance.

    Distances x are in m along the road; elevations in m; slopes dz/dx in m/m.
    """

    surface: Surface | None = None
    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        obstacles = tuple(self.obstacles)
        for o in obstacles:
            if not isinstance(o, OBSTACLE_TYPES):
                raise SpecError(f"not an obstacle: {o!r}; valid: Plate, CosineBump, Pothole, Step")
        object.__setattr__(self, "obstacles", obstacles)

    def with_obstacles(self, *obstacles: Obstacle) -> Road:
        """A copy of this road with ``obstacles`` added."""
        return Road(self.surface, self.obstacles + obstacles)

    def evaluate(self, x: ArrayLike, tracks: Sequence[str] = TRACKS, *, slope: bool = True
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Elevation (m) and slope (m/m) at ``x`` (m, any shape), each x.shape + (len(tracks),).

        ``slope=False`` skips the slope (about half the cost) and returns zeros in its place.
        """
        names = tuple(check_track(t) for t in tracks)
        xa = np.asarray(x, dtype=float)
        flat = xa.ravel()
        if not np.isfinite(flat).all():
            raise SpecError("distances x must be finite")
        z, dz = np.zeros((flat.size, len(names))), None
        if self.surface is not None:
            z, dz = self.surface.evaluate(flat, names, slope=slope)
        dz = np.zeros_like(z) if dz is None else dz
        for o in self.obstacles:
            oz, odz = o.profile(flat)
            for j, t in enumerate(names):
                if o.track in ("both", t):
                    z[:, j] += oz
                    if slope:
                        dz[:, j] += odz
        shape = (*xa.shape, len(names))
        return z.reshape(shape), dz.reshape(shape)

    def elevation(self, x: ArrayLike, track: Track) -> np.ndarray:
        """Elevation (m) of ``track`` at ``x`` (m), the shape of ``x``."""
        return self.evaluate(x, (track,), slope=False)[0][..., 0]

    def slope(self, x: ArrayLike, track: Track) -> np.ndarray:
        """Slope dz/dx (m/m) of ``track`` at ``x`` (m), the shape of ``x``."""
        return self.evaluate(x, (track,))[1][..., 0]

    def sample(self, dx: float, length: float, start: float = 0.0
               ) -> tuple[np.ndarray, np.ndarray]:
        """Both tracks on x = start + i dx, 0 <= i dx < length: (x (N,) m, z (N, 2) m)."""
        step = check_number("dx [m]", dx, positive=True)
        span = check_number("length [m]", length, positive=True)
        x = check_number("start [m]", start) + step * np.arange(math.ceil(span / step - 1e-9))
        return x, self.evaluate(x, slope=False)[0]
