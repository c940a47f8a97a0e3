"""A tilted three-axis unit: the vertical and the forward axis found from gravity and braking."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from modelgen.errors import DataError
from modelgen.world.scenarios import scenario
from modelgen.world.speed_profiles import ramp, stop_and_go
from modelgen.world.three_axis import G_STANDARD, vertical_acceleration

NOISE = 0.05  # m/s^2 per axis, a MEMS unit's noise at 200 Hz


def _drive(profile):
    kw = {} if profile is None else {"speed_profile": profile}
    m = scenario("quarter-car", sensors="instrumented", rate_hz=200, length_m=600, **kw)
    return m.simulate()


@pytest.fixture(scope="module", params=["stop-and-go", "ramp", "constant"])
def drive(request):
    profile = {"stop-and-go": stop_and_go(72, 10, cruise_s=10, crawl_s=3, accel_mps2=2.0),
               "ramp": ramp(36, 72, 600), "constant": None}[request.param]
    return request.param, _drive(profile)


def _reading(meas, R, rng, lateral=True):
    """The unit's reading: the vehicle-frame specific force (the speed's derivative forward, a
    zero-mean lateral sway, gravity plus the body's vertical acceleration above the wheel)
    rotated into the unit's axes (R takes unit axes to vehicle axes), plus noise."""
    a_z = meas.truth.corner_accelerations[:, 0]
    a_lon = np.gradient(meas.speed, meas.dt)
    a_lat = 0.5 * np.sin(2 * np.pi * meas.time / 7.0) if lateral else np.zeros_like(a_z)
    f_vehicle = np.column_stack([a_lon, a_lat, G_STANDARD + a_z])
    return f_vehicle @ R + rng.normal(0.0, NOISE, f_vehicle.shape), a_z, a_lon, a_lat


def test_recovered_rotation_and_vertical_against_the_truth(drive):
    kind, meas = drive
    rng = np.random.default_rng(11)
    for R in Rotation.random(3, random_state=rng).as_matrix():
        f, a_z, a_lon, a_lat = _reading(meas, R, rng)
        a_vert, info = vertical_acceleration(f, meas.dt, meas.speed)
        Rhat = np.array(info["rotation"])
        np.testing.assert_allclose(Rhat @ Rhat.T, np.eye(3), atol=1e-8)
        tilt = np.degrees(np.arccos(np.clip(Rhat[2] @ R[2], -1, 1)))
        # The stated uncertainty is an honest bound: the scatter of the low-passed reading
        # over the drive's independent samples, plus (heading unknown) the mean longitudinal
        # acceleration that cannot be told from gravity: atan(m / g), 1.5 deg on the ramp.
        assert tilt <= info["tilt_uncertainty_deg"]
        if kind == "stop-and-go":
            # Braking at 2 m/s^2 every 20 s: the forward axis is determined, and the tilt to
            # what the fit cannot separate from gravity: the sway's mean over the drive plus
            # 3x the noise over its independent samples (40 s at two per 1/0.5 Hz).
            n_eff = 2 * 0.5 * meas.time[-1]
            limit = (abs(np.mean(a_lat)) + 3 * NOISE / np.sqrt(n_eff)) / G_STANDARD
            assert info["heading_known"] and tilt < np.degrees(limit)
            assert np.degrees(np.arccos(Rhat[0] @ R[0])) < info["heading_uncertainty_deg"]
            assert info["forward_gain"] == pytest.approx(1.0, abs=0.02)
        else:
            # A constant acceleration (or none) cannot be told from a tilt: heading unknown.
            assert not info["heading_known"]
        if kind == "ramp":
            expected = np.degrees(np.arctan2(np.mean(a_lon), G_STANDARD))
            assert tilt == pytest.approx(expected, rel=0.1)
        assert info["gravity_mps2"] == pytest.approx(G_STANDARD, rel=1e-3)
        # The vertical's error: the noise projected on the vertical (NOISE), the horizontal
        # accelerations leaking through the tilt error (sin(tilt) x their RMS) and the
        # (1 - cos(tilt)) g offset, plus the body's own mean acceleration over the drive.
        d = np.radians(tilt)
        horizontal = np.sqrt(np.mean(a_lon ** 2 + a_lat ** 2))
        bound = np.sqrt(NOISE ** 2 + (np.sin(d) * horizontal) ** 2) + (1 - np.cos(d)) * \
            G_STANDARD + abs(np.mean(a_z))
        err = np.sqrt(np.mean((a_vert - a_z) ** 2))
        assert err < 1.05 * bound
        assert err < 0.2 * np.sqrt(np.mean(a_z ** 2))


