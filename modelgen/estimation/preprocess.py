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
channels leave undetermined is reconstructed through the model rows no road input drives, its
zero dynamics (:class:`ZeroDynamics`: the quarter car's wheel from a body accelerometer, a
tractor wheel whose deflection sensor failed from the body's rows), when those are stable;
otherwise a DataError names the channels that would determine it. A channel's logger pre-filter
stages are undone first, offline (:func:`undo_prefilter_phase`): their phase always, their gain
where the stage allows; what they removed for good is in the sensors record (``prefilters``,
``longest_wave_m``, ``shortest_wave_m``).

The relations are the kinematics linearized about the static equilibrium: the neglected terms
are of third order in the angles, below 3 um for ride angles under 25 mrad on a 2 m track.

Long-wave limit: double integration needs its drift removed, here by a zero-phase high-pass
(2nd-order Butterworth applied forward and backward, after each integration, over the record
extended at each end by a quadratic continuation plus the mirrored residual,
:func:`extend_smoothly`) with cut-off speed / ``longest_wave_m`` (default 250 m): waves longer
than that are lost from every integrated coordinate, so from the road estimated on it. At the
default the loss at the evaluation band's 50 m limit is 0.03 dB (four passes of
|H|^2 = r^4 / (1 + r^4), r = 5); the price is the drift of the integrated sensor noise at waves
of 50-250 m: 0.02 m/s^2 of accelerometer noise leaves about 0.6 mm there
(:func:`integrated_noise_sigma` above speed / 250 m; 0.4-2.4 mm measured on lcpc-plates),
outside the evaluated band, and about 0.05 mm above the 50 m wave.

Gaps: a short gap is interpolated through the filters; a coordinate is missing (NaN) where a
channel it is made of was. A long gap in an accelerometer (:data:`SPLIT_GAP_S`) is filled from
the other channels where they determine it (:mod:`modelgen.estimation.gap_fill`; those rows
are data), else it splits that channel's integration, and the coordinates made from it are
missing over :data:`SPLIT_MARGIN_SHARE` of the high-pass wavelength next to the split.

Runtime-safe: NumPy and SciPy only.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError
from modelgen.estimation.gap_fill import filled_from_others
from modelgen.estimation.gaps import DEFAULT_MAX_GAP_S, interpolated_measurement
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel
from modelgen.runtime.core import compiled_model
from modelgen.world.logger_filters import Prefilter, compensate, lost_waves
from modelgen.world.sensors import Channel, body_point, channel_catalog

Array = NDArray[np.float64]
DEFAULT_LONGEST_WAVE = 250.0
#: The wavelength (m) above which the integrated-noise drift is counted as "long-wave", not as
#: measurement noise, by :func:`measurement_sigmas` (the evaluation band's longest wave).
NOISE_LONGEST_WAVE = 50.0
#: The shortest wavelength (m) the estimates are judged on: differentiated coordinates are
#: low-passed at speed / SHORTEST_WAVE Hz.
SHORTEST_WAVE = 0.5
#: Singular values below this fraction of the largest leave a direction undetermined.
RANK_TOLERANCE = 1e-9
#: Smallest sigma a row is weighted with (a noise-free channel), in its SI unit.
SIGMA_FLOOR = 1e-12
#: A gap in an accelerometer longer than this (s; a logger that stopped) that the other
#: channels cannot fill (:mod:`modelgen.estimation.gap_fill`) splits its integration: each
#: piece is integrated on its own, as the observers restart after such a gap
#: (:data:`modelgen.estimation.gaps.DEFAULT_MAX_GAP_S`). Interpolated
#: through the integrators instead, the accelerations at the gap's two ends would be held
#: across it and integrated twice: a T^2 / 2, 0.9 m for a wheel's 20 m/s^2 over 0.3 s, enough
#: to make an observer diverge, and the zero-phase high-pass spreads it over the samples
#: either side.
SPLIT_GAP_S = DEFAULT_MAX_GAP_S
#: Next to a split the integrated coordinates are not valid over this share of the drift
#: high-pass's cut-off wavelength (``longest_wave_m``; 30 m at the default 250 m), travelled
#: at the piece's mean speed. Each piece's double integral is known up to a + b t; its
#: zero-phase high-pass then cannot tell that trend from the road's long waves near the
#: piece's end, whose continuation it does not know. Measured on the logger corpus's gaps
#: drive (a 1 s gap in every channel at 36 km/h): the body's height is off by up to 12 mm
#: over the last 3 s before the gap against under 1 mm in the same drive unsplit; the
#: corpus's band-passed error is 6.3x / 2.4x / 1.4x / 1.15x / 1.15x / 1.2x the clean
#: file's (sta-implicit) with margins of 0 / 1 / 2 / 3 / 4 / 5 s, akf-rts 1.6x at 2 s,
#: 1.1x at 3 s and 1.3x at 4 s.
SPLIT_MARGIN_SHARE = 0.12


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

    a = np.asarray(acc, dtype=float)
    flat = a.reshape(a.shape[0], -1)
    vel = _drift_removed(cumulative_trapezoid(flat, dx=dt, initial=0.0, axis=0), dt, speed,
                         longest_wave_m)
    disp = _drift_removed(cumulative_trapezoid(vel, dx=dt, initial=0.0, axis=0), dt, speed,
                          longest_wave_m)
    return disp.reshape(a.shape)


