"""``modelgen check``: the verdicts against hand-derived invariant zeros.

Quarter car without its tyre, the tyre force F the unknown input:

    m_s z_s'' = -k_s (z_s - z_u) - c_s (z_s' - z_u'),   m_u z_u'' = k_s (...) + c_s (...) + F.

* z_s and z_u measured: F = m_u z_u'' - (k_s, c_s terms) at once, no zero (exact);
* z_s only: z_s / F = (c_s s + k_s) / (...), one zero at -k_s / c_s (asymptotic);
* the deflection z_s - z_u only: the rigid motion of both masses (z_s = z_u = a + b t) leaves
  it unchanged: a double zero at 0 (band-limited);
* the body acceleration only: z_s'' / F = s^2 (c_s s + k_s) / (...): zeros 0, 0, -k_s / c_s.

Full car (paper suite) without one wheel's displacement: that wheel's height follows from the
body rows (its suspension acts on the body), no zero; with the anti-roll bars removed too, the
wheel couples to the rest only through its own spring and damper: one zero at -k_i / B_i.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from modelgen.cli import main
from modelgen.errors import DataError
from modelgen.estimation.observer import Observer
from modelgen.estimation.reconstructability import check
from modelgen.model.vehicle import load_model
from modelgen.runtime.core import compiled_model
from modelgen.world.scenarios import scenario
from modelgen.world.sensors import make_channel, sensor_suite


def verdict_of(vehicle, channels, params=None, **changes):
    model = load_model(vehicle)
    pset = model.load_parameters(params)
    if changes:
        pset = pset.replace(**changes)
    linear, _, geometry = compiled_model(model, pset)
    chans = [make_channel(model, c) for c in channels]
    return check(model, linear, geometry, chans, pset.values), pset.values


def real_zeros(verdict):
    return sorted(z.real for z in verdict.zeros)


def test_quarter_car_both_heights_exact():
    v, _ = verdict_of("quarter_car", [{"kind": "displacement", "of": "z_s"},
                                      {"kind": "displacement", "of": "z_u"}])
    assert v.verdict == "exact" and v.inputs == {"wheel": "exact"}
    assert v.zeros == []


def test_quarter_car_body_height_only_asymptotic_zero_at_minus_ks_over_cs():
    v, p = verdict_of("quarter_car", [{"kind": "displacement", "of": "z_s"}])
    assert v.verdict == "asymptotic"
    assert len(v.zeros) == 1
    assert v.zeros[0] == pytest.approx(-p["k_s"] / p["c_s"], rel=1e-6)


def test_quarter_car_zero_moves_with_the_parameters():
    v, p = verdict_of("quarter_car", [{"kind": "displacement", "of": "z_s"}], k_s=40000.0,
                      c_s=1000.0)
    assert v.zeros[0] == pytest.approx(-40.0, rel=1e-6)


@pytest.mark.parametrize("channel", [{"kind": "deflection", "of": "wheel"},
                                     {"kind": "deflection", "of": 0}])
def test_quarter_car_deflection_only_band_limited_double_zero_at_origin(channel):
    v, _ = verdict_of("quarter_car", [channel])
    assert v.verdict == "band-limited"
    assert real_zeros(v) == pytest.approx([0.0, 0.0], abs=1e-6)
    assert any("high-pass" in s for s in v.suggest)


def test_quarter_car_body_acceleration_only():
    v, p = verdict_of("quarter_car", [{"kind": "acceleration", "at": "wheel"}])
    assert v.verdict == "band-limited"
    assert real_zeros(v) == pytest.approx([-p["k_s"] / p["c_s"], 0.0, 0.0], abs=1e-6)


def test_quarter_car_no_sensor_is_no():
    v, _ = verdict_of("quarter_car", [{"kind": "laser", "at": "wheel"}])
    assert v.verdict == "no"
    assert any("z_s_m" in s or "z_u_m" in s for s in v.suggest)


def paper_without(model, coordinate):
    return [{"kind": "displacement", "of": c} for c in model.coordinates if c != coordinate]


@pytest.mark.parametrize("wheel", ["z1", "z4"])
def test_full_car_without_one_wheel_is_exact(wheel):
    model = load_model("full_car")
    v, _ = verdict_of("full_car", paper_without(model, wheel))
    assert v.verdict == "exact", v.as_json()


def test_full_car_without_one_wheel_or_anti_roll_bars_has_the_corner_zero():
    model = load_model("full_car")
    v, p = verdict_of("full_car", paper_without(model, "z1"), k_arf=0.0, k_arr=0.0)
    assert v.verdict == "asymptotic"
    wheel_input = model.inputs[0]
    assert v.inputs[wheel_input] == "asymptotic"
    assert all(v.inputs[w] == "exact" for w in model.inputs[1:])
    assert [z.real for z in v.zeros] == pytest.approx([-p["k_1"] / p["B_1"]], rel=1e-6)


def test_full_car_body_accelerometers_alone_cannot_tell_the_wheels_apart():
    model = load_model("full_car")
    v, _ = verdict_of("full_car", [{"kind": "acceleration", "at": w} for w in model.inputs])
    assert v.verdict == "no"
    assert v.suggest


def test_full_car_instrumented_accelerometers_band_limited():
    model = load_model("full_car")
    chans = [c.description() for c in sensor_suite(model, "instrumented")
             if c.kind == "acceleration"]
    v, _ = verdict_of("full_car", chans)
    assert v.verdict == "band-limited"
    assert set(v.inputs.values()) == {"band-limited"}


def test_check_cli_json(capsys, tmp_path):
    sensors = tmp_path / "s.toml"
    sensors.write_text('[[channel]]\nkind = "displacement"\nof = "z_s"\n', encoding="utf-8")
    assert main(["check", "quarter_car", "--sensors", str(sensors), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"verdict", "invariant_zeros", "inputs", "suggest"}
    assert out["verdict"] == "asymptotic" and out["inputs"] == {"wheel": "asymptotic"}
    (re, im), = out["invariant_zeros"]
    assert (re, im) == pytest.approx((-25000.0 / 1600.0, 0.0), abs=1e-6)
    assert main(["check", "quarter_car", "--sensors", str(sensors)]) == 0
    assert "asymptotic" in capsys.readouterr().out


def test_check_cli_bad_sensor_file_names_the_key(capsys, tmp_path):
    sensors = tmp_path / "s.toml"
    sensors.write_text('[[channel]]\nkind = "displacment"\nof = "z_s"\n', encoding="utf-8")
    assert main(["check", "quarter_car", "--sensors", str(sensors)]) == 1
    err = capsys.readouterr().err
    assert str(sensors) in err and "kind must be one of" in err


def test_observer_refuses_a_no_configuration():
    meas = scenario("quarter-car", length_m=60.0).simulate()
    meas.channels = {"laser_wheel_m": np.zeros(len(meas))}
    with pytest.raises(DataError, match="cannot recover the road under wheel"):
        Observer("quarter_car", "sta", "implicit").run(meas)


def test_band_limited_estimate_states_its_high_pass(tmp_path):
    sensors = tmp_path / "acc.toml"
    sensors.write_text('[[channel]]\nkind = "acceleration"\nat = "wheel"\n', encoding="utf-8")
    meas = scenario("quarter-car", sensors=sensors, length_m=150.0).simulate()
    est = Observer("quarter_car", "sta", "implicit").run(meas)
    record = est.metadata["sensors"]
    assert record["verdict"] == "band-limited"
    assert record["highpass_wave_m"] == 250.0
    assert record["zero_dynamics"] == ["z_u"]
