"""Sensor files: the TOML schema, body points, the loggers' pre-filters, and recordings that
carry only what a real vehicle carries (no speed channel, no description, own column names).

References: the rigid body's kinematics (a body point's acceleration is affine in its
position), SciPy's filters (the pre-filter the simulator applies and the estimator undoes), the
simulated truth (the estimate of a pre-filtered or a renamed recording equals the plain one's).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, sosfilt

from modelgen.cli import main
from modelgen.errors import DataError, SpecError
from modelgen.estimation.baselines import available, run_baseline
from modelgen.model.vehicle import load_model
from modelgen.world.measurement_files import load_measurement, save_measurement
from modelgen.world.scenarios import scenario
from modelgen.world.sensors import (
    SUITES_DIR,
    describe_channels,
    load_sensor_file,
    sensor_suite,
)

ISSUE_EXAMPLE = """
[[channel]]
name = "acc_body_fl_mps2"   # column in measurement files
kind = "acceleration"       # displacement | rate | acceleration | deflection | laser
of = "z_s"
at = [1.2, 0.75]            # optional: body point (x forward, y left, m)
sigma = 0.02                # noise sigma in SI units of the channel
quantum = 0.0               # optional quantization step
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_builtin_suites_are_the_shipped_files():
    model = load_model("quarter_car")
    for name in ("paper", "instrumented"):
        from_file = load_sensor_file(model, SUITES_DIR / f"{name}.toml")
        assert [c.name for c in sensor_suite(model, name)] == [c.name for c in from_file]
    assert [c.name for c in sensor_suite(model, "paper")] == ["z_u_m", "z_s_m"]
    # a vehicle's own suite of a built-in name replaces the file's (the full car's paper suite
    # adds the body rates)
    full = load_model("full_car")
    assert len(sensor_suite(full, "paper")) > len(load_sensor_file(full, SUITES_DIR /
                                                                   "paper.toml"))


def test_the_issue_schema_reads(tmp_path):
    model = load_model("full_car")
    suite = load_sensor_file(model, write(tmp_path, ISSUE_EXAMPLE))
    (ch,) = suite.channels
    assert (ch.name, ch.kind, ch.at, ch.sigma, ch.quantum) == (
        "acc_body_fl_mps2", "acceleration", (1.2, 0.75), 0.02, 0.0)
    assert suite.name == "s"


@pytest.mark.parametrize(("text", "fragments"), [
    ('[[channel]]\nkind = "acceleration"\nat = "nowhere"\n', ["channel 0", "'at' must name"]),
    ('[[channel]]\nkind = "displacement"\nof = "z9"\n', ["channel 0", "z1, z2"]),
    ('[[channel]]\nkind = "deflection"\nof = 7\n', ["index 0..3"]),
    ('[[channel]]\nkind = "acceleration"\nat = [1.0]\n', ["[x, y]"]),
    ('[[channel]]\nkind = "displacement"\nof = "z"\ncolour = 1\n', ["unknown key", "colour"]),
    ('[[channel]]\nkind = "displacement"\nof = "z"\nsigma = -1\n', ["sigma"]),
    ('[[channel]]\nkind = "acceleration"\nat = "front_left"\n'
     'prefilter = {type = "bessel", cutoff_hz = 10}\n', ["prefilter", "first-order"]),
    ('[[channel]]\nkind = "acceleration"\nat = "front_left"\n'
     'prefilter = {type = "butterworth", cutoff_hz = 10, order = 20}\n', ["order", "1..8"]),
    ('[[channel]]\nkind = "acceleration"\nat = ["r1 + nope", 0]\n', ["nope"]),
    ("wheels = 4\n", ["unknown key", "wheels"]),
    ("", ["[[channel]]"]),
    ('[[channel]]\nkind = "displacement"\nof = "z"\n[[channel]]\nkind = "displacement"\n'
     'of = "z"\n', ["more than once", "z_m"]),
    ("[[channel]\n", ["not valid TOML"]),
], ids=["at", "of", "deflection-index", "point", "unknown-key", "sigma", "prefilter-type",
        "prefilter-order", "expression", "top-key", "empty", "twice", "toml"])
