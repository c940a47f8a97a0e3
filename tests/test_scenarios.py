"""Named scenarios: reproducible bit for bit, obstacles under the right wheels at the right time.

The full ``lcpc-plates`` drive (50 s at 1 kHz) is simulated once per module (and once more for
the reproducibility check); the other checks use shortened drives.
"""

from __future__ import annotations

import numpy as np
import pytest

from modelgen.errors import SpecError
from modelgen.model.vehicle import load_model
from modelgen.world.obstacles import Plate
from modelgen.world.roads import iso8608_road
from modelgen.world.scenarios import SCENARIOS, scenario, simulate_drive

# Full car input order (modelgen.model.vehicles.full_car): rear left, rear right, front left,
# front right.
RL, RR, FL, FR = range(4)
SPEED = 72.0 / 3.6  # m/s, lcpc-plates
RAMP = 0.05  # m, the plates' default edge ramp (modelgen.world.obstacles.DEFAULT_RAMP)
# Height of a plate edge, measured as the change of u across the ramp minus the base road's
# change (trapezoid of its slopes u'/v at the two samples just outside the ramp, d = 0.08 m
# apart). What is left is the base's d^3/12 z''': ISO 8608 class A has an rms z''' of
# (2 pi)^3 sqrt(Gd0 n0^2 (n_hi^5 - n_lo^5) / 5) = 0.6 m^-2 in its band, so 5 rms give 1.3e-4 m.
EDGE_TOL = 2e-4  # m, 2 % of the 10 mm plate


@pytest.fixture(scope="module")
def plates():
    return scenario("lcpc-plates", seed=3).simulate()


@pytest.fixture(scope="module")
def wheelbase():
    values = load_model("full_car").load_parameters("passenger").values
    return values["r1"] + values["r2"]


def edge_height(m, wheel: int, offset: float, edge: float) -> float:
    """Change of u across the plate edge at ``edge`` (m) minus the base road's own change."""
    x = m.distance - offset
    before = np.flatnonzero(x <= edge - RAMP / 2)[-1]
    after = np.flatnonzero(x >= edge + RAMP / 2)[0]
    u, slope = m.truth.u[:, wheel], m.truth.ud[:, wheel] / SPEED
    base = 0.5 * (slope[before] + slope[after]) * (x[after] - x[before])
    return float(u[after] - u[before] - base)


def test_lcpc_plates_is_the_documented_drive(plates):
    assert plates.vehicle == "full_car" and plates.sensors == "paper"
    assert len(plates) == 50_001  # 1000 m at 20 m/s and 1 kHz, both ends
    np.testing.assert_allclose(plates.time[-1], 50.0, rtol=1e-15)
    np.testing.assert_array_equal(plates.speed, SPEED)
    np.testing.assert_allclose(plates.distance, SPEED * plates.time, rtol=1e-15)
    assert plates.metadata["scenario"] == "lcpc-plates" and plates.metadata["seed"] == 3
    assert plates.metadata["road_class"] == "A"
    plates.validate()


def test_same_scenario_and_seed_is_bit_identical(plates):
    again = scenario("lcpc-plates", seed=3).simulate()
    assert list(again.channels) == list(plates.channels)
    for name, values in plates.channels.items():
        np.testing.assert_array_equal(again.channels[name], values, err_msg=name)
    for field in ("q", "qd", "qdd", "u", "ud", "tyre_forces", "deflections",
                  "corner_accelerations", "body_heights"):
        np.testing.assert_array_equal(getattr(again.truth, field), getattr(plates.truth, field),
                                      err_msg=field)


@pytest.mark.parametrize("track, start, height, hit, miss", [
    ("left", 400.0, 0.010, (FL, RL), (FR, RR)),
    ("right", 600.0, 0.008, (FR, RR), (FL, RL)),
])
def test_plates_are_under_the_right_wheels_at_the_right_time(plates, wheelbase, track, start,
                                                             height, hit, miss):
    for wheel in (*hit, *miss):
        offset = wheelbase if wheel in (RL, RR) else 0.0
        expected = height if wheel in hit else 0.0
        assert edge_height(plates, wheel, offset, start) == pytest.approx(expected, abs=EDGE_TOL)
        assert edge_height(plates, wheel, offset, start + 1.0) == pytest.approx(
            -expected, abs=EDGE_TOL)
    # Timing: the half-height point of the leading edge is at x = start, i.e. the front wheel
    # is there at t = start / v and the rear one wheelbase / v later. A one-sample shift moves
    # u there by ~0.48 height (raised-cosine ramp over 2.5 samples): 0.05 height tells them
    # apart.
    for wheel, t_edge in ((hit[0], start / SPEED), (hit[1], (start + wheelbase) / SPEED)):
        k = int(round(t_edge * 1000.0))
        assert plates.time[k] == pytest.approx(t_edge, abs=1e-9)
        before = k - 2  # 4 cm before the edge, outside the ramp
        rise = (plates.truth.u[k, wheel] - plates.truth.u[before, wheel]
                - plates.truth.ud[before, wheel] * (plates.time[k] - plates.time[before]))
        assert rise == pytest.approx(height / 2, abs=0.05 * height), (wheel, k)


