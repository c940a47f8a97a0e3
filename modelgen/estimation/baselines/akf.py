"""Augmented-state Kalman filter (and Rauch-Tung-Striebel smoother) with the road as states.

Model. The vehicle's linearization M q'' + B q' + K q = C u + D u' with the road under each
tyre given the ISO 8608 first-order shaping filter (per tyre, independent)

    u' = -a u + w,      a = 2 pi n_c v,      E[w(t) w(s)] = q_w delta(t - s),
    q_w = 2 pi^2 G_d(n0) n0^2 v,

whose displacement PSD G_d(n0) n0^2 / (n^2 + n_c^2) is the ISO 8608 G_d(n0) (n / n0)^-2 above
the corner n_c (default 0.011 cycles/m, the ISO band's lower end; ``road_model="random-walk"``
sets n_c = 0, Brownian motion in distance). G_d(n0) is the class mean (metrics.spectrum), v
the mean speed. Substituting u' in D u' handles the tyre damping exactly: with the state
x = [q, q', u] (2 n_q + n_u),

    x' = F x + G w,   F = [[0, I, 0], [-M^-1 K, -M^-1 B, M^-1 (C - a D)], [0, 0, -a I]],
                      G = [[0], [M^-1 D], [I]],

so the white road-rate noise drives both the road states and the wheel accelerations (through
the tyre damper); the continuous-time covariance of G w is correlated between those rows.
An optional ``model_noise`` (m/s^2 or rad/s^2 per sqrt(Hz), white) on every acceleration row
stands for the mismatch between the linearization and the vehicle; it defaults to 0.

Discretization: exact for a sample time dt, Ad = expm(F dt) and
Qd = integral_0^dt expm(F s) G Q G^T expm(F s)^T ds by Van Loan's block exponential.

Measurement: the observers' y = q (modelgen.estimation.preprocess), y_k = H x_k + v_k, H = [I 0 0],
R = diag(sigma^2) from the sensor suite's sigmas
(modelgen.estimation.preprocess.measurement_sigmas), when the channels determine every
coordinate by themselves. Otherwise (accelerometers only, say) the filter takes the channels as
they are, each a row of H: a displacement e_i on q, a rate e_i on q', a deflection the
deflection Jacobian's row on q, a laser the corner height's row on q minus the road under the
tyre, an acceleration (of a coordinate, of the body point above a tyre or at a body point) its
Jacobian row J times the acceleration rows of F, q'' = F_acc x + M^-1 D w; the road noise fed
through (J M^-1 D w, white) and the model noise are added to that channel's variance as their
sampled equivalents q_w |J M^-1 D|^2 / dt and model_noise^2 |J|^2 / dt (their correlation with
the process noise is neglected). Pre-filtered channels have their logger's filter stages undone
first, the same stage model as the observers' (:mod:`modelgen.world.logger_filters`,
:func:`modelgen.estimation.preprocess.undo_prefilter_phase`).

Filter: steady-state (stationary) Kalman gain from the discrete algebraic Riccati equation,
P = Ad P Ad^T + Qd - Ad P H^T (H P H^T + R)^-1 H P Ad^T (the predicted covariance),
K = P H^T (H P H^T + R)^-1. P comes from :func:`modelgen.estimation.baselines.riccati.
stationary_covariance`: SciPy's Schur method, else (when the reordering fails at high rates) a
structure-preserving doubling, either checked against the DARE's residual and the closed
loop's stability; a problem neither solves is refused in one line. The stationary filter
differs from the time-varying one only while that one converges (on the quarter car, started
from 1000 times the stationary covariance: within 2e-4 of the states' range after 0.1 s, 1e-6
after 1 s; the evaluation skips the first 5 s). Run as
one matrix-vector product per sample:

    x_k|k = x_k|k-1 + K (y_k - H x_k|k-1),     x_k+1|k = Ad x_k|k.

Smoother (``smooth=True``, "akf-rts"): the stationary RTS smoother, with the filtered covariance
P_f = (I - K H) P and the constant gain J = P_f Ad^T P^-1,

    x_k|N = x_k|k + J (x_k+1|N - x_k+1|k).

Runtime-safe: NumPy and SciPy only (the linear model comes from the compiled core).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError, SpecError
from modelgen.estimation.baselines import BaselineEstimate
from modelgen.metrics.iso8608 import N0

Array = NDArray[np.float64]
ROAD_MODELS = ("iso", "random-walk")
DEFAULT_CORNER = 0.011  # cycles/m, the ISO 8608 band's lower end (modelgen.world.roads)


@dataclass(frozen=True)
class KalmanModel:
    """The discrete augmented model and its stationary filter and smoother gains.

    Attributes
    ----------
    Ad, Qd : ndarray, (n_x, n_x)
        State transition and process-noise covariance over one sample.
    H : ndarray, (n_q, n_x)
    R : ndarray, (n_q, n_q)
    P : ndarray, (n_x, n_x)
        Stationary predicted covariance.
    K : ndarray, (n_x, n_q)
        Stationary Kalman gain.
    J : ndarray, (n_x, n_x)
        Stationary RTS smoother gain.
    n_q, n_u : int
    riccati : dict
        How P was found: ``method`` (``schur`` or ``doubling``), the relative DARE
        ``residual`` and the closed loop's ``spectral_radius``
        (:func:`~modelgen.estimation.baselines.riccati.stationary_covariance`).
    """

    Ad: Array
    Qd: Array
    H: Array
    R: Array
    P: Array
    K: Array
    J: Array
    n_q: int
    n_u: int
    riccati: dict[str, Any] = field(default_factory=dict)


def road_noise(road_class: str, speed: float, corner: float = DEFAULT_CORNER
               ) -> tuple[float, float]:
    """(a 1/s, q_w m^2/s): the shaping filter's pole and white-noise intensity (module doc)."""
    from modelgen.metrics.iso8608 import iso8608_gd0

    if not (speed > 0 and np.isfinite(speed)):
        raise SpecError(f"the road model needs a speed > 0 m/s, got {speed!r}")
    if not (corner >= 0 and np.isfinite(corner)):
        raise SpecError(f"the road model's corner must be >= 0 cycles/m, got {corner!r}")
    gd = iso8608_gd0(road_class)
    return 2 * np.pi * corner * speed, 2 * np.pi**2 * gd * N0**2 * speed


