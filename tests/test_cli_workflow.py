"""The simulate -> estimate workflow through the command line (``modelgen.cli.main`` in-process,
and the installed ``modelgen`` console script once as a subprocess).

Accuracy is checked against the truth the simulator writes into the measurement file
(``true_road_<input>_m``), after a zero-phase band-pass keeping 0.5-50 m wavelengths: the band a
displacement-based observer resolves at these speeds (below 0.5 m the tyre contact filters the
road, above 50 m the sensor drift and the start-up offset dominate) and the band road profilers
report. The bound, correlation > 0.9 after the first 10 m (0.5 s at 72 km/h, far beyond the
observers' finite-time convergence), leaves a wide margin under the measured 0.97-0.999: the
residual error comes from the sensors' seeded noise (50 um on displacements), amplified by the
differentiation inside the observer.

Bad input must give exit code 1, exactly ONE line on stderr naming the file and the line, column
or channel at fault, and leave no output or temporary file behind; bad usage exits 2.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _shared import subcommands

from modelgen import __version__
from modelgen.cli import build_parser, main
from modelgen.estimation.observer import Observer
from modelgen.io.csv import read_measurement_csv
from modelgen.io.erd import read_erd
from modelgen.io.metadata import decode_metadata
from modelgen.metrics.spectrum import bandpass
from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model
from modelgen.observers.layout import observer_layout
from modelgen.world.measurement_files import load_measurement

BAND_M = (0.5, 50.0)  # shortest, longest wavelength kept [m]
SKIP_M = 10.0  # start-up transient excluded [m]
RATE_SUFFIX = {"m": "mps", "rad": "radps"}


def cli(capsys, caplog, *argv):
    """Run ``modelgen *argv`` in-process: exit code, stdout, stderr lines (prints + log lines)."""
    caplog.clear()
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    return code, out, lines + [r.getMessage() for r in caplog.records]


def model_json(capsys, caplog, vehicle):
    """Coordinates, units and inputs as ``modelgen model NAME --json`` lists them."""
    code, out, _ = cli(capsys, caplog, "model", vehicle, "--json")
    assert code == 0
    return json.loads(out)


def expected_estimate_columns(model):
    """The documented estimate CSV header (docs/cli.md, modelgen.estimation.estimate_files)."""
    inputs, coords = model["inputs"], model["coordinates"]
    units = model["coordinate_units"]
    return (["time_s", "distance_m"] + [f"road_{i}_m" for i in inputs]
            + [f"zeta_{i}_N" for i in inputs]
            + [f"{c}_{u}" for c, u in zip(coords, units, strict=True)]
            + [f"{c}_d_{RATE_SUFFIX[u]}" for c, u in zip(coords, units, strict=True)])


def header(path):
    """The column names of a modelgen CSV file (first line not starting with '#')."""
    with open(path, encoding="utf-8") as f:
        return next(line for line in f if not line.startswith("#")).strip().split(",")


def banded_correlation(distance, estimate, truth):
    a, b = (bandpass(distance, z, *BAND_M) for z in (estimate, truth))
    keep = distance >= distance[0] + SKIP_M
    return float(np.corrcoef(a[keep], b[keep])[0, 1])


def listing(directory):
    """Every entry of a directory, hidden (temporary) files included."""
    return sorted(os.listdir(directory))


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A 300 m quarter-car drive as CSV and MDF4, and its estimates (CSV, ERD, CSV from MDF4)."""
    d = tmp_path_factory.mktemp("workflow")
    for out in ("m.csv", "m.mf4"):
        assert main(["simulate", "--scenario", "quarter-car", "--length", "300",
                     "--out", str(d / out)]) == 0
    assert main(["estimate", str(d / "m.csv"), "--out", str(d / "e.csv")]) == 0
    assert main(["estimate", str(d / "m.csv"), "--out", str(d / "e.erd")]) == 0
    assert main(["estimate", str(d / "m.mf4"), "--out", str(d / "e_mf4.csv")]) == 0
    return d


# ---------------------------------------------------------------- the workflow

