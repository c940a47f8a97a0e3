"""The 2008 paper's coordinates for the tractor: deflections q1, q2 and roll, and the relations
back to wheel heights and body heave (IJVD 2008, eqs. 3-6), against the simulated truth."""

from __future__ import annotations

import numpy as np
import pytest

import modelgen
from modelgen.estimation.preprocess import measured_coordinates
from modelgen.model.vehicle import VehicleModel
from modelgen.model.vehicles.half_tractor import (
    body_heave_acceleration,
    suspension_deflections,
    wheel_heights,
)


@pytest.fixture(scope="module")
def drive():
    meas = modelgen.scenario("tractor-roll", length_m=200.0, noise=0.0).simulate()
    params = VehicleModel("half_tractor").load_parameters("tractor")
    return meas, params.values["T_w"]


def test_deflections_are_the_models_suspension_deflections(drive) -> None:
    meas, track = drive
    q = meas.truth.q
    q1, q2 = suspension_deflections(q[:, 2], q[:, 3], q[:, 0], q[:, 1], track)
    # The simulator's deflections come from the SymPy kinematics through CasADi: same formula,
    # independent code path; agreement to rounding of the metre-scale terms.
    np.testing.assert_allclose(np.column_stack([q1, q2]), meas.truth.deflections, rtol=0,
                               atol=1e-15)
    # The paper suite measures exactly these (noise switched off).
    np.testing.assert_array_equal(meas.channels["q1_m"], meas.truth.deflections[:, 0])


def test_wheel_heights_invert_the_deflections(drive) -> None:
    meas, track = drive
    q = meas.truth.q
    q1, q2 = suspension_deflections(q[:, 2], q[:, 3], q[:, 0], q[:, 1], track)
    z_l, z_r = wheel_heights(q1, q2, q[:, 3], q[:, 2], track)
    np.testing.assert_allclose(np.column_stack([z_l, z_r]), q[:, :2], rtol=0, atol=1e-15)


def test_body_heave_acceleration_from_deflection_and_wheel_accelerations(drive) -> None:
    meas, track = drive
    q, qd, qdd = meas.truth.q, meas.truth.qd, meas.truth.qdd
    theta, rate, acc = q[:, 3], qd[:, 3], qdd[:, 3]
    # Second derivative of q1 = z + (T/2) sin(theta) - z_l, by hand.
    roll_term = track / 2 * (np.cos(theta) * acc - np.sin(theta) * rate**2)
    q1_dd = qdd[:, 2] + roll_term - qdd[:, 0]
    q2_dd = qdd[:, 2] - roll_term - qdd[:, 1]
    z_dd = body_heave_acceleration(q1_dd, q2_dd, qdd[:, 0], qdd[:, 1])
    np.testing.assert_allclose(z_dd, qdd[:, 2], rtol=0, atol=1e-12 * np.abs(qdd).max())


def test_paper_suite_preprocessing_is_the_linearized_kinematics(drive) -> None:
    meas, track = drive
    model = VehicleModel("half_tractor")
    y = measured_coordinates(meas, model, model.load_parameters("tractor"))
    q = meas.truth.q
    # The roll is measured directly; q1, q2 are the exact deflections (checked above).
    np.testing.assert_allclose(y[:, 3], q[:, 3], rtol=0, atol=1e-15)
    # The wheels relative to the body: z_l - z = (T_w/2) theta - q1 (linearized), against the
    # exact (T_w/2) sin(theta) - q1: the difference is (T_w/2)(theta - sin theta), to rounding
    # (the body's own double-integrated heave cancels in z_l - z).
    theta = q[:, 3]
    assert np.abs(theta).max() < 25e-3  # the documented bound's range
    third_order = track / 2 * (theta - np.sin(theta))
    for j, sign in ((0, 1.0), (1, -1.0)):
        relative = (y[:, j] - y[:, 2]) - (q[:, j] - q[:, 2])
        np.testing.assert_allclose(relative, sign * third_order, rtol=0, atol=1e-15)
        # The documented linearization bound: below 3 um at 25 mrad.
        assert np.abs(relative).max() <= 3e-6