def continuous_model(lin: Any, a: float, q_w: float, model_noise: float = 0.0
                     ) -> tuple[Array, Array]:
    """F (n_x, n_x) and the continuous noise covariance G Q G^T (n_x, n_x) (module doc)."""
    M, B, K, C, D = lin.M, lin.B, lin.K, lin.C, lin.D
    n, m = C.shape
    Minv = np.linalg.inv(M)
    F = np.zeros((2 * n + m, 2 * n + m))
    F[:n, n:2 * n] = np.eye(n)
    F[n:2 * n, :n] = -Minv @ K
    F[n:2 * n, n:2 * n] = -Minv @ B
    F[n:2 * n, 2 * n:] = Minv @ (C - a * D)
    F[2 * n:, 2 * n:] = -a * np.eye(m)
    G = np.zeros((2 * n + m, m))
    G[n:2 * n] = Minv @ D
    G[2 * n:] = np.eye(m)
    Qc = q_w * (G @ G.T)
    Qc[n:2 * n, n:2 * n] += model_noise**2 * np.eye(n)
    return F, Qc


def discretize(F: Array, Qc: Array, dt: float) -> tuple[Array, Array]:
    """Exact discretization (Ad, Qd) of x' = F x + noise of covariance Qc (Van Loan, 1978)."""
    from scipy.linalg import expm

    n = F.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n], block[:n, n:], block[n:, n:] = -F * dt, Qc * dt, F.T * dt
    E = expm(block)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    return Ad, 0.5 * (Qd + Qd.T)