def test_files_and_columns_as_documented(drive, capsys, caplog):
    model = model_json(capsys, caplog, "quarter_car")
    assert listing(drive) == ["e.csv", "e.erd", "e_mf4.csv", "m.csv", "m.mf4"]  # no temp files
    meas = read_measurement_csv(drive / "m.csv")
    assert meas.metadata["vehicle"] == "quarter_car"
    assert {"speed_mps", "distance_m"} <= set(meas.columns)
    assert [f"true_road_{i}_m" for i in model["inputs"]] == \
        [c for c in meas.columns if c.startswith("true_road_")]
    assert meas["distance_m"][-1] == pytest.approx(300.0, abs=1e-9)
    assert header(drive / "e.csv") == expected_estimate_columns(model)
    assert header(drive / "e_mf4.csv") == expected_estimate_columns(model)
    est = read_measurement_csv(drive / "e.csv")
    assert est.metadata["observer"] == "sta" and est.metadata["scheme"] == "implicit"
    np.testing.assert_array_equal(est.time, meas.time)


def test_estimate_tracks_the_true_road(drive):
    meas = read_measurement_csv(drive / "m.csv")
    est = read_measurement_csv(drive / "e.csv")
    corr = banded_correlation(est["distance_m"], est["road_wheel_m"],
                              meas["true_road_wheel_m"])
    assert corr > 0.9, corr  # measured 0.997


def test_mdf4_measurement_gives_the_same_estimate(drive):
    """MDF4 stores float64 samples and the CSV their shortest round-trip text: both read back
    the same numbers, so the estimates are equal bit for bit."""
    a = read_measurement_csv(drive / "e.csv")
    b = read_measurement_csv(drive / "e_mf4.csv")
    np.testing.assert_array_equal(a.time, b.time)
    for name in a.columns:
        np.testing.assert_array_equal(a.columns[name], b.columns[name], err_msg=name)
    assert b.metadata["measurement"].endswith("m.mf4")


