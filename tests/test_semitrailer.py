"""The tractor-semitrailer example vehicle (modelgen/model/examples/tractor_semitrailer.py):
built through the user-vehicle path, its statics, its road estimate and its rollover indicator.

References: statics by hand (the weight splits over the trailer's axle group and the kingpin
by the lever rule, the tractor's load over its two axles by the moment balance; the tyres carry
the whole weight), the simulated truth (band-passed road error and correlation, load transfer
ratio per axle), the build's own verification against the NumPy oracle.
"""

from __future__ import annotations

import pytest

from modelgen.model.examples import example_vehicle
from modelgen.model.mechanics import STANDARD_GRAVITY as G
from modelgen.model.vehicle import load_model


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The example built into a fresh cache (derive, generate, compile, verify)."""
    from modelgen.codegen.build import CACHE_ENV, build

    mp = pytest.MonkeyPatch()
    mp.setenv(CACHE_ENV, str(tmp_path_factory.mktemp("cache")))
    model = load_model(example_vehicle("tractor_semitrailer"))
    params = model.load_parameters()
    _, manifest = build(model, params)
    yield model, params, manifest
    mp.undo()


def test_it_is_a_user_vehicle_file_with_sourced_parameters(built):
    model, params, manifest = built
    assert not model.builtin
    assert len(model.coordinates) == 11 and len(model.inputs) == 6
    text = example_vehicle("tractor_semitrailer").with_suffix(".toml").read_text()
    assert text.count("source =") == len(model.parameters)
    assert all(c["deviation"] <= c["tolerance"] for c in manifest["verification"])


def test_static_loads_by_hand(built):
    from modelgen.runtime.core import compiled_linear_model

    model, params, _ = built
    p = params.values
    _, static = compiled_linear_model(model, params)
    f3 = p["m_s"] * G * p["a_s"] / p["l_3"]
    fk = p["m_s"] * G - f3
    f1 = (p["a_2"] * (p["m_t"] * G + fk) - p["x_5"] * fk) / (p["a_1"] + p["a_2"])
    f2 = p["m_t"] * G + fk - f1
    expected = [f / 2 + p[f"m_a{i}"] * G / 2 for i, f in enumerate((f1, f2, f3), start=1)
                for _ in range(2)]
    assert list(static) == pytest.approx(expected, rel=1e-12)
    total = p["m_t"] + p["m_s"] + sum(p[f"m_a{i}"] for i in (1, 2, 3))
    assert sum(static) == pytest.approx(total * G, rel=1e-12)
    # within the EU limits the parameter file states: 10 t steer, 11.5 t drive, 24 t tri-axle
    axle_tonnes = [(static[2 * i] + static[2 * i + 1]) / G / 1000 for i in range(3)]
    assert axle_tonnes[0] <= 10 and axle_tonnes[1] <= 11.5 and axle_tonnes[2] <= 24


@pytest.fixture(scope="module")
def bench(built):
    from modelgen.analysis.bench.accuracy import run_accuracy
    from modelgen.world.scenarios import scenario

    meas = scenario("semitrailer-roll", length_m=400.0).simulate()
    return meas, run_accuracy(meas, estimators=["smo1-implicit", "sta-implicit", "akf-rts"])


def test_the_scenario_records_the_vehicle_file(bench, built):
    meas, _ = bench
    model, _, _ = built
    assert meas.metadata["vehicle_file"] == str(model.source.path)
    assert meas.metadata["vehicle_sha256"] == model.source.sha256


def test_the_road_under_every_tyre(bench):
    _, results = bench
    best = max(results[n].corr for n in ("smo1-implicit", "sta-implicit"))
    assert best >= 0.98, {n: (r.rms_mm, r.corr) for n, r in results.items()}
    assert results["akf-rts"].corr >= 0.98


def test_load_transfer_ratio_per_axle(bench):
    _, results = bench
    ltr = results["akf-rts"].metadata["load_transfer"]
    assert list(ltr) == ["steer axle", "drive axle", "trailer axle"]
    for axle, figures in ltr.items():
        assert 0.05 < abs(figures["true_peak"]) < 1.0, axle
        assert figures["rms_error"] < 0.05, (axle, figures)
        assert figures["estimated_peak"] == pytest.approx(figures["true_peak"], abs=0.1)
