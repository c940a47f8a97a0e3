"""A logger's filters as data: the stages of a channel's ``prefilter`` (docs/sensors.md).

A channel's ``prefilter`` is one table or a list of tables (stages), applied in order:

``type``            ``first-order``, ``butterworth``, ``chebyshev1``, ``chebyshev2`` or
                    ``elliptic`` (scipy.signal's ``butter``, ``cheby1``, ``cheby2``, ``ellip``);
``btype``           ``lowpass`` (default), ``highpass`` or ``bandpass``;
``order``           1..8 (default 2; a ``first-order`` stage is 1);
``cutoff_hz``       a number, or ``[lo, hi]`` for a ``bandpass`` (Hz);
``ripple_db``       pass-band ripple (dB) of ``chebyshev1`` and ``elliptic``;
``attenuation_db``  stop-band attenuation (dB) of ``chebyshev2`` and ``elliptic``;

or ``{sos = [[b0, b1, b2, a0, a1, a2], ...], rate_hz = R}``: second-order sections at the
logger's rate R (normalized to a0 = 1; every section's poles inside the unit circle).

Every stage becomes second-order sections at the file's rate (:func:`design`: the bilinear,
pre-warped designs of scipy.signal; ``sos`` as given, refused when R is not the file's rate
within the time base's tolerance). The simulator applies the cascade causally, from rest at the
first sample's value (:func:`apply`). The preprocessing undoes it offline
(:func:`compensate`), stage by stage (:attr:`Stage.compensation`):

- ``backward``: a first-order or Butterworth low-pass runs again backward in time (as before
  stages existed): the pair has zero phase and the gain |H|^2 (maximally flat, -6 dB at the
  cut-off).
- ``inverse``: a stage's zeros at z = 1 (every zero of a first-order, Butterworth or Chebyshev I
  high-pass: an AC coupling; the low side of a band-pass), with as many of its poles nearest
  z = 1, form its high-pass factor, undone by its causal inverse (from rest), each integrator
  made leaky at f_c / 1000, and the mean removed: exact in phase and gain above the leak,
  causal (no end effect at the record's end), the noise below f_c amplified as the signal is.
  The high-pass's state when the record began is unknown: through one integrator an offset
  (the mean removes it), through two (a 2nd-order high-pass, a band-pass) a ramp as well,
  left in.
- ``zero-phase``: what is left of a stage (the rest of a band-pass; ripple: a ``chebyshev1``
  low-pass, an ``elliptic``; a ``chebyshev2``; ``sos``) is inverted in the frequency domain,
  conj(H) T(|H|^2) / |H|^2 with T a smooth step from 0 to 1 through 1/2 at |H|^2 = 1/2
  (:func:`_target`): zero phase, unit gain (ripple removed, to 1e-4) in the half-power band,
  never amplifying by more than 1.23. It looks ahead and behind (30 periods of the lowest
  corner until its ringing is below 1e-3): the record is continued past both ends by a
  linear predictor fitted to each end (:func:`_continued`), so that a causal filter's delay
  is carried on rather than reversed (a mirror left 5.7 mm at the end of an 8 mm rms
  deflection);
  the first and last second are then compensated as well as the interior (low-passes:
  within 1.4 times its error). A high-pass without a zero at z = 1, such as an even-order
  elliptic one, is undone this way too, less well at the ends (up to 3e-3 of the signal).

What lies outside the cascade's half-power band [f_lo, f_hi] is lost for good
(:func:`half_power_band`, :func:`lost_waves`): at speed v, waves longer than v / f_lo (a
high-pass) and shorter than v / f_hi (a low-pass).

Runtime-safe: NumPy and SciPy only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError

Array = NDArray[np.float64]
TYPES = ("first-order", "butterworth", "chebyshev1", "chebyshev2", "elliptic")
BTYPES = ("lowpass", "highpass", "bandpass")
#: Keys a stage of each type takes beyond ``type``, ``btype``, ``order`` and ``cutoff_hz``.
_EXTRA = {"first-order": (), "butterworth": (), "chebyshev1": ("ripple_db",),
          "chebyshev2": ("attenuation_db",), "elliptic": ("ripple_db", "attenuation_db")}
_FORM = ("{type = first-order | butterworth | chebyshev1 | chebyshev2 | elliptic, "
         "btype = lowpass | highpass | bandpass, order = 1..8, cutoff_hz = F or [lo, hi], "
         "ripple_db, attenuation_db} or {sos = [[b0, b1, b2, a0, a1, a2], ...], rate_hz = R}")
#: The compensated gain is 1 where the cascade's |H|^2 is at least this (its half-power band).
HALF_POWER = 0.5
_STEEPNESS = 16


@dataclass(frozen=True)
class Stage:
    """One stage of a logger's filter (module doc).

    Attributes
    ----------
    type : str
        One of :data:`TYPES`, or ``"sos"``.
    btype : str
        ``lowpass``, ``highpass`` or ``bandpass`` (``"sos"``: ``""``).
    order : int
    cutoff_hz : tuple of float
        One cut-off (Hz), two for a band-pass.
    ripple_db, attenuation_db : float or None
    sos : tuple of 6-tuples or None
        The sections of an ``sos`` stage, normalized to a0 = 1.
    rate_hz : float or None
        The rate the ``sos`` sections were designed at.
    where : str
        Where the stage was described (errors name it); not part of the stage's identity.
    """

    type: str
    btype: str = "lowpass"
    order: int = 1
    cutoff_hz: tuple[float, ...] = ()
    ripple_db: float | None = None
    attenuation_db: float | None = None
    sos: tuple[tuple[float, ...], ...] | None = None
    rate_hz: float | None = None
    where: str = field(default="", compare=False, repr=False)

    @property
    def compensation(self) -> str:
        """How :func:`compensate` undoes the stage (module doc): ``backward`` (a first-order or
        Butterworth low-pass), ``inverse`` (a stage whose zeros all lie at z = 1: a
        first-order, Butterworth or Chebyshev I high-pass), ``inverse and zero-phase`` (zeros
        at z = 1 and elsewhere: a band-pass, an odd-order elliptic or Chebyshev II high-pass)
        or ``zero-phase`` (no zero at z = 1). Judged from the design at 1 kHz (or the ``sos``
        stage's own rate): where the zeros lie does not depend on the rate."""
        if self.btype == "lowpass" and self.type in ("first-order", "butterworth"):
            return "backward"
        rate = self.rate_hz or max(1000.0, 4.0 * max(self.cutoff_hz))
        hp, rest = _split(design((self,), 1.0 / rate), 1.0 / rate)
        if hp is None:
            return "zero-phase"
        return "inverse" if rest is None or _is_gain(rest) else "inverse and zero-phase"

    def description(self) -> dict[str, Any]:
        """The stage as a table of the sensor-file schema (plain data; parses back equal)."""
        if self.type == "sos":
            return {"sos": [list(s) for s in self.sos or ()], "rate_hz": self.rate_hz}
        cutoff: Any = list(self.cutoff_hz) if self.btype == "bandpass" else self.cutoff_hz[0]
        out: dict[str, Any] = {"type": self.type}
        if self.btype != "lowpass":
            out["btype"] = self.btype
        out["cutoff_hz"] = cutoff
        if self.type != "first-order":
            out["order"] = self.order
        if self.ripple_db is not None:
            out["ripple_db"] = self.ripple_db
        if self.attenuation_db is not None:
            out["attenuation_db"] = self.attenuation_db
        return out


Prefilter = tuple[Stage, ...]


def _positive(value: object, key: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or \
            not (np.isfinite(value) and value > 0):
        raise SpecError(f"{where}: prefilter {key} must be a number > 0, got {value!r}")
    return float(value)


def parse(value: object, where: str) -> Prefilter | None:
    """The stages of a channel's ``prefilter`` value (a table or a list of tables), checked.

    Parameters
    ----------
    value : mapping, sequence of mappings or None
    where : str
        The sensor file and channel (``"s.toml channel 0"``); errors add the stage and key.

    Raises
    ------
    SpecError
        Naming ``where``, the stage, the key and the valid values.
    """
    if value is None:
        return None
    if isinstance(value, Mapping):
        return (_stage(value, where),)
    if isinstance(value, Sequence) and not isinstance(value, str) and value:
        return tuple(_stage(v, f"{where} prefilter[{i}]") for i, v in enumerate(value))
    raise SpecError(f"{where}: prefilter must be a table or a list of tables {_FORM}, "
                    f"got {value!r}")


def _stage(value: object, where: str) -> Stage:
    if not isinstance(value, Mapping):
        raise SpecError(f"{where}: a prefilter stage must be a table {_FORM}, got {value!r}")
    if "sos" in value:
        return _sos_stage(value, where)
    kind = value.get("type")
    if kind not in TYPES:
        raise SpecError(f"{where}: prefilter type must be one of {', '.join(TYPES)} (or give "
                        f"sos = [[b0, b1, b2, a0, a1, a2], ...] and rate_hz), got {kind!r}")
    allowed = {"type", "btype", "order", "cutoff_hz", *_EXTRA[kind]}
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise SpecError(f"{where}: prefilter key(s) {unknown} do not apply to a {kind} stage; "
                        f"valid: {', '.join(sorted(allowed))}")
    btype = value.get("btype", "lowpass")
    if btype not in BTYPES:
        raise SpecError(f"{where}: prefilter btype must be one of {', '.join(BTYPES)}, "
                        f"got {btype!r}")
    order = value.get("order", 1 if kind == "first-order" else 2)
    if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 8 or \
            (kind == "first-order" and order != 1):
        valid = "1 (or omitted)" if kind == "first-order" else "an integer 1..8"
        raise SpecError(f"{where}: prefilter order of a {kind} stage must be {valid}, "
                        f"got {order!r}")
    cutoff = value.get("cutoff_hz")
    if btype == "bandpass":
        if not isinstance(cutoff, Sequence) or isinstance(cutoff, str) or len(cutoff) != 2:
            raise SpecError(f"{where}: prefilter cutoff_hz of a bandpass must be [lo, hi] "
                            f"(Hz), got {cutoff!r}")
        cut = tuple(_positive(c, "cutoff_hz", where) for c in cutoff)
        if not cut[0] < cut[1]:
            raise SpecError(f"{where}: prefilter cutoff_hz [lo, hi] needs lo < hi, "
                            f"got {list(cutoff)}")
    else:
        cut = (_positive(cutoff, "cutoff_hz", where),)
    extra = {}
    for key in _EXTRA[kind]:
        if key not in value:
            raise SpecError(f"{where}: a prefilter of type {kind} needs "
                            f"{' and '.join(_EXTRA[kind])} (dB); {key} is missing")
        extra[key] = _positive(value[key], key, where)
    if kind == "elliptic" and not extra["attenuation_db"] > extra["ripple_db"]:
        raise SpecError(f"{where}: an elliptic prefilter's attenuation_db must exceed its "
                        f"ripple_db, got {extra['attenuation_db']:g} <= {extra['ripple_db']:g}")
    return Stage(kind, btype, order, cut, extra.get("ripple_db"), extra.get("attenuation_db"),
                 where=where)


def _sos_stage(value: Mapping[str, Any], where: str) -> Stage:
    unknown = sorted(set(value) - {"sos", "rate_hz", "type"})
    if unknown or value.get("type", "sos") != "sos":
        raise SpecError(f"{where}: an sos prefilter is {{sos = [[b0, b1, b2, a0, a1, a2], ...], "
                        f"rate_hz = R}}, got the key(s) {sorted(value)}")
    rows = value["sos"]
    ok = isinstance(rows, Sequence) and not isinstance(rows, str) and len(rows) > 0 and all(
        isinstance(r, Sequence) and not isinstance(r, str) and len(r) == 6 and all(
            isinstance(c, int | float) and not isinstance(c, bool) and np.isfinite(c)
            for c in r) for r in rows)
    if not ok:
        raise SpecError(f"{where}: prefilter sos must be a list of sections [b0, b1, b2, a0, "
                        f"a1, a2] of finite numbers, got {rows!r}")
    rate = _positive(value.get("rate_hz"), "rate_hz", where)
    sections = []
    for i, r in enumerate(rows):
        row = np.array(r, dtype=float)
        if row[3] == 0:
            raise SpecError(f"{where}: prefilter sos[{i}] has a0 = 0; a section is "
                            "[b0, b1, b2, a0, a1, a2] with a0 != 0")
        row /= row[3]
        poles = np.roots(row[3:])
        if poles.size and not np.all(np.abs(poles) < 1.0):
            raise SpecError(f"{where}: prefilter sos[{i}] is unstable (pole radius "
                            f"{np.abs(poles).max():.6g} >= 1); every section's poles must lie "
                            "inside the unit circle")
        sections.append(tuple(float(c) for c in row))
    return Stage("sos", "", 2 * len(sections), (), sos=tuple(sections), rate_hz=rate,
                 where=where)


def describe(stages: Prefilter) -> dict[str, Any] | list[dict[str, Any]]:
    """The ``prefilter`` value of a sensor file for ``stages``: one table for one stage (as the
    two forms before stages existed), else a list."""
    tables = [s.description() for s in stages]
    return tables[0] if len(tables) == 1 else tables


def design(stages: Prefilter, dt: float, tolerance_s: float | None = None) -> Array:
    """The cascade's second-order sections (n, 6) at the sample time ``dt`` (s).

    Parameters
    ----------
    stages : tuple of Stage
    dt : float
        The file's sample time (s).
    tolerance_s : float, optional
        How far 1 / rate_hz of an ``sos`` stage may differ from ``dt`` (s); default the time
        base's: 0.5 us + 0.1 % of the step.

    Raises
    ------
    SpecError
        A cut-off at or above the Nyquist frequency; an ``sos`` stage designed at another rate.
    """
    from scipy.signal import butter, cheby1, cheby2, ellip

    fs = 1.0 / dt
    tol = 0.5e-6 + 1e-3 * dt if tolerance_s is None else float(tolerance_s)
    parts = []
    for s in stages:
        if s.type == "sos":
            assert s.rate_hz is not None and s.sos is not None
            if abs(1.0 / s.rate_hz - dt) > tol:
                raise SpecError(f"{s.where}: prefilter rate_hz = {s.rate_hz:g} differs from the "
                                f"file's rate {fs:.6g} Hz (step {dt:.9g} s, tolerance "
                                f"{tol:.3g} s); give the sections at the file's rate")
            parts.append(np.array(s.sos, dtype=float))
            continue
        if not max(s.cutoff_hz) < 0.5 * fs:
            raise SpecError(f"{s.where}: a pre-filter cut-off of {max(s.cutoff_hz):g} Hz is at "
                            f"or above the Nyquist frequency {0.5 * fs:g} Hz of the sampling")
        wn = s.cutoff_hz[0] if len(s.cutoff_hz) == 1 else list(s.cutoff_hz)
        if s.type in ("first-order", "butterworth"):
            sos = butter(s.order, wn, btype=s.btype, fs=fs, output="sos")
        elif s.type == "chebyshev1":
            sos = cheby1(s.order, s.ripple_db, wn, btype=s.btype, fs=fs, output="sos")
        elif s.type == "chebyshev2":
            sos = cheby2(s.order, s.attenuation_db, wn, btype=s.btype, fs=fs, output="sos")
        else:
            sos = ellip(s.order, s.ripple_db, s.attenuation_db, wn, btype=s.btype, fs=fs,
                        output="sos")
        parts.append(sos)
    return parts[0] if len(parts) == 1 else np.vstack(parts)


def apply(signal: Array, stages: Prefilter, dt: float) -> Array:
    """The stages applied causally, in order, from rest at the first sample's value: (N,)."""
    from scipy.signal import sosfilt, sosfilt_zi

    sos = design(stages, dt)
    return sosfilt(sos, signal, zi=sosfilt_zi(sos) * signal[0])[0]


def compensate(values: Array, stages: Prefilter, dt: float) -> Array:
    """A pre-filtered channel (N,) with the stages undone, offline (module doc).

    Each stage by its :attr:`Stage.compensation` (the stages commute, being linear and
    time-invariant). ``backward``: the stage runs again backward in time, from rest at the last
    sample's value (zero phase, gain |H|^2). Otherwise the stage's m zeros at z = 1 and its m
    poles nearest z = 1 form its high-pass factor (unit gain at the Nyquist frequency), undone
    by its causal inverse with each integrator 1 / (1 - z^-1) made leaky at f_c / 1000
    (:data:`LEAK`), the mean removed (0 Hz is lost; the high-pass's state at the start is
    unknown); what is left (``zero-phase``) is inverted in the frequency domain, all stages'
    together: conj(H) T(|H|^2) / |H|^2, T of :func:`_target` (unit gain and zero phase in
    its half-power band), over the record continued at both ends by linear prediction
    (:func:`_continued`, :data:`PAD_PERIODS` periods of the lowest half-power frequency, at
    most 4 record lengths).

    Residual at the ends (a band-limited random signal, the logger running before the record
    began; tests/test_logger_filters.py): the error's rms over the first and the last second
    is 0.8-1.4 times the interior's (elliptic, Chebyshev I and ``sos`` low-passes; a
    Chebyshev II, 1e-7 of the signal's rms inside: 1e-5 at the ends); a zero-phase
    high-pass (an even-order elliptic at 1 Hz) 10-30 times, up to 3e-3 of the signal's rms.
    """
    from scipy.signal import sosfilt, sosfilt_zi

    out = np.asarray(values, dtype=np.float64)
    back = tuple(s for s in stages if s.compensation == "backward")
    rests = []
    for s in stages:
        if s.compensation == "backward":
            continue
        hp, rest = _split(design((s,), dt), dt)
        if hp is not None:
            inv = _leaky_inverse(hp, dt, min(s.cutoff_hz) if s.cutoff_hz else None)
            # from rest: the steady state for a constant first sample would be that sample
            # through m integrators (1e6 times it at f_c / 1000), a ramp of several times
            # the signal when the logger's high-pass was running before the record began
            out = sosfilt(inv, out)
            # its 0 Hz is lost for good, and the high-pass's unknown state when the record
            # began comes back through the m integrators as an offset (slowly leaking away)
            # for m = 1, which the mean removes; for m > 1 also a ramp (degree m - 1), left
            # in: a least-squares line would take the long waves' share (a 0.1-30 Hz
            # band-pass at 18 km/h: akf-rts 1.4 times the plain channel's error)
            out = out - np.mean(out)
        if rest is not None:
            rests.append(rest)
    if back:
        sos = design(back, dt)
        reverse = out[::-1]
        out = sosfilt(sos, reverse, zi=sosfilt_zi(sos) * reverse[0])[0][::-1]
    if rests:
        sos = np.vstack(rests)
        if _is_gain(sos):
            out = out / np.prod(sos[:, 0])  # a gain only (what is left of pure high-passes)
        else:
            out = _inverted(out, sos, dt, _lowest_frequency(sos, dt))
    return out


#: The leak of a high-pass inverse's integrators: the ratio of its corner to the leak's.
LEAK = 1000.0
#: Zeros within this of z = 1 count as at z = 1 (a double root computes to about 1e-8).
_AT_ONE = 1e-5


def _split(sos: Array, dt: float) -> tuple[tuple[Array, Array, float] | None, Array | None]:
    """A stage's sections split into its high-pass factor (zeros at z = 1, the as many poles
    nearest z = 1, unit gain at the Nyquist frequency) as (zeros, poles, gain), and the rest
    as sections (None when it is a gain of 1)."""
    from scipy.signal import freqz_zpk, sos2zpk, zpk2sos

    z, p, k = sos2zpk(sos)
    dc = np.abs(z - 1.0) < _AT_ONE
    m = int(dc.sum())
    if m == 0:
        return None, sos
    near = np.argsort(np.abs(p - 1.0), kind="stable")
    p_hp, p_rest = p[near[:m]], p[near[m:]]
    _, h = freqz_zpk(np.ones(m), p_hp, 1.0, worN=[0.5 / dt], fs=1.0 / dt)
    gain = 1.0 / float(np.abs(h[0]))
    z_rest = z[~dc]
    k_rest = float(np.real(k)) / gain
    if not z_rest.size and not p_rest.size:
        rest = None if abs(k_rest - 1.0) < 1e-9 else np.array([[k_rest, 0, 0, 1, 0, 0]])
    else:
        rest = zpk2sos(z_rest, p_rest, k_rest)
    return (np.ones(m), p_hp, gain), rest


def _is_gain(sos: Array) -> bool:
    return not np.any(sos[:, 1:3]) and not np.any(sos[:, 4:])


def _leaky_inverse(hp: tuple[Array, Array, float], dt: float, cutoff: float | None) -> Array:
    """The causal inverse (n, 6) of a high-pass factor (zeros at z = 1, poles, gain): its poles
    become zeros, its zeros poles at z = rho = exp(-2 pi f_leak dt), f_leak = f_c / LEAK, f_c
    the stage's cut-off (or, for ``sos``, the factor's fastest pole's frequency): stable."""
    from scipy.signal import zpk2sos

    zeros, poles, gain = hp
    if cutoff is None:
        cutoff = float(np.max(np.abs(np.log(np.abs(poles)))) / (2.0 * np.pi * dt))
    rho = float(np.exp(-2.0 * np.pi * cutoff / LEAK * dt))
    return zpk2sos(poles, np.full(len(zeros), rho), 1.0 / gain)


def _lowest_frequency(sos: Array, dt: float) -> float:
    lo, hi = half_power_band((), dt, sos)
    return lo if lo else (hi if hi else 0.5 / dt)


def _target(power: Array) -> Array:
    """The compensated gain as a function of the stages' power gain p = |H|^2: a smooth
    (analytic) step T(p) = (1 + q) p^16 / (p^16 + q), q = 2^-16: 1 at p = 1, 1/2 at p = 1/2,
    within 1e-4 of 1 for p >= 0.89 (0.5 dB of ripple), below 2e-5 for p <= 1/4; T / |H| peaks
    at 1.23 (p = 0.62). A sharp cap would give the inverse slowly decaying tails in time."""
    q = HALF_POWER ** _STEEPNESS
    p = power ** _STEEPNESS
    return (1.0 + q) * p / (p + q)


#: The frequency-domain inverse looks this many periods of the cascade's lowest half-power
#: frequency ahead and behind: its impulse response has decayed below 1e-3 of its peak by
#: about 30 periods (the smooth step :func:`_target` rings at the corner), so the record is
#: continued that far at both ends.
PAD_PERIODS = 30.0
#: The continuation's linear predictor: its order, and the samples at each end it is fitted
#: to (in predictor orders).
AR_ORDER = 20
AR_FIT = 100


def _inverted(x: Array, sos: Array, dt: float, f_low: float) -> Array:
    """The frequency-domain inverse conj(H) T(|H|^2) / |H|^2 of ``sos`` applied to ``x`` (N,),
    over the record continued at both ends by linear prediction (:func:`_continued`)."""
    from scipy.fft import irfft, next_fast_len, rfft, rfftfreq
    from scipy.signal import sosfreqz

    n = len(x)
    # beyond a few record lengths the continuation has died out into the mean
    pad = int(min(np.ceil(PAD_PERIODS / (f_low * dt)), 4 * n))
    head, tail = _continued(x[::-1], pad)[::-1], _continued(x, pad)
    # the mean taken out and put back through the inverse's gain at 0 Hz (real: a real
    # filter's H(1) is real), so that the zeros the FFT pads with meet no step
    level = float(np.mean(x))
    ext = np.concatenate([head, x, tail]) - level
    nfft = next_fast_len(len(ext), real=True)
    _, h = sosfreqz(sos, worN=rfftfreq(nfft, dt), fs=1.0 / dt)
    power = np.abs(h) ** 2
    factor = np.conj(h) * _target(power) / np.maximum(power, np.finfo(float).tiny)
    out = irfft(rfft(ext, nfft) * factor, nfft)[pad:pad + n]
    return out + level * float(np.real(factor[0]))


def _continued(x: Array, pad: int) -> Array:
    """``pad`` samples continuing ``x`` (N,) past its last one: (pad,).

    A causal filter delays the signal: its inverse needs the filtered record beyond the end,
    which a mirror cannot give (a mirror reverses the delay: an error of about twice the
    delay times the slope: 5.7 mm at the end of a deflection of 8 mm rms behind a 60 Hz
    elliptic). The
    continuation is the least-squares linear predictor of order :data:`AR_ORDER`, fitted to
    the last ``AR_FIT * AR_ORDER`` samples (their mean removed; roots outside the unit circle
    reflected into it, the same spectrum without growth), run on past the end: it carries
    the end's value, slope and curvature and the band-limited signal's oscillation. It is
    faded out into the mean over the last two thirds of ``pad`` (what a root on the unit
    circle keeps oscillating ends before the FFT's zeros). A record too short for the fit
    (fewer than 4 orders), or one with a sample not finite, is mirrored instead.
    """
    from scipy.signal import lfilter, lfiltic

    p = AR_ORDER
    seg = x[-min(len(x), AR_FIT * p):]
    if len(seg) < 4 * p or not np.all(np.isfinite(seg)):
        if len(x) < 2:
            return np.full(pad, x[-1])
        # the record mirrored about its last sample, repeated as often as pad needs
        idx = np.abs((len(x) - 2 - np.arange(pad)) % (2 * len(x) - 2) - (len(x) - 1))
        return x[len(x) - 1 - idx]
    mean = float(np.mean(seg))
    s = seg - mean
    lagged = np.column_stack([s[p - k - 1:len(s) - k - 1] for k in range(p)])
    coef = np.linalg.lstsq(lagged, s[p:], rcond=None)[0]
    roots = np.roots(np.concatenate([[1.0], -coef]))
    outside = np.abs(roots) > 1.0
    if np.any(outside):
        roots[outside] = 1.0 / np.conj(roots[outside])  # the same spectrum, not growing
        coef = -np.real(np.poly(roots))[1:]
    den = np.concatenate([[1.0], -coef])
    zi = lfiltic([1.0], den, s[::-1][:p])
    ahead = lfilter([1.0], den, np.zeros(pad), zi=zi)[0]
    fade = np.ones(pad)
    k = pad // 3
    fade[k:] = 0.5 * (1.0 + np.cos(np.pi * np.arange(pad - k) / (pad - k)))
    return ahead * fade + mean


def half_power_band(stages: Prefilter, dt: float, sos: Array | None = None
                    ) -> tuple[float | None, float | None]:
    """The cascade's half-power band (Hz): the lowest and highest frequency where
    |H|^2 >= 1/2; None where it reaches 0 Hz (no high-pass) or the Nyquist frequency (no
    low-pass). Below f_lo and above f_hi :func:`compensate` cannot restore the signal."""
    from scipy.optimize import brentq
    from scipy.signal import sosfreqz

    sos = design(stages, dt) if sos is None else sos
    fs = 1.0 / dt
    grid = np.geomspace(1e-6 * fs, 0.5 * fs, 4000)

    def excess(f: float) -> float:
        return float(np.abs(sosfreqz(sos, worN=[f], fs=fs)[1][0]) ** 2 - HALF_POWER)

    power = np.abs(sosfreqz(sos, worN=grid, fs=fs)[1]) ** 2
    inside = np.flatnonzero(power >= HALF_POWER)
    if not inside.size:
        raise SpecError(f"{stages[0].where if stages else 'a prefilter'}: the prefilter passes "
                        "no frequency at half power "
                        f"(|H|^2 < 1/2 everywhere below the Nyquist frequency {0.5 * fs:g} Hz)")
    i, j = int(inside[0]), int(inside[-1])
    lo = None if i == 0 else brentq(excess, grid[i - 1], grid[i])
    hi = None if j == len(grid) - 1 else brentq(excess, grid[j], grid[j + 1])
    return lo, hi


def lost_waves(stages: Prefilter, dt: float, speed: float) -> dict[str, Any]:
    """What the preprocessing cannot undo, as plain data for an estimate's ``sensors`` record.

    Returns
    -------
    dict
        ``stages`` (the description), ``compensation`` (per stage, :attr:`Stage.compensation`),
        ``lost_below_hz``/``longest_wave_m`` (the highest half-power corner of a high-pass stage:
        waves longer than speed / f_lo lose energy) and ``lost_above_hz``/``shortest_wave_m``
        (the lowest of a low-pass stage: waves shorter than speed / f_hi), each present only when
        it applies;
        ``speed`` in m/s.
    """
    # per stage, so that one stage's ripple does not move another's corner
    bands = [half_power_band((s,), dt) for s in stages]
    los = [b[0] for b in bands if b[0] is not None]
    his = [b[1] for b in bands if b[1] is not None]
    lo, hi = (max(los) if los else None), (min(his) if his else None)
    out: dict[str, Any] = {"stages": describe(stages),
                           "compensation": [s.compensation for s in stages]}
    if lo is not None:
        out["lost_below_hz"] = float(lo)
        if speed > 0:
            out["longest_wave_m"] = float(speed / lo)
    if hi is not None:
        out["lost_above_hz"] = float(hi)
        if speed > 0:
            out["shortest_wave_m"] = float(speed / hi)
    return out
