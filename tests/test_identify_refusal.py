"""`modelgen identify` on files as they come, and no identification that made the model worse
or that the data cannot determine written as if it were good (issue 30).

Each drive is simulated with a perturbed truth (recorded in the measurement's metadata), the
independent reference the results are judged against.
"""

from __future__ import annotations

import csv
from types import SimpleNamespace

import numpy as np
import pytest

from modelgen.cli import main
from modelgen.identification.identify import Identified, refusals
from modelgen.identification.spectral import Z_BOUND, _spectral_undetermined
from modelgen.model.vehicle import load_model
from modelgen.world.measurement_files import save_measurement
from modelgen.world.scenarios import scenario

BODY = '[[channel]]\nkind = "acceleration"\nat = "wheel"\n'


@pytest.fixture(scope="module")
def body_drive(tmp_path_factory):
    """A quarter car with a body accelerometer alone; its suspension 20 % softer and 30 % less
    damped than the passenger set it is told."""
    folder = tmp_path_factory.mktemp("body")
    sensors = folder / "body.toml"
    sensors.write_text(BODY, encoding="utf-8")
    meas = scenario("quarter-car", sensors=sensors, speed_kmh=36.0, length_m=1000.0,
                    perturb={"suspension_stiffness": 0.8, "suspension_damping": 0.7}).simulate()
    path = folder / "body.csv"
    save_measurement(path, meas)
    return SimpleNamespace(path=path, sensors=sensors, truth=meas.metadata["param_values"])


def _bare(path, out, keep):
    """The file as a logger writes it: no metadata header, only ``keep`` columns."""
    with open(path, encoding="utf-8") as src:
        rows = csv.reader(line for line in src if not line.startswith("#"))
        header = next(rows)
        idx = [header.index(c) for c in keep]
        with open(out, "w", encoding="utf-8", newline="") as dst:
            w = csv.writer(dst)
            w.writerow(keep)
            w.writerows([r[i] for i in idx] for r in rows)
    return out


