"""A user's own vehicle, end to end through the command line: a vehicle file in, a verified
compiled core out, and the road estimated from a drive of it (docs/vehicles.md).

The vehicle (tests/data/tandem_trailer.py) is none of the built-ins: a semitrailer on a tandem
axle in the pitch plane, resting on the kingpin, its rear axle running 1.3 m behind the front
one in the same track. Everything runs in subprocesses of the installed package, with the build
cache in a temporary folder; the installed package's folder must not be written to.

References: the true road of the simulated drive (band-passed RMS error and correlation, as
``modelgen bench accuracy`` scores), the NumPy oracle (the build's own verification), and the
file's hash recorded in the measurement.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import modelgen

DATA = Path(__file__).parent / "data"
PACKAGE = Path(modelgen.__file__).resolve().parent


def package_files() -> dict[str, tuple[int, int]]:
    """(size, mtime) of every file of the installed package (bytecode caches aside: Python
    writes those wherever it may)."""
    return {str(p): (p.stat().st_size, p.stat().st_mtime_ns) for p in PACKAGE.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}


def cli(args: list[str], cwd: Path, cache: Path, env: dict[str, str] | None = None,
        ) -> subprocess.CompletedProcess[str]:
    environment = {**os.environ, "MODELGEN_CACHE": str(cache), **(env or {})}
    return subprocess.run([sys.executable, "-m", "modelgen", *args], cwd=cwd, env=environment,
                          capture_output=True, text=True, timeout=600, check=False)


@pytest.fixture(scope="module")
def trailer(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("trailer")
    for name in ("tandem_trailer.py", "tandem_trailer.toml"):
        shutil.copy(DATA / name, folder / name)
    return folder


@pytest.fixture(scope="module")
def drive(trailer: Path):
    """build, simulate, estimate: the commands' results and the files."""
    cache = trailer / "cache"
    before = package_files()
    runs = {
        "build": cli(["build", "tandem_trailer.py", "--json"], trailer, cache),
        "build again": cli(["build", "tandem_trailer.py"], trailer, cache),
        "simulate": cli(["simulate", "--vehicle", "tandem_trailer.py", "--params",
                         "tandem_trailer.toml", "--class", "C", "--speed", "60", "--length",
                         "600", "--sensors", "paper", "--out", "m.csv"], trailer, cache),
        "estimate": cli(["estimate", "m.csv", "--vehicle", "tandem_trailer.py", "--params",
                         "tandem_trailer.toml", "--observer", "sta", "--scheme", "implicit",
                         "--out", "e.csv"], trailer, cache),
    }
    return runs, before, package_files(), cache


def test_the_commands_succeed(drive):
    runs, *_ = drive
    for what, run in runs.items():
        assert run.returncode == 0, f"{what}: {run.stderr}"


def test_build_reports_each_stage_and_verifies_against_the_oracle(drive):
    runs, *_ = drive
    lines = runs["build"].stderr.splitlines()
    for stage in ("derive", "generate", "compile", "verify", "built"):
        assert any(line.startswith(stage) for line in lines), (stage, lines)
    manifest = json.loads(runs["build"].stdout)
    assert manifest["vehicle"] == "tandem_trailer"
    checks = manifest["verification"]
    assert len(checks) == 16  # 4 methods x 2 schemes, double against the oracle and float
    assert all(c["deviation"] <= c["tolerance"] for c in checks)
    assert "cached" in runs["build again"].stderr


def test_the_estimate_recovers_the_true_road(drive, trailer):
    """Band-passed RMS error (0.5-50 m) and correlation against the simulated true road: the
    issue's goals are 1 mm and 0.99 (measured 0.76 mm, 0.9976)."""
    from modelgen.analysis.evaluation import accuracy
    from modelgen.estimation.estimate_files import load_estimate
    from modelgen.world.measurement_files import load_measurement, true_road

    est, _ = load_estimate(trailer / "e.csv")
    meas = load_measurement(trailer / "m.csv")
    result = accuracy(est, meas, truth_u=true_road(trailer / "m.csv", est.inputs))
    assert result.rms_mm <= 1.0, result.rms_mm
    assert result.corr >= 0.99, result.corr