def test_erd_holds_the_estimated_profile(drive):
    """The ERD is the same road on a uniform distance grid, in mm. At constant speed the grid
    (``linspace``) and the samples' distance (speed * time) differ by rounding only, ~1e-15 m;
    times the estimate's sample-to-sample slope (< 10 m/m) that moves values by < 1e-13 m."""
    est = read_measurement_csv(drive / "e.csv")
    erd = read_erd(drive / "e.erd")
    assert list(erd.channels) == ["road_wheel"] and erd.units["road_wheel"] == "mm"
    np.testing.assert_allclose(erd.distance, est["distance_m"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(erd.channels["road_wheel"], est["road_wheel_m"],
                               rtol=0, atol=1e-12)


def test_vehicle_class_speed_length(tmp_path, capsys, caplog):
    model = model_json(capsys, caplog, "full_car")
    m, e = tmp_path / "fc.csv", tmp_path / "fc_est.csv"
    code, _, err = cli(capsys, caplog, "simulate", "--vehicle", "full_car", "--class", "C",
                       "--speed", "50", "--length", "200", "--out", m)
    assert code == 0, err
    meas = read_measurement_csv(m)
    assert meas.metadata["road_class"] == "C" and float(meas.metadata["speed_kmh"]) == 50.0
    np.testing.assert_allclose(meas["speed_mps"], 50 / 3.6, rtol=1e-15)
    assert meas["distance_m"][-1] == pytest.approx(200.0, abs=50 / 3.6 / 1000)  # one sample
    assert cli(capsys, caplog, "estimate", m, "--out", e)[0] == 0
    assert header(e) == expected_estimate_columns(model)
    est = read_measurement_csv(e)
    for name in model["inputs"]:
        corr = banded_correlation(est["distance_m"], est[f"road_{name}_m"],
                                  meas[f"true_road_{name}_m"])
        assert corr > 0.9, (name, corr)  # measured 0.976-0.999


def test_road_file(tmp_path, capsys, caplog):
    """A two-column profile (distance m, elevation m) is the road under the wheel."""
    x = np.arange(0.0, 150.0, 0.05)
    z = 0.01 * np.sin(2 * np.pi * x / 7.0) + 0.004 * np.sin(2 * np.pi * x / 1.3 + 1.0)
    profile = tmp_path / "profile.txt"
    profile.write_text("# distance m, elevation m\n"
                       + "".join(f"{a:.2f} {b:.6f}\n" for a, b in zip(x, z, strict=True)))
    z = np.round(z, 6)  # as written
    m, e = tmp_path / "m.csv", tmp_path / "e.csv"
    code, _, err = cli(capsys, caplog, "simulate", "--vehicle", "quarter_car", "--road", profile,
                       "--speed", "36", "--length", "100", "--out", m)
    assert code == 0, err
    meas = read_measurement_csv(m)
    assert meas.metadata["road_file"] == str(profile)
    # linear interpolation of the file's samples; both sides round differently at 1e-17 m
    np.testing.assert_allclose(meas["true_road_wheel_m"], np.interp(meas["distance_m"], x, z),
                               rtol=0, atol=1e-12)
    assert cli(capsys, caplog, "estimate", m, "--out", e)[0] == 0
    est = read_measurement_csv(e)
    corr = banded_correlation(est["distance_m"], est["road_wheel_m"],
                              np.interp(est["distance_m"], x, z))
    assert corr > 0.9, corr


def test_chunked_run_with_progress_bar_is_bit_identical(drive, tmp_path, monkeypatch):
    """On a terminal, long runs go in chunks behind a tqdm bar (the estimate command passes a
    progress callback to ``Observer.run``); the result must not change."""
    import io

    from modelgen.cli import estimate as command
    from modelgen.estimation import observer as observer_module

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    meas = load_measurement(drive / "m.csv")
    obs = Observer("quarter_car", "sta", "implicit")
    whole = obs.run(meas)
    monkeypatch.setattr(observer_module, "PROGRESS_CHUNK", 4000)  # 15001 samples: 4 chunks
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    bar = command._progress(len(meas), quiet=False)
    assert bar is not None
    done = []
    chunked = obs.run(meas, progress=lambda n: (done.append(n), bar(n)))
    assert done == [4000, 8000, 12000, 15001]
    assert "15001/15001" in terminal.getvalue()  # the bar ran to the end
    # the command itself: a bar on a terminal, the same file as the unchunked run
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(["estimate", str(drive / "m.csv"), "--out", str(tmp_path / "bar.csv")]) == 0
    assert "15001/15001" in terminal.getvalue()
    quiet = Terminal()
    monkeypatch.setattr(sys, "stderr", quiet)
    assert command._progress(len(meas), quiet=True) is None
    assert main(["-q", "estimate", str(drive / "m.csv"), "--out",
                 str(tmp_path / "quiet.csv")]) == 0
    assert quiet.getvalue() == ""
    monkeypatch.undo()
    for name in ("states", "u", "zeta", "q_hat", "qd_hat"):
        np.testing.assert_array_equal(getattr(chunked, name), getattr(whole, name),
                                      err_msg=name)
    unchunked = read_measurement_csv(drive / "e.csv")
    for out in ("bar.csv", "quiet.csv"):
        table = read_measurement_csv(tmp_path / out)
        assert list(table.columns) == list(unchunked.columns)
        for name in unchunked.columns:
            np.testing.assert_array_equal(table.columns[name], unchunked.columns[name],
                                          err_msg=(out, name))


def erd_metadata(path):
    """The typed ``MODELGEN key: value`` header lines of an estimate ERD."""
    pairs = (line.removeprefix("MODELGEN ").split(": ", 1) for line in read_erd(path).header_lines
             if line.startswith("MODELGEN "))
    return decode_metadata(dict(pairs))


def test_estimate_files_record_the_provenance(drive):
    """Every estimate file's header holds what reproduces it: the parameter set and its values,
    the gains and their design (dt, speed), the generator and the layout hash."""
    model = load_model("quarter_car")
    params = model.load_parameters("passenger")  # the quarter-car scenario's set
    meas = load_measurement(drive / "m.csv")
    design = Observer(model, "sta", "implicit", "auto", "passenger").design(
        meas.dt, float(np.mean(meas.speed)))
    headers = {name: decode_metadata(read_measurement_csv(drive / name).metadata)
               for name in ("e.csv", "e_mf4.csv")}
    headers["e.erd"] = erd_metadata(drive / "e.erd")
    for name, meta in headers.items():
        assert meta["params"] == "passenger", name
        assert meta["params_file"] == str(params.path), name
        assert meta["param_values"] == dict(params.values), name
        assert meta["design"] == design, name
        assert set(meta["design"]["gains"]) == set(observer_layout(model, "sta").parameters[
            observer_layout(model, "sta").n_vehicle_parameters:]), name
        assert meta["design"]["dt"] == pytest.approx(0.001, rel=1e-12), name
        assert meta["design"]["speed_mps"] == pytest.approx(72 / 3.6, rel=1e-12), name
        assert meta["generator"] == f"modelgen {__version__}", name
        assert meta["layout_hash"] == observer_layout(model, "sta").layout_hash(), name
        assert meta["core"] == "quarter_car/sta/implicit/f64", name


def test_estimate_uses_the_parameter_set_the_file_names(tmp_path, capsys, caplog):
    """A drive simulated with ``--params golden`` is estimated with golden (not the vehicle's
    default set), and the estimate's header says so."""
    model = load_model("quarter_car")
    golden = model.load_parameters("golden")
    assert model.default_parameter_set() != "golden"  # else this would test nothing
    m = tmp_path / "m.csv"
    code, _, err = cli(capsys, caplog, "simulate", "--scenario", "quarter-car", "--params",
                       "golden", "--length", "100", "--out", m)
    assert code == 0, err
    meas = decode_metadata(read_measurement_csv(m).metadata)
    assert meas["params"] == "golden" and meas["param_values"] == dict(golden.values)
    code, _, err = cli(capsys, caplog, "estimate", m, "--out", tmp_path / "e.csv")
    assert code == 0, err
    assert f"parameters: golden ({golden.path}), as the measurement file names" in err
    est = read_measurement_csv(tmp_path / "e.csv")
    meta = decode_metadata(est.metadata)
    assert meta["params"] == "golden" and meta["params_file"] == str(golden.path)
    assert meta["param_values"] == dict(golden.values)
    # the same bits as naming golden explicitly, not those of the default set
    for which in ("golden", model.default_parameter_set()):
        code, _, err = cli(capsys, caplog, "estimate", m, "--params", which,
                           "--out", tmp_path / f"e_{which}.csv")
        assert code == 0, err
    explicit = read_measurement_csv(tmp_path / "e_golden.csv").columns
    default = read_measurement_csv(
        tmp_path / f"e_{model.default_parameter_set()}.csv").columns
    for name in est.columns:
        np.testing.assert_array_equal(est.columns[name], explicit[name], err_msg=name)
    assert not np.array_equal(est.columns["zeta_wheel_N"], default["zeta_wheel_N"])


def test_parameter_set_the_file_names_must_exist(bad_dir, capsys, caplog):
    """A header naming a parameter set that cannot be found is refused (exit 1, one line), not
    replaced by the vehicle's default."""
    text = (bad_dir / "m.csv").read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    head = [("# params: sporty\n" if line.startswith("# params: ") else
             f"# params_file: {bad_dir / 'elsewhere' / 'sporty.toml'}\n"
             if line.startswith("# params_file: ") else line) for line in lines[:k]]
    assert "# params: sporty\n" in head and any("sporty.toml" in line for line in head)
    (bad_dir / "sporty.csv").write_text("".join(head + lines[k:]), encoding="utf-8")
    before = listing(bad_dir)
    code, _, lines = cli(capsys, caplog, "estimate", bad_dir / "sporty.csv",
                         "--out", bad_dir / "e.csv")
    sets = ", ".join(load_model("quarter_car").parameter_sets())
    assert_one_line_error(code, lines, "sporty.csv", "parameter set 'sporty'",
                          "not found for quarter_car", "--params", f"sets: {sets}")
    assert listing(bad_dir) == before


# ---------------------------------------------------------------- bad input: exit 1

def edit_csv(source, target, change):
    """Copy a measurement CSV, applying ``change(header list, rows list of lists)``."""
    lines = source.read_text(encoding="utf-8").splitlines()
    k = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    names = lines[k].split(",")
    rows = [line.split(",") for line in lines[k + 1:]]
    names, rows = change(names, rows)
    target.write_text("\n".join(lines[:k] + [",".join(names)] + [",".join(r) for r in rows])
                      + "\n", encoding="utf-8")
    return k + 2  # line number of the first data row


def drop_column(name):
    def change(names, rows):
        j = names.index(name)
        return names[:j] + names[j + 1:], [r[:j] + r[j + 1:] for r in rows]
    return change


def rename_column(old, new):
    return lambda names, rows: ([new if n == old else n for n in names], rows)


def nan_run(column, start, count, value="nan"):
    def change(names, rows):
        j = names.index(column)
        for r in rows[start:start + count]:
            r[j] = value
        return names, rows
    return change


def swap_rows(k):
    def change(names, rows):
        rows[k], rows[k + 1] = rows[k + 1], rows[k]
        return names, rows
    return change


def assert_one_line_error(code, lines, *fragments):
    assert code == 1, lines
    assert len(lines) == 1, lines
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


@pytest.fixture
def bad_dir(drive, tmp_path):
    """A clean folder holding a copy of the good measurement."""
    shutil.copy(drive / "m.csv", tmp_path / "m.csv")
    return tmp_path


@pytest.mark.parametrize(("change", "fragments"), [
    (lambda n, r: drop_column("z_s_m")(*drop_column("z_u_m")(n, r)),
     ["bad.csv", "cannot recover the road under wheel", "add one of", "z_u_m"]),
    (rename_column("z_s_m", "z_s_mm"),
     ["bad.csv", "column 'z_s_mm'", "unit suffix", "name it '<channel>_<unit>'"]),
    (nan_run("z_s_m", 100, 5, "inf"), ["bad.csv", "column 'z_s_m'", "5 non-finite", "inf"]),
    (nan_run("speed_mps", 100, 5), ["bad.csv", "column 'speed_mps'", "5 non-finite"]),
    (swap_rows(50), ["bad.csv", "time is not strictly increasing"]),
], ids=["missing-channel", "unit-suffix", "inf-run", "nan-speed", "time-order"])
def test_bad_measurement(bad_dir, capsys, caplog, change, fragments):
    edit_csv(bad_dir / "m.csv", bad_dir / "bad.csv", change)
    before = listing(bad_dir)
    code, _, lines = cli(capsys, caplog, "estimate", bad_dir / "bad.csv",
                         "--out", bad_dir / "e.csv")
    assert_one_line_error(code, lines, *fragments)
    assert listing(bad_dir) == before  # no estimate, no temporary file


def test_bad_measurement_lines_are_named(bad_dir, capsys, caplog):
    """The inf run and the time step out of order are located by their line in the file."""
    first = edit_csv(bad_dir / "m.csv", bad_dir / "nan.csv", nan_run("z_s_m", 100, 5, "inf"))
    _, _, lines = cli(capsys, caplog, "estimate", bad_dir / "nan.csv", "--out", bad_dir / "e.csv")
    assert f"from line {first + 100}" in lines[0]
    first = edit_csv(bad_dir / "m.csv", bad_dir / "time.csv", swap_rows(50))
    _, _, lines = cli(capsys, caplog, "estimate", bad_dir / "time.csv",
                      "--out", bad_dir / "e.csv")
    assert f"at line {first + 51}" in lines[0]
    assert not (bad_dir / "e.csv").exists()


def test_a_nan_run_in_a_channel_is_a_bridged_gap(bad_dir, capsys, caplog):
    """A sensor channel's NaN run is a gap (docs/robustness.md): the estimate is written and
    says where it was bridged."""
    edit_csv(bad_dir / "m.csv", bad_dir / "gap.csv", nan_run("z_s_m", 100, 5))
    code, _, _ = cli(capsys, caplog, "estimate", bad_dir / "gap.csv", "--out", bad_dir / "e.csv")
    assert code == 0
    header = (bad_dir / "e.csv").read_text(encoding="utf-8").split("\ntime_s", 1)[0]
    assert 'missing_samples":5,' in header


@pytest.mark.parametrize("argv", [
    ["simulate", "--vehicle", "no_such_car", "--class", "C", "--out", "OUT"],
    ["estimate", "MEAS", "--vehicle", "no_such_car", "--out", "OUT"],
], ids=["simulate", "estimate"])
def test_unknown_vehicle(bad_dir, capsys, caplog, argv):
    argv = [{"OUT": bad_dir / "out.csv", "MEAS": bad_dir / "m.csv"}.get(a, a) for a in argv]
    before = listing(bad_dir)
    code, _, lines = cli(capsys, caplog, *argv)
    assert_one_line_error(code, lines, "unknown vehicle 'no_such_car'",
                          f"valid: {', '.join(VEHICLES)}")
    assert listing(bad_dir) == before


@pytest.mark.parametrize("command", ["simulate", "estimate"])
@pytest.mark.parametrize(("text", "fragments"), [
    (None, ["missing.toml", "not found"]),
    ("[parameters\nm_s = 1\n", ["bad.toml", "not valid TOML"]),
], ids=["unknown", "malformed"])
def test_bad_parameter_file(bad_dir, capsys, caplog, command, text, fragments):
    params = bad_dir / fragments[0]
    if text is not None:
        params.write_text(text)
    before = listing(bad_dir)
    source = ["--scenario", "quarter-car"] if command == "simulate" else [bad_dir / "m.csv"]
    code, _, lines = cli(capsys, caplog, command, *source, "--params", params,
                         "--out", bad_dir / "out.csv")
    assert_one_line_error(code, lines, *fragments)
    assert listing(bad_dir) == before


def test_unknown_parameter_set_name(bad_dir, capsys, caplog):
    code, _, lines = cli(capsys, caplog, "estimate", bad_dir / "m.csv", "--params", "sporty",
                         "--out", bad_dir / "out.csv")
    assert_one_line_error(code, lines, "'sporty'", "valid: golden, passenger")


def test_unreadable_crg_road_is_refused(bad_dir, capsys, caplog, shared_file):
    """The shared belgian_block.crg is damaged (see tests/test_io_crg.py): one clear line naming
    the file, nothing written."""
    crg = shared_file("opencrg/belgian_block.crg")
    before = listing(bad_dir)
    code, _, lines = cli(capsys, caplog, "simulate", "--vehicle", "quarter_car", "--road", crg,
                         "--out", bad_dir / "out.csv")
    assert_one_line_error(code, lines, f"{crg}:", "damaged")
    assert listing(bad_dir) == before


def test_crg_road_drives_the_wheel_tracks(tmp_path, belgian_block_crg):
    """--road FILE.crg cuts the tracks at +-half the track width: the true road under the front
    wheels is the CRG track there (relative to the tracks' mean start height)."""
    from modelgen.io.crg import read_crg, track

    out = tmp_path / "m.csv"
    assert main(["simulate", "--vehicle", "full_car", "--road", str(belgian_block_crg),
                 "--speed", "20", "--length", "9", "--out", str(out)]) == 0
    table = read_measurement_csv(out)
    surface = read_crg(belgian_block_crg)
    (d, left), (_, right) = (track(surface, v, nan_policy="interpolate") for v in (0.76, -0.76))
    start = (left[0] + right[0]) / 2
    x = table.columns["distance_m"]
    np.testing.assert_allclose(table.columns["true_road_front_left_m"],
                               np.interp(x, d, left) - start, rtol=0, atol=1e-12)
    np.testing.assert_allclose(table.columns["true_road_front_right_m"],
                               np.interp(x, d, right) - start, rtol=0, atol=1e-12)


def test_malformed_erd_header_is_refused(drive, tmp_path):
    """No command reads ERD files yet (``modelgen iri`` takes text profiles), so the estimate's
    ERD output is read back through the API: a broken storage line names file and line."""
    from modelgen.errors import DataError

    lines = (drive / "e.erd").read_text().splitlines()
    lines[1] = ",".join(lines[1].split(",")[:4])
    bad = tmp_path / "bad.erd"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match=r"bad\.erd: line 2: expected the storage line"):
        read_erd(bad)


@pytest.mark.parametrize("command", ["simulate", "estimate"])
def test_existing_output_needs_force(bad_dir, capsys, caplog, command):
    out = bad_dir / "out.csv"
    out.write_text("keep me\n")
    stamp = out.stat().st_mtime_ns
    source = (["--scenario", "quarter-car", "--length", "50"] if command == "simulate"
              else [bad_dir / "m.csv"])
    before = listing(bad_dir)
    code, _, lines = cli(capsys, caplog, command, *source, "--out", out)
    assert_one_line_error(code, lines, str(out), "already exists", "--force")
    assert out.read_text() == "keep me\n" and out.stat().st_mtime_ns == stamp
    assert listing(bad_dir) == before
    code, _, _ = cli(capsys, caplog, command, *source, "--out", out, "--force")
    assert code == 0
    assert out.read_text().startswith("# format: modelgen.measurement/1\n")
    assert listing(bad_dir) == before  # replaced in place, no temporary file left


# ---------------------------------------------------------------- bad usage: exit 2

@pytest.mark.parametrize("argv", [
    ["simulate", "--scenario", "quarter-car"],  # no --out
    ["estimate", "m.csv"],  # no --out
    ["estimate", "m.csv", "--out", "e.csv", "--no-such-option"],
    ["simulate", "--scenario", "quarter-car", "--speed", "fast", "--out", "m.csv"],
    ["no-such-command"],
])
def test_bad_usage_exits_2(tmp_path, capsys, argv, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "usage: modelgen" in capsys.readouterr().err
    assert listing(tmp_path) == []


def test_no_command_exits_2(capsys):
    assert main([]) == 2


# ---------------------------------------------------------------- help texts

UNIT = re.compile(r"(\bm\b|\bmm\b|km/h|\bHz\b|\bs\b|m/s|\bN\b|cycles/m|m/km|\bSI\b)")
#: What each command's help must name: the units of the physical values it takes or writes.
HELP_UNITS = {
    "simulate": ["km/h", "Hz", "m"],
    "estimate": ["in m", "mm", "_N"],
    "road": ["in m", "cycles/m"],
    "iri": ["in m", "elevation [m]"],
    "psd": ["cycles/m", "in m"],
    "model": ["SI"],
    "models": ["in m"],
    "report": ["in m", "(N)", "cycles/m"],
}


def test_help_names_units():
    """Every float option states its unit (or is a factor); the commands in HELP_UNITS name the
    units of what they take and write. A new command is held to the option rule."""
    for path, sub in subcommands(build_parser()):
        text = " ".join(sub.format_help().split())
        for action in sub._actions:
            if action.type is float:
                assert UNIT.search(action.help or "") or "factor" in (action.help or ""), \
                    (path, action.dest, action.help)
        for unit in HELP_UNITS.get(path[0], []) if len(path) == 1 else []:
            assert unit in text, (path, unit)


def test_every_help_exits_0(capsys):
    for path, _ in subcommands(build_parser()):
        with pytest.raises(SystemExit) as info:
            main([*path, "--help"])
        assert info.value.code == 0, path
        assert capsys.readouterr().out.startswith(f"usage: modelgen {' '.join(path)}")


# ---------------------------------------------------------------- the console script

def console_script():
    found = shutil.which("modelgen") or str(Path(sys.executable).with_name("modelgen"))
    if not Path(found).exists():
        pytest.fail("the `modelgen` console script is not installed (pip install -e .)")
    return found


def test_console_script_quiet_workflow(tmp_path):
    """``--quiet`` prints nothing on success; errors still give one line (exit 1)."""
    script = console_script()

    def run(*argv):
        return subprocess.run([script, *map(str, argv)], cwd=tmp_path, capture_output=True,
                              text=True, timeout=120)

    r = run("--quiet", "simulate", "--scenario", "quarter-car", "--length", "100",
            "--out", "m.mf4")
    assert (r.returncode, r.stdout, r.stderr) == (0, "", "")
    r = run("-q", "estimate", "m.mf4", "--out", "e.csv")
    assert (r.returncode, r.stdout, r.stderr) == (0, "", "")
    assert header(tmp_path / "e.csv")[:3] == ["time_s", "distance_m", "road_wheel_m"]
    # without --quiet: progress messages on stderr, nothing on stdout; no third-party chatter
    r = run("estimate", "m.mf4", "--out", "e2.csv")
    assert r.returncode == 0 and r.stdout == ""
    passenger = load_model("quarter_car").load_parameters("passenger")  # the scenario's set
    assert r.stderr.splitlines() == [
        f"parameters: passenger ({passenger.path}), as the measurement file names",
        "wrote e2.csv: sta-implicit on 5001 samples"]
    # an MDF4 measurement without any motion channel: one line, naming file and channels
    from modelgen.io.mdf import read_measurement_mdf, write_measurement_mdf

    table = read_measurement_mdf(tmp_path / "m.mf4")
    channels = {k: v for k, v in table.columns.items() if k not in ("z_u_m", "z_s_m")}
    write_measurement_mdf(tmp_path / "bad.mf4", table.time, channels, table.metadata)
    before = listing(tmp_path)
    r = run("estimate", "bad.mf4", "--out", "e3.csv")
    assert r.returncode == 1 and r.stdout == ""
    assert len(r.stderr.splitlines()) == 1, r.stderr
    assert "bad.mf4" in r.stderr and "add one of z_u_m" in r.stderr
    assert listing(tmp_path) == before
    r = run("estimate", "bad.mf4")
    assert r.returncode == 2 and "--out" in r.stderr


def test_sample_rate_disagreeing_with_the_time_column_is_refused(tmp_path, capsys):
    meas = tmp_path / "m.csv"
    assert main(["simulate", "--scenario", "quarter-car", "--length", "50", "--out",
                 str(meas)]) == 0
    text = meas.read_text().replace("# rate_hz: 1000.0", "# rate_hz: 500.0")
    assert "# rate_hz: 500.0" in text
    meas.write_text(text)
    capsys.readouterr()
    assert main(["estimate", str(meas), "--out", str(tmp_path / "e.csv")]) == 1
    err = capsys.readouterr().err
    assert "rate_hz = 500 Hz disagrees with the time column's 1000 Hz" in err
    assert not (tmp_path / "e.csv").exists()


def test_float_variant_from_the_command_line(tmp_path):
    meas = tmp_path / "m.csv"
    assert main(["simulate", "--scenario", "quarter-car", "--length", "100", "--out",
                 str(meas)]) == 0
    for precision in ("f64", "f32"):
        assert main(["estimate", str(meas), "--precision", precision, "--out",
                     str(tmp_path / f"{precision}.csv")]) == 0
    f64 = read_measurement_csv(tmp_path / "f64.csv").columns["road_wheel_m"]
    f32 = read_measurement_csv(tmp_path / "f32.csv").columns["road_wheel_m"]
    assert read_measurement_csv(tmp_path / "f32.csv").metadata["observer"] == "sta"
    # float32 carries ~7 digits: on a road of ~1 cm the two runs differ by well under 0.01 mm
    # rms (sta implicit follows the double run sample by sample; see tests/test_extension.py).
    assert 0 < np.sqrt(np.mean((f32 - f64) ** 2)) < 1e-5


def test_baked_variant_from_the_command_line(tmp_path, capsys, caplog):
    """``--baked`` runs the variant with the default parameter set compiled in (what
    ``--precision fixed`` was): the same road as the parametric double run to rounding of the
    folded constants; a drive made with another set is refused; ``fixed`` is no precision."""
    model = load_model("quarter_car")
    meas = tmp_path / "m.csv"
    assert main(["simulate", "--scenario", "quarter-car", "--length", "100", "--out",
                 str(meas)]) == 0
    assert decode_metadata(read_measurement_csv(meas).metadata)["params"] == \
        model.default_parameter_set()
    for name, extra in (("f64", []), ("baked", ["--baked"])):
        assert main(["estimate", str(meas), *extra, "--out", str(tmp_path / f"{name}.csv")]) == 0
    baked = read_measurement_csv(tmp_path / "baked.csv")
    f64 = read_measurement_csv(tmp_path / "f64.csv").columns["road_wheel_m"]
    meta = decode_metadata(baked.metadata)
    assert meta["baked"] is True and meta["precision"] == "f64"
    assert meta["core"] == "quarter_car/sta/implicit/f64-baked"
    # constant folding changes the last bits only (measured 2e-17 m on a road of ~1 cm)
    np.testing.assert_allclose(baked.columns["road_wheel_m"], f64, rtol=0, atol=1e-12)
    golden = tmp_path / "golden.csv"
    assert main(["simulate", "--scenario", "quarter-car", "--params", "golden", "--length", "50",
                 "--out", str(golden)]) == 0
    before = listing(tmp_path)
    code, _, lines = cli(capsys, caplog, "estimate", golden, "--baked",
                         "--out", tmp_path / "e.csv")
    assert_one_line_error(code, lines, "baked", f"{model.default_parameter_set()!r}", "'golden'")
    assert listing(tmp_path) == before
    with pytest.raises(SystemExit) as info:
        main(["estimate", str(meas), "--precision", "fixed", "--out", str(tmp_path / "x.csv")])
    assert info.value.code == 2
    assert listing(tmp_path) == before
