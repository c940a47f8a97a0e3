"""Logger files as they come: the sensor file's mapping, time bases, units, refusals.

The references are a simulated drive's SI channels (the truth of what a logger file written in
another layout must load back to), analytic signals (a sine, a speed ramp and its integral) and
the estimate of the same drive's modelgen-format file.
"""

from __future__ import annotations

import logging
import textwrap
from pathlib import Path

import numpy as np
import pytest
from _shared import QC_LOGGER as QC_HEIGHTS

from modelgen.cli import main
from modelgen.errors import DataError, SpecError
from modelgen.io.mdf import write_mdf_groups
from modelgen.model.vehicle import load_model
from modelgen.world.logger_files import save_logger_file
from modelgen.world.logger_map import GRAVITY
from modelgen.world.recording import load_recording
from modelgen.world.scenarios import Scenario, simulate_drive
from modelgen.world.sensors import sensor_suite

#: Every channel unit of the schema on one half_tractor (two displacements, the roll angle,
#: their rates, accelerations with and without gravity).
TRACTOR_CHANNELS = """
[[channel]]
kind = "displacement"
of = "z_l"
column = "Wheel L [mm]"
unit = "mm"
[[channel]]
kind = "displacement"
of = "z_r"
column = "Wheel R"
unit = "m"
scale = 0.5
offset = 0.01
[[channel]]
kind = "rate"
of = "z"
column = "Heave rate"
unit = "mm/s"
[[channel]]
kind = "rate"
of = "z_l"
column = "Wheel L rate"
unit = "m/s"
[[channel]]
kind = "displacement"
of = "theta"
column = "Roll [deg]"
unit = "deg"
[[channel]]
kind = "displacement"
of = "theta"
name = "theta_again_rad"
column = "Roll [rad]"
unit = "rad"
[[channel]]
kind = "rate"
of = "theta"
column = "Roll rate"
unit = "deg/s"
[[channel]]
kind = "rate"
of = "theta"
name = "theta_rate_again_radps"
column = "Roll rate [rad/s]"
unit = "rad/s"
[[channel]]
kind = "acceleration"
at = "left"
column = "AccZ L"
unit = "g"
gravity = "included"
[[channel]]
kind = "acceleration"
at = "right"
column = "AccZ R"
unit = "m/s^2"
"""
TIME_UNITS = ("s", "ms", "us", "ns", "iso8601")
SPEED_UNITS = ("m/s", "km/h", "mph")


def _write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text).lstrip(), encoding="utf-8")
    return path


def _sensor_file(path: Path, time_unit: str = "s", speed_unit: str = "km/h",
                 channels: str = TRACTOR_CHANNELS, time_column: str = "Time") -> Path:
    return _write(path, f"""
        name = "test-logger"
        [time]
        column = "{time_column}"
        unit = "{time_unit}"
        [speed]
        column = "Vehicle speed"
        unit = "{speed_unit}"
        """ + channels)


@pytest.fixture(scope="module")
def tractor(tmp_path_factory):
    """A noise-free 20 s half_tractor drive measured by every unit's channel (SI)."""
    d = tmp_path_factory.mktemp("tractor")
    toml = _sensor_file(d / "s.toml")
    sc = Scenario("t", "half_tractor", "tractor", 36.0, 500.0, 200.0, "C", seed=3,
                  sensors=toml, noise=0.0)
    return simulate_drive(sc), load_model("half_tractor")


@pytest.mark.parametrize("time_unit", TIME_UNITS)
@pytest.mark.parametrize("speed_unit", SPEED_UNITS)
def test_every_unit_loads_back_to_the_si_drive(tractor, tmp_path, time_unit, speed_unit):
    """A drive written in a logger's layout (any time and speed unit, every channel unit,
    scale/offset, gravity included) loads back to its SI channels within the conversions'
    rounding (a few ulp of the signal; time within 1 ns for ISO 8601's nanoseconds)."""
    meas, model = tractor
    toml = _sensor_file(tmp_path / "s.toml", time_unit, speed_unit)
    lmap = sensor_suite(model, toml).logger
    path = save_logger_file(tmp_path / "log.csv", meas, lmap)
    back = load_recording(path, sensors=toml)
    assert back.vehicle == "half_tractor"
    np.testing.assert_allclose(back.time, meas.time, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.speed, meas.speed, rtol=1e-14)
    np.testing.assert_allclose(back.distance, meas.distance, rtol=1e-9, atol=1e-9)
    assert set(back.channels) == set(meas.channels)
    for name, si in meas.channels.items():
        scale = float(np.max(np.abs(si)))
        np.testing.assert_allclose(back.channels[name], si, rtol=0, atol=1e-12 * scale + 1e-15,
                                   err_msg=name)
    rec = back.metadata["recording"]
    assert rec["time"]["unit"] == time_unit and rec["time"]["uniform"]
    assert rec["speed_source"] == "column"
    assert rec["gravity_removed"] == ["acc_body_left_mps2"]


