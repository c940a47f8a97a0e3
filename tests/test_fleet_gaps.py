"""Issue 30, no silent wrong number: ``batch`` writes ``estimate``'s file byte for byte on
drives with gaps (every channel, one channel, across a piece boundary, with and without a
restart), its summary's validity, speed and per-track columns agree with the estimate file,
both commands say in one ``warning:`` line what a drive's gaps were, and ``iri`` reads an
estimate against its distance, not its time."""

from __future__ import annotations

import json
import logging

import numpy as np
import pyarrow.parquet as pq
import pytest
from _shared import QC_LOGGER

from modelgen.cli import main
from modelgen.estimation.estimate_files import load_estimate
from modelgen.estimation.gaps import SETTLE_S
from modelgen.fleet.batch import run_batch
from modelgen.fleet.config import BatchConfig
from modelgen.fleet.segments import MIN_VALID_SHARE
from modelgen.io.profile_text import ProfileWarning
from modelgen.metrics.iri import iri_segments


def _edit(source, target, change):
    """Copy a measurement CSV, ``change(names, rows)`` applied to its data rows in place."""
    lines = source.read_text(encoding="utf-8").splitlines()
    k = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    names, rows = lines[k].split(","), [line.split(",") for line in lines[k + 1:]]
    change(names, rows)
    target.write_text("\n".join(lines[:k] + [",".join(names)] + [",".join(r) for r in rows])
                      + "\n", encoding="utf-8")
    return target


def _nan(columns, first, count):
    def change(names, rows):
        for r in rows[first:first + count]:
            for c in columns:
                r[names.index(c)] = "nan"
    return change


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clean")
    assert main(["-q", "simulate", "--scenario", "quarter-car", "--length", "300", "--out",
                 str(folder / "qc.csv")]) == 0
    assert main(["-q", "simulate", "--scenario", "lcpc-plates", "--length", "260", "--seed",
                 "2", "--gps", "45.0,5.0,90", "--out", str(folder / "car.csv")]) == 0
    return folder


#: name -> (clean drive, channels set to NaN, first row, rows, chunk_s, whether streamed).
#: 1 kHz drives: a 1 s gap restarts the estimator, 30 ms is bridged; with chunk_s 2 the
#: pieces end at rows 2000, 4000, ...; z_d_mps is a channel the observer does not read.
LAYOUTS = {
    "every channel 1 s": ("qc.csv", ("z_u_m", "z_s_m"), 5000, 1000, 10.0, False),
    "one channel 30 ms": ("car.csv", ("z3_m",), 6000, 30, 10.0, False),
    "across a piece boundary": ("car.csv", ("z1_m", "z2_m", "z3_m", "z4_m"), 3990, 120, 2.0,
                                False),
    "at the first sample": ("qc.csv", ("z_s_m",), 0, 400, 10.0, False),
    "an unread channel": ("car.csv", ("z_d_mps",), 100, 50, 2.0, True),
    "none": ("car.csv", (), 0, 0, 2.0, True),
}


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_batch_equals_estimate_on_drives_with_gaps(clean, tmp_path, layout):
    """Streamed pieces cannot interpolate across a gap or look a wheelbase ahead, so a drive
    with a gap in a channel the observer reads is run whole: the file is ``estimate``'s, bit
    for bit (before, the streamed file bridged causally: different roads, no track fill)."""
    source, columns, first, count, chunk, streamed = LAYOUTS[layout]
    drive = _edit(clean / source, tmp_path / "drive.csv", _nan(columns, first, count))
    out = tmp_path / "batch"
    report = run_batch([drive], BatchConfig(chunk_s=chunk), out)
    assert report.failed == []
    expected = tmp_path / "estimate.csv"
    assert main(["-q", "estimate", str(drive), "--out", str(expected)]) == 0
    ours = next((out / "estimates").glob("drive-*.csv"))
    assert ours.read_bytes() == expected.read_bytes()
    assert report.streamed == int(streamed)
    header = expected.read_text().split("\ntime_s", 1)[0]
    assert ("# gaps: " in header) == (count > 0 and not streamed)