def integrate_once(acc: Array, dt: float, speed: float,
                   longest_wave_m: float = DEFAULT_LONGEST_WAVE) -> Array:
    """Rate from acceleration, (N, k): the first stage of :func:`integrate_twice`."""
    from scipy.integrate import cumulative_trapezoid

    return _drift_removed(cumulative_trapezoid(acc, dx=dt, initial=0.0, axis=0), dt, speed,
                          longest_wave_m)


def _drift_removed(v: Array, dt: float, speed: float, longest_wave_m: float) -> Array:
    """Each column (N, k) through the zero-phase drift high-pass, over the extended record."""
    from scipy.signal import sosfiltfilt

    sos = _highpass(speed, longest_wave_m, dt)
    n = v.shape[0]
    wave = longest_wave_m / speed / dt  # samples per cut-off wavelength
    fit = int(min(n, max(3, np.ceil(3 * wave))))
    pad = int(min(fit - 1, np.ceil(2 * wave)))
    cols = [sosfiltfilt(sos, extend_smoothly(c, pad, fit, "even"))[pad:pad + n] for c in v.T]
    return np.column_stack(cols)


def extend_smoothly(z: Array, pad: int, fit: int, reflection: str = "odd",
                    end_samples: int = 1) -> Array:
    """z (N,) extended by ``pad`` samples at both ends, for zero-phase filtering near the ends.

    At each end a quadratic is fitted by least squares over the last ``fit`` samples; the
    extension is that quadratic continued plus the residual's reflection about the end
    sample. The quadratic keeps the long-wave curvature continuous: a plain reflection flips
    it, a kink whose transient through a high-pass at wavelength L grows as
    curvature * (L / 2 pi)^2 (on class C roads several mm at L = 100 m).

    ``reflection="odd"`` (point reflection about the end sample) keeps value and slope
    continuous: right for a profile, whose residual is smooth at the end. ``"even"`` (mirror)
    keeps the value continuous and the residual's mean: right for a signal that oscillates
    faster than the filter's cut-off (a wheel's velocity): the odd reflection of one ending
    on a peak p is offset by 2 p over the whole extension, a step the high-pass smears back
    into the record (on the full car's hub velocity at 72 km/h, 37 mm/s over the last 100 m
    with a 250 m cut-off; 0.4 mm/s mirrored). ``end_samples`` > 1 turns the odd reflection
    about the end point of a straight line fitted to the residual's last ``end_samples``
    samples instead of the end sample itself: for a signal with noise on a smooth part (an
    estimate's error), whose last sample is a noise draw that the point reflection would
    double into an offset of the whole extension. Returns an array of N + 2 pad samples.

    Raises
    ------
    DataError
        If ``pad`` is not below ``fit`` or ``fit`` exceeds N (or is below 3).
    """
    z = np.asarray(z, dtype=float)
    if not (3 <= fit <= z.size and 0 <= pad < fit):
        raise DataError(f"extend_smoothly needs 0 <= pad < fit <= N and fit >= 3, got pad "
                        f"{pad}, fit {fit}, N {z.size}")
    if reflection not in ("odd", "even"):
        raise DataError(f"extend_smoothly reflection must be 'odd' or 'even', got "
                        f"{reflection!r}")
    if not 1 <= end_samples <= fit:
        raise DataError(f"extend_smoothly needs 1 <= end_samples <= fit ({fit}), got "
                        f"{end_samples}")
    even = reflection == "even"

    def tail(v: Array) -> Array:
        n = np.arange(fit, dtype=float)
        seg = v[-fit:]
        coef = np.polyfit(n, seg, 2)
        r = seg - np.polyval(coef, n)
        d = np.arange(1, pad + 1)
        mirrored = r[-1 - d]
        end = r[-1] if end_samples < 2 else \
            np.polyval(np.polyfit(np.arange(end_samples), r[-end_samples:], 1), end_samples - 1)
        return np.polyval(coef, fit - 1 + d) + (mirrored if even else 2 * end - mirrored)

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
    prefiltered : dict of str to tuple of Stage
        The channels a logger pre-filtered, with their filter stages (undone,
        :func:`undo_prefilter_phase`).
    dynamic : ZeroDynamics or None
        The coordinates the channels leave undetermined, reconstructed through the model.
    """

    channels: tuple[str, ...]
    integrated: tuple[bool, ...]
    A: Array
    sigma: Array
    G: Array
    zeroed: tuple[str, ...]
    direct: bool
    prefiltered: dict[str, Prefilter] = field(default_factory=dict)
    dynamic: ZeroDynamics | None = None

    @property
    def band_limited(self) -> bool:
        """Whether some coordinate comes from integrated accelerations (long waves removed)."""
        return any(self.integrated) or (self.dynamic is not None and self.dynamic.integrated)


@dataclass(frozen=True)
class ZeroDynamics:
    """Coordinates U the channels leave undetermined, reconstructed from the determined ones K
    through the rows R of the model that no road input drives (its zero dynamics):

        M_RU q_U'' + B_RU q_U' + K_RU q_U = -(M_RK q_K'' + B_RK q_K' + K_RK q_K),

    the right side from q_K (the least squares), q_K' and q_K'' (from accelerometers where
    they measure them, else by differentiation), integrated exactly (zero-order hold) from a
    quasi-static start. Stable by construction (a DataError otherwise): the invariant zeros of
    the sensor set are the poles of this system (``modelgen check``).

    Attributes
    ----------
    unknown, known, rows : tuple of int
        Coordinate indices U, K and the model rows R used.
    F, Gin : ndarray
        x' = F x + Gin r, x = q_U (first order) or [q_U, q_U'] (second order).
    order : int
        0 (algebraic), 1 or 2.
    M_RK, B_RK, K_RK, K_RU : ndarray
    acceleration_rows : tuple of str
        Channels whose raw accelerations give q_K'' (least squares over them).
    A_acc : ndarray
        Their rows' relation to q'' (the same Jacobians as the displacement rows).
    integrated : bool
        Whether q_K comes from integrated accelerations.
    """

    unknown: tuple[int, ...]
    known: tuple[int, ...]
    rows: tuple[int, ...]
    F: Array
    Gin: Array
    order: int
    M_RK: Array
    B_RK: Array
    K_RK: Array
    K_RU: Array
    acceleration_rows: tuple[str, ...]
    A_acc: Array
    integrated: bool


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


def _row(model: VehicleModel, ch: Channel, geometry: Any, values: Mapping[str, float]
         ) -> Array | None:
    n = len(model.coordinates)
    if ch.kind == "displacement" or (ch.kind == "acceleration" and ch.of is not None):
        return np.eye(n)[model.coordinates.index(ch.of)]
    if ch.kind == "deflection":
        return geometry.deflection_jacobian[model.inputs.index(ch.of)]
    if ch.kind == "acceleration" and ch.at_point:
        return geometry.body_point_jacobian(*body_point(ch, values), where=f"channel "
                                                                          f"{ch.name!r}")
    if ch.kind == "acceleration":
        return geometry.corner_jacobian[model.inputs.index(ch.at)]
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
    catalog = channel_catalog(model, meas.metadata.get("channels") or ())
    present = [catalog[n] for n in meas.channels if n in catalog]
    prefiltered = {c.name: c.prefilter for c in present if c.prefilter}
    direct = {c.of: c.name for c in present if c.kind == "displacement"}
    coords = model.coordinates
    stated = dict(channel_sigmas(meas) if sigmas is None else sigmas)
    if all(c in direct for c in coords):
        rows = [catalog[direct[c]] for c in coords]
        eye = np.eye(len(coords))
        return Reconstruction(tuple(ch.name for ch in rows), (False,) * len(coords), eye,
                              np.array([stated.get(ch.name, ch.sigma) for ch in rows]), eye,
                              (), True, prefiltered)
    linear, _, geometry = compiled_model(model, params)
    wheels = {coords[r] for r in geometry.wheel_rows}
    speed, dt = float(np.mean(meas.speed)), meas.dt

    def rows_of(channels: list[Channel]) -> list[tuple[Channel, Array, bool, float]]:
        out = []
        for ch in channels:
            row = _row(model, ch, geometry, params.values)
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
    seen = np.any(np.abs(geometry.corner_jacobian) > 0, axis=0)
    zeroed = [i for i, c in enumerate(coords) if not seen[i] and c not in wheels
              and c not in direct]
    wanted = [i for i in range(len(coords)) if i not in zeroed]

    def matrix(rows: list[tuple[Channel, Array, bool, float]]) -> Array:
        return np.array([r[1] for r in rows]).reshape(len(rows), len(coords))

    if not _determined(matrix(used), wanted).all():
        used += rows_of(hub)
    A = matrix(used)
    ok = _determined(A, wanted)
    dynamic = None
    if not ok.all():
        missing = [i for i, good in zip(wanted, ok, strict=True) if not good]
        dynamic = _zero_dynamics(model, linear, used, missing, wanted, zeroed)
        if dynamic is None:
            raise DataError(_missing_message(model, [coords[i] for i in missing],
                                             geometry.wheel_rows, [c.name for c in present],
                                             list(meas.channels)))
        # the least squares then covers the determined coordinates only, from the rows that
        # involve no undetermined one
        keep = [k for k, r in enumerate(used) if not np.any(np.abs(r[1][missing]) > 0)]
        used = [used[k] for k in keep]
        A = matrix(used)
        wanted = list(dynamic.known)
    sigma = np.array([r[3] for r in used])
    w = 1.0 / np.maximum(sigma, SIGMA_FLOOR)
    G = np.zeros((len(coords), len(used)))
    G[wanted] = np.linalg.pinv(A[:, wanted] * w[:, None]) * w[None, :]
    if dynamic is not None:
        accel = [r for r in used if r[0].kind == "acceleration"]
        dynamic = ZeroDynamics(**{**dynamic.__dict__,
                                  "acceleration_rows": tuple(r[0].name for r in accel),
                                  "A_acc": matrix(accel), "integrated": bool(accel)})
    return Reconstruction(tuple(r[0].name for r in used), tuple(r[2] for r in used), A, sigma,
                          G, tuple(coords[i] for i in zeroed), False, prefiltered, dynamic)


def _zero_dynamics(model: VehicleModel, linear: Any, used: list[Any], unknown: list[int],
                   wanted: list[int], zeroed: list[int]) -> ZeroDynamics | None:
    """The zero-dynamics reconstruction of ``unknown`` (ZeroDynamics doc), or None when the
    model's road-free rows do not determine them (then the channels cannot)."""
    n = len(model.coordinates)
    known = [i for i in wanted if i not in unknown]
    rows_free = [i for i in range(n) if not np.any(linear.C[i]) and not np.any(linear.D[i])]
    U = np.array(unknown)
    free = [i for i in rows_free if np.any(linear.M[i, U]) or np.any(linear.B[i, U])
            or np.any(linear.K[i, U])]
    if len(free) < len(U) or not known:
        return None
    rows_involving = [r[1] for r in used if not np.any(np.abs(r[1][U]) > 0)]
    A_known = np.array(rows_involving).reshape(len(rows_involving), n)
    if A_known.size == 0 or not _determined(A_known, known).all():
        return None
    # more road-free rows than unknowns (one wheel unmeasured under a body with heave and
    # roll): any len(U) of them give the unknowns; take the stable choice whose inertia
    # block is best conditioned
    candidates = []
    for R in map(list, itertools.combinations(free, len(U))):
        zd = _zero_dynamics_of(linear, R, U)
        if zd is not None:
            candidates.append((float(np.linalg.cond(linear.M[np.ix_(R, U)]))
                               if zd[2] == 2 else 0.0, R, zd))
    if not candidates:
        return None
    _, R, (F, Gin, order) = min(candidates, key=lambda c: c[0])
    K_ = np.array(known)
    K_RU = linear.K[np.ix_(R, U)]
    return ZeroDynamics(tuple(unknown), tuple(known), tuple(R), F, Gin, order,
                        *(m[np.ix_(R, K_)] for m in (linear.M, linear.B, linear.K)), K_RU,
                        (), np.zeros((0, n)), False)


