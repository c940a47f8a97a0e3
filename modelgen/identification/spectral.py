"""Identification from one accelerometer on an unknown road: a fit of its spectrum.

With a body accelerometer alone the coordinates cannot be formed without the model whose
parameters are sought (the equation-error fit would confirm its start), but the channel's
power spectral density still carries the vehicle: for a road whose elevation spectrum falls as
the inverse square of frequency (ISO 8608, waviness 2: a white road slope, so at constant speed
a white road velocity) the acceleration's PSD is

    P(f) = A |H(f; theta)|^2 / (2 pi f)^2 + N,

(N from the channel's stated noise sigma)

H the linear model's transfer function from the road to the channel (H = -w^2 J (K - w^2 M + j
w B)^-1 (C + j w D), J the channel's row), A the road's level and N the sensor's white noise
floor. The fit is a least-squares fit of log P to the Welch estimate over a band (SciPy's
``least_squares`` from three starts, the parameters as log ratios to their start values, A in
closed form per step). H tends to the road itself at low frequency (the body follows slow
waves), so the shape fixes the parameters and A only scales: with the body mass as the
reference, springs, dampers, the unsprung mass and the tyre stiffness are identifiable (the
tyre damping barely: it shows above the wheel hop only). For vehicles with one road input;
several inputs share one spectrum only with their cross-spectra, not modelled here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import welch

from modelgen.errors import DataError, SpecError
from modelgen.estimation.baselines.akf import channel_rows, raw_channels
from modelgen.estimation.gaps import interpolated_measurement
from modelgen.identification.identify import Identified
from modelgen.model.parameters import ParameterSet
from modelgen.model.perturbation import parameter_group
from modelgen.model.vehicle import VehicleModel
from modelgen.runtime.core import compiled_model

Array = NDArray[np.float64]
DEFAULT_BAND_HZ = (0.5, 30.0)
ISO_BAND = (0.011, 2.83)  # cycles/m
SEGMENT_S = 8.0
#: The shortest drive the spectral fit takes (s): its held-back fifth must hold at least one
#: and a half Welch segments. Measured (quarter car, body accelerometer, suspension +20 %,
#: unsprung mass -20 %): 15 s and 25 s drives gave rms log errors of 0.70 and 0.31 and the
#: stiffness +50 % / the unsprung mass -31 % with held-back scores no better than noise; an
#: 80 s drive every value within 3.2 % of the truth.
MIN_DRIVE_S = 60.0
#: The fit's bound on each log ratio to the start value (x20 either way).
Z_BOUND = 3.0
#: The largest 1-sigma uncertainty of a parameter's log ratio (about +-30 %) still counted
#: as determined by the spectrum.
LOG_STD_LIMIT = 0.3


@dataclass
class SpectralFit:
    """The result of :func:`identify_spectrum`."""

    params: ParameterSet
    free: tuple[str, ...]
    channel: str
    rms_log_error: float
    road_level: float
    noise_floor: float
    validation: float = float("nan")
    start_validation: float = float("nan")
    undetermined: dict[str, str] = field(default_factory=dict)

    def as_identified(self, source: str) -> Identified:
        """The fit as an :class:`~modelgen.identification.identify.Identified` (no intervals;
        the validation is 1 - the rms log error of the PSD on the held-back last fifth of the
        drive, the fit made on the rest; the start values' on the same stretch beside it)."""
        return Identified(self.params, self.free, {}, self.validation, {},
                          f"spectral fit of {self.channel} on an unknown ISO 8608 road",
                          [source], {}, self.start_validation, dict(self.undetermined))


def _response(model: VehicleModel, values: dict[str, float], row: Array, w: Array) -> Array:
    lin, _, _ = compiled_model(model, ParameterSet(model.name, "fit", values, {}, "<fit>"))
    out = np.empty(w.size, dtype=complex)
    for k, wk in enumerate(w):
        q = np.linalg.solve(lin.K - wk * wk * lin.M + 1j * wk * lin.B, lin.C + 1j * wk * lin.D)
        out[k] = -wk * wk * (row @ q[:, 0])
    return out


def identify_spectrum(meas: object, model: VehicleModel, start: ParameterSet,
                      free: Sequence[str] | None = None, channel: str | None = None,
                      band: tuple[float, float] = DEFAULT_BAND_HZ) -> SpectralFit:
    """Fit the free parameters to one acceleration channel's spectrum (module doc).

    Raises
    ------
    SpecError
        For a vehicle with several road inputs, or an unknown free parameter.
    DataError
        Without an acceleration channel, or when the fit fails.
    """
    if len(model.inputs) != 1:
        raise SpecError(f"the spectral fit takes vehicles with one road input; {model.name} has "
                        f"{len(model.inputs)} (use the equation-error fit with deflection "
                        "sensors)")
    meas = interpolated_measurement(meas)
    chans = [c for c in raw_channels(meas, model) if c.kind == "acceleration"]
    if channel is not None:
        chans = [c for c in chans if c.name == channel]
    if not chans:
        raise DataError(f"no acceleration channel{' ' + repr(channel) if channel else ''} in "
                        f"the measurement; present: {', '.join(meas.channels)}")
    ch = chans[0]
    # default: every mass, spring and damper but the body mass (the scale) and the tyre damping
    # (it shapes the spectrum only above the wheel hop, where the road is weak: -57 % to -83 %
    # off on the benchmark when freed)
    free = [p.name for p in model.parameters if p.unit in ("kg", "N/m", "N*s/m")
            and parameter_group(p) not in ("body_mass", "tyre_damping") and not p.role] \
        if free is None else list(free)
    bad = [n for n in free if n not in start.values]
    if bad:
        raise SpecError(f"unknown parameter(s) {bad}; {model.name} has {list(start.values)}")
    lin, _, geometry = compiled_model(model, start)
    row = channel_rows(model, [ch], geometry, start.values)[0, 2:]
    fs = 1.0 / float(meas.dt)
    x = np.asarray(meas.channels[ch.name], float)
    if len(x) / fs < MIN_DRIVE_S:
        raise DataError(f"{meas.metadata.get('source', 'the drive')}: {len(x) / fs:.1f} s is too "
                        f"short for the spectral fit (at least {MIN_DRIVE_S:g} s: the spectrum of "
                        f"a shorter drive is mostly the estimate's own scatter); give a longer "
                        "drive")
    speed = float(np.mean(meas.speed))
    low, high = max(band[0], ISO_BAND[0] * speed), min(band[1], 0.45 * fs, ISO_BAND[1] * speed)
    # the sensor's white noise, one-sided PSD from its stated sigma
    N = 2.0 * float(ch.sigma) ** 2 / fs

    def problem(part: Array) -> tuple[Array, Any]:
        """(log P, model_psd) over the band for a stretch of the channel."""
        f, P = welch(part, fs=fs, nperseg=min(int(SEGMENT_S * fs), len(part)))
        # ISO 8608 states the road's spectrum over 0.011-2.83 cycles/m: beyond it the model's
        # white slope is an extrapolation (the simulated roads stop there)
        keep = (f >= low) & (f <= high)
        if keep.sum() < 10:
            raise DataError(f"too few frequencies in the band {band} Hz: give a longer drive")
        f, P = f[keep], P[keep]
        w = 2 * np.pi * f

        def model_psd(z: Array) -> tuple[Array, float]:
            values = {**start.values, **{n: start.values[n] * np.exp(z[j])
                                         for j, n in enumerate(free)}}
            shape = np.abs(_response(model, values, row, w)) ** 2 / (w * w)
            # the road level in closed form: the mean log ratio (the log residual's offset)
            A = float(np.exp(np.mean(np.log(np.maximum(P - N, 1e-3 * P)) - np.log(shape))))
            return A * shape + N, A

        return np.log(P), model_psd

    def fitted(part: Array) -> tuple[Any, Any]:
        logP, model_psd = problem(part)

        def residual(z: Array) -> Array:
            return np.log(model_psd(z)[0]) - logP

        # a few starts around the data sheet: the log-spectrum has local minima where a
        # resonance is fitted with the wrong mode
        best = None
        for start_z in ([0.0] * len(free), [0.3] * len(free), [-0.3] * len(free)):
            trial = least_squares(residual, np.array(start_z), bounds=(-Z_BOUND, Z_BOUND))
            if best is None or (trial.success and trial.cost < best.cost):
                best = trial
        if not best.success:
            raise DataError(f"the spectral fit did not converge: {best.message}")
        return best, residual

    fit, _ = fitted(x)
    values = {**start.values, **{n: start.values[n] * float(np.exp(fit.x[j]))
                                 for j, n in enumerate(free)}}
    A = problem(x)[1](fit.x)[1]
    # held-back validation: fitted on the first 80 % of the drive, scored on the rest against
    # the start values on the same stretch (1 - the rms log error of the PSD)
    cut = int(0.8 * len(x))
    early, _ = fitted(x[:cut])
    logP_late, psd_late = problem(x[cut:])

    def held(z: Array) -> float:
        return 1.0 - float(np.sqrt(np.mean((np.log(psd_late(z)[0]) - logP_late) ** 2)))

    validation, start_validation = held(early.x), held(np.zeros(len(free)))
    undetermined = _spectral_undetermined(fit, free)
    source = f"identified from the spectrum of {ch.name} (least squares on log PSD)"
    params = ParameterSet(model.name, "identified", values,
                          {**start.sources, **dict.fromkeys(free, source)}, "<identified>")
    return SpectralFit(params, tuple(free), ch.name,
                       float(np.sqrt(np.mean(fit.fun ** 2))), float(A), float(N),
                       validation, start_validation, undetermined)


def _spectral_undetermined(fit: Any, free: Sequence[str]) -> dict[str, str]:
    """Free parameters at the fit's bound, or whose log ratio the spectrum pins down no
    better than :data:`LOG_STD_LIMIT` (1 sigma from the Gauss-Newton covariance
    s^2 (J^T J)^-1 of the log-PSD residual; Welch's neighbouring bins are correlated, so that
    sigma is optimistic, which makes the check lenient, never strict)."""
    out = {}
    J = np.asarray(fit.jac, float)
    dof = max(J.shape[0] - J.shape[1], 1)
    s2 = float(np.sum(fit.fun ** 2)) / dof
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    null = sv <= 1e-9 * max(sv.max(), 1e-300)
    # var(z_j) = s^2 sum_k V_jk^2 / sv_k^2; a direction the residual does not see (sv ~ 0)
    # makes every parameter with a share in it undetermined
    var = s2 * ((vt[~null].T ** 2) @ (1.0 / sv[~null] ** 2))
    var[np.any(np.abs(vt[null]) > 1e-6, axis=0)] = np.inf
    std = np.sqrt(var)
    for j, name in enumerate(free):
        if abs(fit.x[j]) > 0.99 * Z_BOUND:
            out[name] = (f"ran to the fit's bound (x{np.exp(Z_BOUND):.0f} or "
                         f"/{np.exp(Z_BOUND):.0f} of the start)")
        elif not std[j] <= LOG_STD_LIMIT:
            out[name] = (f"the spectrum barely depends on it (its log ratio +-{std[j]:.2g}, "
                         "1 sigma): fix it (leave it out of --free)")
    return out
