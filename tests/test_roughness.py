"""The report's road figures (modelgen.analysis.roughness): the IRI per segment is `modelgen iri`'s
on the same profile, bit for bit; a reference is scored on aligned segments; the ISO 8608 class
of a synthesized road is its class."""

from __future__ import annotations

import json

import numpy as np
import pytest

import modelgen
from modelgen.analysis.evaluation import vehicle_wheels
from modelgen.analysis.roughness import profile_class, wheel_roughness
from modelgen.cli import main
from modelgen.errors import DataError
from modelgen.estimation.observer import Observer
from modelgen.metrics.iri import iri_segments


@pytest.fixture(scope="module")
def drive():
    m = modelgen.scenario("lcpc-plates", length_m=450.0).simulate()
    return m, Observer(m.vehicle, "smo1").run(m)


def _iri_cli(tmp_path, x, z, capsys, *args):
    path = tmp_path / "profile.txt"
    np.savetxt(path, np.column_stack([x, z]), fmt="%.17g", header="distance_m elevation_m")
    capsys.readouterr()
    assert main(["iri", str(path), "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("segment", [100.0, 40.0])
def test_iri_per_segment_is_modelgen_iri_on_the_wheel_profile(drive, tmp_path, capsys, segment):
    m, est = drive
    wheels = vehicle_wheels(m)
    rough = wheel_roughness(m.distance, est.u, wheels, segment_m=segment)
    for w, (name, _, offset) in zip(rough, wheels, strict=True):
        assert w.wheel == name
        np.testing.assert_array_equal(w.position, m.distance - offset)
        cli = _iri_cli(tmp_path, w.position, est.road(name), capsys, "--segment", f"{segment}")
        assert [s["iri_m_per_km"] for s in cli["segments"]] == w.iri.iri_m_per_km.tolist()
        assert [s["start_m"] for s in cli["segments"]] == w.iri.start_m.tolist()
        assert cli["iri_m_per_km"] == w.iri.overall_m_per_km


def test_truth_reference_is_the_truth_iri_on_the_same_segments(drive):
    m, est = drive
    wheels = vehicle_wheels(m)
    rough = wheel_roughness(m.distance, est.u, wheels, reference=m.truth.u)
    for j, w in enumerate(rough):
        truth = iri_segments(w.position, m.truth.u[:, j])
        np.testing.assert_array_equal(w.reference_at(), truth.iri_m_per_km)
        # the estimate is a good one: IRI within 10 % on every segment
        np.testing.assert_allclose(w.iri.iri_m_per_km, truth.iri_m_per_km, rtol=0.1)
        assert w.worst[2] == w.iri.iri_m_per_km.max()


def test_a_shorter_reference_is_scored_on_aligned_segments(drive):
    m, est = drive
    wheels = vehicle_wheels(m)
    x = np.arange(37.0, 420.0, 0.05)  # starts inside the estimate's first segment
    z = np.column_stack([np.interp(x, m.distance - off, m.truth.u[:, j])
                         for j, (_, _, off) in enumerate(wheels)])
    rough = wheel_roughness(m.distance, est.u, wheels, reference=(x, z))
    for w in rough:
        ref = w.reference_at()
        covered = (w.iri.start_m >= x[0]) & (w.iri.end_m <= x[-1])
        assert np.isfinite(ref[covered]).all() and np.isnan(ref[~covered]).all()
        np.testing.assert_array_equal(w.reference.start_m, w.iri.start_m[covered])


@pytest.mark.parametrize("road_class", ["B", "D"])
def test_iso_class_of_a_synthesized_road(road_class):
    from modelgen.world.roads import iso8608_road

    road = iso8608_road(road_class, 2000.0, seed=3)
    x = np.arange(0.0, 2000.0, 0.05)
    assert profile_class(x, road.elevation(x, "left")) == road_class


def test_too_short_a_path_names_the_wheel(drive):
    m, est = drive
    wheels = vehicle_wheels(m)
    with pytest.raises(DataError, match="IRI of wheel rear_left"):
        wheel_roughness(m.distance, est.u, wheels, segment_m=1000.0)