def test_mdf4_logger_layout_loads_back(tractor, tmp_path):
    meas, model = tractor
    toml = _sensor_file(tmp_path / "s.toml", "ms", "mph")
    path = save_logger_file(tmp_path / "log.mf4", meas, sensor_suite(model, toml).logger)
    back = load_recording(path, sensors=toml)
    for name, si in meas.channels.items():
        np.testing.assert_allclose(back.channels[name], si, rtol=0,
                                   atol=1e-12 * float(np.max(np.abs(si))), err_msg=name)
    np.testing.assert_allclose(back.speed, meas.speed, rtol=1e-14)


QC_CHANNEL = """
[[channel]]
kind = "acceleration"
at = "wheel"
column = "Acc"
unit = "m/s^2"
"""


def _qc_file(tmp_path: Path, time_text: list[str], acc: np.ndarray, time_unit: str = "s",
             extra: str = "", speed: list[str] | None = None) -> tuple[Path, Path]:
    toml = _write(tmp_path / "qc.toml", f"""
        [time]
        column = "t"
        unit = "{time_unit}"
        """ + extra + (QC_CHANNEL if speed is None else
                       '[speed]\ncolumn = "v"\nunit = "m/s"\n' + QC_CHANNEL))
    rows = ["t,Acc" + (",v" if speed is not None else "")]
    for k, (t, a) in enumerate(zip(time_text, acc, strict=True)):
        rows.append(f"{t},{float(a)!r}" + (f",{speed[k]}" if speed is not None else ""))
    data = tmp_path / "qc.csv"
    data.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return data, toml


def test_iso8601_stamps_with_zone_are_seconds_from_the_first(tmp_path):
    t = np.arange(200) / 100.0
    stamps = [f"2026-05-01T10:00:{s:09.6f}Z" for s in t]
    stamps[100:] = [f"2026-05-01T12:00:{s:09.6f}+02:00" for s in t[100:]]  # the same instant
    data, toml = _qc_file(tmp_path, stamps, np.sin(t), "iso8601")
    meas = load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    np.testing.assert_allclose(meas.time, t, rtol=0, atol=1e-9)
    assert meas.metadata["recording"]["start_time"].startswith("2026-05-01 10:00:00")


def test_microsecond_rounded_stamps_of_a_1652_hz_logger_are_uniform(tmp_path):
    """The issue's logger: steps of 0.000605 and 0.000606 s; accepted as the uniform grid
    whose step is the least-squares one (1/1652 s to 1e-9), jitter recorded (<= 0.5 us)."""
    k = np.arange(3304)
    stamps = [f"{x:.6f}" for x in k / 1652.0]
    assert {"0.000605", "0.001211"} <= set(stamps[:3])
    acc = np.sin(2 * np.pi * 3.0 * k / 1652.0)
    data, toml = _qc_file(tmp_path, stamps, acc)
    meas = load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    assert abs(meas.dt * 1652.0 - 1.0) < 1e-9
    rec = meas.metadata["recording"]
    assert rec["time"]["uniform"] and "resampling" not in rec
    assert 0.3e-6 < rec["time"]["jitter_max_s"] <= 0.5e-6 + 1e-12
    np.testing.assert_array_equal(meas.channels["acc_body_wheel_mps2"], acc)