def _zero_dynamics_of(linear: Any, R: list[int], U: Array
                      ) -> tuple[Array, Array, int] | None:
    """(F, G, order) of the unknowns' dynamics through the model rows R, or None when those
    rows do not determine them or their dynamics are not stable."""
    M_RU, B_RU, K_RU = (m[np.ix_(R, U)] for m in (linear.M, linear.B, linear.K))
    nu = len(U)
    if abs(np.linalg.det(M_RU)) > 1e-12 * max(np.abs(M_RU).max(), 1e-300) ** nu:
        Minv = np.linalg.inv(M_RU)
        F = np.block([[np.zeros((nu, nu)), np.eye(nu)], [-Minv @ K_RU, -Minv @ B_RU]])
        Gin, order = np.vstack([np.zeros((nu, nu)), Minv]), 2
    elif not np.any(M_RU) and abs(np.linalg.det(B_RU)) > 0:
        Binv = np.linalg.inv(B_RU)
        F, Gin, order = -Binv @ K_RU, Binv, 1
    elif not np.any(M_RU) and not np.any(B_RU) and abs(np.linalg.det(K_RU)) > 0:
        F, Gin, order = np.zeros((0, 0)), np.linalg.inv(K_RU), 0
    else:
        return None
    if order and np.max(np.linalg.eigvals(F).real) >= 0:
        return None  # unstable zero dynamics: the road is not recoverable this way
    return F, Gin, order