def test_the_files_record_the_vehicle_file(drive, trailer):
    from modelgen.estimation.estimate_files import load_estimate
    from modelgen.world.measurement_files import load_measurement

    meas = load_measurement(trailer / "m.csv")
    est, _ = load_estimate(trailer / "e.csv")
    sha = hashlib.sha256((trailer / "tandem_trailer.py").read_bytes()).hexdigest()
    assert meas.metadata["vehicle_sha256"] == sha == est.metadata["vehicle_sha256"]
    header = next(line for line in (trailer / "m.csv").read_text().splitlines()
                  if not line.startswith("#"))
    assert {"true_road_front_m", "true_road_rear_m"} <= set(header.split(","))
    assert est.metadata["param_values"]["a2"] == 2.3


def test_a_different_vehicle_file_is_refused(drive, trailer):
    _, _, _, cache = drive
    other = trailer / "other.py"
    other.write_text((trailer / "tandem_trailer.py").read_text() + "\n# edited\n")
    run = cli(["estimate", "m.csv", "--vehicle", "other.py", "--params", "tandem_trailer.toml",
               "--out", "e2.csv"], trailer, cache)
    assert run.returncode == 1
    assert "different file" in run.stderr and "sha256" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    assert not (trailer / "e2.csv").exists()


def test_the_installed_package_is_not_written_to(drive):
    _, before, after, cache = drive
    assert after == before
    assert any(cache.iterdir())


def test_python_api_takes_the_path(drive, trailer, monkeypatch):
    _, _, _, cache = drive
    monkeypatch.setenv("MODELGEN_CACHE", str(cache))
    model = modelgen.load_vehicle(trailer / "tandem_trailer.py")
    assert model.name == "tandem_trailer" and model.inputs == ("front", "rear")
    obs = modelgen.Observer(trailer / "tandem_trailer.py", "smo1", "implicit",
                            params=trailer / "tandem_trailer.toml")
    assert obs.core.__name__.startswith("mg_core_tandem_trailer_")


def test_a_user_vehicle_runs_in_lanes_too(drive, trailer, monkeypatch):
    """The user core has the SIMD lanes of every observer: several drives of the trailer at
    once (pieces of the simulated drive, of different lengths) equal run() bit for bit, in
    double and, with float32 arrays end to end, in float."""
    import dataclasses

    import numpy as np

    _, _, _, cache = drive
    monkeypatch.setenv("MODELGEN_CACHE", str(cache))
    m = modelgen.load_measurement(trailer / "m.csv")

    def piece(start: int, length: int):
        part = slice(start, start + length)
        return dataclasses.replace(
            m, time=m.time[part] - m.time[start], distance=m.distance[part] - m.distance[start],
            speed=m.speed[part], channels={k: v[part] for k, v in m.channels.items()},
            truth=None)

    drives = [piece(113 * k, 1200 - 50 * (k % 3)) for k in range(16)]  # full lanes groups
    for precision in ("f64", "f32"):
        obs = modelgen.Observer(trailer / "tandem_trailer.py", "sta", "implicit",
                                params=trailer / "tandem_trailer.toml", precision=precision)
        assert obs.core.info(obs.core_name)["lanes"] > 0
        singles = [obs.run(d, check=False) for d in drives]
        for est, one in zip(obs.run_many(drives, check=False), singles, strict=True):
            assert est.states.base is not None  # in lanes, not the scalar fallback
            np.testing.assert_array_equal(est.states, one.states)
            np.testing.assert_array_equal(est.u, one.u)
        if precision == "f32":
            for est, one in zip(obs.run_many(drives, check=False, dtype=np.float32), singles,
                                strict=True):
                np.testing.assert_array_equal(est.u, one.u.astype(np.float32))


def test_a_builtin_vehicle_builds_through_the_same_path(tmp_path):
    """A built-in vehicle is a vehicle file like any other: the same build verifies it."""
    run = cli(["build", "quarter_car", "--json"], tmp_path, tmp_path / "cache")
    assert run.returncode == 0, run.stderr
    manifest = json.loads(run.stdout)
    assert manifest["vehicle"] == "quarter_car" and manifest["vehicle_file"].endswith(
        "model/vehicles/quarter_car.py")
    assert all(c["deviation"] <= c["tolerance"] for c in manifest["verification"])


# ------------------------------------------------------------------ bad vehicle files
GOOD = (DATA / "tandem_trailer.py").read_text(encoding="utf-8")