def test_summary_validity_speed_and_tracks_from_the_estimate_file(clean, tmp_path):
    """valid_share against the rows made NaN plus the settling after the restart (an
    independent mask), the IRI against modelgen.metrics over the valid rows of the
    estimate's road, the mean speed against the file's distance over time, the partial
    status below MIN_VALID_SHARE, and the track rows against their tyres."""
    drive = _edit(clean / "car.csv", tmp_path / "drive.csv",
                  _nan(("z1_m", "z2_m", "z3_m", "z4_m"), 5000, 1000))
    out, geo = tmp_path / "batch", tmp_path / "map.geojson"
    run_batch([drive], BatchConfig(), out, geojson=geo)
    rows = pq.read_table(out / "summary.parquet").to_pylist()
    est_file = next((out / "estimates").glob("drive-*.csv"))
    est, _ = load_estimate(est_file)
    n = est.time.size
    expected = np.ones(n, dtype=bool)
    expected[5000:6000 + int(round(SETTLE_S / 1e-3))] = False
    assert np.array_equal(est.valid, expected)
    d, t = est.distance, est.time
    tyres = [r for r in rows if r["kind"] == "tyre"]
    assert {r["input"] for r in tyres} == set(est.inputs)
    for j, name in enumerate(est.inputs):
        with pytest.warns(ProfileWarning, match="largest 30.02 m"):  # the bridged gap
            iri = iri_segments(d[expected], est.u[expected, j], 100.0)
        mine = [r for r in tyres if r["input"] == name]
        assert [r["segment"] for r in mine] == list(range(len(iri.iri_m_per_km)))
        assert [r["iri_m_per_km"] for r in mine] == iri.iri_m_per_km.tolist()
        for r in mine:
            inside = np.flatnonzero((d >= r["start_m"]) & (d < r["end_m"]))
            assert r["samples"] == inside.size
            assert r["valid_share"] == expected[inside].mean()
            speed = (d[inside[-1]] - d[inside[0]]) / (t[inside[-1]] - t[inside[0]])
            assert r["mean_speed_mps"] == pytest.approx(speed, rel=1e-12)
            assert r["vehicle"] == "full_car" and r["drive_start_s"] == 0.0
            low = r["valid_share"] < MIN_VALID_SHARE
            assert r["status"] == ("partial" if low else "ok")
            assert ("valid share" in r["message"]) == low
    assert any(r["status"] == "partial" for r in tyres)
    tracks = [r for r in rows if r["kind"] == "track"]
    assert sorted({r["track"] for r in tracks}) == ["left", "right"]
    for r in tracks:
        mine = [x for x in tyres if x["track"] == r["track"] and x["segment"] == r["segment"]]
        assert len(mine) == 2
        assert r["iri_m_per_km"] == pytest.approx(np.mean([x["iri_m_per_km"] for x in mine]),
                                                  rel=1e-15)
        assert r["valid_share"] == mine[0]["valid_share"]
    features = json.loads(geo.read_text())["features"]
    assert len(features) == len({r["segment"] for r in tyres})
    for f in features:
        props = f["properties"]
        mine = [r for r in tracks if r["segment"] == props["segment"]]
        assert props["valid_share"] == mine[0]["valid_share"]
        assert props["status"] == mine[0]["status"] and props["vehicle"] == "full_car"
        for r in mine:
            assert props[f"iri_{r['track']}_m_per_km"] == r["iri_m_per_km"]


def _warnings(caplog):
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]


def test_one_warning_line_per_drive_with_gaps(clean, tmp_path, caplog):
    """estimate and batch: one ``warning:`` line per drive with gaps, naming the drive, the
    number and total length of the gaps and the restarts; none for a clean drive."""
    gap = _edit(clean / "qc.csv", tmp_path / "gap.csv",
                _nan(("z_u_m", "z_s_m"), 5000, 1000))
    two = _edit(gap, tmp_path / "two.csv", _nan(("z_u_m",), 9000, 20))
    caplog.set_level(logging.INFO, logger="modelgen")
    assert main(["estimate", str(gap), "--out", str(tmp_path / "e.csv")]) == 0
    lines = _warnings(caplog)
    assert len(lines) == 1 and lines[0].startswith(f"modelgen estimate: warning: {gap}: ")
    assert "1 gap(s) in the channels, 1.000 s in all" in lines[0]
    assert "1 restart(s) of the estimator at 6 s from the start" in lines[0]
    caplog.clear()
    assert main(["estimate", str(clean / "qc.csv"), "--out", str(tmp_path / "c.csv")]) == 0
    assert _warnings(caplog) == []
    caplog.clear()
    assert main(["batch", str(gap), str(two), str(clean / "qc.csv"), "--out",
                 str(tmp_path / "batch"), "--workers", "1"]) == 0
    lines = _warnings(caplog)
    assert len(lines) == 2
    assert lines[0].startswith("modelgen batch: warning: gap.csv: 1 gap(s)")
    assert lines[1].startswith("modelgen batch: warning: two.csv: 2 gap(s) in the channels, "
                               "1.020 s in all")
    assert "1 restart(s)" in lines[1]


