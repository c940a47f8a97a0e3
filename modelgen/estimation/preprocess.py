"""From sensor channels to the measured coordinates y = q the observers take.

Every channel the observers use is a linear relation of the coordinates, read from the
vehicle's geometry (:class:`~modelgen.model.vehicle.Geometry`, from the compiled model):

  displacement of a coordinate          y_i = q_i
  suspension deflection above tyre j    d_j = D_j q           (D the deflection Jacobian)
  body accelerometer above tyre j       h_j = (E_j + D_j) q   (the corner height, E_j q the
                                                               wheel's height), its
                                                               acceleration integrated twice
  acceleration of a coordinate          q_i, integrated twice

Stacked, the relations A q = b are solved sample by sample by weighted least squares (weights
1 / sigma^2 of each row, an integrated acceleration counted with its in-band noise,
:func:`integrated_noise_sigma`): q = G b with G = pinv(W^(1/2) A) W^(1/2). Hub accelerometers
(accelerations of a wheel coordinate) enter only when the other channels leave a coordinate
undetermined: integrated twice they drift at long waves, where the deflection sensors do not.
Rates and laser heights are not used (the laser is the inertial profiler's sensor,
:mod:`modelgen.estimation.baselines.inertial`). When every coordinate is measured directly, y is
those channels as they are.

So the ``paper`` suites give y directly; the 2008 tractor's paper suite (q1, q2, roll, body
acceleration) gives z by double integration and the wheels from the deflections; the
``instrumented`` suite gives the body from the corner heights (least squares over the corners)
and the wheels from the corners minus the deflections. A coordinate no vertical sensor can see
(its column of the corner Jacobian is zero and it is no tyre's wheel: the full car's yaw, whose
linearization is decoupled from the vertical motion) is set to 0. Any other coordinate the
channels leave undetermined is a DataError naming the channels that would determine it.

The relations are the kinematics linearized about the static equilibrium: the neglected terms
are of third order in the angles, below 3 um for ride angles under 25 mrad on a 2 m track.

Long-wave limit: double integration needs its drift removed, here by a zero-phase high-pass
(2nd-order Butterworth applied forward and backward, after each integration) with cut-off
speed / ``longest_wave_m`` (default 250 m): waves longer than that are lost from every
integrated coordinate, so from the road estimated on it. At the default the loss at the
evaluation band's 50 m limit is 0.03 dB (four passes of |H|^2 = r^4 / (1 + r^4), r = 5); the
price is the drift of the integrated sensor noise at waves of 50-250 m: 0.02 m/s^2 of
accelerometer noise leaves about 0.6 mm there (:func:`integrated_noise_sigma` above
speed / 250 m; 0.4-2.4 mm measured on lcpc-plates), outside the evaluated band, and about
0.05 mm above the 50 m wave.

Runtime-safe: NumPy and SciPy only.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel
from modelgen.runtime.core import compiled_geometry
from modelgen.world.sensors import Channel, channel_catalog

Array = NDArray[np.float64]
DEFAULT_LONGEST_WAVE = 250.0
#: The wavelength (m) above which the integrated-noise drift is counted as "long-wave", not as
#: measurement noise, by :func:`measurement_sigmas` (the evaluation band's longest wave).
NOISE_LONGEST_WAVE = 50.0
#: Singular values below this fraction of the largest leave a direction undetermined.
RANK_TOLERANCE = 1e-9
#: Smallest sigma a row is weighted with (a noise-free channel), in its SI unit.
SIGMA_FLOOR = 1e-12


def _highpass(speed: float, longest_wave_m: float, dt: float) -> Array:
    from scipy.signal import butter

    if not (longest_wave_m > 0 and np.isfinite(longest_wave_m)):
        raise DataError(f"longest_wave_m must be > 0 m, got {longest_wave_m!r}")
    if not (speed > 0 and np.isfinite(speed)):
        raise DataError(f"integrating accelerations needs a forward speed > 0, got {speed!r}")
    return butter(2, speed / longest_wave_m, btype="highpass", fs=1.0 / dt, output="sos")


def integrate_twice(acc: Array, dt: float, speed: float,
                    longest_wave_m: float = DEFAULT_LONGEST_WAVE) -> Array:
    """Displacement (m) from acceleration (m/s^2), shape (N,) or (N, k).

    Trapezoidal double integration along axis 0; after each integration the drift is removed by
    a 2nd-order zero-phase Butterworth high-pass at ``speed / longest_wave_m`` (Hz), so waves
    longer than ``longest_wave_m`` (m) are not recovered. Each filtering runs over the record
    extended by two cut-off wavelengths at both ends (:func:`extend_smoothly`), so the
    filter's start-up transients stay outside the record.
    """
    from scipy.integrate import cumulative_trapezoid
    from scipy.signal import sosfiltfilt

    sos = _highpass(speed, longest_wave_m, dt)
    a = np.asarray(acc, dtype=float)
    flat = a.reshape(a.shape[0], -1)
    n = flat.shape[0]
    wave = longest_wave_m / speed / dt  # samples per cut-off wavelength
    fit = int(min(n, max(3, np.ceil(3 * wave))))
    pad = int(min(fit - 1, np.ceil(2 * wave)))

    def highpass(v: Array) -> Array:
        cols = [sosfiltfilt(sos, extend_smoothly(c, pad, fit))[pad:pad + n] for c in v.T]
        return np.column_stack(cols)

    vel = highpass(cumulative_trapezoid(flat, dx=dt, initial=0.0, axis=0))
    disp = highpass(cumulative_trapezoid(vel, dx=dt, initial=0.0, axis=0))
    return disp.reshape(a.shape)


def extend_smoothly(z: Array, pad: int, fit: int) -> Array:
    """z (N,) extended by ``pad`` samples at both ends, for zero-phase filtering near the ends.

    At each end a quadratic is fitted by least squares over the last ``fit`` samples; the
    extension is that quadratic continued plus the residual's odd reflection about the end
    sample. Value and slope stay continuous (as with a plain odd reflection) and so does the
    long-wave curvature the quadratic carries: a plain reflection flips it, a kink whose
    transient through a high-pass at wavelength L grows as curvature * (L / 2 pi)^2 (on class C
    roads several mm at L = 100 m). Returns an array of N + 2 pad samples.

    Raises
    ------
    DataError
        If ``pad`` is not below ``fit`` or ``fit`` exceeds N (or is below 3).
    """
    z = np.asarray(z, dtype=float)
    if not (3 <= fit <= z.size and 0 <= pad < fit):
        raise DataError(f"extend_smoothly needs 0 <= pad < fit <= N and fit >= 3, got pad "
                        f"{pad}, fit {fit}, N {z.size}")

    def tail(v: Array) -> Array:
        n = np.arange(fit, dtype=float)
        seg = v[-fit:]
        coef = np.polyfit(n, seg, 2)
        r = seg - np.polyval(coef, n)
        d = np.arange(1, pad + 1)
        return np.polyval(coef, fit - 1 + d) + 2 * r[-1] - r[-1 - d]

    return np.concatenate([tail(z[::-1])[::-1], z, tail(z)])


def integrated_noise_sigma(sigma_acc: float, dt: float, speed: float,
                           longest_wave_m: float = NOISE_LONGEST_WAVE) -> float:
    """Std (m) of white acceleration noise (sigma_acc m/s^2 per sample) integrated twice,
    counted above the frequency speed / longest_wave_m only.

    One-sided noise density S_a = 2 sigma^2 dt; the displacement density S_a / (2 pi f)^4
    integrated from f_0 = speed / longest_wave_m gives S_a / (3 (2 pi)^4 f_0^3). Below f_0
    the drift is indistinguishable from long road waves (and is removed with them).
    """
    f0 = speed / longest_wave_m
    return float(np.sqrt(2 * sigma_acc**2 * dt / (3 * (2 * np.pi) ** 4 * f0**3)))


@dataclass(frozen=True)
class Reconstruction:
    """How y = q is formed from a measurement's channels (module doc).

    Attributes
    ----------
    channels : tuple of str
        The channels used, one row each.
    integrated : tuple of bool
        Whether each row's value is its channel integrated twice.
    A : ndarray, (n_rows, n_q)
        The linear relation of each row to the coordinates.
    sigma : ndarray, (n_rows,)
        White-noise-equivalent std of each row's value (m or rad).
    G : ndarray, (n_q, n_rows)
        y = G b, b the rows' values; the zeroed coordinates' rows of G are 0.
    zeroed : tuple of str
        Coordinates no vertical sensor sees, set to 0.
    direct : bool
        Every coordinate is a channel of its own: y is those channels as they are.
    """

    channels: tuple[str, ...]
    integrated: tuple[bool, ...]
    A: Array
    sigma: Array
    G: Array
    zeroed: tuple[str, ...]
    direct: bool


def channel_sigmas(meas: Any) -> dict[str, float]:
    """The channels' noise sigmas a measurement states (``metadata['noise_sigma']``, a mapping
    or its JSON text); {} when it states none."""
    value = meas.metadata.get("noise_sigma", {})
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except json.JSONDecodeError:
            raise DataError(f"metadata noise_sigma is not a JSON object of channel sigmas: "
                            f"{value[:80]!r}") from None
    if not isinstance(value, Mapping):
        raise DataError(f"metadata noise_sigma must map channels to sigmas, got {value!r}")
    try:
        return {str(k): float(v) for k, v in value.items()}
    except (TypeError, ValueError):
        raise DataError(f"metadata noise_sigma must map channels to numbers, got {value!r}"
                        ) from None


def _row(model: VehicleModel, ch: Channel, corner: Array, deflection: Array) -> Array | None:
    n = len(model.coordinates)
    if ch.kind == "displacement" or (ch.kind == "acceleration" and ch.of is not None):
        return np.eye(n)[model.coordinates.index(ch.of)]
    if ch.kind == "deflection":
        return deflection[model.inputs.index(ch.of)]
    if ch.kind == "acceleration":
        return corner[model.inputs.index(ch.at)]
    return None  # rates and lasers are not used


def _determined(A: Array, columns: list[int]) -> Array:
    """Whether each of ``columns`` is fixed by the rows of A (not in A's null space)."""
    if A.shape[0] == 0:
        return np.zeros(len(columns), bool)
    sub = A[:, columns]
    _, s, vt = np.linalg.svd(sub)
    rank = int(np.sum(s > RANK_TOLERANCE * max(s.max(initial=0.0), 1e-300)))
    null = vt[rank:]
    return np.all(np.abs(null) < 1e-9, axis=0) if null.size else np.ones(len(columns), bool)


def reconstruction(meas: Any, model: VehicleModel, params: ParameterSet,
                   sigmas: Mapping[str, float] | None = None) -> Reconstruction:
    """The plan of :func:`measured_coordinates` for a measurement (module doc).

    Raises
    ------
    DataError
        Naming the coordinates the channels leave undetermined and the channels that would
        determine them.
    """
    catalog = channel_catalog(model)
    present = [catalog[n] for n in meas.channels if n in catalog]
    direct = {c.of: c.name for c in present if c.kind == "displacement"}
    coords = model.coordinates
    if all(c in direct for c in coords):
        rows = [catalog[direct[c]] for c in coords]
        eye = np.eye(len(coords))
        return Reconstruction(tuple(ch.name for ch in rows), (False,) * len(coords), eye,
                              np.array([ch.sigma for ch in rows]), eye, (), True)
    geometry = compiled_geometry(model, params)
    corner, deflection = geometry.corner_jacobian, geometry.deflection_jacobian
    wheels = {coords[r] for r in geometry.wheel_rows}
    stated = dict(channel_sigmas(meas) if sigmas is None else sigmas)
    speed, dt = float(np.mean(meas.speed)), meas.dt

    def rows_of(channels: list[Channel]) -> list[tuple[Channel, Array, bool, float]]:
        out = []
        for ch in channels:
            row = _row(model, ch, corner, deflection)
            if row is None:
                continue
            integrated = ch.kind == "acceleration"
            sigma = stated.get(ch.name, ch.sigma)
            if integrated:
                sigma = integrated_noise_sigma(sigma, dt, speed)
            out.append((ch, row, integrated, sigma))
        return out

    hub = [c for c in present if c.kind == "acceleration" and c.of in wheels]
    used = rows_of([c for c in present if c not in hub])
    seen = np.any(np.abs(corner) > 0, axis=0)
    zeroed = [i for i, c in enumerate(coords) if not seen[i] and c not in wheels
              and c not in direct]
    wanted = [i for i in range(len(coords)) if i not in zeroed]

    def matrix(rows: list[tuple[Channel, Array, bool, float]]) -> Array:
        return np.array([r[1] for r in rows]).reshape(len(rows), len(coords))

    if not _determined(matrix(used), wanted).all():
        used += rows_of(hub)
    A = matrix(used)
    ok = _determined(A, wanted)
    if not ok.all():
        missing = [coords[i] for i, good in zip(wanted, ok, strict=True) if not good]
        raise DataError(_missing_message(model, missing, geometry.wheel_rows,
                                         [c.name for c in present], list(meas.channels)))
    sigma = np.array([r[3] for r in used])
    w = 1.0 / np.maximum(sigma, SIGMA_FLOOR)
    G = np.zeros((len(coords), len(used)))
    G[wanted] = np.linalg.pinv(A[:, wanted] * w[:, None]) * w[None, :]
    return Reconstruction(tuple(r[0].name for r in used), tuple(r[2] for r in used), A, sigma,
                          G, tuple(coords[i] for i in zeroed), False)


def _missing_message(model: VehicleModel, missing: list[str], rows: tuple[int, ...],
                     usable: list[str], present: list[str]) -> str:
    catalog = channel_catalog(model)
    by = {(c.kind, c.of, c.at): c.name for c in catalog.values()}
    wheel_of = {model.coordinates[r]: w for w, r in zip(model.inputs, rows, strict=True)}
    hints = []
    for c in missing:
        options = [repr(by[("displacement", c, None)]), repr(by[("acceleration", c, None)])]
        if c in wheel_of:
            options.insert(1, f"{by[('deflection', wheel_of[c], None)]!r} with the body's "
                              "coordinates")
        hints.append(f"{c}: give {' or '.join(options)}")
    return (f"the observer needs every coordinate of {model.name}, and the channels present "
            f"leave {', '.join(missing)} undetermined ({'; '.join(hints)}); usable channels "
            f"present: {', '.join(usable) or 'none'} (all present: {', '.join(present)})")


def measured_coordinates(meas: Any, model: VehicleModel, params: ParameterSet,
                         longest_wave_m: float = DEFAULT_LONGEST_WAVE) -> Array:
    """The observers' measurement y (N, n_q) from a measurement's channels (module doc).

    Parameters
    ----------
    meas : Measurement
    model : VehicleModel
    params : ParameterSet
        The vehicle's parameters (its geometry).
    longest_wave_m : float
        Drift-removal limit (m) of integrated accelerations.

    Raises
    ------
    DataError
        Naming the coordinates left undetermined and the channels that would determine them.
    """
    plan = reconstruction(meas, model, params)
    if plan.direct:
        return np.column_stack([meas.channels[n] for n in plan.channels])
    b = np.column_stack([meas.channels[n] for n in plan.channels])
    integrated = [k for k, flag in enumerate(plan.integrated) if flag]
    if integrated:
        b[:, integrated] = integrate_twice(b[:, integrated], meas.dt,
                                           float(np.mean(meas.speed)), longest_wave_m)
    return b @ plan.G.T


def measurement_sigmas(meas: Any, model: VehicleModel, params: ParameterSet,
                       sigmas: Mapping[str, float] | None = None) -> Array:
    """White-noise-equivalent std (m or rad) of each coordinate of y, shape (n_q,).

    From the channels' sigmas (default those the measurement states, else the channels' own)
    through the least squares of :func:`measured_coordinates`: cov(y) = G diag(sigma^2) G^T,
    an integrated acceleration counted with its in-band part (:func:`integrated_noise_sigma`).
    A zeroed coordinate gets the smallest sigma of the others. Used as the measurement noise of
    the Kalman baseline.
    """
    plan = reconstruction(meas, model, params, sigmas)
    if plan.direct:
        stated = dict(channel_sigmas(meas) if sigmas is None else sigmas)
        catalog = channel_catalog(model)
        return np.array([stated.get(n, catalog[n].sigma) for n in plan.channels])
    var = (plan.G**2) @ plan.sigma**2
    zeroed = [model.coordinates.index(c) for c in plan.zeroed]
    if zeroed:
        others = np.delete(var, zeroed)
        var[zeroed] = others.min() if others.size else 0.0
    return np.sqrt(var)