def write_vehicle(folder: Path, text: str, toml: str | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "tandem_trailer.py"
    path.write_text(text, encoding="utf-8")
    params = (DATA / "tandem_trailer.toml").read_text(encoding="utf-8") if toml is None else toml
    (folder / "tandem_trailer.toml").write_text(params, encoding="utf-8")
    return path


def one_line_failure(run: subprocess.CompletedProcess[str]) -> str:
    assert run.returncode == 1, run.stderr
    errors = [line for line in run.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1, run.stderr
    assert "Traceback" not in run.stderr
    return errors[0]


TOML = (DATA / "tandem_trailer.toml").read_text(encoding="utf-8")
BAD_FILES = {
    "syntax error": (GOOD.replace("def define() -> VehicleDefinition:",
                                  "def define( -> VehicleDefinition:"), TOML,
                     r"tandem_trailer\.py:\d+: syntax error"),
    "missing name": (GOOD.replace('NAME = "tandem_trailer"\n', ""), TOML,
                     "does not define NAME"),
    "parameter without unit": (GOOD.replace('Parameter("m", "kg", "sprung mass")',
                                            'Parameter("m", "", "sprung mass")'), TOML,
                               "parameter 'm' has no unit"),
    "TOML lacks a parameter": (GOOD, TOML.replace('c_k = { value = 2.0e4, unit = "N*s/m", '
                                                  'source = "typical" }\n', ""),
                               r"missing parameter\(s\) \['c_k'\]"),
    "TOML names an unknown one": (GOOD, TOML + 'bogus = { value = 1.0, unit = "m", '
                                  'source = "x" }\n', r"unknown parameter\(s\) \['bogus'\]"),
    "equilibrium not at q = 0": (GOOD.replace("V += p[\"k_k\"] * kingpin**2 / 2 - kingpin_load "
                                              "* kingpin",
                                              "V += p[\"k_k\"] * kingpin**2 / 2"), TOML,
                                 r"static equilibrium is not at q = 0.*\{z: .*phi: "),
    "singular mass matrix": (GOOD.replace('p["I_y"] * s.qd[3] ** 2', "0"), TOML,
                             "mass matrix at rest is singular"),
    "expression CasADi cannot take": (GOOD.replace("R = p[\"c_k\"] * rate(kingpin) ** 2 / 2",
                                                   "R = p[\"c_k\"] * sp.besselj(0, z) "
                                                   "* rate(kingpin) ** 2 / 2"), TOML,
                                      "no CasADi mapping for SymPy node besselj"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_a_bad_vehicle_file_gets_one_clear_line(case, tmp_path):
    text, toml, match = BAD_FILES[case]
    write_vehicle(tmp_path, text, toml)
    cache = tmp_path / "cache"
    line = one_line_failure(cli(["build", "tandem_trailer.py"], tmp_path, cache))
    assert re.search(match, line), line
    assert "tandem_trailer" in line  # names the file
    assert not cache.exists() or not list(cache.iterdir()), "a half-built build was left"


def test_a_failing_compiler_shows_its_first_error(tmp_path):
    write_vehicle(tmp_path, GOOD)
    fake = tmp_path / "fakecc"
    fake.write_text("#!/bin/sh\necho 'fakecc: error: out of ink' >&2\nexit 3\n")
    fake.chmod(0o755)
    cache = tmp_path / "cache"
    line = one_line_failure(cli(["build", "tandem_trailer.py"], tmp_path, cache,
                                env={"CC": str(fake)}))
    assert "the C compiler failed (exit 3): fakecc: error: out of ink" in line
    assert not cache.exists() or not list(cache.iterdir())


def test_a_missing_compiler_is_named(tmp_path):
    write_vehicle(tmp_path, GOOD)
    empty = tmp_path / "bin"
    empty.mkdir()
    cache = tmp_path / "cache"
    line = one_line_failure(cli(["build", "tandem_trailer.py"], tmp_path, cache,
                                env={"CC": "no-such-cc", "PATH": str(empty)}))
    assert "no C compiler found" in line


def test_a_vehicle_file_changed_during_the_build_is_not_cached(tmp_path):
    """The compiler (a wrapper around the real one) edits the vehicle file while the build
    runs: what was built may match either version, so the build fails and caches nothing."""
    vehicle = write_vehicle(tmp_path, GOOD)
    real = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if real is None:
        pytest.skip("needs a C compiler")
    wrapper = tmp_path / "editing-cc"
    wrapper.write_text(f"#!/bin/sh\necho '# edited during the build' >> '{vehicle}'\n"
                       f"exec '{real}' \"$@\"\n")
    wrapper.chmod(0o755)
    cache = tmp_path / "cache"
    line = one_line_failure(cli(["build", "tandem_trailer.py"], tmp_path, cache,
                                env={"CC": str(wrapper)}))
    assert "changed while the build ran; nothing was cached" in line
    assert not any(p.is_dir() and not p.name.startswith(".") for p in cache.iterdir())