def _missing_message(model: VehicleModel, missing: list[str], rows: tuple[int, ...],
                     usable: list[str], present: list[str]) -> str:
    by: dict[tuple[Any, ...], str] = {}
    for c in channel_catalog(model).values():  # a suite's own name before the default one
        by.setdefault((c.kind, c.of, c.at), c.name)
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


def channel_verdict(meas: Any, model: VehicleModel, params: ParameterSet) -> Any:
    """The reconstructability check of the measurement's channels
    (:func:`modelgen.estimation.reconstructability.check`).

    Raises
    ------
    DataError
        When the verdict is ``no`` for some road input (naming the inputs and the channels
        that would fix it).
    """
    from modelgen.estimation.reconstructability import check

    catalog = channel_catalog(model, meas.metadata.get("channels") or ())
    present = [catalog[n] for n in meas.channels if n in catalog]
    linear, _, geometry = compiled_model(model, params)
    verdict = check(model, linear, geometry, present, params.values)
    if verdict.verdict == "no":
        bad = [w for w, v in verdict.inputs.items() if v == "no"]
        unknown = [n for n in meas.channels if n not in catalog]
        if unknown:
            unknown_note = (f"; the columns {', '.join(unknown)} are no sensor modelgen knows "
                            "by name: describe them in a sensor file (--sensors FILE.toml)")
        else:
            unknown_note = ""
        raise DataError(f"the channels present ({', '.join(verdict.channels) or 'none'}) "
                        f"cannot recover the road under {', '.join(bad)} of {model.name} "
                        f"(`modelgen check`: {'; '.join(verdict.suggest)}){unknown_note}")
    return verdict