def test_iri_of_an_estimate_reads_its_distance(clean, tmp_path, capsys, caplog):
    """``modelgen iri EST --column road_..._m`` is modelgen.metrics' IRI of the road against
    distance_m (the old reading, against time_s, is far off); with gaps it skips the rows the
    estimate marks not valid and says so; a file with time but no distance is refused."""
    est_file = tmp_path / "e.csv"
    assert main(["-q", "estimate", str(clean / "qc.csv"), "--out", str(est_file)]) == 0
    est, _ = load_estimate(est_file)
    capsys.readouterr()
    assert main(["iri", str(est_file), "--column", "road_wheel_m", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    right = iri_segments(est.distance, est.u[:, 0], 100.0)
    assert [s["iri_m_per_km"] for s in got["segments"]] == right.iri_m_per_km.tolist()
    assert got["segments"][-1]["end_m"] == pytest.approx(est.distance[-1])
    wrong = iri_segments(est.time, est.u[:, 0], 5.0)  # the old reading: time as metres
    assert abs(wrong.overall_m_per_km - got["iri_m_per_km"]) > 0.1 * got["iri_m_per_km"]

    gap = _edit(clean / "qc.csv", tmp_path / "gap.csv", _nan(("z_s_m",), 5000, 1000))
    gap_est = tmp_path / "ge.csv"
    assert main(["-q", "estimate", str(gap), "--out", str(gap_est)]) == 0
    est, _ = load_estimate(gap_est)
    caplog.clear()
    capsys.readouterr()
    assert main(["iri", str(gap_est), "--column", "road_wheel_m", "--json"]) == 0
    valid = est.valid
    assert valid is not None and (~valid).sum() == 1500
    with pytest.warns(ProfileWarning, match="exceed 0.25 m"):
        right = iri_segments(est.distance[valid], est.u[valid, 0], 100.0)
    got = json.loads(capsys.readouterr().out)
    assert [s["iri_m_per_km"] for s in got["segments"]] == right.iri_m_per_km.tolist()
    assert any("1500 of 15001 rows skipped: 1500 the estimate marks not valid" in w
               for w in _warnings(caplog))

    timed = tmp_path / "timed.csv"
    timed.write_text("time_s,left_m,right_m\n" + "".join(f"{k / 100},0.001,0.002\n"
                                                         for k in range(2000)))
    assert main(["iri", str(timed), "--column", "left_m"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "column 'time_s' is time, not distance" in err[0]
    assert "time_s, left_m, right_m" in err[0] and "distance_m" in err[0]


def test_iri_skips_a_standstill(tmp_path, capsys, caplog):
    """Rows where a recording's distance does not advance (a stop) are skipped with a
    warning: the IRI is that of the moving rows (before: a refusal on repeated distances)."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 60.0, 0.01)
    v = np.where((t > 20) & (t < 30), 0.0, 15.0)
    d = np.concatenate([[0.0], np.cumsum(v[1:] * 0.01)])
    z = np.cumsum(rng.normal(0.0, 3e-4, t.size))
    path = tmp_path / "rec.csv"
    path.write_text("time_s,distance_m,road_m\n" + "".join(
        f"{a!r},{b!r},{c!r}\n" for a, b, c in zip(t.tolist(), d.tolist(), z.tolist(), strict=True)))
    moving = np.concatenate([[True], np.diff(d) > 0])
    caplog.set_level(logging.INFO, logger="modelgen")
    assert main(["iri", str(path), "--column", "road_m", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    right = iri_segments(d[moving], z[moving], 100.0)
    assert got["iri_m_per_km"] == right.overall_m_per_km
    assert any(f"{int((~moving).sum())} where the distance does not advance" in w
               for w in _warnings(caplog))


def test_batch_equals_estimate_on_a_logger_file(tmp_path, caplog):
    """A logger's own layout (time in ms, speed in km/h, heights in mm) read through the
    sensor file: ``batch --sensors`` loads it whole through load_recording and writes
    ``estimate --sensors``'s file byte for byte; a standstill the recording marks not valid
    gets the warning line in both."""
    toml = tmp_path / "logger.toml"
    toml.write_text(QC_LOGGER, encoding="utf-8")
    drive = tmp_path / "log.csv"
    assert main(["-q", "simulate", "--vehicle", "quarter_car", "--speed", "36", "--length",
                 "200", "--rate", "500", "--seed", "4", "--sensors", str(toml), "--out",
                 str(drive)]) == 0

    def stop(names, rows):  # the speed column reads 0 km/h from 6 s to 9 s
        j, t = names.index("VehSpd"), names.index("Time [ms]")
        for r in rows:
            if 6000.0 <= float(r[t]) < 9000.0:
                r[j] = "0"

    stopped = _edit(drive, tmp_path / "stopped.csv", stop)
    caplog.set_level(logging.INFO, logger="modelgen")
    for source in (drive, stopped):
        caplog.clear()
        expected = tmp_path / f"{source.stem}.est.csv"
        assert main(["estimate", str(source), "--sensors", str(toml), "--out",
                     str(expected)]) == 0
        warned = _warnings(caplog)
        out = tmp_path / f"batch-{source.stem}"
        report = run_batch([source], BatchConfig(sensors=str(toml)), out)
        assert report.failed == [] and report.streamed == 0
        ours = next((out / "estimates").glob(f"{source.stem}-*.csv"))
        assert ours.read_bytes() == expected.read_bytes()
        assert "\n# recording: {" in expected.read_text()
        if source is stopped:
            assert len(warned) == 1 and "1 standstill stretch(es) marked not valid" in warned[0]
            assert report.warnings and "standstill" in report.warnings[0][1]
        else:
            assert warned == [] and report.warnings == []


def test_a_baselines_gaps_reach_the_summary_and_iri(clean, tmp_path):
    """akf-rts only interpolates across a gap: its header lists the rows that were missing,
    batch equals estimate byte for byte, the summary's valid_share is the share of rows not
    made NaN, and its IRI is that of the other rows."""
    drive = _edit(clean / "qc.csv", tmp_path / "drive.csv", _nan(("z_s_m",), 5000, 1000))
    out = tmp_path / "batch"
    report = run_batch([drive], BatchConfig(estimator="akf-rts"), out)
    assert report.failed == [] and "1 gap(s) in the channels, 1.000 s" in report.warnings[0][1]
    expected = tmp_path / "estimate.csv"
    assert main(["-q", "estimate", str(drive), "--estimator", "akf-rts", "--out",
                 str(expected)]) == 0
    assert next((out / "estimates").glob("drive-*.csv")).read_bytes() == expected.read_bytes()
    text = expected.read_text()
    assert '"invalid_runs":[[5000,6000]]' in text
    body = [line for line in text.splitlines() if not line.startswith("#")]
    assert body[0].startswith("time_s,distance_m,road_wheel_m")
    data = np.array([[float(v) for v in line.split(",")[1:3]] for line in body[1:]])
    d, u = data[:, 0], data[:, 1]
    mask = np.ones(d.size, dtype=bool)
    mask[5000:6000] = False
    rows = [r for r in pq.read_table(out / "summary.parquet").to_pylist()
            if r["kind"] == "tyre"]
    with pytest.warns(ProfileWarning, match="exceed 0.25 m"):
        iri = iri_segments(d[mask], u[mask], 100.0)
    assert [r["iri_m_per_km"] for r in rows] == iri.iri_m_per_km.tolist()
    assert [r["valid_share"] for r in rows] == [1.0, 0.8, 1.0]


def test_the_drive_start_of_an_iso8601_logger_file(tmp_path):
    """A logger writing ISO 8601 stamps: every summary row carries the first stamp as the
    drive's start (and 0 s on its time base)."""
    toml = tmp_path / "iso.toml"
    toml.write_text(QC_LOGGER.replace('unit = "ms"', 'unit = "iso8601"')
                    .replace("Time [ms]", "Stamp"), encoding="utf-8")
    drive = tmp_path / "iso.csv"
    assert main(["-q", "simulate", "--vehicle", "quarter_car", "--speed", "36", "--length",
                 "120", "--rate", "500", "--sensors", str(toml), "--out", str(drive)]) == 0
    first = next(line for line in drive.read_text().splitlines()
                 if line[:1].isdigit()).split(",")[0]
    run_batch([drive], BatchConfig(sensors=str(toml)), tmp_path / "batch")
    rows = pq.read_table(tmp_path / "batch" / "summary.parquet").to_pylist()
    assert rows and all(r["drive_start_s"] == 0.0 for r in rows)
    starts = {r["drive_start"] for r in rows}
    assert len(starts) == 1
    assert np.datetime64(first.rstrip("Z")) == np.datetime64(starts.pop()[:19])


@pytest.mark.parametrize("stamps", ["rounded to 1 us", "jittered 20 us"])
def test_batch_equals_estimate_on_stamps_a_logger_writes(tmp_path, stamps):
    """A 1652 Hz drive whose time stamps are rounded to the microsecond (accepted as uniform)
    or jittered beyond the tolerance (resampled): batch reads it as estimate does, so the
    files are the same bytes."""
    drive = tmp_path / "r.csv"
    assert main(["-q", "simulate", "--scenario", "quarter-car", "--length", "150", "--rate",
                 "1652", "--out", str(drive)]) == 0
    rng = np.random.default_rng(5)

    def restamp(names, rows):
        for r in rows:
            t = float(r[0])
            r[0] = f"{t:.6f}" if stamps.startswith("rounded") else \
                repr(t + float(rng.uniform(-2e-5, 2e-5)))

    edited = _edit(drive, tmp_path / "stamped.csv", restamp)
    out = tmp_path / "batch"
    report = run_batch([edited], BatchConfig(), out)
    assert report.failed == []
    expected = tmp_path / "estimate.csv"
    assert main(["-q", "estimate", str(edited), "--out", str(expected)]) == 0
    assert next((out / "estimates").glob("stamped-*.csv")).read_bytes() == \
        expected.read_bytes()