def test_jitter_above_the_tolerance_is_resampled_and_recorded(tmp_path):
    """+-20 % jitter on 500 Hz stamps: linear interpolation onto the median-step grid; a 2 Hz
    sine comes back within linear interpolation's bound (w dt)^2 / 8 of its amplitude."""
    rng = np.random.default_rng(5)
    dt = 0.002
    t = np.arange(2000) * dt + rng.uniform(-0.2, 0.2, 2000) * dt
    w = 2 * np.pi * 2.0
    data, toml = _qc_file(tmp_path, [repr(float(x)) for x in t], np.sin(w * t))
    meas = load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    rec = meas.metadata["recording"]
    assert not rec["time"]["uniform"] and rec["time"]["jitter_max_s"] > rec["time"]["tolerance_s"]
    assert "jitter" in rec["resampling"]["Acc"]["method"]
    assert abs(meas.dt / dt - 1) < 0.01
    bound = (w * 1.4 * dt) ** 2 / 8 + 1e-12  # the longest source step is 1.4 dt
    absolute = meas.time + t[0]  # the time base counts from the first stamp
    assert np.max(np.abs(meas.channels["acc_body_wheel_mps2"] - np.sin(w * absolute))) < bound


def test_the_tolerance_is_the_sensor_files(tmp_path):
    """Stamps alternating 4 us apart at 1 kHz lie +-2 us off the fitted grid: above the
    default 1.5 us, within a stated 3 us."""
    t = np.arange(1000) * 1e-3 + np.tile([0.0, 4e-6], 500)
    text = [repr(float(x)) for x in t]
    data, toml = _qc_file(tmp_path, text, np.cos(t))
    assert not load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0
                              ).metadata["recording"]["time"]["uniform"]
    data, toml = _qc_file(tmp_path, text, np.cos(t), extra="tolerance_s = 3e-6\n")
    meas = load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    assert meas.metadata["recording"]["time"]["uniform"]
    k = np.arange(1000)
    grid = np.polyval(np.polyfit(k, t, 1), k)  # the least-squares line, by numpy
    np.testing.assert_allclose(meas.time, grid, rtol=0, atol=1e-12)