def sensor_check(meas: Any, model: VehicleModel, params: ParameterSet) -> dict[str, Any]:
    """What the measurement's channels can recover (:func:`channel_verdict`) and how the
    observers' y is formed from them, as plain data for an estimate's metadata.

    Raises
    ------
    DataError
        When the verdict is ``no``, or the channels leave a coordinate y needs undetermined.
    """
    return checked_plan(meas, model, params)[1]


def checked_plan(meas: Any, model: VehicleModel, params: ParameterSet
                 ) -> tuple[Reconstruction, dict[str, Any]]:
    """The reconstruction plan and the :func:`sensor_check` record, computed once (the plan
    goes on to :func:`measured_coordinates`)."""
    verdict = channel_verdict(meas, model, params)
    plan = reconstruction(meas, model, params)
    record: dict[str, Any] = {"verdict": verdict.verdict, "inputs": verdict.inputs,
                              "channels": list(plan.channels)}
    if plan.band_limited:
        record["highpass_wave_m"] = DEFAULT_LONGEST_WAVE
    if plan.dynamic is not None:
        record["zero_dynamics"] = [model.coordinates[i] for i in plan.dynamic.unknown]
    if plan.prefiltered:
        record["prefilters_compensated"] = sorted(plan.prefiltered)
        record.update(_prefilter_limits(plan, meas))
    return plan, record


