"""International Roughness Index (IRI) of longitudinal road profiles.

The golden quarter car of ASTM E1926 / World Bank Technical Paper 46 (per unit sprung mass k1 = 653,
k2 = 63.3 1/s^2, c = 6.0 1/s, mu = 0.15) runs at V = 80 km/h. With X = d/dx [z_s, z_s', z_u, z_u'],

    X' = A X + B s,  A = [[0, 1, 0, 0], [-k2, -c, k2, c], [0, 0, 0, 1],
                          [k2/mu, c/mu, -(k1 + k2)/mu, -c/mu]],  B = [0, 0, 0, k1/mu],

driven by the road slope s = dy/dx; IRI = 1000 / L * integral |X1 - X3| dx over a segment of length
L, in m/km (mean |z_s' - z_u'| / V). The car starts at the first sample in X = [s0, 0, s0, 0], s0
the slope over the first 11 m, and runs over the whole profile; segments are windows on that run.

The profile is the piecewise-linear interpolant of its samples: its slope is piecewise constant,
or piecewise linear after the 250 mm moving average (exact slope (y(x + 0.125) - y(x - 0.125)) /
0.25), and the state is propagated exactly over every interval, regular or not, by the matrix
exponential in modal form (no resampling; Sroubek, Sorel and Zak, IJPRT 2021). On an interval
r = X1 - X3 = 2 Re sum_k c_k exp(lambda_k t) and its integral are closed-form, and the integral of
|r| is exact up to roots found to 1e-10 of the interval. ``integration="samples"`` is the ASTM E1926
rule instead: |r| at the samples times the interval lengths. The default, ``"auto"``, takes the
ASTM rule on regularly spaced profiles (so the figures match ASTM implementations and published
values) and the exact integral on irregular ones (where the sample sum has no standard meaning).
Details in ``docs/metrics.md``.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from modelgen.errors import DataError, SpecError
from modelgen.io.profile_text import ProfileWarning, as_profile

K1, K2, C, MU = 653.0, 63.3, 6.0, 0.15
SPEED = 80.0 / 3.6  #: m/s
BASE_LENGTH = 0.25  #: m, moving-average base length and the maximum spacing ASTM E1926 assumes
INIT_LENGTH = 11.0  #: m, length over which the initial slope is taken
_H_CAP = 16.0  # s: beyond this, exp(-2.59 t) < 1e-18 and the car has settled
_TOL = 1e-9  # m: positions closer than this are one breakpoint


@dataclass(frozen=True)
class IriResult:
    """IRI per segment and over the covered length.

    ``start_m``, ``end_m`` (n_segments,) [m] and ``iri_m_per_km`` (n_segments,) [m/km] per
    segment; ``overall_m_per_km`` over [start_m[0], end_m[-1]]; whether the 250 mm
    ``moving_average`` was applied; the ``integration`` rule ("exact" or "samples").
    """

    start_m: np.ndarray
    end_m: np.ndarray
    iri_m_per_km: np.ndarray
    overall_m_per_km: float
    moving_average: bool
    integration: str


def golden_car_system() -> tuple[np.ndarray, np.ndarray]:
    """Continuous slope-form system of the golden car: A (4, 4) [1/s] and B (4,) [1/s^2]."""
    a = np.array([[0.0, 1.0, 0.0, 0.0], [-K2, -C, K2, C], [0.0, 0.0, 0.0, 1.0],
                  [K2 / MU, C / MU, -(K1 + K2) / MU, -C / MU]])
    return a, np.array([0.0, 0.0, 0.0, K1 / MU])


def golden_car_matrices(dx: float, speed: float = SPEED) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretization for a slope constant over each sample interval ``dx`` [m].

    Returns ``ST = expm(A dx / speed)`` (4, 4) and ``PR = A^-1 (ST - I) B`` (4,), so that
    ``X[i+1] = ST @ X[i] + PR * s[i]`` (the published tables of ASTM E1926 at dx = 0.25 m).
    """
    a, b = golden_car_system()
    st = expm(a * (dx / speed))
    return st, np.linalg.solve(a, (st - np.eye(4)) @ b)


@functools.cache
def _modes():
    lam, vec = np.linalg.eig(golden_car_system()[0])
    keep = lam.imag > 0  # one eigenvalue of each conjugate pair; X = 2 Re(V_keep xi)
    inv = np.linalg.inv(vec)[keep]
    gamma = (np.array([1.0, 0.0, -1.0, 0.0]) @ vec)[keep]  # r = X1 - X3 = 2 Re(gamma . xi)
    unit = inv @ np.array([1.0, 0.0, 1.0, 0.0])  # equilibrium per unit slope: -A^-1 B
    ramp = inv @ np.array([-MU / K1, 1.0, -MU / K1, 1.0])  # A^-1 of it: offset per unit slope rate
    return lam[keep], inv, gamma, unit, ramp