def test_identify_takes_vehicle_sensors_and_speed_for_a_bare_file(body_drive, tmp_path, capsys):
    """Today: "no vehicle in the file's metadata; pass --vehicle" although it was passed."""
    bare = _bare(body_drive.path, tmp_path / "bare.csv", ["time_s", "acc_body_wheel_mps2"])
    out = tmp_path / "id.toml"
    code = main(["identify", str(bare), "--vehicle", "quarter_car", "--speed", "36",
                 "--sensors", str(body_drive.sensors), "--params", "passenger",
                 "--method", "spectral", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    got = load_model("quarter_car").load_parameters(out).values
    # the spectral fit's accuracy on this setting (docs/identification.md: within 2 %)
    assert got["k_s"] == pytest.approx(body_drive.truth["k_s"], rel=0.05)
    assert got["c_s"] == pytest.approx(body_drive.truth["c_s"], rel=0.05)


def test_a_body_accelerometer_alone_is_refused_not_confirmed(body_drive, tmp_path, capsys):
    """The equation-error fit reconstructs the wheel through the rows it fits: it returns its
    start values (99.9 % explained) while the truth is 20 % and 30 % off."""
    out = tmp_path / "id.toml"
    args = ["identify", str(body_drive.path), "--params", "passenger", "--bootstrap", "5",
            "--out", str(out)]
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "cannot determine k_s, c_s" in err and "z_u" in err
    assert "--accept" in err and not out.exists()
    assert main(args + ["--accept"]) == 0
    assert "warning: kept with --accept" in capsys.readouterr().out
    text = out.read_text(encoding="utf-8")
    assert "accepted_despite" in text and "[identification.undetermined]" in text
    got = load_model("quarter_car").load_parameters(out).values
    start = load_model("quarter_car").load_parameters("passenger").values
    # the refusal was right: the result sits at the start values, far from the truth
    for name in ("k_s", "c_s"):
        assert abs(got[name] / start[name] - 1) < 0.03
        assert abs(got[name] / body_drive.truth[name] - 1) > 0.15


@pytest.fixture(scope="module")
def instrumented_drive(tmp_path_factory):
    folder = tmp_path_factory.mktemp("inst")
    meas = scenario("quarter-car", sensors="instrumented", speed_kmh=36.0, length_m=600.0,
                    perturb={"suspension_stiffness": 0.8, "tyre_stiffness": 1.1}).simulate()
    path = folder / "inst.csv"
    save_measurement(path, meas)
    road = np.column_stack([meas.distance, meas.truth.u[:, 0]])[::5]
    return SimpleNamespace(path=path, road=road, truth=meas.metadata["param_values"])


@pytest.mark.parametrize("height", [1.0, 0.5])
def test_a_known_road_fit_that_makes_the_model_worse_is_refused(instrumented_drive, tmp_path,
                                                                capsys, height):
    """The true road identifies the tyre (its stiffness within 1 %); the same road given at
    half its height (a profile in the wrong unit, say) drives the wheel rows' fit to a model
    that explains less of the held-back data than its start values (measured: -145 % against
    50 %): refused."""
    profile = tmp_path / "road.csv"
    np.savetxt(profile, instrumented_drive.road * [1.0, height], delimiter=",",
               header="distance_m,elevation_m", comments="")
    out = tmp_path / "id.toml"
    code = main(["identify", str(instrumented_drive.path), "--params", "passenger",
                 "--road", str(profile), "--free", "k_s,c_s,m_u,k_t", "--bootstrap", "5",
                 "--out", str(out)])
    captured = capsys.readouterr()
    if height == 1.0:
        assert code == 0, captured.err
        got = load_model("quarter_car").load_parameters(out).values
        assert got["k_t"] == pytest.approx(instrumented_drive.truth["k_t"], rel=0.01)
    else:
        assert code == 1 and not out.exists()
        err = captured.err.strip()
        assert "\n" not in err and "is worse than the start values'" in err


def _identified(validation, start_validation, undetermined=None):
    model = load_model("quarter_car")
    return Identified(model.load_parameters(), ("k_s",), {}, validation, {}, "test", [], {},
                      start_validation, undetermined or {})


def test_refusals_name_each_reason():
    assert refusals(_identified(0.99, 0.5)) == []
    # within the margin a correct start scores by chance: not refused
    assert refusals(_identified(0.99997, 0.999972)) == []
    assert "worse than the start values'" in refusals(_identified(-1.45, 0.50))[0]
    assert "validation score is nan" in refusals(_identified(float("nan"), 0.5))[0]
    why = refusals(_identified(0.99, 0.5, {"k_s": "reason a", "c_s": "reason a"}))
    assert why == ["the data cannot determine k_s, c_s: reason a"]


def test_the_spectral_fit_names_what_the_spectrum_does_not_determine():
    """A parameter at the bound, and one the residual does not depend on (a zero Jacobian
    column: an infinite Gauss-Newton variance), are named; a well-determined one is not."""
    rng = np.random.default_rng(0)
    jac = rng.normal(size=(200, 3))
    jac[:, 2] = 0.0
    fit = SimpleNamespace(x=np.array([Z_BOUND, 0.1, 0.0]), jac=jac,
                          fun=0.05 * rng.normal(size=200))
    out = _spectral_undetermined(fit, ["m_u", "k_s", "c_t"])
    assert set(out) == {"m_u", "c_t"}
    assert "bound" in out["m_u"] and "barely depends" in out["c_t"]


def test_the_spectral_fit_refuses_a_drive_too_short_for_its_spectrum(body_drive):
    """15 s: the Welch estimate of so short a drive is mostly its own scatter (measured: rms
    log error 0.70, the stiffness +50 % for a true +20 %)."""
    from modelgen.errors import DataError
    from modelgen.identification.spectral import MIN_DRIVE_S, identify_spectrum

    meas = scenario("quarter-car", sensors=body_drive.sensors, length_m=300.0,
                    rate_hz=100.0).simulate()
    assert len(meas) * meas.dt < MIN_DRIVE_S
    model = load_model("quarter_car")
    with pytest.raises(DataError, match="too short for the spectral fit"):
        identify_spectrum(meas, model, model.load_parameters("passenger"))
