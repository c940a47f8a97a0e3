"""The vertical acceleration of a tilted three-axis accelerometer (telematics box, phone).

A three-axis unit mounted at any angle reads the specific force f = R^T (a - g_vec) in its own
axes: at rest +9.80665 m/s^2 along its up axis. With the vehicle axes forward (x), left (y)
and up (z), the reading of a unit whose rotation R takes sensor axes to vehicle axes is

    f_sensor(t) = R^T [a_lon(t), a_lat(t), g + a_z(t)].

Over a drive the vertical acceleration a_z averages to zero (the body's height is bounded) and,
on a straight road, so does a_lat; the longitudinal acceleration a_lon is the derivative of the
speed, which the recording has. So, low-passed (zero phase, :data:`LOWPASS_HZ`: the body and
wheel motion above it only adds scatter), the reading is fitted by least squares as

    f_lp(t) = c + w a_lon,lp(t),     c = g R^T e_z (up),   w = R^T e_x (forward).

The vertical is ``up = c / |c|`` (``|c|`` is gravity as the unit measures it: far from
9.81 m/s^2 means a wrong unit or scale); the forward axis is ``w`` made orthogonal to it, when
the drive brakes or accelerates enough for the fit to determine its direction (the standard
error of w's direction below :data:`HEADING_DETERMINED_DEG`); otherwise the heading is unknown,
only the vertical is used, and ``c`` is then the plain mean (a mean longitudinal acceleration
m tilts it by up to atan(m / g), recorded as the tilt's uncertainty). The vertical
acceleration is the projection f . up - g (standard gravity).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from modelgen.errors import DataError

Array = NDArray[np.float64]
G_STANDARD = 9.80665  #: m/s^2
#: The low-pass (Hz) before the fit: below the body's heave (1-1.5 Hz), above the seconds over
#: which a drive brakes or accelerates.
LOWPASS_HZ = 0.5
#: The forward axis is used when the standard error of its direction is below this (deg).
HEADING_DETERMINED_DEG = 5.0
#: |c| must be within this share of standard gravity (a wrong unit or scale otherwise).
GRAVITY_TOLERANCE = 0.1


def _lowpass(x: Array, dt: float) -> Array:
    sos = butter(2, LOWPASS_HZ, fs=1.0 / dt, output="sos")
    return sosfiltfilt(sos, x, axis=0, padlen=min(x.shape[0] - 1, int(3.0 / (LOWPASS_HZ * dt))))


def _angle_deg(a: Array, b: Array) -> float:
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b))))


def _basis(up: Array, forward: Array | None) -> Array:
    """Rows forward, left, up (sensor coordinates): R with R f_sensor = f_vehicle."""
    if forward is None:
        # Any horizontal direction: the sensor axis least aligned with up, made horizontal.
        axis = np.eye(3)[int(np.argmin(np.abs(up)))]
        forward = axis - np.dot(axis, up) * up
    forward = forward / np.linalg.norm(forward)
    left = np.cross(up, forward)
    return np.vstack([forward, left, up])


def _tilt_angles(R: Array) -> dict[str, float]:
    """Roll and pitch of the unit (deg; the standard tilt of an accelerometer from gravity in
    its axes), the tilt of its z axis from the vertical, and its yaw (ZYX, deg)."""
    ux, uy, uz = R[2]
    roll = float(np.degrees(np.arctan2(uy, uz)))
    pitch = float(np.degrees(np.arctan2(-ux, np.hypot(uy, uz))))
    tilt = float(np.degrees(np.arccos(np.clip(uz, -1.0, 1.0))))
    yaw = float(np.degrees(np.arctan2(R[1, 0], R[0, 0])))
    return {"roll_deg": round(roll, 4), "pitch_deg": round(pitch, 4),
            "tilt_deg": round(tilt, 4), "yaw_deg": round(yaw, 4)}


def vertical_acceleration(acc_xyz: Array, dt_s: float, speed_mps: Array | float, *,
                          columns: tuple[str, str, str] = ("x", "y", "z")
                          ) -> tuple[Array, dict[str, Any]]:
    """The vertical acceleration (gravity removed) of a tilted three-axis unit.

    Parameters
    ----------
    acc_xyz : (N, 3) m/s^2, the unit's three axes, gravity included (no NaN).
    dt_s : float, s, the sample interval.
    speed_mps : (N,) m/s or a scalar (a constant speed: the heading stays unknown).
    columns : the three columns' names, for messages.

    Returns
    -------
    a_vertical : (N,) m/s^2, positive up, zero mean in the long run.
    info : dict
        ``rotation`` (3x3 nested list, rows the vehicle's forward, left, up in sensor axes:
        ``R @ f_sensor = f_vehicle``), ``roll_deg``, ``pitch_deg``, ``tilt_deg``, ``yaw_deg``
        (meaningful only with the heading known), ``heading_known``, ``tilt_uncertainty_deg``,
        ``heading_uncertainty_deg`` (None when unknown), ``gravity_mps2`` (as measured),
        ``forward_gain`` (|w|: 1 when the unit and the speed agree), ``lowpass_hz``,
        ``method``.

    Raises
    ------
    DataError
        A shape other than (N, 3), a non-finite value, too short a record (under 10 s), or a
        mean specific force that is not gravity (wrong unit or scale), naming the columns.
    """
    names = ", ".join(repr(c) for c in columns)
    f = np.asarray(acc_xyz, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3:
        raise DataError(f"three-axis columns {names}: expected (N, 3) values, got {f.shape}")
    if not np.all(np.isfinite(f)):
        k = int(np.flatnonzero(~np.isfinite(f).all(axis=1))[0])
        raise DataError(f"three-axis columns {names}: non-finite value at sample {k} "
                        "(fill or cut gaps before the rotation is found)")
    n = f.shape[0]
    if not (dt_s > 0 and n * dt_s >= 10.0):
        raise DataError(f"three-axis columns {names}: {n * dt_s:.3g} s of data; the vertical "
                        "is found from gravity over at least 10 s")
    try:
        v = np.broadcast_to(np.asarray(speed_mps, dtype=np.float64), (n,))
    except ValueError:
        raise DataError(f"three-axis columns {names}: the speed needs one value per sample "
                        f"({n}) or one for the drive, got shape {np.shape(speed_mps)}") from None
    if not np.all(np.isfinite(v)):
        raise DataError(f"three-axis columns {names}: the speed is not finite at sample "
                        f"{int(np.flatnonzero(~np.isfinite(v))[0])}")
    a_lon = np.gradient(v, dt_s)
    f_lp, a_lp = _lowpass(f, dt_s), _lowpass(a_lon, dt_s)
    # Effective independent samples of low-passed data: two per 1/LOWPASS_HZ.
    n_eff = max(2.0 * LOWPASS_HZ * n * dt_s, 3.0)
    spread = float(np.std(a_lp))
    heading_known, heading_se = False, None
    if spread > 0:
        X = np.column_stack([np.ones(n), a_lp - a_lp.mean()])
        coef, *_ = np.linalg.lstsq(X, f_lp, rcond=None)
        c, w = coef[0], coef[1]
        resid = f_lp - X @ coef
        sigma = np.sqrt(np.mean(resid ** 2, axis=0))
        se_w = float(np.linalg.norm(sigma)) / (spread * np.sqrt(n_eff))
        gain = float(np.linalg.norm(w))
        heading_se = float(np.degrees(np.arctan2(se_w, gain))) if gain > 0 else 180.0
        heading_known = heading_se < HEADING_DETERMINED_DEG
        # c is the fit at the mean a_lon; gravity alone is at a_lon = 0.
        c = c - w * a_lp.mean()
    if not heading_known:
        c = f_lp.mean(axis=0)
        resid = f_lp - c
        sigma = np.sqrt(np.mean(resid ** 2, axis=0))
    g_meas = float(np.linalg.norm(c))
    if abs(g_meas / G_STANDARD - 1.0) > GRAVITY_TOLERANCE:
        raise DataError(f"three-axis columns {names}: the mean specific force is "
                        f"{g_meas:.4g} m/s^2, not gravity ({G_STANDARD} m/s^2 within "
                        f"{100 * GRAVITY_TOLERANCE:g} %); check the channel's unit and scale")
    up = c / g_meas
    forward = None
    if heading_known:
        forward = w - np.dot(w, up) * up
    R = _basis(up, forward)
    # The tilt's standard error: c's scatter across the vertical over g; without the heading,
    # plus the mean longitudinal acceleration that could not be separated from gravity.
    tilt_se = float(np.degrees(np.linalg.norm(sigma) / np.sqrt(n_eff) / g_meas))
    if not heading_known:
        tilt_se += float(np.degrees(np.arctan2(abs(a_lon.mean()), g_meas)))
    a_vertical = f @ up - G_STANDARD
    info = {"rotation": np.round(R, 9).tolist(), **_tilt_angles(R),
            "heading_known": heading_known,
            "tilt_uncertainty_deg": round(tilt_se, 4),
            "heading_uncertainty_deg": None if heading_se is None else round(heading_se, 3),
            "gravity_mps2": round(g_meas, 5),
            "forward_gain": round(float(np.linalg.norm(w)), 4) if spread > 0 else None,
            "lowpass_hz": LOWPASS_HZ, "columns": list(columns),
            "method": "vertical = direction of the low-passed mean specific force, fitted "
                      "with the speed's derivative along the forward axis; a_vertical = "
                      "f . up - 9.80665 m/s^2"}
    return a_vertical, info