def test_an_untilted_unit_reads_zero_angles():
    meas = _drive(stop_and_go(72, 10, cruise_s=10, crawl_s=3, accel_mps2=2.0))
    f, a_z, _, _ = _reading(meas, np.eye(3), np.random.default_rng(2), lateral=False)
    _, info = vertical_acceleration(f, meas.dt, meas.speed)
    for key in ("roll_deg", "pitch_deg", "tilt_deg", "yaw_deg"):
        assert abs(info[key]) < 0.1, key
    # A unit pitched nose-up by 10 deg about its y axis reads pitch 10 deg.
    R = Rotation.from_euler("y", -10, degrees=True).as_matrix()
    f, *_ = _reading(meas, R, np.random.default_rng(3), lateral=False)
    _, info = vertical_acceleration(f, meas.dt, meas.speed)
    assert info["tilt_deg"] == pytest.approx(10.0, abs=0.1)
    assert abs(info["pitch_deg"]) == pytest.approx(10.0, abs=0.1)


def test_refusals():
    meas = _drive(None)
    f, *_ = _reading(meas, np.eye(3), np.random.default_rng(4))
    with pytest.raises(DataError, match=r"'Ax', 'Ay', 'Az'.*not gravity.*unit"):
        vertical_acceleration(f / G_STANDARD, meas.dt, meas.speed, columns=("Ax", "Ay", "Az"))
    with pytest.raises(DataError, match=r"\(N, 3\)"):
        vertical_acceleration(f[:, :2], meas.dt, meas.speed)
    g = f.copy()
    g[5, 1] = np.nan
    with pytest.raises(DataError, match="sample 5"):
        vertical_acceleration(g, meas.dt, meas.speed)
    with pytest.raises(DataError, match="speed is not finite at sample 3"):
        vertical_acceleration(f, meas.dt, np.where(np.arange(len(meas)) == 3, np.nan, 20.0))
    with pytest.raises(DataError, match="one value per sample"):
        vertical_acceleration(f, meas.dt, meas.speed[:10])
    with pytest.raises(DataError, match="at least 10 s"):
        vertical_acceleration(f[:1000], meas.dt, meas.speed[:1000])


def test_a_can_speed_held_at_10_hz_and_rounded_to_1_kmh_finds_the_same_axes():
    # A logger's speed: CAN at 10 Hz, held between messages, in whole km/h. Its derivative is
    # spikes at the updates; low-passed at 0.5 Hz they are the same braking.
    meas = _drive(stop_and_go(72, 10, cruise_s=10, crawl_s=3, accel_mps2=2.0))
    rng = np.random.default_rng(5)
    R = Rotation.random(random_state=rng).as_matrix()
    f, *_ = _reading(meas, R, rng)
    held = meas.speed[(np.arange(len(meas)) // 20) * 20]
    can = np.round(held * 3.6) / 3.6
    _, exact = vertical_acceleration(f, meas.dt, meas.speed)
    _, info = vertical_acceleration(f, meas.dt, can)
    Rhat = np.array(info["rotation"])
    assert info["heading_known"]
    assert np.degrees(np.arccos(Rhat[0] @ R[0])) < info["heading_uncertainty_deg"]
    assert np.degrees(np.arccos(Rhat[2] @ R[2])) < info["tilt_uncertainty_deg"]
    assert info["heading_uncertainty_deg"] < 1.1 * exact["heading_uncertainty_deg"]
