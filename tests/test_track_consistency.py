"""The track fit (modelgen.identification.track_consistency): both axles roll one road.

Reference: the simulated truth's parameter values (a drive of a vehicle perturbed away from
the data sheet the fit starts from) and its road.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from modelgen.errors import DataError, SpecError
from modelgen.estimation.inputs import parameters_of
from modelgen.identification.self_identify import self_identified
from modelgen.identification.track_consistency import track_identified, track_pairs
from modelgen.model.vehicle import load_model
from modelgen.world.scenarios import scenario, simulate_drive


@pytest.fixture(scope="module")
def loaded_car():
    """lcpc-plates (full car, `paper` suite) with a body 20 % lighter and tyres 10 % stiffer
    than the sheet: what the road-free fit cannot see (its scale is the body mass and it has
    no tyre rows)."""
    meas = simulate_drive(replace(scenario("lcpc-plates"), seed=2,
                                  perturb={"body_mass": 0.8, "tyre_stiffness": 1.1}))
    model = load_model("full_car")
    return meas, model, parameters_of(meas, model)


def test_the_pairs_are_the_same_track_axles():
    model = load_model("full_car")
    pairs = track_pairs(model, parameters_of(scenario("lcpc-plates").simulate(), model))
    names = [(model.inputs[p.ahead], model.inputs[p.behind]) for p in pairs]
    assert sorted(names) == [("front_left", "rear_left"), ("front_right", "rear_right")]
    assert all(p.gap_m > 1.0 for p in pairs)


def test_the_body_mass_and_the_tyres_come_back(loaded_car):
    meas, model, sheet = loaded_car
    params, record = track_identified(meas, model, sheet)
    truth = meas.metadata["param_values"]
    # measured: within 3.5 %, a common +3 % scale (the unsprung masses, which set it, have a
    # small share of the wheel rows)
    for name in ("m", "I_x", "I_y", "k_1", "k_4", "B_1", "B_4", "k_r1", "k_r2", "k_f1",
                 "k_f2"):
        assert params.values[name] == pytest.approx(truth[name], rel=0.05), name
        assert name in record["values"]
    for name in ("m_w1", "B_r1", "I_z"):  # the scale, the tyre dampers, the unseen yaw
        assert params.values[name] == sheet.values[name], name
    assert "I_z" in record["not_identifiable"]
    assert 0.95 < record["validation"] < 1.0
    # the data sheet is off by 20 % and 10 %: the fit is not the start
    assert abs(params.values["m"] / sheet.values["m"] - 0.8) < 0.05


def test_self_identification_takes_the_track_fit_when_there_are_two_axles(loaded_car):
    meas, model, sheet = loaded_car
    _, record = self_identified(meas, model, sheet)
    assert record["method"].startswith("track consistency")


def test_one_axle_and_bad_input_are_refused_clearly(loaded_car):
    meas, model, sheet = loaded_car
    quarter = scenario("quarter-car", length_m=200.0).simulate()
    qmodel = load_model("quarter_car")
    with pytest.raises(SpecError, match="two tyres on one track"):
        track_identified(quarter, qmodel, parameters_of(quarter, qmodel))
    with pytest.raises(SpecError, match="unknown parameter"):
        track_identified(meas, model, sheet, free=["m", "k_9"])
    short = replace(meas, time=meas.time[:5000], distance=meas.distance[:5000],
                    speed=meas.speed[:5000], truth=None,
                    channels={c: v[:5000] for c, v in meas.channels.items()})
    with pytest.raises(DataError, match="25 s"):
        track_identified(short, model, sheet)