def test_rear_wheels_see_the_front_profile_a_wheelbase_later(plates, wheelbase):
    # wheelbase / v = 2.7 m / 20 m/s = 135 samples exactly. The rear position x - 2.7 and the
    # earlier front position x(t - 0.135 s) differ by float rounding (~1e-13 m at 1000 m),
    # times a slope of at most ~0.3 (plate edge): 1e-12 m. The rates: v times the curvature
    # of the ramp, up to (pi^2 / 2) h / ramp^2 = 20 m^-1, times 1e-13 m: 1e-10 m/s.
    lag = wheelbase / SPEED * 1000.0
    assert lag == pytest.approx(round(lag), abs=1e-9)
    lag = int(round(lag))
    u, ud = plates.truth.u, plates.truth.ud
    for rear, front in ((RL, FL), (RR, FR)):
        np.testing.assert_allclose(u[lag:, rear], u[:-lag, front], rtol=0, atol=1e-12)
        np.testing.assert_allclose(ud[lag:, rear], ud[:-lag, front], rtol=0, atol=1e-10)
    assert np.abs(u[:, FL] - u[:, FR]).max() > 1e-3  # the two tracks are different roads


def test_rear_delay_when_not_a_whole_number_of_samples(wheelbase):
    # At 70 km/h the wheelbase takes 138.86 samples: compare with the Road object at each
    # wheel's own position, x_front - offset (same rounding bound as above).
    road = iso8608_road("A", 300.0, seed=5, track_width=1.52,
                        obstacles=(Plate(0.01, 1.0, 20.0, "left"),))
    sc = scenario("lcpc-plates", seed=4, length_m=40.0, speed_kmh=70.0)
    m = simulate_drive(sc, road)
    v = 70.0 / 3.6
    assert abs(wheelbase / v * 1000.0 - round(wheelbase / v * 1000.0)) > 0.1
    x = v * m.time
    for wheel, track, offset in ((RL, "left", wheelbase), (RR, "right", wheelbase),
                                 (FL, "left", 0.0), (FR, "right", 0.0)):
        z, dz = road.evaluate(x - offset, (track,))
        np.testing.assert_allclose(m.truth.u[:, wheel], z[:, 0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(m.truth.ud[:, wheel], v * dz[:, 0], rtol=0, atol=1e-10)
    # The rear-left wheel meets the plate's half-height point (wheelbase + 20 m) / v after
    # the start; the front-left 20 / v: a delay of wheelbase / v in between samples.
    t_front, t_rear = 20.0 / v, (20.0 + wheelbase) / v
    plate_only = Plate(0.01, 1.0, 20.0, "left")
    for wheel, t_edge, offset in ((FL, t_front, 0.0), (RL, t_rear, wheelbase)):
        k = int(np.searchsorted(m.time, t_edge))
        base = road.surface.evaluate(x[k - 1 : k + 1] - offset, ("left",))[0][:, 0]
        bump = m.truth.u[k - 1 : k + 1, wheel] - base
        np.testing.assert_allclose(bump, plate_only.profile(x[k - 1 : k + 1] - offset)[0],
                                   rtol=0, atol=1e-12)
        assert bump[0] < 0.005 < bump[1]  # the half-height point lies between the samples


@pytest.mark.parametrize("name, channels", [
    ("tractor-roll", ["q1_m", "q2_m", "theta_rad", "acc_z_mps2"]),
    ("quarter-car", ["z_u_m", "z_s_m"]),
])
def test_short_scenarios_validate(name, channels):
    m = scenario(name, seed=2, length_m=100.0).simulate()
    m.validate()
    assert list(m.channels) == channels
    assert m.vehicle == SCENARIOS[name].vehicle
    speed = SCENARIOS[name].speed_kmh / 3.6
    assert len(m) == int(round(100.0 / speed * 1000.0)) + 1
    inst = scenario(name, seed=2, length_m=100.0, sensors="instrumented").simulate()
    inst.validate()
    np.testing.assert_array_equal(inst.truth.u, m.truth.u)  # the sensors do not change the road
    other = scenario(name, seed=5, length_m=100.0).simulate()
    assert not np.array_equal(other.truth.u, m.truth.u)


def test_unknown_scenario_raises():
    with pytest.raises(SpecError, match=r"unknown scenario 'lcpc'; valid: lcpc-plates, "
                                        r"tractor-roll, quarter-car"):
        scenario("lcpc")


def test_unknown_sensor_suite_raises():
    # The suites depend on the vehicle (its file may declare its own), so the check is made
    # when the drive is simulated, before any integration.
    sc = scenario("quarter-car", sensors="lidar")
    with pytest.raises(SpecError, match=r"unknown sensor suite 'lidar' for quarter_car; "
                                        r"valid: paper, instrumented"):
        sc.simulate()


@pytest.mark.parametrize("field, value", [
    ("speed_kmh", 0.0), ("speed_kmh", -72.0), ("speed_kmh", float("nan")), ("speed_kmh", "fast"),
    ("rate_hz", 0.0), ("length_m", -1.0),
])
def test_non_positive_speed_rate_or_length_raises(field, value):
    sc = scenario("quarter-car", **{field: value})
    with pytest.raises(SpecError, match=rf"quarter-car: {field} must be > 0, got "):
        sc.simulate()
