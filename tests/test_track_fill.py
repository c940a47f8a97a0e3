"""A gap's road from the wheel that rolls the same track (modelgen.estimation.track_fill).

References: a known road function r(x) under wheels at known offsets (each wheel's road is
r(s - offset), so a filled sample must equal r at its own position, up to the linear
interpolation's dx^2 r'' / 8), and the simulated truth of a full-car drive with dropouts.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from modelgen.analysis.evaluation import accuracy
from modelgen.estimation.observer import Observer
from modelgen.estimation.track_fill import track_filled
from modelgen.world.faults import SensorFaults
from modelgen.world.scenarios import scenario, simulate_drive

TRACKS = ("left", "right", "left", "right")
OFFSETS = (0.0, 0.0, 2.6, 2.6)


def road(x: np.ndarray) -> np.ndarray:
    return 0.01 * np.sin(2 * np.pi * x / 3.7) + 0.004 * np.sin(2 * np.pi * x / 0.9 + 1.0)


def wheel_roads(s: np.ndarray) -> np.ndarray:
    return np.column_stack([road(s - o) + (0.0 if t == "left" else 0.002)
                            for t, o in zip(TRACKS, OFFSETS, strict=True)])


@pytest.fixture
def drive():
    """The front axle's distance at 1 kHz: 20 m/s, a stop of 0.3 s, then 10 m/s."""
    t = np.arange(6000) * 1e-3
    v = np.where(t < 2.0, 20.0, np.where(t < 2.3, 0.0, 10.0))
    s = 5.0 + np.concatenate([[0.0], np.cumsum(v[:-1]) * 1e-3])
    return s


def test_a_filled_sample_is_the_partner_s_road_at_its_own_position(drive):
    s = drive
    truth = wheel_roads(s)
    valid = np.ones(s.size, bool)
    gaps = [slice(1000, 1050), slice(2100, 2150), slice(4000, 4050)]  # moving, stopped, slow
    u = truth.copy()
    for g in gaps:
        valid[g] = False
        u[g] = 0.05  # what a bridged observer might say: nothing like the road
    filled, counts = track_filled(u, valid, s, TRACKS, OFFSETS)
    for g in gaps:
        # ds = 20 mm at most: |r''| dx^2 / 8 <= 1.2e-6 m
        np.testing.assert_allclose(filled[g], truth[g], rtol=0, atol=2e-6)
    assert counts == [150, 150, 150, 150]
    assert np.array_equal(filled[valid], u[valid])  # valid samples untouched


def test_nothing_is_invented_where_the_partner_has_no_valid_road(drive):
    s = drive
    u = wheel_roads(s)
    valid = np.ones(s.size, bool)
    valid[:40] = False  # the rear wheels' partner road was 2.6 m before the drive started
    u[:40] = 0.05
    filled, counts = track_filled(u, valid, s, TRACKS, OFFSETS)
    np.testing.assert_allclose(filled[:40, :2], wheel_roads(s)[:40, :2], atol=2e-6)
    assert np.all(filled[:40, 2:] == 0.05) and counts == [40, 40, 0, 0]
    # two gaps a wheelbase apart, each where the other's partner road is: what maps into
    # the other gap stays as it was, what maps beside it is filled
    valid = np.ones(s.size, bool)
    k = int(np.searchsorted(s, s[500] + 2.6))  # the front axle when the rear is at s[500]
    valid[500:510] = False
    valid[k - 5:k + 15] = False
    u = wheel_roads(s)
    u[~valid] = 0.05
    filled, _ = track_filled(u, valid, s, TRACKS, OFFSETS)
    assert np.all(filled[500:510, :2] == 0.05)  # their rear partner's road there is a gap
    rear = np.arange(k - 5, k + 15)
    behind = s[rear] - 2.6  # where the front wheels were on the rear wheels' road
    inside = (behind > s[499]) & (behind <= s[510])  # both bracketing samples valid
    assert np.all(filled[rear[inside], 2:] == 0.05) and inside.any()
    np.testing.assert_allclose(filled[rear[~inside], 2:], wheel_roads(s)[rear[~inside], 2:],
                               atol=2e-6)


def test_a_vehicle_without_partners_is_returned_unchanged(drive):
    u = wheel_roads(drive)[:, :2]
    valid = np.ones(drive.size, bool)
    valid[100:200] = False
    filled, counts = track_filled(u, valid, drive, ("left", "right"), (0.0, 0.0))
    assert np.array_equal(filled, u) and counts == [0, 0]


def test_the_lead_widens_the_filled_stretch_backwards(drive):
    u = wheel_roads(drive)
    valid = np.ones(drive.size, bool)
    valid[1000:1010] = False
    u[996:1010] = 0.05
    filled, counts = track_filled(u, valid, drive, TRACKS, OFFSETS, lead=4)
    np.testing.assert_allclose(filled[996:1010], wheel_roads(drive)[996:1010], atol=2e-6)
    assert counts == [14, 14, 14, 14]


def test_dropouts_on_the_full_car_cost_little_once_filled():
    """lcpc-plates with a 50 ms dropout in one channel every 10 s (seed 1: the seed where
    bridging alone cost most, +6.6 % in bench robustness): the offline estimate takes the
    gaps' road from the other axle and stays within 3 % of the clean drive's band-passed RMS
    (measured +2.1 % with the design noise; +1.1 % with the measured noise the bench uses);
    the causal bridge (predict) is never filled."""
    base = replace(scenario("lcpc-plates"), seed=1)
    clean = simulate_drive(base)
    meas = simulate_drive(replace(base, faults=SensorFaults(dropout_s=0.05,
                                                            dropout_every_s=10.0)))
    obs = Observer("full_car", "smo1", "implicit", params=base.params)
    est = obs.run(meas)
    filled = est.metadata["gaps"]["track_filled"]
    assert sum(filled.values()) > 0 and set(filled) == set(obs.model.inputs)
    cost = accuracy(est, meas).rms_mm / accuracy(obs.run(clean), clean).rms_mm - 1.0
    assert cost < 0.03, cost
    causal = Observer("full_car", "smo1", "implicit", params=base.params, bridge="predict")
    assert "track_filled" not in causal.run(meas).metadata["gaps"]
    # a stream predicts across its gaps, whatever the observer's offline bridge: unfilled
    edges = np.linspace(0, len(meas), 5).astype(int)
    pieces = [replace(meas, time=meas.time[a:b], distance=meas.distance[a:b],
                      speed=meas.speed[a:b], truth=None,
                      channels={c: v[a:b] for c, v in meas.channels.items()})
              for a, b in zip(edges[:-1], edges[1:], strict=True)]
    for piece in obs.stream(pieces):
        assert "track_filled" not in piece.metadata.get("gaps", {})