def test_a_10_hz_speed_beside_1_khz_channels(tmp_path):
    """Empty cells between the speed's samples: the speed is interpolated (a ramp, exactly),
    the distance is its integral (analytic), the 1 kHz channel is kept as it is."""
    t = np.arange(5001) * 1e-3
    v = 10.0 + 0.5 * t
    speed = [repr(float(x)) if k % 100 == 0 else "" for k, x in enumerate(v)]
    acc = np.sin(2 * np.pi * t)
    data, toml = _qc_file(tmp_path, [repr(float(x)) for x in t], acc, speed=speed)
    meas = load_recording(data, vehicle="quarter_car", sensors=toml)
    np.testing.assert_allclose(meas.speed, v, rtol=1e-12)
    np.testing.assert_allclose(meas.distance, 10.0 * t + 0.25 * t ** 2, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(meas.channels["acc_body_wheel_mps2"], acc)
    rec = meas.metadata["recording"]
    assert rec["time"]["uniform"] and abs(rec["rate_hz"] - 1000.0) < 1e-6
    assert abs(rec["resampling"]["v"]["source_rate_hz"] - 10.0) < 1e-6


def test_mdf4_with_two_groups(tmp_path):
    """A 1 kHz group and a 10 Hz group (the master time bases): one 1 kHz base."""
    t = np.arange(3001) * 1e-3
    ts = np.arange(31) * 0.1
    path = write_mdf_groups(tmp_path / "two.mf4", [
        (t, {"AccZ": np.sin(2 * np.pi * t) / GRAVITY}), (ts, {"VehSpd": 36.0 + 3.6 * ts})])
    toml = _write(tmp_path / "m.toml", """
        [time]
        column = "master"
        [speed]
        column = "VehSpd"
        unit = "km/h"
        [[channel]]
        kind = "acceleration"
        at = "wheel"
        column = "AccZ"
        unit = "g"
        """)
    meas = load_recording(path, vehicle="quarter_car", sensors=toml)
    np.testing.assert_allclose(meas.time, t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(meas.channels["acc_body_wheel_mps2"], np.sin(2 * np.pi * t),
                               rtol=0, atol=1e-14)
    np.testing.assert_allclose(meas.speed, 10.0 + t, rtol=1e-12)
    assert "VehSpd" in meas.metadata["recording"]["resampling"]


def test_a_gap_stays_a_gap(tmp_path):
    """Empty cells of a fast channel and missing rows are NaN (bridged by the estimators),
    never a straight line."""
    t = np.arange(1000) * 2e-3
    acc = [repr(float(np.sin(x))) for x in t]
    acc[100:150] = [""] * 50
    rows = ["t,Acc"] + [f"{repr(float(x))},{a}" for x, a in zip(t, acc, strict=True)]
    del rows[601:701]  # lost rows: 0.2 s without a stamp
    _write(tmp_path / "qc.toml", '[time]\ncolumn = "t"\n' + QC_CHANNEL)
    (tmp_path / "g.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    meas = load_recording(tmp_path / "g.csv", vehicle="quarter_car",
                          sensors=tmp_path / "qc.toml", speed_kmh=36.0)
    x = meas.channels["acc_body_wheel_mps2"]
    assert meas.time.size == 1000
    assert np.isnan(x[100:150]).all() and np.isnan(x[601:700]).all()
    ok = ~np.isnan(x)
    np.testing.assert_allclose(x[ok], np.sin(meas.time[ok]), rtol=0, atol=1e-12)


# ------------------------------------------------------------------ refusals, one line each
def _one_line_error(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


def test_a_missing_column_lists_the_files_columns(tmp_path):
    data, _ = _qc_file(tmp_path, ["0", "0.001"], np.zeros(2))
    toml = _write(tmp_path / "bad.toml", '[time]\ncolumn = "t"\n' + QC_CHANNEL.replace(
        '"Acc"', '"AccZ FL"'))
    with pytest.raises(DataError) as exc:
        load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    text = _one_line_error(exc)
    assert "'AccZ FL'" in text and "'t', 'Acc'" in text


def test_gravity_left_in_a_channel_is_refused_naming_the_key(tmp_path):
    t = np.arange(100) * 1e-3
    data, toml = _qc_file(tmp_path, [repr(float(x)) for x in t], GRAVITY + 0.1 * np.sin(t))
    with pytest.raises(DataError) as exc:
        load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    assert 'gravity = "included"' in _one_line_error(exc)
    data, toml = _qc_file(tmp_path, [repr(float(x)) for x in t], -GRAVITY + 0.1 * np.sin(t))
    with pytest.raises(DataError) as exc:
        load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    assert "scale = -1" in _one_line_error(exc)


def test_a_truncated_last_line_is_dropped_with_a_warning(tmp_path, caplog):
    t = np.arange(50) * 1e-3
    data, toml = _qc_file(tmp_path, [repr(float(x)) for x in t], np.sin(t))
    data.write_text(data.read_text() + "0.05", encoding="utf-8")  # cut after the time cell
    with caplog.at_level(logging.WARNING, logger="modelgen"):
        meas = load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    assert meas.time.size == 50 and meas.metadata["recording"]["truncated_line"] == 52
    assert any("line 52" in r.getMessage() and "truncated" in r.getMessage()
               for r in caplog.records)


def test_a_short_line_inside_the_file_names_its_line(tmp_path):
    t = np.arange(50) * 1e-3
    data, toml = _qc_file(tmp_path, [repr(float(x)) for x in t], np.sin(t))
    lines = data.read_text().splitlines()
    lines[10] = lines[10].split(",")[0]
    data.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(DataError) as exc:
        load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    assert "line 11 has 1 fields" in _one_line_error(exc)


def test_a_folder_names_modelgen_batch(tmp_path, capsys):
    with pytest.raises(DataError) as exc:
        load_recording(tmp_path)
    assert "modelgen batch" in _one_line_error(exc)
    code = main(["estimate", str(tmp_path), "--vehicle", "quarter_car",
                 "--out", str(tmp_path / "e.csv")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and "\n" not in err and "is a folder" in err and "modelgen batch" in err
    assert not (tmp_path / "e.csv").exists()


def test_bad_mapping_keys_are_spec_errors(tmp_path):
    model = load_model("quarter_car")
    for body, match in ((QC_CHANNEL.replace('"m/s^2"', '"mm"'), "valid: m/s\\^2, g"),
                        ('[time]\nunit = "min"\n' + QC_CHANNEL, "iso8601"),
                        ('[speed]\ncolumn = "v"\nunit = "knots"\n' + QC_CHANNEL, "mph"),
                        (QC_CHANNEL + 'gravity = "maybe"\n', "removed, included")):
        toml = _write(tmp_path / "s.toml", body)
        with pytest.raises(SpecError, match=match):
            sensor_suite(model, toml)


# ------------------------------------------------------------------ the command line
QC_LOGGER = QC_HEIGHTS + """
[[channel]]
kind = "acceleration"
at = "wheel"
column = "AccZ body"
unit = "g"
gravity = "included"
"""


def test_check_and_estimate_on_a_logger_file_equal_the_modelgen_file(tmp_path, capsys):
    """`simulate --sensors LOGGER.toml` writes the logger's layout; `check` takes the logger
    sensor file with the plain one's verdict; `estimate` on the logger file gives the modelgen
    file's estimate of the same drive to the unit conversion's rounding."""
    from modelgen.estimation.estimate_files import load_estimate

    logger = _write(tmp_path / "logger.toml", QC_LOGGER)
    plain = _write(tmp_path / "plain.toml", "\n".join(
        line for line in QC_LOGGER.splitlines()
        if not line.startswith(("column", "unit", "gravity", "[time]", "[speed]"))))
    common = ["simulate", "--vehicle", "quarter_car", "--speed", "36", "--length", "200",
              "--rate", "500", "--seed", "4"]
    assert main([*common, "--sensors", str(logger), "--out", str(tmp_path / "log.csv")]) == 0
    assert main([*common, "--sensors", str(plain), "--out", str(tmp_path / "si.csv")]) == 0
    header = (tmp_path / "log.csv").read_text().split("\n# ")[-1].splitlines()[1]
    assert header.startswith("Time [ms],VehSpd,Wheel height,Body height,AccZ body")
    capsys.readouterr()
    verdicts = []
    for toml in (logger, plain):
        assert main(["check", "quarter_car", "--sensors", str(toml), "--json"]) == 0
        verdicts.append(capsys.readouterr().out)
    assert verdicts[0] == verdicts[1]
    for name, toml in (("log", logger), ("si", plain)):
        assert main(["estimate", str(tmp_path / f"{name}.csv"), "--sensors", str(toml),
                     "--out", str(tmp_path / f"e_{name}.csv")]) == 0
    a, _ = load_estimate(tmp_path / "e_log.csv")
    b, _ = load_estimate(tmp_path / "e_si.csv")
    assert np.max(np.abs(b.u)) > 1e-3
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-9)
    assert a.metadata["recording"]["speed_source"] == "column"


# ------------------------------------------------------------------ GPS speed, a tilted unit
def test_gps_positions_give_the_speed_when_no_speed_column(tmp_path):
    """10 Hz fixes (empty cells between) of a 10 m/s drive beside 500 Hz channels: the speed
    comes from the positions (speed_source gps) within 1 % of the truth away from the ends."""
    from modelgen.world.gps import track

    t = np.arange(15000) * 2e-3
    pos = track(10.0 * t, (48.0, 11.0, 30.0))
    lat, lon = pos["lat_deg"], pos["lon_deg"]
    rows = ["t,Acc,Lat,Lon"]
    for k in range(t.size):
        fix = f",{float(lat[k])!r},{float(lon[k])!r}" if k % 50 == 0 else ",,"
        rows.append(f"{float(t[k])!r},{float(np.sin(t[k]))!r}{fix}")
    (tmp_path / "g.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    toml = _write(tmp_path / "g.toml", '[time]\ncolumn = "t"\n[position]\nlat = "Lat"\n'
                  'lon = "Lon"\n' + QC_CHANNEL)
    meas = load_recording(tmp_path / "g.csv", vehicle="quarter_car", sensors=toml)
    rec = meas.metadata["recording"]
    assert rec["speed_source"] == "gps" and abs(rec["gps"]["fix_rate_hz"] - 10.0) < 1e-6
    inner = slice(2500, 12500)
    np.testing.assert_allclose(meas.speed[inner], 10.0, rtol=0.01)
    np.testing.assert_allclose(meas.distance[-1], 10.0 * t[-1], rtol=0.01)


def _rotation(roll_deg: float, pitch_deg: float) -> np.ndarray:
    r, p = np.radians([roll_deg, pitch_deg])
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    return ry @ rx


def test_a_tilted_three_axis_unit_gives_the_vertical(tmp_path):
    """A unit tilted 8 deg in roll and 5 deg in pitch, in g, gravity in its reading: the
    loaded channel is the body's vertical acceleration within 1 % of its RMS, the rotation
    recorded (tilt within 0.5 deg of the 9.4 deg truth)."""
    toml = _write(tmp_path / "a3.toml", """
        [time]
        column = "Time"
        unit = "ms"
        [speed]
        column = "v"
        unit = "km/h"
        [[channel]]
        kind = "acceleration3"
        at = "wheel"
        columns = ["Ax", "Ay", "Az"]
        unit = "g"
        """)
    sc = Scenario("a3", "quarter_car", "passenger", 36.0, 500.0, 200.0, "C", seed=2,
                  sensors=toml, noise=0.0)
    meas = simulate_drive(sc)
    path = save_logger_file(tmp_path / "a3.csv", meas,
                            sensor_suite(load_model("quarter_car"), toml).logger)
    text = path.read_text().splitlines()
    start = next(i for i, line in enumerate(text) if line.startswith("Time,"))
    header = text[start].split(",")
    cols = [header.index(c) for c in ("Ax", "Ay", "Az")]
    R = _rotation(8.0, 5.0)
    for i in range(start + 1, len(text)):
        cells = text[i].split(",")
        f = R.T @ np.array([float(cells[j]) for j in cols])  # the unit's axes
        for j, v in zip(cols, f, strict=True):
            cells[j] = repr(float(v))
        text[i] = ",".join(cells)
    path.write_text("\n".join(text) + "\n", encoding="utf-8")
    back = load_recording(path, sensors=toml)
    truth = meas.channels["acc_body_wheel_mps2"]
    err = back.channels["acc_body_wheel_mps2"] - truth
    assert np.sqrt(np.mean(err ** 2)) < 0.01 * np.sqrt(np.mean(truth ** 2))
    info = back.metadata["recording"]["three_axis"]["acc_body_wheel_mps2"]
    tilt = np.degrees(np.arccos(R[2, 2]))
    assert abs(info["tilt_deg"] - tilt) < 0.5


def test_a_standstill_is_recorded_not_fatal(tmp_path):
    """A 10 Hz speed that stops for 3 s: the stop is recorded (its rows found by
    standstill_rows, which the estimates mark not valid), the channel is as written."""
    from modelgen.world.standstill import standstill_rows

    t = np.arange(6000) * 2e-3
    v = np.where((t > 4.0) & (t < 7.0), 0.0, 10.0)
    speed = [repr(float(x)) if k % 50 == 0 else "" for k, x in enumerate(v)]
    acc = np.sin(5 * t)
    data, toml = _qc_file(tmp_path, [repr(float(x)) for x in t], acc, speed=speed)
    meas = load_recording(data, vehicle="quarter_car", sensors=toml)
    (stop,) = meas.metadata["recording"]["standstill"]["intervals"]
    x = meas.channels["acc_body_wheel_mps2"]
    assert 3.8 < stop["start_s"] < 4.2 and 6.8 < stop["end_s"] < 7.2
    np.testing.assert_array_equal(np.flatnonzero(standstill_rows(meas)),
                                  np.arange(stop["first"], stop["end"]))
    np.testing.assert_array_equal(x, acc)


def test_a_modelgen_file_with_rounded_stamps_is_accepted(tmp_path):
    """The modelgen format with microsecond-rounded time_s (refused by the strict reader):
    read through the default mapping onto the least-squares grid, channels as written."""
    from modelgen.io.csv import write_measurement_csv
    from modelgen.world.measurement_files import load_measurement

    k = np.arange(2000)
    t = np.round(k / 1652.0, 6)
    acc = np.cos(2 * np.pi * 4.0 * k / 1652.0)
    path = write_measurement_csv(tmp_path / "m.csv", t, {
        "acc_body_wheel_mps2": acc, "speed_mps": np.full(k.size, 10.0)},
        {"vehicle": "quarter_car"})
    with pytest.raises(DataError, match="not uniformly sampled"):
        load_measurement(path)
    meas = load_recording(path)
    assert meas.vehicle == "quarter_car" and abs(meas.dt * 1652.0 - 1.0) < 1e-9
    np.testing.assert_array_equal(meas.channels["acc_body_wheel_mps2"], acc)
    np.testing.assert_allclose(meas.distance, 10.0 * (meas.time - meas.time[0]), rtol=1e-12)
    assert meas.metadata["recording"]["time"]["uniform"]


def test_simulate_refuses_position_columns_without_a_gps_track(tmp_path, capsys, caplog):
    toml = _write(tmp_path / "g.toml", '[position]\nlat = "Lat"\nlon = "Lon"\n' + QC_CHANNEL)
    with caplog.at_level(logging.INFO, logger="modelgen"):
        code = main(["simulate", "--vehicle", "quarter_car", "--length", "50", "--sensors",
                     str(toml), "--out", str(tmp_path / "g.csv")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and "--gps" in err and "\n" not in err
    assert not caplog.records and not (tmp_path / "g.csv").exists()  # no progress line first


def test_the_true_road_of_a_logger_layout_lines_up(tractor, tmp_path):
    """`report --measurement LOGGER.csv` scores against the truth the logger layout carries,
    on the loaded time base: the simulator's road, as written."""
    from modelgen.world.recording import recorded_true_road

    meas, model = tractor
    toml = _sensor_file(tmp_path / "s.toml", "us", "mph")
    path = save_logger_file(tmp_path / "log.csv", meas, sensor_suite(model, toml).logger)
    road = recorded_true_road(path, model.inputs, sensors=toml)
    np.testing.assert_array_equal(road, meas.truth.u)
    assert recorded_true_road(path, model.inputs) is None  # without its sensor file: unknown


def test_akf_rts_on_an_accelerometer_in_g_with_gravity_equals_the_si_file(tmp_path):
    """The accelerometer-only estimator on a body accelerometer written in g with gravity in
    it: the same road as from the SI file of the same drive (to the conversion's rounding)."""
    channel = '[[channel]]\nkind = "acceleration"\nat = "wheel"\n'
    logger = _write(tmp_path / "acc.toml", '[time]\ncolumn = "Time [us]"\nunit = "us"\n'
                    '[speed]\ncolumn = "VehSpd"\nunit = "mph"\n' + channel
                    + 'column = "AccZ"\nunit = "g"\ngravity = "included"\n')
    plain = _write(tmp_path / "plain.toml", channel)
    common = ["simulate", "--vehicle", "quarter_car", "--speed", "36", "--length", "120",
              "--rate", "500", "--seed", "6"]
    for name, toml in (("log", logger), ("si", plain)):
        assert main([*common, "--sensors", str(toml), "--out", str(tmp_path / f"{name}.csv")]
                    ) == 0
        assert main(["estimate", str(tmp_path / f"{name}.csv"), "--sensors", str(toml),
                     "--estimator", "akf-rts", "--out", str(tmp_path / f"e_{name}.csv")]) == 0
    a, b = (_road_column(tmp_path / f"e_{name}.csv") for name in ("log", "si"))
    assert a.shape == b.shape and np.max(np.abs(b)) > 1e-2
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def _road_column(path: Path) -> np.ndarray:
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    j = lines[0].split(",").index("road_wheel_m")
    return np.array([float(line.split(",")[j]) for line in lines[1:]])


def test_windows_exports_a_bom_latin1_and_a_units_row(tmp_path):
    """A byte-order mark, a Latin-1 header (m/s\xb2) and a row of units under the header:
    read, the units row skipped and recorded; the values are the written ones."""
    t = np.arange(100) * 1e-3
    acc = np.sin(3 * t)
    toml = _write(tmp_path / "w.toml", '[time]\ncolumn = "Zeit"\n[[channel]]\n'
                  'kind = "acceleration"\nat = "wheel"\ncolumn = "Beschl. [m/s²]"\n')
    rows = ["Zeit;Beschl. [m/s²];Kommentar", "s;m/s²;-"]
    rows += [f"{float(x)!r};{float(a)!r};ok" for x, a in zip(t, acc, strict=True)]
    (tmp_path / "w.csv").write_bytes("\n".join(rows).encode("latin-1") + b"\n")
    meas = load_recording(tmp_path / "w.csv", vehicle="quarter_car", sensors=toml,
                          speed_kmh=36.0)
    np.testing.assert_array_equal(meas.channels["acc_body_wheel_mps2"], acc)
    rec = meas.metadata["recording"]
    assert rec["encoding"] == "latin-1" and rec["units_row"] == "s,m/s²,-"
    (tmp_path / "w.csv").write_bytes(b"\xef\xbb\xbf# vehicle: quarter_car\n"
                                     + "\n".join(rows).encode("utf-8"))
    meas = load_recording(tmp_path / "w.csv", sensors=toml, speed_kmh=36.0)
    assert meas.vehicle == "quarter_car"  # named by the metadata line after the mark
    np.testing.assert_array_equal(meas.channels["acc_body_wheel_mps2"], acc)


def test_decimal_commas_are_named(tmp_path):
    _write(tmp_path / "d.csv", "t;Acc\n0,000;0,5\n0,001;0,25\n")
    toml = _write(tmp_path / "d.toml", '[time]\ncolumn = "t"\n' + QC_CHANNEL)
    with pytest.raises(DataError) as exc:
        load_recording(tmp_path / "d.csv", vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    assert "decimal commas" in _one_line_error(exc) and "line 2" in str(exc.value)


def test_epoch_milliseconds_become_seconds_from_the_first_stamp(tmp_path):
    """A logger's clock in epoch ms (1.7e12): read relative to its first stamp, which the
    record keeps; in absolute seconds float64 could not hold a uniform 1 ms step."""
    epoch = 1_714_557_600_000
    stamps = [str(epoch + k) for k in range(500)]
    data, toml = _qc_file(tmp_path, stamps, np.sin(np.arange(500) * 1e-3), time_unit="ms")
    meas = load_recording(data, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    np.testing.assert_allclose(meas.time, np.arange(500) * 1e-3, rtol=0, atol=1e-12)
    assert meas.metadata["recording"]["start_time"] == f"{epoch} ms"


def test_a_speed_that_starts_late_cuts_the_drive_not_holds_it(tmp_path, caplog):
    """A 10 Hz speed from 2 s on beside 1 kHz channels from 0 s: the speed is held for at most
    one of its steps (0.1 s), the drive cut to 1.9 s onward with one warning."""
    t = np.arange(5001) * 1e-3
    v = 10.0 + 0.5 * t
    speed = [repr(float(x)) if k % 100 == 0 and k >= 2000 else "" for k, x in enumerate(v)]
    data, toml = _qc_file(tmp_path, [repr(float(x)) for x in t], np.sin(t), speed=speed)
    with caplog.at_level(logging.WARNING, logger="modelgen"):
        meas = load_recording(data, vehicle="quarter_car", sensors=toml)
    assert abs(meas.time[0] - 1.9) < 1e-9 and abs(meas.time[-1] - 5.0) < 1e-9
    assert meas.metadata["recording"]["trimmed_s"][0] == pytest.approx(1.9)
    np.testing.assert_allclose(meas.speed[meas.time >= 2.0], v[t >= 2.0 - 1e-12], rtol=1e-12)
    assert np.all(meas.speed[meas.time < 2.0] == v[2000])  # held, 0.1 s at most
    assert sum("cut to that stretch" in r.getMessage() for r in caplog.records) == 1


def test_an_mdf4_unit_that_contradicts_the_sensor_file_is_refused(tmp_path):
    """The MDF4 channel says g, the sensor file (no unit: m/s^2) would read it as m/s^2."""
    t = np.arange(300) * 1e-3
    path = write_mdf_groups(tmp_path / "u.mf4", [(t, {"AccZ": 0.1 * np.sin(t)})],
                            units={"AccZ": "g"})
    toml = _write(tmp_path / "u.toml", '[time]\ncolumn = "master"\n[[channel]]\n'
                  'kind = "acceleration"\nat = "wheel"\ncolumn = "AccZ"\n')
    with pytest.raises(DataError) as exc:
        load_recording(path, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    assert 'unit = "g"' in _one_line_error(exc)
    _write(tmp_path / "u.toml", toml.read_text() + 'unit = "g"\n')
    meas = load_recording(path, vehicle="quarter_car", sensors=toml, speed_kmh=36.0)
    np.testing.assert_allclose(meas.channels["acc_body_wheel_mps2"], 0.1 * GRAVITY * np.sin(t),
                               rtol=1e-15)