def _recurrence(a: np.ndarray, b: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """x[j+1] = a[j] x[j] + b[j], complex (n, m), 0 < |a| <= 1 -> (n+1, m): blocks of the closed
    form x = P (x_block + cumsum(b / P)), P the running product, kept above exp(-300)."""
    n, m = a.shape
    decay = float((-np.log(np.abs(a))).max(initial=0.0))  # largest decay per step
    blk = int(max(1, min(4096, 300.0 / max(decay, 1e-300))))
    nb = -(-n // blk)
    p = np.cumprod(np.concatenate([a, np.ones((nb * blk - n, m))]).reshape(nb, blk, m), axis=1)
    g = np.cumsum(np.concatenate([b, np.zeros((nb * blk - n, m))]).reshape(nb, blk, m) / p, axis=1)
    starts, y = np.empty((nb, m), dtype=complex), np.asarray(x0, dtype=complex)
    for k in range(nb):
        starts[k], y = y, p[k, -1] * (y + g[k, -1])
    return np.vstack([x0[None, :], (p * (starts[:, None, :] + g)).reshape(-1, m)[:n]])


def _pair(v):  # 2 Re of the sum over the two modes
    return 2.0 * (v[:, 0] + v[:, 1]).real


def _r(c, lam, t):  # r(t) and r'(t), coefficients c (n, 2), times t (n,) [s]
    ce = c * np.exp(t[:, None] * lam)
    return _pair(ce), _pair(ce * lam)


def _big_r(c, lam, t):  # R(t) = integral_0^t r dt
    return _pair(c * (np.expm1(t[:, None] * lam) / lam))


def _abs_integrals(c, lam, h, r0, r1, full) -> np.ndarray:
    """Exact integral over [0, h] of |r(t)|, r = 2 Re sum c exp(lambda t), for each interval [s]."""
    kmode = 2.0 * np.abs(c) * np.abs(lam) ** 2  # |r''| on [t, h] <= sum kmode exp(Re lambda t)
    out, idx, ta, tb, ra, rb = np.zeros(h.size), np.arange(h.size), np.zeros(h.size), h, r0, r1
    da, done, roots = _pair(c * lam), [], []
    for level in range(41):
        length, cross = tb - ta, ra * rb < 0
        k = kmode.sum(1) if level == 0 else (kmode[idx] * np.exp(ta[:, None] * lam.real)).sum(1)
        mono = np.abs(da) > k * length
        single = mono & cross
        sure = ~cross & (mono | (np.minimum(np.abs(ra), np.abs(rb)) >= k * length**2 / 8)) \
            if level < 40 else ~single
        if level == 0:
            out[sure] = np.abs(full[sure])
        else:
            done.append((idx[sure], ta[sure], tb[sure]))
        roots.append((idx[single], ta[single], tb[single], ra[single], rb[single]))
        split = ~(sure | single)
        if not split.any():
            break
        idx, ta, tb, ra, rb, da = idx[split], ta[split], tb[split], ra[split], rb[split], da[split]
        rm, dm = _r(c[idx], lam, tm := 0.5 * (ta + tb))
        idx, ta, tb = np.tile(idx, 2), np.concatenate([ta, tm]), np.concatenate([tm, tb])
        ra, rb, da = np.concatenate([ra, rm]), np.concatenate([rm, rb]), np.concatenate([da, dm])
    for i, a, b in done:
        out += np.bincount(i, np.abs(_big_r(c[i], lam, b) - _big_r(c[i], lam, a)), h.size)
    i, a, b, ra, rb = (np.concatenate(v) for v in zip(*roots, strict=True))
    root = _newton(c[i], lam, a, b, ra, rb)
    ci, r_root = c[i], _big_r(c[i], lam, root)
    part = np.abs(r_root - _big_r(ci, lam, a)) + np.abs(_big_r(ci, lam, b) - r_root)
    return out + np.bincount(i, part, h.size)


def _newton(c, lam, a, b, ra, rb):
    """Root of r on [a, b], monotone there with a sign change: safeguarded Newton (bisection)."""
    lo, hi, t, todo = a.copy(), b.copy(), a + (b - a) * ra / (ra - rb), np.arange(a.size)
    for _ in range(60):
        rt, dt = _r(c[todo], lam, t[todo])
        same = np.sign(rt) == np.sign(ra[todo])
        lo[todo], hi[todo] = np.where(same, t[todo], lo[todo]), np.where(same, hi[todo], t[todo])
        new = t[todo] - rt / dt  # r' does not vanish on a certified-monotone piece
        moved = ~(np.abs(new - t[todo]) <= 1e-10 * (b[todo] - a[todo]))
        bisect = moved & ~((new > lo[todo]) & (new < hi[todo]))
        t[todo] = np.clip(np.where(bisect, 0.5 * (lo[todo] + hi[todo]), new), a[todo], b[todo])
        if not (todo := todo[moved]).size:
            break
    return t


def _breakpoints(x, z, extra, moving_average):
    """Breakpoints of the car input over [x0, xn] and the slope at both ends of each interval."""
    s_init = (np.interp(x[0] + INIT_LENGTH, x, z) - z[0]) / INIT_LENGTH
    half = BASE_LENGTH / 2
    pts = np.sort(np.concatenate([x, extra, x - half, x + half] if moving_average else [x, extra]))
    pts = pts[(pts >= x[0]) & (pts <= x[-1])]
    pts = pts[np.concatenate([[True], np.diff(pts) > _TOL])]
    pts[-1] = x[-1]
    if moving_average:
        xe = np.concatenate([[x[0] - BASE_LENGTH], x, [x[-1] + BASE_LENGTH]])
        s_last = (z[-1] - z[-2]) / (x[-1] - x[-2])
        ze = np.concatenate([[z[0] - s_init * BASE_LENGTH], z, [z[-1] + s_last * BASE_LENGTH]])
        slope = (np.interp(pts + half, xe, ze) - np.interp(pts - half, xe, ze)) / BASE_LENGTH
        return pts, slope[:-1], slope[1:], s_init
    k = np.clip(np.searchsorted(x, 0.5 * (pts[:-1] + pts[1:])) - 1, 0, x.size - 2)
    slope = (np.diff(z) / np.diff(x))[k]
    return pts, slope, slope, s_init


def _locate(pts, values):  # index of each value among the breakpoints
    return np.clip(np.searchsorted(pts, values - _TOL), 0, pts.size - 1)


def _cumulative(x, z, knots, moving_average, integration):
    """Positions (m) and cumulative integral of |X1 - X3| dx from x0 (m) at those positions."""
    lam, inv, gamma, unit, ramp = _modes()
    pts, s0, s1, s_init = _breakpoints(x, z, knots, moving_average)
    h = np.diff(pts) / SPEED
    hc, rate = np.minimum(h, _H_CAP), (s1 - s0) / h
    em1 = np.expm1(hc[:, None] * lam)
    offset = s0[:, None] * unit + rate[:, None] * ramp
    xi = _recurrence(em1 + 1.0, -em1 * offset + (rate * h)[:, None] * unit,
                     inv @ np.array([s_init, 0.0, s_init, 0.0]))
    r = 2.0 * (xi @ gamma).real
    if integration == "samples":
        at = np.sort(_locate(pts, np.concatenate([x, knots])))
        at = at[np.concatenate([[True], np.diff(at) > 0])]
        return pts[at], np.concatenate([[0.0], np.cumsum(np.abs(r[at[1:]]) * np.diff(pts[at]))])
    c = (xi[:-1] - offset) * gamma
    part = _abs_integrals(c, lam, hc, r[:-1], r[1:], _pair(c * (em1 / lam))) * SPEED
    return pts, np.concatenate([[0.0], np.cumsum(part)])


def _segments(x, length, start, step):
    start, step = x[0] if start is None else float(start), length if step is None else float(step)
    if not (length > 0 and step > 0):
        raise SpecError(f"segment length and step must be positive, got {length} m, {step} m")
    if not x[0] - _TOL <= start <= x[-1]:
        raise SpecError(f"segment start {start} m is outside the profile [{x[0]}, {x[-1]}] m")
    count = int(np.floor((x[-1] - start - length + 1e-6) / step)) + 1
    if count < 1:
        raise DataError(f"the profile from {start} m to {x[-1]} m ({x[-1] - start:.3f} m) is "
                        f"shorter than one {length} m segment")
    starts = max(start, x[0]) + step * np.arange(count)
    return starts, np.minimum(starts + length, x[-1])


def segment_bounds(distance, segment_length: float = 100.0, start: float | None = None,
                   step: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The segment starts and ends (m) :func:`iri_segments` uses for a profile's distances."""
    x = np.asarray(distance, dtype=float)
    return _segments(x, float(segment_length), start, step)


def iri_segments(distance, elevation, segment_length: float = 100.0, *, start: float | None = None,
                 step: float | None = None, moving_average: bool | None = None,
                 integration: str = "auto") -> IriResult:
    """IRI of a profile in segments.

    Parameters
    ----------
    distance, elevation : array_like, shape (N,)
        The profile [m]: strictly increasing distances, any spacing (irregular allowed).
    segment_length : float
        Segment length [m] (20 and 100 are usual).
    start : float, optional
        Start of the first segment [m]; default the first sample (earlier samples are run-in).
    step : float, optional
        Shift between segment starts [m]; default ``segment_length`` (no overlap).
    moving_average : bool, optional
        Apply the 250 mm moving average; default when the mean spacing is below 0.25 m.
    integration : {"auto", "exact", "samples"}
        The ASTM sum over the samples, or the exact integral of |X1 - X3|; ``auto`` (default)
        takes the ASTM sum on regular spacing (within 1e-6) and the exact integral otherwise.

    Returns
    -------
    IriResult

    Raises
    ------
    DataError
        Invalid profile (:func:`~modelgen.io.profile_text.as_profile`), or shorter than 11 m or than
        one segment. SpecError: non-positive length or step, start outside, unknown integration.

    Warns
    -----
    ProfileWarning
        When some sample interval exceeds 0.25 m.
    """
    if integration not in ("auto", "exact", "samples"):
        raise SpecError(f"integration must be 'auto', 'exact' or 'samples', got {integration!r}")
    x, z = as_profile(distance, elevation)
    if integration == "auto":
        steps = np.diff(x)
        regular = steps.max() - steps.min() <= 1e-6 * steps.mean()
        integration = "samples" if regular else "exact"
    if x[-1] - x[0] < INIT_LENGTH:
        raise DataError(f"profile is {x[-1] - x[0]:.3f} m long; the IRI needs at least "
                        f"{INIT_LENGTH:g} m (its initial state is the slope over the first 11 m)")
    dx, sparse = np.diff(x), np.diff(x) > BASE_LENGTH * (1 + 1e-6)
    if sparse.any():
        warnings.warn(ProfileWarning(
            f"{sparse.sum()} of {dx.size} sample intervals exceed 0.25 m (largest {dx.max():.4g} "
            f"m): ASTM E1926 assumes profiles sampled at 0.25 m or finer, so short waves are "
            f"missed and the IRI is less accurate"), stacklevel=2)
    ma = (x[-1] - x[0]) / dx.size < BASE_LENGTH * (1 - 1e-6) if moving_average is None else \
        moving_average
    starts, ends = _segments(x, float(segment_length), start, step)
    pts, cum = _cumulative(x, z, np.concatenate([starts, ends]), bool(ma), integration)
    fa, fb = cum[_locate(pts, starts)], cum[_locate(pts, ends)]
    overall = 1000.0 * (fb[-1] - fa[0]) / (ends[-1] - starts[0])
    return IriResult(starts, ends, 1000.0 * (fb - fa) / (ends - starts), float(overall),
                     bool(ma), integration)


def international_roughness_index(distance, elevation, **options) -> float:
    """IRI [m/km] over the whole profile (N,) [m]; ``options`` as for :func:`iri_segments`."""
    x, z = as_profile(distance, elevation)
    return iri_segments(x, z, max(x[-1] - x[0], 1e-300), **options).overall_m_per_km


def half_car_roughness_index(distance, left, right, segment_length: float = 100.0,
                             **options) -> IriResult:
    """Half-car roughness index: the IRI of the mean of the two tracks, shapes (N,) [m]."""
    (x, zl), (_, zr) = as_profile(distance, left, "left"), as_profile(distance, right, "right")
    return iri_segments(x, 0.5 * (zl + zr), segment_length, **options)


def mean_roughness_index(distance, left, right, segment_length: float = 100.0,
                         **options) -> IriResult:
    """Mean roughness index: the mean of the two tracks' IRI per segment, shapes (N,) [m]."""
    a, b = (iri_segments(*as_profile(distance, z, name), segment_length, **options)
            for z, name in ((left, "left"), (right, "right")))
    return IriResult(a.start_m, a.end_m, 0.5 * (a.iri_m_per_km + b.iri_m_per_km),
                     0.5 * (a.overall_m_per_km + b.overall_m_per_km), a.moving_average,
                     a.integration)