def _prefilter_limits(plan: Reconstruction, meas: Any) -> dict[str, Any]:
    """What the logger's filters took that the preprocessing cannot give back, per channel,
    and the waveband left (module doc): the shorter of the integrators' long-wave limit and
    speed / f_lo of a high-pass (an AC coupling: undone once, by its inverse, and claimed above
    f_lo only, where its noise is not amplified; the integrators' high-pass is not moved), and
    the longest speed / f_hi of a low-pass. Speed: the drive's mean."""
    speed = float(np.mean(meas.speed))
    limits = {n: lost_waves(plan.prefiltered[n], meas.dt, speed) for n in sorted(plan.prefiltered)}
    used = [limits[n] for n in plan.channels if n in limits]
    out: dict[str, Any] = {"prefilters": limits}
    longest = [d["longest_wave_m"] for d in used if "longest_wave_m" in d]
    if plan.band_limited:
        longest.append(DEFAULT_LONGEST_WAVE)
    if longest:
        out["longest_wave_m"] = min(longest)
    shortest = [d["shortest_wave_m"] for d in used if "shortest_wave_m" in d]
    if shortest:
        out["shortest_wave_m"] = max(shortest)
    return out


def measured_coordinates(meas: Any, model: VehicleModel, params: ParameterSet,
                         longest_wave_m: float = DEFAULT_LONGEST_WAVE,
                         plan: Reconstruction | None = None,
                         record: dict[str, Any] | None = None) -> Array:
    """The observers' measurement y (N, n_q) from a measurement's channels (module doc).

    Parameters
    ----------
    meas : Measurement
    model : VehicleModel
    params : ParameterSet
        The vehicle's parameters (its geometry).
    longest_wave_m : float
        Drift-removal limit (m) of integrated accelerations.
    plan : Reconstruction, optional
        :func:`reconstruction` of this measurement, if already made.
    record : dict, optional
        Given, it gets what was done about long gaps in integrated channels: ``gap_fill``
        (per channel, the samples filled from the other channels and the share of its
        variance they explain) and ``split_margin`` (per channel split at a gap, the samples
        not valid next to it and ``margin_m``).

    Raises
    ------
    DataError
        Naming the coordinates left undetermined and the channels that would determine them.
    """
    plan = reconstruction(meas, model, params) if plan is None else plan
    raw_channels = [np.asarray(meas.channels[n], dtype=np.float64) for n in plan.channels]
    lost = np.column_stack([np.isnan(c) for c in raw_channels])
    if lost.any():
        # A gap goes through the filters interpolated (the integrations and the pre-filter's
        # phase removal would spread NaN over the whole record); each coordinate is then
        # missing where a channel it is made of was.
        meas = interpolated_measurement(meas)
    columns = [_channel(meas, n, plan) for n in plan.channels]
    if plan.direct:
        b = np.column_stack(columns)
        b[lost] = np.nan
        return b
    Y, unsure, filled = _combined(meas, plan, columns, lost, longest_wave_m, record)
    # a filled accelerometer gap is data (gap_fill); the margins of a split are not
    lost = (lost & ~filled) | unsure
    if lost.any():
        uses = np.abs(plan.G) > 0  # (n_q, n_channels)
        if plan.dynamic is not None:
            uses[list(plan.dynamic.unknown), :] = True
        Y[(lost.astype(np.int64) @ uses.T.astype(np.int64)) > 0] = np.nan
    return Y


def long_gaps(gone: NDArray[np.bool_], dt: float) -> NDArray[np.bool_]:
    """The samples (N,) of the runs of ``gone`` (N,) (every channel missing) longer than
    :data:`SPLIT_GAP_S`."""
    edges = np.diff(np.concatenate([[0], gone.astype(np.int8), [0]]))
    out = np.zeros(gone.size, dtype=bool)
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        if (b - a) * dt > SPLIT_GAP_S + 1e-12:
            out[a:b] = True
    return out


def _pieces(gone: NDArray[np.bool_], dt: float) -> list[tuple[int, int]]:
    """[first, end) of the stretches between the :func:`long_gaps` of ``gone`` (N,);
    stretches shorter than 3 samples are left out (NaN)."""
    edges = np.diff(np.concatenate([[1], long_gaps(gone, dt).astype(np.int8), [1]]))
    return [(int(a), int(b)) for a, b in zip(np.flatnonzero(edges == -1),
                                             np.flatnonzero(edges == 1), strict=True)
            if b - a >= 3]


