"""Cheap imports (no SymPy or CasADi on the runtime path) and a clean ``ruff check``."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from modelgen.model.library import VEHICLES

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("sympy", "casadi")


def _modules_after(code: str) -> list[str]:
    """Run ``code`` in a clean interpreter; return the heavy modules it left imported."""
    probe = (
        f"{code}\n"
        "import json, sys\n"
        f"print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r})))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONSTARTUP",)}
    result = subprocess.run([sys.executable, "-I", "-c", probe], capture_output=True, text=True,
                            env=env, cwd=ROOT, timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_import_modelgen_imports_neither_sympy_nor_casadi():
    assert _modules_after("import modelgen") == []


def test_runtime_path_imports_neither_sympy_nor_casadi(tmp_path):
    # Simulate (compiled truth), estimate (compiled observer, auto gains), score and write files:
    # the whole runtime path, none of which may need the symbolic or code-generation stack.
    code = (
        "import modelgen\n"
        "from modelgen.estimation.estimate_files import save_estimate\n"
        "from modelgen.world.measurement_files import load_measurement, save_measurement\n"
        "from modelgen.metrics.iri import iri_segments\n"
        "from modelgen.metrics.spectrum import displacement_psd\n"
        "m = modelgen.scenario('quarter-car', length_m=150.0).simulate()\n"
        f"save_measurement({str(tmp_path / 'm.csv')!r}, m)\n"
        f"m = load_measurement({str(tmp_path / 'm.csv')!r})\n"
        "obs = modelgen.Observer('quarter_car', 'sta', 'implicit')\n"
        "est = obs.run(m)\n"
        "iri_segments(est.distance, est.u[:, 0], 50.0)\n"
        "displacement_psd(est.distance, est.u[:, 0])\n"
        f"save_estimate({str(tmp_path / 'e.csv')!r}, est, obs.model.coordinate_units)\n"
    )
    assert _modules_after(code) == []
    assert (tmp_path / "e.csv").stat().st_size > 0


@pytest.mark.parametrize("module", [
    "modelgen.model.library",
    *(f"modelgen.model.vehicles.{name}" for name in VEHICLES),
    "modelgen.model.mechanics",
    "modelgen.model.parameters",
    "modelgen.model.vehicle",
    "modelgen.cli",
])
def test_metadata_modules_import_without_sympy(module):
    assert _modules_after(f"import {module}") == []


def test_model_metadata_and_parameters_need_no_sympy():
    code = (
        "from modelgen.model.vehicle import load_model\n"
        "m = load_model('full_car')\n"
        "p = m.load_parameters()\n"
        "assert m.parameter_vector(p).shape == (len(m.parameter_names),)\n"
    )
    assert _modules_after(code) == []


def test_listing_vehicles_needs_no_sympy():
    code = (
        "import contextlib, io\n"
        "from modelgen.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['models', '--json']) == 0\n"
    )
    assert _modules_after(code) == []


def test_deriving_does_import_sympy():
    """The probe itself works: defining a vehicle does pull SymPy in."""
    code = "from modelgen.model.vehicles import quarter_car\nquarter_car.define()\n"
    assert "sympy" in _modules_after(code)


def test_ruff_check_passes():
    ruff = shutil.which("ruff")
    if ruff is None:
        if os.environ.get("CI") == "true":
            pytest.fail("ruff is not installed, and CI must run it (pip install '.[test]')")
        pytest.skip("the ruff executable is not on PATH (install the test extras to run it)")
    targets = [d for d in ("modelgen", "tests", "benchmarks") if (ROOT / d).is_dir()]
    result = subprocess.run([ruff, "check", *targets], capture_output=True, text=True, cwd=ROOT,
                            timeout=300, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
