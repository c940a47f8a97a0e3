"""The main job: `modelgen demo` writes the report, figures, metrics and the best estimate."""

from __future__ import annotations

import json

import numpy as np
import pytest

from modelgen import __version__
from modelgen.cli import main
from modelgen.io.csv import read_measurement_csv
from modelgen.io.metadata import decode_metadata
from modelgen.model.vehicle import load_model
from modelgen.observers.layout import observer_layout
from modelgen.world.scenarios import SCENARIOS


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--out", str(out), "--scenario", "quarter-car", "--force"]) == 0
    return out


def test_demo_writes_every_output(demo_dir) -> None:
    for name in ("report.html", "metrics.json", "estimate.csv", "profile.png", "psd.png"):
        assert (demo_dir / name).stat().st_size > 0, name
    assert (demo_dir / "profile.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_metrics_have_the_benchmark_shape_and_a_working_best_observer(demo_dir) -> None:
    metrics = json.loads((demo_dir / "metrics.json").read_text())
    assert metrics["scenario"] == "quarter-car" and metrics["seed"] == 1
    best = metrics["estimators"][metrics["best_observer"]]
    for key in ("rms_mm", "corr", "band_db", "plates_err_mm", "per_wheel"):
        assert key in best
    # Regression floor a broken observer cannot pass (the quarter-car floor).
    assert best["corr"] >= 0.95
    assert set(best["band_db"]) == {"PO", "MO", "GO"}


def test_estimate_csv_is_the_best_observers_road(demo_dir) -> None:
    table = read_measurement_csv(demo_dir / "estimate.csv")
    metrics = json.loads((demo_dir / "metrics.json").read_text())
    method, scheme = metrics["best_observer"].rsplit("-", 1)
    assert table.metadata["observer"] == method and table.metadata["scheme"] == scheme
    road = table.columns["road_wheel_m"]
    assert np.all(np.isfinite(road)) and 1e-4 < np.std(road) < 0.1  # metres, class C road
    assert np.all(np.diff(table.columns["distance_m"]) > 0)
    # the header is the estimate's provenance, typed (the seed reads back as an int)
    meta = decode_metadata(table.metadata)
    assert meta["scenario"] == "quarter-car" and meta["seed"] == 1
    sc = SCENARIOS["quarter-car"]
    model = load_model(sc.vehicle)
    layout = observer_layout(model, method)
    assert meta["params"] == sc.params
    assert meta["param_values"] == dict(model.load_parameters(sc.params).values)
    assert set(meta["design"]["gains"]) == set(layout.parameters[layout.n_vehicle_parameters:])
    assert meta["design"]["dt"] == pytest.approx(1 / sc.rate_hz, rel=1e-12)
    assert meta["design"]["speed_mps"] == pytest.approx(sc.speed_kmh / 3.6, rel=1e-12)
    assert meta["generator"] == f"modelgen {__version__}"
    assert meta["layout_hash"] == layout.layout_hash()


def test_demo_refuses_to_overwrite_without_force(demo_dir, capsys) -> None:
    assert main(["demo", "--out", str(demo_dir), "--scenario", "quarter-car"]) == 1
    assert "--force" in capsys.readouterr().err