def _combined(meas: Any, plan: Reconstruction, columns: list[Array], lost: NDArray[np.bool_],
              longest_wave_m: float, record: dict[str, Any] | None = None
              ) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
    """y (N, n_q) from the channels (N,) of a plan that is not direct, ``lost`` (N, n_rows)
    where each was missing (its short gaps interpolated in ``columns``): integrate, combine,
    zero dynamics.

    An integrated channel is integrated piece by piece between its own long gaps
    (:func:`long_gaps`), each piece at its own mean speed: interpolated through the
    integrators, a gap's end values would be held across it and integrated twice (the
    :data:`SPLIT_GAP_S` note). The zero dynamics run piece by piece between the long gaps of
    any channel, each from its own quasi-static start. The rows of a long gap are left to the
    caller (NaN where a coordinate uses the channel)."""
    n = len(meas.time)
    b = np.column_stack(columns)
    raw = b.copy()
    dt, speed = meas.dt, float(np.mean(meas.speed))
    split = lost.copy()  # where each channel's integration is split (its long gaps)
    unsure = np.zeros_like(lost)
    filled_rows = np.zeros_like(lost)
    for k, flag in enumerate(plan.integrated):
        gap = long_gaps(lost[:, k], dt) if flag else None
        if gap is not None and gap.any():
            # filled from the other channels where they determine it (gap_fill), else split
            b[:, k], filled, share = filled_from_others(raw, lost, gap, plan.integrated, k,
                                                        dt, speed / SHORTEST_WAVE)
            split[:, k] &= ~filled
            filled_rows[:, k] = filled
            if record is not None and filled.any():
                record.setdefault("gap_fill", {})[plan.channels[k]] = {
                    "samples": int(filled.sum()), "explained": round(share, 6)}
    for k, flag in enumerate(plan.integrated):
        if not flag:
            continue
        col = np.zeros(n)  # a long gap's rows: 0 here, NaN in y (caller)
        pieces = _pieces(split[:, k], dt) if split[:, k].any() else [(0, n)]
        for a, e in pieces:
            col[a:e] = integrate_twice(b[a:e, k], dt, float(np.mean(meas.speed[a:e])),
                                       longest_wave_m)
        b[:, k] = col
        # the piece ends next to a split: their long-wave trend is undetermined
        for a, e in pieces:
            margin = int(round(SPLIT_MARGIN_SHARE * longest_wave_m
                               / max(float(np.mean(meas.speed[a:e])), 1e-9) / dt))
            if a > 0:
                unsure[a:a + margin, k] = True
            if e < n:
                unsure[max(e - margin, a):e, k] = True
        if record is not None and unsure[:, k].any():
            record.setdefault("split_margin", {})[plan.channels[k]] = {
                "samples": int(unsure[:, k].sum()),
                "margin_m": round(SPLIT_MARGIN_SHARE * longest_wave_m, 6)}
    Y = b @ plan.G.T
    if plan.dynamic is not None:
        acc = [plan.channels.index(c) for c in plan.dynamic.acceleration_rows]
        unknown = list(plan.dynamic.unknown)
        gone = lost.any(axis=1)
        Y[:, unknown] = 0.0
        for a, e in _pieces(gone, dt) if gone.any() else [(0, n)]:
            Y[a:e, unknown] = _integrate_zero_dynamics(
                plan.dynamic, Y[a:e], raw[a:e][:, acc], dt, float(np.mean(meas.speed[a:e])),
                longest_wave_m)
    return Y, unsure, filled_rows


def _channel(meas: Any, name: str, plan: Reconstruction) -> Array:
    values = np.asarray(meas.channels[name], dtype=np.float64)
    if name in plan.prefiltered:
        return undo_prefilter_phase(values, plan.prefiltered[name], meas.dt)
    return values


def channel_values(meas: Any, channel: Channel) -> Array:
    """A channel's samples (N,), its logger's pre-filter phase removed (if it has one)."""
    values = np.asarray(meas.channels[channel.name], dtype=np.float64)
    if channel.prefilter:
        return undo_prefilter_phase(values, channel.prefilter, meas.dt)
    return values


def undo_prefilter_phase(values: Array, prefilter: Prefilter, dt: float) -> Array:
    """A pre-filtered channel (N,) with its filter stages undone, offline
    (:func:`modelgen.world.logger_filters.compensate`): a first-order or Butterworth low-pass
    run again backward (zero phase, gain |H|^2, as before stages existed), a high-pass (AC
    coupling) through its causal leaky inverse, any other stage inverted zero-phase within its
    half-power band."""
    return compensate(values, prefilter, dt)


