"""``modelgen batch``: per-drive results equal ``modelgen estimate`` + the IRI of its file,
reruns skip, a broken drive is a row, a Dask cluster gives the same table, and a drive read in
pieces is the drive read whole, bit for bit."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from modelgen.cli import main
from modelgen.errors import DataError
from modelgen.estimation.estimate_files import load_estimate, save_estimate, stream_estimate_csv
from modelgen.estimation.observer import Observer
from modelgen.fleet.batch import run_batch
from modelgen.fleet.config import BatchConfig
from modelgen.fleet.inputs import expand_inputs
from modelgen.io.csv import iter_measurement_csv
from modelgen.metrics.iri import iri_segments
from modelgen.world.measurement_files import iter_measurement, load_measurement


@pytest.fixture(scope="module")
def drives(tmp_path_factory):
    folder = tmp_path_factory.mktemp("drives")
    assert main(["simulate", "--scenario", "lcpc-plates", "--length", "260", "--seed", "2",
                 "--gps", "45.0,5.0,90", "--out", str(folder / "car.csv")]) == 0
    assert main(["simulate", "--scenario", "quarter-car", "--length", "230", "--out",
                 str(folder / "qc.csv")]) == 0
    text = (folder / "qc.csv").read_text().splitlines()
    text[40] = text[40].replace(",", ",x", 1)  # a cell that is not a number
    (folder / "broken.csv").write_text("\n".join(text) + "\n")
    return folder


def _rows(out):
    return pq.read_table(out / "summary.parquet").to_pylist()


def test_batch_equals_estimate_and_iri(drives, tmp_path):
    out = tmp_path / "batch"
    report = run_batch(expand_inputs([str(drives)]), BatchConfig(), out)
    assert report.done == 3 and report.streamed == 2
    assert [name for name, _ in report.failed] == ["broken.csv"]
    rows = _rows(out)
    for name in ("car.csv", "qc.csv"):
        est_file = tmp_path / f"{name}.est.csv"
        assert main(["estimate", str(drives / name), "--out", str(est_file)]) == 0
        ours = next((out / "estimates").glob(f"{name[:-4]}-*.csv"))
        assert ours.read_bytes() == est_file.read_bytes()
        est, _ = load_estimate(est_file)
        mine = [r for r in rows if r["drive"] == name]
        for j, inp in enumerate(est.inputs):
            iri = iri_segments(est.distance, est.u[:, j], 100.0)
            got = [r["iri_m_per_km"] for r in mine if r["input"] == inp]
            assert got == iri.iri_m_per_km.tolist()
    broken = [r for r in rows if r["drive"] == "broken.csv"]
    assert len(broken) == 1 and broken[0]["status"] == "failed"
    assert "line 41" in broken[0]["message"] and "not a number" in broken[0]["message"]
    car = [r for r in rows if r["drive"] == "car.csv"]
    assert {r["track"] for r in car} == {"left", "right"}
    assert all(0 <= r["peak_abs_ltr"] <= 1 for r in car)
    assert all(r["iso8608_class"] in "ABCDEFGH" for r in car)
    assert (out / "summary.csv").read_text().count("\n") == len(rows) + 1


def test_self_identify_batch_equals_estimate_and_is_its_own_result(tmp_path):
    """`batch --self-identify` writes `estimate --self-identify`'s file byte for byte (the
    drive loaded whole), under a configuration digest of its own, and a drive too short to
    identify from (the fit needs 25 s) is a failed row naming the option, not the end of the
    batch."""
    config = BatchConfig(self_identify=True)
    assert config.digest() != BatchConfig().digest()
    car, short = tmp_path / "car.csv", tmp_path / "short.csv"
    assert main(["simulate", "--scenario", "lcpc-plates", "--length", "600", "--out",
                 str(car)]) == 0
    assert main(["simulate", "--scenario", "quarter-car", "--length", "200", "--out",
                 str(short)]) == 0
    out = tmp_path / "batch"
    report = run_batch([car, short], config, out)
    assert report.streamed == 0
    assert [name for name, _ in report.failed] == ["short.csv"]
    assert "--self-identify" in report.failed[0][1] and "25 s" in report.failed[0][1]
    est_file = tmp_path / "car.est.csv"
    assert main(["estimate", str(car), "--self-identify", "--out", str(est_file)]) == 0
    ours = next((out / "estimates").glob("car-*.csv"))
    assert ours.read_bytes() == est_file.read_bytes()
    assert "# self_identified: " in est_file.read_text()


def test_rerun_skips_and_the_cli_reports_the_failure(drives, tmp_path, capsys):
    out = tmp_path / "batch"
    assert main(["batch", str(drives / "*.csv"), "--out", str(out), "--workers", "2",
                 "--quiet"]) == 1
    first = _rows(out)
    report = run_batch(expand_inputs([str(drives)]), BatchConfig(), out)
    assert report.skipped == 2 and report.done == 1  # the failed drive is tried again
    assert _rows(out) == first
    manifest = json.loads((out / "manifest.json").read_text())
    assert [d["status"] for d in manifest["drives"]] == ["failed", "ok", "ok"]
    assert "broken.csv: failed" in capsys.readouterr().err
    changed = run_batch(expand_inputs([str(drives)]), BatchConfig(segment_m=50.0), out)
    assert changed.skipped == 0  # another configuration redoes every drive


def test_dask_cluster_gives_the_same_table(drives, tmp_path):
    distributed = pytest.importorskip("distributed")
    local = tmp_path / "local"
    run_batch(expand_inputs([str(drives)]), BatchConfig(), local)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = tmp_path / "cluster"
        report = run_batch(expand_inputs([str(drives)]), BatchConfig(), remote,
                           scheduler=cluster.scheduler_address)
    assert report.done == 3
    assert _rows(remote) == _rows(local)


def test_pieces_are_the_whole_bit_for_bit(drives, tmp_path):
    path = drives / "car.csv"
    whole = load_measurement(path)
    pieces = list(iter_measurement(path, chunk_rows=997))
    assert len(pieces) > 3 and len({len(p) for p in pieces}) == 2
    for key in ("time", "distance", "speed"):
        assert np.array_equal(np.concatenate([getattr(p, key) for p in pieces]),
                              getattr(whole, key))
    design = {"dt": whole.dt, "speed": float(np.mean(whole.speed))}
    one = Observer("full_car", "smo1", **design).run(whole)
    save_estimate(tmp_path / "one.csv", one, ("m",) * 5 + ("rad",) * 3)
    obs = Observer("full_car", "smo1", **design)
    streamed = list(stream_estimate_csv(tmp_path / "many.csv", obs.stream(pieces),
                                        ("m",) * 5 + ("rad",) * 3))
    assert np.array_equal(np.vstack([e.u for e in streamed]), one.u)
    assert np.array_equal(np.vstack([e.states for e in streamed]), one.states)
    assert (tmp_path / "many.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()


def test_chunked_reader_names_the_bad_line_of_a_later_chunk(drives):
    with pytest.raises(DataError, match="line 41, column"):
        for _ in iter_measurement_csv(drives / "broken.csv", 7):
            pass


def test_inputs_expand_and_refuse(drives, tmp_path):
    assert [p.name for p in expand_inputs([str(drives)])] == ["broken.csv", "car.csv", "qc.csv"]
    assert len(expand_inputs([str(drives / "c*.csv"), str(drives / "car.csv")])) == 1
    with pytest.raises(DataError, match="no such file"):
        expand_inputs([str(tmp_path / "none.csv")])
    with pytest.raises(DataError, match="matches no measurement"):
        expand_inputs([str(tmp_path / "*.mf4")])


def test_streamed_load_transfer_equals_the_whole(drives):
    """|LTR| per sample formed piece by piece (the road rate one sample late) equals the load
    transfer of the whole estimate's tyre forces (modelgen.analysis.load_transfer)."""
    from modelgen.analysis.load_transfer import estimated_tyre_forces
    from modelgen.fleet.drive import _LoadTransfer
    from modelgen.metrics.loads import axle_pairs, load_transfer_ratio
    from modelgen.runtime.core import compiled_model

    path = drives / "car.csv"
    whole = load_measurement(path)
    design = {"dt": whole.dt, "speed": float(np.mean(whole.speed))}
    obs = Observer("full_car", "sta", **design)
    forces = estimated_tyre_forces(obs.run(whole), whole)
    pairs = axle_pairs(obs.model.inputs)
    linear, static, _ = compiled_model(obs.model, obs.params)
    streamed = _LoadTransfer(linear, static, pairs)
    for piece in Observer("full_car", "sta", **design).stream(iter_measurement(path,
                                                                               chunk_rows=613)):
        streamed.add(piece)
    got = streamed.per_sample()
    for _, left, right in pairs:
        assert np.array_equal(got[left], np.abs(load_transfer_ratio(forces[:, left],
                                                                    forces[:, right])))


