"""Parameter files: every way a file can be wrong raises SpecError naming the file and the key."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from modelgen.errors import ModelgenError, SpecError
from modelgen.model.library import VEHICLES, load_vehicle_source
from modelgen.model.parameters import load_parameter_file
from modelgen.model.vehicle import VehicleModel, load_model

# A valid quarter-car set, one line per parameter, edited line by line by the tests below.
VALID = {
    "m_s": ("375.0", "kg"),
    "m_u": ("40.0", "kg"),
    "k_s": ("25000.0", "N/m"),
    "c_s": ("1600.0", "N*s/m"),
    "k_t": ("200000.0", "N/m"),
    "c_t": ("100.0", "N*s/m"),
}


def _entry(name: str, value: str | None = None, unit: str | None = None,
           source: str | None = '"test data"') -> str:
    value = VALID[name][0] if value is None else value
    unit = f'"{VALID[name][1]}"' if unit is None else unit
    fields = [f"value = {value}", f"unit = {unit}"]
    if source is not None:
        fields.append(f"source = {source}")
    return f"{name} = {{ {', '.join(fields)} }}"


def _write(tmp_path: Path, lines: dict[str, str | None] | None = None,
           vehicle: str = '"quarter_car"', extra: str = "", name: str = "set.toml") -> Path:
    """Write a quarter-car set; ``lines`` replaces (str) or drops (None) parameter lines."""
    body = {n: _entry(n) for n in VALID}
    body.update(lines or {})
    text = [f"vehicle = {vehicle}", 'description = "test"', "", "[parameters]"]
    text += [line for line in body.values() if line is not None]
    path = tmp_path / name
    path.write_text("\n".join(text) + "\n" + extra, encoding="utf-8")
    return path


def _load(path: Path):
    return VehicleModel("quarter_car").load_parameters(path)


def _fails(path: Path, *fragments: str) -> SpecError:
    """Loading ``path`` raises SpecError whose message holds the path and every fragment."""
    with pytest.raises(SpecError, match=re.escape(str(path))) as info:
        _load(path)
    for fragment in fragments:
        assert fragment in str(info.value), (fragment, str(info.value))
    return info.value


def test_valid_file_loads_with_values_sources_and_layout(tmp_path):
    path = _write(tmp_path)
    params = _load(path)
    assert params.vehicle == "quarter_car" and params.name == "set" and params.path == str(path)
    assert list(params.values) == list(VALID)
    np.testing.assert_array_equal(params.vector(), [float(v) for v, _ in VALID.values()])
    assert set(params.sources.values()) == {"test data"}


def test_error_hierarchy_lets_callers_catch_value_error(tmp_path):
    with pytest.raises(ValueError, match="missing parameter"):
        _load(_write(tmp_path, {"k_s": None}))
    assert issubclass(SpecError, ModelgenError)


def test_missing_parameter(tmp_path):
    _fails(_write(tmp_path, {"k_s": None}), "missing", "k_s")


def test_unknown_parameter(tmp_path):
    path = _write(tmp_path, {"k_x": 'k_x = { value = 1.0, unit = "N/m", source = "x" }'})
    err = _fails(path, "unknown", "k_x")
    assert "valid:" in str(err) and "k_s" in str(err)


@pytest.mark.parametrize("value", ['"stiff"', "true", "[1.0]"])
def test_non_numeric_value(tmp_path, value):
    _fails(_write(tmp_path, {"k_s": _entry("k_s", value=value)}), "parameters.k_s", "number")


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "+nan"])
def test_non_finite_value(tmp_path, value):
    _fails(_write(tmp_path, {"k_t": _entry("k_t", value=value)}), "parameters.k_t", "finite")


@pytest.mark.parametrize(("name", "value"), [("m_s", "0.0"), ("m_s", "-375.0"), ("m_u", "0"),
                                             ("k_s", "-1.0"), ("k_t", "0.0")])
def test_zero_or_negative_mass_or_stiffness(tmp_path, name, value):
    _fails(_write(tmp_path, {name: _entry(name, value=value)}), f"parameters.{name}", "> 0")


def test_negative_damping_rejected_but_zero_damping_allowed(tmp_path):
    _fails(_write(tmp_path, {"c_s": _entry("c_s", value="-1.0")}), "parameters.c_s", ">= 0")
    assert _load(_write(tmp_path, {"c_t": _entry("c_t", value="0.0")}, name="ok.toml")
                 ).values["c_t"] == 0.0


@pytest.mark.parametrize("unit", ['"N/mm"', '"kN/m"', '""', "1"])
def test_wrong_unit(tmp_path, unit):
    _fails(_write(tmp_path, {"k_s": _entry("k_s", unit=unit)}), "parameters.k_s", "'N/m'")


def test_missing_unit(tmp_path):
    line = 'k_s = { value = 25000.0, source = "x" }'
    _fails(_write(tmp_path, {"k_s": line}), "parameters.k_s", "unit")


@pytest.mark.parametrize("source", [None, '""', '"   "', "3"])
def test_missing_or_empty_source(tmp_path, source):
    _fails(_write(tmp_path, {"m_u": _entry("m_u", source=source)}), "parameters.m_u", "source")


def test_bare_value_instead_of_table(tmp_path):
    _fails(_write(tmp_path, {"m_s": "m_s = 375.0"}), "parameters.m_s", "value")


@pytest.mark.parametrize("vehicle", ['"half_tractor"', '"golden"'])
def test_wrong_vehicle_key(tmp_path, vehicle):
    _fails(_write(tmp_path, vehicle=vehicle), "'vehicle'", "quarter_car")


def test_missing_vehicle_key(tmp_path):
    path = _write(tmp_path)
    path.write_text(path.read_text().replace('vehicle = "quarter_car"\n', ""), encoding="utf-8")
    _fails(path, "'vehicle'", "None")


def test_missing_parameters_table(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text('vehicle = "quarter_car"\n', encoding="utf-8")
    _fails(path, "[parameters]")


def test_toml_syntax_error(tmp_path):
    path = _write(tmp_path, {"k_s": "k_s = { value = 25000.0, unit = "})
    err = _fails(path, "not valid TOML")
    assert re.search(r"line \d+", str(err)), "the message should locate the error"


def test_duplicate_key_is_a_syntax_error(tmp_path):
    path = _write(tmp_path, extra=_entry("k_s") + "\n")
    _fails(path, "not valid TOML", "line")


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.toml"
    _fails(path, "not found")


def test_load_parameter_file_directly_names_file_and_key(tmp_path):
    path = _write(tmp_path, {"k_t": _entry("k_t", value="nan")})
    module = load_vehicle_source("quarter_car").module
    with pytest.raises(SpecError, match=rf"{re.escape(str(path))}: parameters\.k_t"):
        load_parameter_file(path, "quarter_car", module.PARAMETERS)


def test_unknown_vehicle_lists_valid_ones():
    with pytest.raises(SpecError, match="unknown vehicle 'bicycle'") as info:
        load_model("bicycle")
    for name in VEHICLES:
        assert name in str(info.value)


def test_unknown_parameter_set_lists_valid_ones():
    model = VehicleModel("quarter_car")
    with pytest.raises(SpecError, match="unknown parameter set 'sports'") as info:
        model.load_parameters("sports")
    for name in ("golden", "passenger"):
        assert name in str(info.value)
    assert ".toml" in str(info.value)


@pytest.mark.parametrize("name", VEHICLES)
def test_every_builtin_set_loads(name):
    model = VehicleModel(name)
    assert model.parameter_sets(), f"{name} has no parameter set"
    for set_name in model.parameter_sets():
        params = model.load_parameters(set_name)
        assert tuple(params.values) == model.parameter_names
        assert all(np.isfinite(params.vector()))


def test_seven_dof_car_borrows_the_full_car_sets():
    params = VehicleModel("full_car_7dof").load_parameters("passenger")
    assert "I_z" not in params.values and "v" not in params.values
    full = VehicleModel("full_car").load_parameters("passenger").values
    assert all(full[k] == v for k, v in params.values.items())


def test_replace_overrides_and_rejects_unknown_names():
    params = VehicleModel("full_car").load_parameters("passenger")
    faster = params.replace(v=30.0)
    assert faster.values["v"] == 30.0 and faster.sources["v"] == "override"
    with pytest.raises(SpecError, match="unknown parameter"):
        params.replace(speed=30.0)