def kalman_model(lin: Any, dt: float, speed: float, road_class: str, sigmas: Array, *,
                 road_model: str = "iso", corner: float = DEFAULT_CORNER,
                 model_noise: float = 0.0, rows: Array | None = None) -> KalmanModel:
    """Discretize the augmented model and solve for the stationary gains.

    Parameters
    ----------
    lin : LinearModel
    dt : float
        Sample time (s).
    speed : float
        Mean forward speed (m/s).
    road_class : str
        ISO 8608 class of the process noise.
    sigmas : ndarray, (n_y,)
        Measurement-noise std of y (SI units); floored at 1e-9 so R stays invertible.
    road_model : {"iso", "random-walk"}
    corner : float
        The shaping filter's corner (cycles/m) for ``road_model="iso"``.
    model_noise : float
        White acceleration noise density on every coordinate (SI units / sqrt(Hz)).
    rows : ndarray (n_y, 2 + n_q), optional
        Raw channels instead of y = q (:func:`channel_rows`); default y = q.
    """
    from modelgen.estimation.baselines.riccati import stationary_covariance

    if road_model not in ROAD_MODELS:
        raise SpecError(f"unknown road model {road_model!r}; valid: {', '.join(ROAD_MODELS)}")
    if not (model_noise >= 0 and np.isfinite(model_noise)):
        raise SpecError(f"model_noise must be >= 0, got {model_noise!r}")
    a, q_w = road_noise(road_class, speed, corner if road_model == "iso" else 0.0)
    F, Qc = continuous_model(lin, a, q_w, model_noise)
    Ad, Qd = discretize(F, Qc, dt)
    n, m = lin.C.shape
    if rows is None:
        H = np.zeros((n, 2 * n + m))
        H[:, :n] = np.eye(n)
        extra = np.zeros(n)
    else:
        H, extra = measurement_rows(lin, F, rows, a, q_w, model_noise, dt)
    sig = np.asarray(sigmas, float)
    if sig.shape != (H.shape[0],) or not np.all(np.isfinite(sig)):
        raise DataError(f"measurement sigmas must be {H.shape[0]} finite values, got {sig!r}")
    R = np.diag(np.maximum(sig, 1e-9) ** 2 + extra)
    # Yaw-like coordinates without stiffness make Qd singular in places; a tiny regularization
    # keeps the Riccati solver's pencil well posed without changing the gains measurably.
    sol = stationary_covariance(Ad, H, Qd + 1e-18 * np.eye(Ad.shape[0]), R,
                                what=f"the augmented Kalman filter at dt = {dt!r} s")
    P = sol.P
    S = H @ P @ H.T + R
    K = np.linalg.solve(S, H @ P).T
    Pf = P - K @ H @ P
    J = np.linalg.solve(P, Ad @ Pf).T  # Pf Ad^T P^-1 (P symmetric)
    return KalmanModel(Ad, Qd, H, R, P, K, J, n, m,
                       {"method": sol.method, "residual": sol.residual,
                        "spectral_radius": sol.spectral_radius})


#: Kind codes of :func:`channel_rows`: what a raw channel measures of the state [q, q', u].
DISPLACEMENT, RATE, ACCELERATION, LASER = 0, 1, 2, 3


def channel_rows(model: Any, channels: list[Any], geometry: Any, values: Any) -> Array:
    """Per raw channel: its kind code, the tyre under a laser (else -1) and its Jacobian row,
    one array (n_y, 2 + n_q)."""
    from modelgen.world.sensors import body_point

    n = len(model.coordinates)
    out = []
    for ch in channels:
        row, code, tyre = None, DISPLACEMENT, -1
        if ch.kind in ("displacement", "rate") or (ch.kind == "acceleration" and ch.of):
            row = np.eye(n)[model.coordinates.index(ch.of)]
            code = {"displacement": DISPLACEMENT, "rate": RATE}.get(ch.kind, ACCELERATION)
        elif ch.kind == "deflection":
            row = geometry.deflection_jacobian[model.inputs.index(ch.of)]
        elif ch.kind == "laser":
            tyre = model.inputs.index(ch.at)
            row, code = geometry.corner_jacobian[tyre], LASER
        elif ch.at_point:
            row = geometry.body_point_jacobian(*body_point(ch, values), where=ch.name)
            code = ACCELERATION
        else:
            row, code = geometry.corner_jacobian[model.inputs.index(ch.at)], ACCELERATION
        out.append(np.concatenate([[code, tyre], row]))
    return np.array(out)


def measurement_rows(lin: Any, F: Array, rows: Array, a: float, q_w: float,
                     model_noise: float, dt: float) -> tuple[Array, Array]:
    """H (n_y, n_x) of raw channels and the variance their noise-fed accelerations add
    (module doc)."""
    n, m = lin.C.shape
    Minv_D = np.linalg.solve(lin.M, lin.D)
    H = np.zeros((rows.shape[0], 2 * n + m))
    extra = np.zeros(rows.shape[0])
    for k, (code, tyre, *jac) in enumerate(rows):
        J = np.asarray(jac)
        if code == DISPLACEMENT or code == LASER:
            H[k, :n] = J
            if code == LASER:
                H[k, 2 * n + int(tyre)] = -1.0
        elif code == RATE:
            H[k, n:2 * n] = J
        else:
            H[k] = J @ F[n:2 * n]
            extra[k] = (q_w * np.sum((J @ Minv_D) ** 2) + model_noise**2 * np.sum(J**2)) / dt
    return H, extra