def test_bad_sensor_files_name_the_file_and_key(tmp_path, text, fragments):
    path = write(tmp_path, text)
    model = load_model("full_car")
    with pytest.raises(SpecError) as info:
        suite = load_sensor_file(model, path)
        # parameter expressions are checked when evaluated, at a parameter set
        scenario("lcpc-plates", sensors=suite, length_m=20.0).simulate()
    message = str(info.value)
    assert str(path) in message or "channel" in message
    for fragment in fragments:
        assert fragment in message, message


def test_body_point_acceleration_is_affine_in_the_position(tmp_path):
    """A rigid body: the acceleration at the midpoint of two points is their mean, and the
    point above a tyre reads the corner accelerometer's signal."""
    model = load_model("full_car")
    p = model.load_parameters("passenger").values
    path = write(tmp_path, """
[[channel]]
name = "a_mps2"
kind = "acceleration"
at = [1.5, 0.6]
[[channel]]
name = "b_mps2"
kind = "acceleration"
at = [-0.9, -0.4]
[[channel]]
name = "mid_mps2"
kind = "acceleration"
at = [0.3, 0.1]
[[channel]]
name = "corner_mps2"
kind = "acceleration"
at = ["r1", "p_f"]
[[channel]]
kind = "acceleration"
at = "front_left"
""")
    meas = scenario("lcpc-plates", sensors=path, noise=0.0, length_m=60.0).simulate()
    ch = meas.channels
    np.testing.assert_allclose(ch["mid_mps2"], (ch["a_mps2"] + ch["b_mps2"]) / 2,
                               atol=1e-9 * np.abs(ch["a_mps2"]).max())
    assert p["r1"] > 0
    np.testing.assert_allclose(ch["corner_mps2"], ch["acc_body_front_left_mps2"],
                               atol=1e-6 * np.abs(ch["corner_mps2"]).max())


def test_prefilter_is_the_stated_filter_and_the_estimate_undoes_its_phase(tmp_path):
    plain = write(tmp_path, '[[channel]]\nkind = "acceleration"\nat = "wheel"\n', "a.toml")
    filtered = write(tmp_path, '[[channel]]\nkind = "acceleration"\nat = "wheel"\n'
                     'prefilter = {type = "butterworth", order = 4, cutoff_hz = 40.0}\n',
                     "b.toml")
    clean = scenario("quarter-car", sensors=plain, noise=0.0, length_m=200.0).simulate()
    logged = scenario("quarter-car", sensors=filtered, noise=0.0, length_m=200.0).simulate()
    name = "acc_body_wheel_mps2"
    sos = butter(4, 40.0, fs=1000.0, output="sos")
    np.testing.assert_allclose(logged.channels[name], sosfilt(sos, clean.channels[name]),
                               atol=1e-9)
    truth = clean.truth.u[:, 0]
    keep = clean.distance > 50.0
    errors = {}
    for label, meas in (("clean", clean), ("logged", logged)):
        u = run_baseline("akf-rts", meas).u[:, 0]
        errors[label] = np.sqrt(np.mean((u - truth)[keep] ** 2))
    # 40 Hz at 20 m/s is a 0.5 m wave: the filter's phase (5 ms delay at low frequency, 0.1 m of
    # road) would dominate the error if it were not undone
    assert errors["logged"] < 1.5 * errors["clean"] + 2e-4, errors


def test_simulated_files_parse_their_noise_sigma(tmp_path):
    path = tmp_path / "m.csv"
    assert main(["simulate", "--scenario", "quarter-car", "--length", "120", "--out",
                 str(path)]) == 0
    meas = load_measurement(path)
    assert meas.metadata["noise_sigma"] == {"z_u_m": 5e-05, "z_s_m": 5e-05}
    est = run_baseline("akf", meas)
    assert est.u.shape == (len(meas), 1)


def test_available_lists_what_can_run(tmp_path):
    assert available(scenario("quarter-car", length_m=50.0).simulate()) == ["akf", "akf-rts"]
    inst = scenario("quarter-car", sensors="instrumented", length_m=50.0).simulate()
    assert available(inst) == ["inertial", "akf", "akf-rts"]
    laser = write(tmp_path, '[[channel]]\nkind = "laser"\nat = "wheel"\n')
    assert available(scenario("quarter-car", sensors=laser, length_m=50.0).simulate()) == []