def _integrate_zero_dynamics(zd: ZeroDynamics, Y: Array, acc: Array, dt: float, speed: float,
                             longest_wave_m: float) -> Array:
    """q_U (N, |U|) from the determined coordinates through the zero dynamics."""
    from scipy.linalg import expm

    known = list(zd.known)
    qK = Y[:, known]
    # q_K' and q_K'' by differentiation, low-passed at the shortest wave's frequency; where
    # the accelerometers determine a coordinate, its acceleration from them (least squares
    # over their rows, the other coordinates' part taken out) and its rate their integral
    vK, aK = _smooth_derivatives(qK, dt, speed)
    if acc.shape[1]:
        A = zd.A_acc[:, known]
        by_acc = _determined(A, list(range(len(known))))
        if by_acc.any():
            rest = acc - aK[:, ~by_acc] @ A[:, ~by_acc].T
            aK[:, by_acc] = rest @ np.linalg.pinv(A[:, by_acc]).T
            vK[:, by_acc] = integrate_once(aK[:, by_acc], dt, speed, longest_wave_m)
    r = -(aK @ zd.M_RK.T + vK @ zd.B_RK.T + qK @ zd.K_RK.T)
    if zd.order == 0:
        return r @ zd.Gin.T
    n, m = zd.F.shape[0], r.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = zd.F * dt, zd.Gin * dt
    phi = expm(aug)
    Ad, Bd = phi[:n, :n], phi[:n, n:]
    x = np.zeros(n)
    x[:m] = np.linalg.solve(zd.K_RU, r[0])  # quasi-static start
    out = np.empty((r.shape[0], m))
    for k in range(r.shape[0]):
        out[k] = x[:m]
        x = Ad @ x + Bd @ r[k]
    return out


def _smooth_derivatives(q: Array, dt: float, speed: float) -> tuple[Array, Array]:
    """q' and q'' (N, k) by central differences of q low-passed (zero-phase, 4th-order
    Butterworth) at speed / :data:`SHORTEST_WAVE` Hz, below the Nyquist frequency."""
    from scipy.signal import butter, sosfiltfilt

    cutoff = min(speed / SHORTEST_WAVE, 0.4 / dt)
    smooth = sosfiltfilt(butter(4, cutoff, fs=1.0 / dt, output="sos"), q, axis=0)
    rate = np.gradient(smooth, dt, axis=0)
    return rate, np.gradient(rate, dt, axis=0)


def measurement_sigmas(meas: Any, model: VehicleModel, params: ParameterSet,
                       sigmas: Mapping[str, float] | None = None,
                       plan: Reconstruction | None = None) -> Array:
    """White-noise-equivalent std (m or rad) of each coordinate of y, shape (n_q,).

    From the channels' sigmas (default those the measurement states, else the channels' own)
    through the least squares of :func:`measured_coordinates`: cov(y) = G diag(sigma^2) G^T,
    an integrated acceleration counted with its in-band part (:func:`integrated_noise_sigma`).
    A zeroed coordinate gets the smallest sigma of the others. Used as the measurement noise of
    the Kalman baseline. ``plan``: :func:`reconstruction` with these ``sigmas``, if made.
    """
    plan = reconstruction(meas, model, params, sigmas) if plan is None else plan
    if plan.direct:
        return plan.sigma.copy()
    var = (plan.G**2) @ plan.sigma**2
    zeroed = [model.coordinates.index(c) for c in plan.zeroed]
    if plan.dynamic is not None:
        var[list(plan.dynamic.unknown)] = _zero_dynamics_variance(plan, var)
    if zeroed:
        others = np.delete(var, zeroed)
        var[zeroed] = others.min() if others.size else 0.0
    return np.sqrt(var)


def _zero_dynamics_variance(plan: Reconstruction, var: Array) -> Array:
    """Variance of the zero-dynamics coordinates: the known ones' (white-equivalent) noise
    through the stiffness term K_RK (the dominant white part at low frequency), filtered by
    the zero dynamics' static gain."""
    zd = plan.dynamic
    assert zd is not None
    r_var = (zd.K_RK**2) @ var[list(zd.known)]
    gain = np.linalg.inv(zd.K_RU)
    return (gain**2) @ r_var