def filter_smooth(km: KalmanModel, Y: Array, x0: Array, smooth: bool) -> tuple[Array, Array]:
    """Stationary filter (and RTS smoother) over Y (N, n_q); returns (x_filtered, x_output).

    ``x_output`` is the smoothed sequence when ``smooth``, else the filtered one; both (N, n_x).
    """
    N = Y.shape[0]
    I_KH = np.eye(km.Ad.shape[0]) - km.K @ km.H
    # x_k|k = (I - K H) Ad x_k-1|k-1 + K y_k: one product per sample; K y_k for all k at once.
    step = I_KH @ km.Ad
    drive = Y @ km.K.T
    xf = np.empty((N, km.Ad.shape[0]))
    x = I_KH @ x0 + drive[0]
    xf[0] = x
    for k in range(1, N):
        x = step @ x + drive[k]
        xf[k] = x
    if not smooth:
        return xf, xf
    # x_k|N = J x_k+1|N + (x_k|k - J Ad x_k|k), the bracket for all k at once.
    base = xf - xf @ (km.J @ km.Ad).T
    xs = np.empty_like(xf)
    x = xf[-1]
    xs[-1] = x
    for k in range(N - 2, -1, -1):
        x = km.J @ x + base[k]
        xs[k] = x
    return xf, xs