def test_segments_on_the_map(drives, tmp_path):
    """A drive with lat_deg/lon_deg channels: each row carries its segment's end points, 100 m
    apart on the ground (haversine), and the GeoJSON has one line per segment with the IRI per
    wheel track; a drive without GPS is left off the map."""
    out, geo = tmp_path / "batch", tmp_path / "map.geojson"
    run_batch(expand_inputs([str(drives)]), BatchConfig(), out, geojson=geo)
    rows = [r for r in _rows(out) if r["drive"] == "car.csv" and r["input"] == "front_left"]
    assert rows[0]["start_lat_deg"] == pytest.approx(45.0) and rows[0]["start_lon_deg"] == 5.0
    lat1, lon1, lat2, lon2 = np.radians([rows[0]["start_lat_deg"], rows[0]["start_lon_deg"],
                                         rows[0]["end_lat_deg"], rows[0]["end_lon_deg"]])
    h = np.sin((lat2 - lat1) / 2) ** 2 + \
        np.cos(lat1) * np.cos(lat2) * np.sin((lon2 - lon1) / 2) ** 2
    assert 2 * 6_371_008.8 * np.arcsin(np.sqrt(h)) == pytest.approx(100.0, rel=1e-6)
    features = json.loads(geo.read_text())["features"]
    assert len(features) == len(rows) and {f["properties"]["drive"] for f in features} == \
        {"car.csv"}
    first = features[0]
    assert first["geometry"]["type"] == "LineString"
    assert len(first["geometry"]["coordinates"]) == 21  # every 5 m over 100 m
    left = [r["iri_m_per_km"] for r in _rows(out) if r["drive"] == "car.csv"
            and r["segment"] == 0 and r["track"] == "left"]
    assert first["properties"]["iri_left_m_per_km"] == pytest.approx(sum(left) / len(left))