def raw_recording(tmp_path, column="accel_z_mps2"):
    """A recording as a logger writes it: time and one body accelerometer, no metadata, no
    speed; and its truth."""
    meas = scenario("quarter-car", sensors=write(
        tmp_path, '[[channel]]\nkind = "acceleration"\nat = "wheel"\n', "sim.toml"),
        speed_kmh=36.0, length_m=300.0).simulate()
    acc = meas.channels["acc_body_wheel_mps2"]
    path = tmp_path / "raw.csv"
    path.write_text(f"time_s,{column}\n" + "".join(f"{t:.17g},{a:.17g}\n" for t, a in
                                                  zip(meas.time, acc, strict=True)))
    return path, meas


def test_a_bare_recording_needs_a_speed(tmp_path, capsys):
    path, _ = raw_recording(tmp_path)
    assert main(["estimate", str(path), "--vehicle", "quarter_car", "--out",
                 str(tmp_path / "e.csv")]) == 1
    err = capsys.readouterr().err
    assert "raw.csv" in err and "--speed KMH" in err


def test_unknown_columns_are_named_with_the_cure(tmp_path, capsys):
    path, _ = raw_recording(tmp_path)
    assert main(["estimate", str(path), "--vehicle", "quarter_car", "--speed", "36",
                 "--out", str(tmp_path / "e.csv")]) == 1
    err = capsys.readouterr().err
    assert "accel_z_mps2" in err and "--sensors" in err
    assert not (tmp_path / "e.csv").exists()


@pytest.mark.parametrize("estimator", ["akf-rts", "sta"])
def test_a_bare_recording_with_a_sensor_file_and_a_speed(tmp_path, estimator):
    path, meas = raw_recording(tmp_path)
    sensors = write(tmp_path, '[[channel]]\nname = "accel_z_mps2"\nkind = "acceleration"\n'
                    'at = [0, 0]\nsigma = 0.02\n', "logger.toml")
    out = tmp_path / "e.csv"
    assert main(["estimate", str(path), "--vehicle", "quarter_car", "--speed", "36",
                 "--sensors", str(sensors), "--estimator", estimator, "--out", str(out)]) == 0
    from modelgen.io.csv import read_measurement_csv
    from modelgen.metrics.spectrum import bandpass

    table = read_measurement_csv(out)
    road = table.columns["road_wheel_m"]
    d = meas.distance
    err = bandpass(d, road, 0.5, 50.0) - bandpass(d, meas.truth.u[:, 0], 0.5, 50.0)
    keep = d > 50.0
    assert np.sqrt(np.mean(err[keep] ** 2)) < 1e-3
    assert '"verdict":"band-limited"' in out.read_text().split("time_s")[0]


def test_describe_channels_refuses_a_file_that_describes_no_column(tmp_path):
    _, meas = raw_recording(tmp_path)
    model = load_model("quarter_car")
    sensors = write(tmp_path, '[[channel]]\nname = "other_mps2"\nkind = "acceleration"\n'
                    'at = "wheel"\n')
    with pytest.raises(DataError, match="other_mps2.*is a column"):
        describe_channels(meas, model, sensors, "raw.csv")


def test_estimate_cli_offers_every_estimator(tmp_path):
    meas = tmp_path / "m.csv"
    assert main(["simulate", "--scenario", "quarter-car", "--sensors", "instrumented",
                 "--length", "150", "--out", str(meas)]) == 0
    for estimator in ("akf", "akf-rts", "inertial", "hosm-model"):
        out = tmp_path / f"{estimator}.csv"
        assert main(["estimate", str(meas), "--estimator", estimator, "--out", str(out)]) == 0
        head = out.read_text().split("time_s")[0]
        assert f"# estimator: {estimator}" in head
    saved = load_measurement(meas)
    assert saved.sensors == "instrumented"


def test_speed_replaces_a_file_s_speed(tmp_path):
    path = tmp_path / "m.csv"
    meas = scenario("quarter-car", length_m=40.0).simulate()
    save_measurement(path, meas)
    loaded = load_measurement(path, speed_kmh=54.0)
    assert np.allclose(loaded.speed, 15.0) and loaded.distance[-1] == pytest.approx(
        15.0 * loaded.time[-1])
    assert loaded.metadata["speed_source"] == "constant"
    with pytest.raises(DataError, match="> 0 km/h"):
        load_measurement(path, speed_kmh=-3.0)