def akf(measurement: Any, *, smooth: bool = False, road_class: str | None = None,
        road_model: str = "iso", corner: float = DEFAULT_CORNER, model_noise: float = 0.0,
        params: Any = None, sigmas: Any = None) -> BaselineEstimate:
    """Road under each tyre by the augmented Kalman filter (``smooth``: with RTS smoothing).

    Parameters
    ----------
    measurement : Measurement
        Any suite :func:`modelgen.estimation.preprocess.measured_coordinates` accepts.
    smooth : bool
        Run the RTS smoother after the filter (offline; method name ``akf-rts``).
    road_class : str, optional
        Default ``measurement.metadata['road_class']``, else "C".
    road_model, corner, model_noise
        See :func:`kalman_model`.
    params : str or ParameterSet, optional
        The vehicle's parameter set (default: the measurement's); its speed parameter, if the
        vehicle has one, is set to the drive's mean speed unless the set overrides it.
    sigmas : mapping of channel to sigma, optional
        Default ``measurement.metadata['noise_sigma']``.

    Returns
    -------
    BaselineEstimate
        ``u`` (N, n_u) m, ``q_hat``, ``qd_hat`` (N, n_q).
    """
    from modelgen.estimation.gaps import (
        SETTLE_S,
        interpolated,
        interpolated_measurement,
        standstill_marked,
    )
    from modelgen.estimation.inputs import parameters_of, vehicle_of
    from modelgen.estimation.preprocess import (
        channel_sigmas,
        channel_values,
        channel_verdict,
        long_gaps,
        measured_coordinates,
        measurement_sigmas,
        reconstruction,
    )
    from modelgen.runtime.core import compiled_model

    measurement.validate(gaps=True)
    lost = np.isnan(np.column_stack(list(measurement.channels.values()))) \
        if measurement.channels else np.zeros((len(measurement.time), 1), dtype=bool)
    missing = int(lost.any(axis=1).sum())
    # A gap in every channel longer than SPLIT_GAP_S (a logger that stopped) splits the
    # drive: each piece is filtered on its own (below); shorter gaps are
    # interpolated between their ends, as the observers' default offline bridge does.
    gone = long_gaps(lost.all(axis=1), measurement.dt)
    # a long gap in any channel splits that channel's integrations (preprocess): y is then
    # made from the gapped measurement, its missing coordinates interpolated
    split = any(long_gaps(col, measurement.dt).any() for col in lost.T)
    unmeasured = np.zeros(len(measurement.time), dtype=bool)
    original = measurement
    if missing:
        measurement = interpolated_measurement(measurement)
    model = vehicle_of(measurement)
    pset = parameters_of(measurement, model, params)
    speed = float(np.mean(measurement.speed))
    role = model.speed_parameter  # the drive's speed, unless the set overrides it explicitly
    if role and pset.sources.get(role) != "override":
        pset = pset.replace(**{role: speed})
    lin, _, geometry = compiled_model(model, pset)
    verdict = channel_verdict(measurement, model, pset)  # refuses a "no"
    rc = road_class or measurement.metadata.get("road_class") or "C"
    try:
        plan = reconstruction(measurement, model, pset, sigmas)
    except DataError:
        plan = None
    done: dict[str, Any] = {}  # what measured_coordinates did about long gaps
    if plan is not None and plan.dynamic is None:
        # With long gaps, the coordinates of the gapped measurement (its integrations split
        # at them; shorter gaps interpolated in y).
        Y = measured_coordinates(original if split else measurement, model, pset,
                                 plan=plan, record=done)
        if split:
            # y is also missing next to a split (preprocess.SPLIT_MARGIN_S): not valid there
            unmeasured = np.isnan(Y).any(axis=1)
            # and where no coordinate is left for long (a gap in every channel with its
            # margins), the filter restarts after, as after a gap in every channel
            gone = gone | long_gaps(np.isnan(Y).all(axis=1), measurement.dt)
            Y = interpolated(Y)
        sig = measurement_sigmas(measurement, model, pset, sigmas, plan=plan)
        rows, used = None, "coordinates"
    else:
        channels = raw_channels(measurement, model)
        stated = dict(channel_sigmas(measurement) if sigmas is None else sigmas)
        Y = np.column_stack([channel_values(measurement, c) for c in channels])
        sig = np.array([stated.get(c.name, c.sigma) for c in channels])
        rows, used = channel_rows(model, channels, geometry, pset.values), "channels"
    km = kalman_model(lin, measurement.dt, speed, rc, sig, road_model=road_model,
                      corner=corner, model_noise=model_noise, rows=rows)
    n, m = km.n_q, km.n_u
    X = np.empty((Y.shape[0], 2 * n + m))
    settling = np.zeros(len(measurement.time), dtype=bool)
    for a, b in _pieces(gone):
        # Each stretch between long gaps is filtered (and smoothed) on its own, from its own
        # start, as the observers restart after a long gap; the gap's rows are held from the
        # piece before (after, at the start) and marked not valid, and so is the filter's
        # settling from its start state after a restart (the observers' SETTLE_S: 2-3 mm of
        # error over the first 0.5 s measured on the logger corpus's gaps drive)
        if a > 0:
            settling[a:a + int(round(SETTLE_S / measurement.dt))] = True
        x0 = np.zeros(2 * n + m)
        if rows is None:
            x0[:n] = Y[a]
        _, X[a:b] = filter_smooth(km, np.ascontiguousarray(Y[a:b], float), x0, smooth)
    filled = np.flatnonzero(~gone)
    X[gone] = X[filled[np.clip(np.searchsorted(filled, np.flatnonzero(gone)) - 1, 0, None)]]
    name = "akf-rts" if smooth else "akf"
    meta = {"road_class": rc, "road_model": road_model, "sigmas": sig.tolist(),
            "model_noise": model_noise, "measurement": used, "riccati": km.riccati,
            "gaps": {"missing_samples": missing, "bridge": "interpolate",
                     "held_samples": int(gone.sum())},
            "sensors": {"verdict": verdict.verdict, "inputs": verdict.inputs,
                        "channels": list(verdict.channels), **done},
            "params": pset.name, "param_values": dict(pset.values)}
    # a standstill's rows are run through and marked not valid (modelgen.world.standstill)
    # split at long gaps, the rows not valid are those whose y is missing (a gap, the margins
    # of a split; not an accelerometer's gap filled from the other channels)
    bad = unmeasured if split and plan is not None and plan.dynamic is None \
        else lost.any(axis=1)
    valid = ~(bad | settling) if missing else None
    valid, meta = standstill_marked(valid, meta, original)
    return BaselineEstimate(name, np.asarray(measurement.time, float),
                            np.asarray(measurement.distance, float), X[:, 2 * n:], model.inputs,
                            X[:, :n], X[:, n:2 * n], meta, model.name, valid=valid)


def _pieces(gone: Array) -> list[tuple[int, int]]:
    """[first, end) of the runs of False in ``gone`` (N,)."""
    edges = np.diff(np.concatenate([[1], gone.astype(np.int8), [1]]))
    return list(zip(np.flatnonzero(edges == -1).tolist(), np.flatnonzero(edges == 1).tolist(),
                    strict=True))


def raw_channels(measurement: Any, model: Any) -> list[Any]:
    """The channels of a measurement the filter can take as they are, in file order."""
    from modelgen.world.sensors import channel_catalog

    catalog = channel_catalog(model, measurement.metadata.get("channels") or ())
    found = [catalog[n] for n in measurement.channels if n in catalog]
    if not found:
        raise DataError(f"no channel of the measurement is a known sensor of {model.name}; "
                        f"present: {', '.join(measurement.channels)}")
    return found