def test_long_profiles_take_the_iri_window_by_window(monkeypatch):
    """Past WHOLE_IRI_SAMPLES the IRI goes in windows with a 300 m run-in: the same segments
    and the same values as one call to 1e-9 m/km (an accumulated-slope road, 0.02 m spacing,
    a window boundary every 200 m)."""
    from modelgen.fleet import segments

    rng = np.random.default_rng(4)
    x = np.arange(0.0, 1500.0, 0.02)
    z = np.cumsum(rng.normal(0.0, 1e-4, x.size))
    whole = iri_segments(x, z, 50.0)
    monkeypatch.setattr(segments, "WHOLE_IRI_SAMPLES", 1000)
    monkeypatch.setattr(segments, "WINDOW_SEGMENTS", 4)
    starts, ends, values = segments.profile_iri(x, z, 50.0)
    assert np.array_equal(starts, whole.start_m) and np.array_equal(ends, whole.end_m)
    assert np.max(np.abs(values - whole.iri_m_per_km)) < 1e-9


def test_segment_peaks_equal_the_whole_drive(drives, tmp_path):
    """The summary's peak |LTR| and residual RMS per segment (formed piece by piece) against
    the same statistics of the whole estimate over iri_segments' bounds."""
    from modelgen.analysis.load_transfer import estimated_tyre_forces
    from modelgen.metrics.loads import load_transfer_ratio

    out = tmp_path / "batch"
    run_batch([drives / "car.csv"], BatchConfig(chunk_s=0.777), out)
    rows = [r for r in _rows(out) if r["input"] == "front_left"]
    whole = load_measurement(drives / "car.csv")
    est = Observer("full_car", "sta").run(whole)
    forces = estimated_tyre_forces(est, whole)
    ltr = np.abs(load_transfer_ratio(forces[:, 2], forces[:, 3]))
    res = np.max(np.abs(est.diagnostics["residual"]), axis=1)
    for r in rows[:-1]:  # the last segment ends at the last sample
        inside = (est.distance >= r["start_m"]) & (est.distance < r["end_m"])
        assert r["peak_abs_ltr"] == np.max(ltr[inside])
        assert r["residual_rms"] == pytest.approx(np.sqrt(np.mean(res[inside] ** 2)),
                                                  rel=1e-12, abs=1e-300)
