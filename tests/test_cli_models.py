"""``modelgen models`` and ``modelgen model``: contents against the Python API, exit codes."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from modelgen.cli import main
from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model


def _passenger_toml() -> Path:
    """The quarter car's shipped ``passenger`` parameter file."""
    return Path(load_model("quarter_car").load_parameters("passenger").path)


def _json(capsys, argv: list[str]) -> dict:
    assert main(argv) == 0
    captured = capsys.readouterr()
    return json.loads(captured.out)


def test_models_json_lists_every_vehicle(capsys):
    data = _json(capsys, ["models", "--json"])
    listed = {v["name"]: v for v in data["vehicles"]}
    assert list(listed) == list(VEHICLES)
    for name, entry in listed.items():
        model = load_model(name)
        assert entry["dof"] == len(model.coordinates)
        assert entry["coordinates"] == list(model.coordinates)
        assert entry["inputs"] == list(model.inputs)
        assert entry["parameter_sets"] == model.parameter_sets()
        assert entry["default_parameter_set"] in entry["parameter_sets"]
        assert entry["description"].strip()
    assert listed["full_car"]["dof"] == 8 and listed["full_car_7dof"]["dof"] == 7
    assert listed["quarter_car"]["parameter_sets"] == ["golden", "passenger"]


def test_models_text_names_each_vehicle_with_dof_inputs_and_sets(capsys):
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    for name in VEHICLES:
        model = load_model(name)
        assert f"{name}: " in out
        assert f"{len(model.coordinates)} DOF" in out
        assert ", ".join(model.inputs) in out
    assert "golden, passenger (default)" in out


@pytest.mark.parametrize("name", VEHICLES)
def test_model_json_matches_linear_model(capsys, name):
    data = _json(capsys, ["model", name, "--json"])
    model = load_model(name)
    params = model.load_parameters()
    lin = model.linear(params)
    for key in ("M", "B", "K", "C", "D"):
        # JSON carries float64 through repr: the round trip is exact.
        np.testing.assert_array_equal(np.array(data[key]), getattr(lin, key), err_msg=key)
        assert isinstance(data[key], list) and isinstance(data[key][0], list)
    assert data["coordinates"] == list(model.coordinates)
    assert data["inputs"] == list(model.inputs)
    assert data["parameters"] == params.values
    assert data["parameter_units"] == {p.name: p.unit for p in model.parameters}
    np.testing.assert_array_equal(data["natural_frequencies_hz"], lin.natural_frequencies_hz())
    assert data["parameter_set"] == model.default_parameter_set()


def test_model_json_with_named_set(capsys):
    data = _json(capsys, ["model", "quarter_car", "--params", "golden", "--json"])
    model = load_model("quarter_car")
    lin = model.linear(model.load_parameters("golden"))
    np.testing.assert_array_equal(np.array(data["K"]), lin.K)
    assert data["parameters"]["k_t"] == 653.0 and data["parameter_set"] == "golden"


def test_model_json_with_parameter_file(capsys, tmp_path):
    source = _passenger_toml()
    path = tmp_path / "stiff.toml"
    path.write_text(source.read_text(encoding="utf-8").replace("25000.0", "30000.0"),
                    encoding="utf-8")
    data = _json(capsys, ["model", "quarter_car", "--params", str(path), "--json"])
    assert data["parameters"]["k_s"] == 30000.0 and data["parameter_file"] == str(path)
    model = load_model("quarter_car")
    np.testing.assert_array_equal(np.array(data["K"]), model.linear(model.load_parameters(path)).K)


def test_model_text_summary(capsys):
    assert main(["model", "quarter_car", "--params", "passenger"]) == 0
    out = capsys.readouterr().out
    assert "vehicle quarter_car, parameter set passenger" in out
    assert "z_u [m], z_s [m]" in out
    assert "k_s    = 25000 N/m" in out
    freqs = load_model("quarter_car").linear().natural_frequencies_hz()
    assert f"natural frequencies (Hz): {freqs[0]:.3f}, {freqs[1]:.3f}" in out
    for title in ("mass M", "damping B", "stiffness K", "road stiffness C", "road damping D"):
        assert title in out


def test_unknown_vehicle_exits_1_with_one_line_naming_valid_ones(capsys):
    assert main(["model", "bicycle", "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1
    assert "unknown vehicle 'bicycle'" in lines[0]
    assert all(name in lines[0] for name in VEHICLES)


def test_unknown_parameter_set_exits_1(capsys):
    assert main(["model", "quarter_car", "--params", "sports"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "golden" in err[0] and "passenger" in err[0]


def test_bad_parameter_file_exits_1_naming_file_and_key(capsys, tmp_path):
    path = tmp_path / "bad.toml"
    source = _passenger_toml()
    path.write_text(source.read_text(encoding="utf-8").replace('unit = "N/m"', 'unit = "N/mm"'),
                    encoding="utf-8")
    assert main(["model", "quarter_car", "--params", str(path)]) == 1
    err = capsys.readouterr().err
    assert str(path) in err and "parameters.k_s" in err


@pytest.mark.parametrize("argv", [["model"], ["model", "quarter_car", "--bogus"],
                                  ["models", "extra"], ["model", "quarter_car", "--params"]])
def test_bad_usage_exits_2(capsys, argv):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "usage:" in capsys.readouterr().err


def test_help_describes_both_commands(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "models" in out and "model" in out


def _console_script() -> list[str]:
    exe = shutil.which("modelgen")
    if exe is None:  # not on PATH (e.g. a venv not activated): the same entry point
        return [sys.executable, "-c", "import sys; from modelgen.cli import main; "
                "sys.exit(main())"]
    return [exe]


def test_console_script_models_json():
    result = subprocess.run([*_console_script(), "models", "--json"], capture_output=True,
                            text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    names = [v["name"] for v in json.loads(result.stdout)["vehicles"]]
    assert names == list(VEHICLES)


def test_console_script_exit_codes():
    bad_name = subprocess.run([*_console_script(), "model", "bicycle"], capture_output=True,
                              text=True, timeout=120, check=False)
    assert bad_name.returncode == 1
    assert len(bad_name.stderr.strip().splitlines()) == 1
    assert all(name in bad_name.stderr for name in VEHICLES)
    bad_usage = subprocess.run([*_console_script(), "model"], capture_output=True, text=True,
                               timeout=120, check=False)
    assert bad_usage.returncode == 2
