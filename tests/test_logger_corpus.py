"""Logger files as they come (issue 30's goals), on the corpus of ``tests/logger_corpus.py``.

Each logger file is estimated by ``modelgen estimate FILE --sensors FILE.toml`` with no renaming,
by akf-rts and by the best observer for its sensors (sta-implicit: on the clean base drive 0.160
mm against hosm-implicit's 0.643 mm, akf-rts 0.130 mm), and scored against the true road of the
same drive's clean modelgen-format file: the band-passed (0.5-50 m) RMS error may be at most
:data:`RATIO` times the clean file's with the same estimator, and the correlation at most
:data:`CORR_LOSS` below the clean file's. The reference is the simulator's truth; the clean
file's error is the bar, since a logger's layout (units, clock, rates, filters, mounting) is to
cost no accuracy beyond what it destroys. A file that may be refused (the truncated last line)
must then be refused in one line naming the fix, exit 1, nothing written at ``--out``. ``batch``
must write every corpus file's estimate byte for byte as ``estimate`` does.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from modelgen.cli import main

sys.path.insert(0, str(Path(__file__).parent))
import logger_corpus as lc  # noqa: E402

RATIO = 1.2  #: the goal: within 1.2x the clean file's band-passed error
#: Correlation may drop by at most this below the clean file's (0.999+ on these drives: a loss
#: of 0.005 is a visibly wrong stretch, e.g. a 1 s gap filled with zeros).
CORR_LOSS = 0.005


@pytest.fixture(scope="session")
def corpus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logger-corpus")
    return {f.kind: f for f in lc.generate(folder)}


@pytest.fixture(scope="session")
def clean_scores(corpus, tmp_path_factory):
    """(drive, estimator) -> Accuracy of the clean file's estimate, computed on first use."""
    folder = tmp_path_factory.mktemp("clean-estimates")
    cache = {}

    def get(f, estimator):
        key = (f.drive, estimator)
        if key not in cache:
            out = folder / f"{f.drive}-{estimator}.csv"
            assert main(lc.estimate_args(f.clean, estimator, out, None, f.vehicle,
                                         f.params)) == 0
            cache[key] = lc.score(out, f.clean)
        return cache[key]

    return get


def _estimate(f, estimator, out, capsys):
    capsys.readouterr()
    code = main(lc.estimate_args(f.path, estimator, out, f.sensors, f.vehicle, f.params))
    return code, capsys.readouterr().err


def test_corpus_has_the_kinds_the_issue_names(corpus):
    assert len(corpus) >= 12
    for kind in ("units", "time-ms", "time-us", "time-iso", "rounded", "jittered", "speed-10hz",
                 "gps", "tilted", "ac-coupled", "elliptic", "gaps", "standstill", "truncated",
                 "mdf4", "full-car"):
        assert Path(corpus[kind].path).is_file() and Path(corpus[kind].sensors).is_file()


def test_corpus_files_carry_what_they_claim(corpus):
    """The generator's own check: the files hold the units and clocks they are said to."""
    import numpy as np

    from modelgen.io.csv import read_measurement_csv

    clean = read_measurement_csv(corpus["units"].clean)
    lines = Path(corpus["units"].path).read_text().splitlines()
    assert lines[0] == "Time [s],AccZ Body [g],Defl [mm],VehSpd [km/h]"
    row = lines[1001].split(",")
    k = 1000
    assert float(row[1]) * lc.G == pytest.approx(clean.columns[lc.ACC][k], rel=1e-8, abs=1e-9)
    assert float(row[2]) / 1e3 == pytest.approx(clean.columns[lc.DEFL][k], rel=1e-8, abs=1e-12)
    assert float(row[3]) / 3.6 == pytest.approx(clean.columns["speed_mps"][k], rel=1e-9)
    rounded = np.loadtxt(corpus["rounded"].path, delimiter=",", skiprows=1, usecols=0)
    assert set(np.round(np.diff(rounded[:100]), 6)) == {0.000605, 0.000606}
    # the tilted unit's reading, rotated back, is gravity plus the vertical channel
    tilted = np.loadtxt(corpus["tilted"].path, delimiter=",", skiprows=1, usecols=(1, 2, 3))
    vehicle = tilted * lc.G @ lc.tilt_rotation().T
    braking = read_measurement_csv(corpus["tilted"].clean).columns[lc.ACC]
    np.testing.assert_allclose(vehicle[:, 2] - lc.G, braking, atol=1e-7)
    assert Path(corpus["truncated"].path).read_bytes()[-1:] != b"\n"


def _cases():
    return [pytest.param(k, e) for k in lc.KINDS for e in lc.kind_estimators(k)]


@pytest.mark.parametrize(("kind", "estimator"), _cases())
def test_logger_file_estimates_like_its_clean_file(corpus, clean_scores, kind, estimator,
                                                    tmp_path, capsys):
    f = corpus[kind]
    out = tmp_path / "est.csv"
    code, err = _estimate(f, estimator, out, capsys)
    if code != 0 and f.expect == "estimate-or-refuse":
        lines = err.strip().splitlines()
        assert code == 1 and len(lines) == 1, err
        assert f.refusal in lines[0] and Path(f.path).name in lines[0], lines[0]
        assert not out.exists()
        return
    assert code == 0, f"{kind}: {err.strip()}"
    if kind == "truncated":  # accepted: the estimate says which line it dropped
        from modelgen.io.csv import read_measurement_csv
        from modelgen.io.metadata import decode_metadata

        recording = decode_metadata(read_measurement_csv(out).metadata)["recording"]
        lines = Path(f.path).read_text().count("\n") + 1
        assert recording.get("truncated_line") == lines, recording
    ref = clean_scores(f, estimator)
    got = lc.score(out, f.clean, f.axis)
    assert got.rms_mm <= RATIO * ref.rms_mm, (kind, estimator, got.rms_mm, ref.rms_mm)
    assert got.corr >= ref.corr - CORR_LOSS, (kind, estimator, got.corr, ref.corr)


@pytest.mark.parametrize("kind", list(lc.KINDS))
def test_batch_writes_what_estimate_writes(corpus, kind, tmp_path, capsys):
    f = corpus[kind]
    one = tmp_path / "one.csv"
    estimator = f.estimators[-1]  # an observer where it is scored (streamed when it can be)
    code, err = _estimate(f, estimator, one, capsys)
    batch = ["batch", f.path, "--sensors", f.sensors, "--vehicle", f.vehicle, "--params",
             f.params, "--estimator", estimator, "--out", str(tmp_path / "batch"), "--quiet"]
    if code != 0:
        assert main(batch) == 1  # a failed drive: the batch says so
        return
    main(batch)
    written = list((tmp_path / "batch" / "estimates").glob(f"{Path(f.path).stem}-*.csv"))
    assert len(written) == 1, capsys.readouterr().err
    assert written[0].read_bytes() == one.read_bytes()


def test_gps_distance_within_the_fixes_noise(corpus, tmp_path, capsys):
    """GPS-only speed: the distance from the 5 Hz fixes (0.1 m noise per axis) stays within
    twice the fixes' noise of the true distance, the speed within 2 % at every sample (the
    smoothing's residual; the road's 0.5 m waves are placed to that precision: scored by time
    in the test above, by distance in the table)."""
    import numpy as np

    from modelgen.io.csv import read_measurement_csv

    f = corpus["gps"]
    out = tmp_path / "est.csv"
    code, err = _estimate(f, "sta", out, capsys)
    assert code == 0, err
    est, clean = read_measurement_csv(out), read_measurement_csv(f.clean)
    error = est.columns["distance_m"] - clean.columns["distance_m"]
    assert np.max(np.abs(error)) <= 2 * lc.GPS_SIGMA_M, np.max(np.abs(error))
    speed = np.gradient(est.columns["distance_m"], est.time)
    assert np.max(np.abs(speed / clean.columns["speed_mps"] - 1)) <= 0.02


def test_a_sensor_file_naming_an_absent_column_is_refused(corpus, tmp_path, capsys):
    """The contract of bad input: one line naming the column and the file's columns, exit 1,
    nothing written."""
    f = corpus["units"]
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(f.sensors).read_text().replace('"AccZ Body [g]"', '"AccZ FL"'))
    out = tmp_path / "est.csv"
    capsys.readouterr()
    assert main(lc.estimate_args(f.path, "sta", out, bad)) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "AccZ FL" in lines[0] and "AccZ Body [g]" in lines[0], lines
    assert not out.exists()


def test_a_logger_mdf4_without_its_sensor_file_is_refused(corpus, tmp_path, capsys):
    """An MDF4 file whose channels carry no unit suffix, read without its sensor file: one line
    naming its channels and --sensors (was an IndexError traceback from the MDF reader)."""
    out = tmp_path / "est.csv"
    capsys.readouterr()
    assert main(lc.estimate_args(corpus["mdf4"].path, "sta", out)) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "AccZ, Defl, VehSpd" in lines[0] and "--sensors" in lines[0]
    assert not out.exists()


def _broken_units(corpus, tmp_path, what):
    """A copy of the ``units`` file and its sensor file, broken one way: (csv, toml, word the
    one-line refusal must contain)."""
    f = corpus["units"]
    text, toml = Path(f.path).read_text(), Path(f.sensors).read_text()
    if what == "gravity":  # the reading still carries +1 g, declared removed
        lines = text.splitlines()
        rows = [r.split(",") for r in lines[1:]]
        for r in rows:
            r[1] = repr(float(r[1]) + 1.0)
        text = "\n".join([lines[0], *(",".join(r) for r in rows)]) + "\n"
        word = "gravity"
    elif what == "unit":  # an acceleration said to be in mm
        toml = toml.replace('unit = "g"', 'unit = "mm"')
        word = "unit"
    elif what == "time-unit":
        toml = toml.replace('unit = "s"', 'unit = "minutes"')
        word = "unit"
    elif what == "backwards":  # two rows swapped: time not increasing
        lines = text.splitlines()
        lines[500], lines[501] = lines[501], lines[500]
        text = "\n".join(lines) + "\n"
        word = "increasing"
    elif what == "text-cell":
        lines = text.splitlines()
        lines[700] = lines[700].replace(",", ",x", 1)
        text = "\n".join(lines) + "\n"
        word = "line"
    else:
        raise ValueError(what)
    csv, sensors = tmp_path / "broken.csv", tmp_path / "broken.csv.toml"
    csv.write_text(text)
    sensors.write_text(toml)
    return csv, sensors, word


@pytest.mark.parametrize("what", ["gravity", "unit", "time-unit", "backwards", "text-cell"])
def test_broken_logger_files_keep_the_contract(corpus, tmp_path, capsys, caplog, what):
    """Bad input: one line naming the file and what is wrong, exit 1, nothing written, no
    progress line before it."""
    csv, sensors, word = _broken_units(corpus, tmp_path, what)
    out = tmp_path / "est.csv"
    capsys.readouterr()
    caplog.clear()
    assert main(lc.estimate_args(csv, "sta", out, sensors)) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert "broken.csv" in lines[0] and word in lines[0].lower(), lines[0]
    assert not out.exists()
    assert not [r for r in caplog.records if "wrote" in r.getMessage()]


@pytest.mark.parametrize("kind", ["units", "mdf4", "tilted"])
def test_sensor_gap_of_a_logger_file_is_its_clean_file_s(corpus, kind, tmp_path, capsys):
    """``estimate --score`` drives the model over the estimated road and compares it with the
    channels: on a logger's file it must compare the channels in SI, as on the clean file
    (the same signals through unit conversions and 10-digit text, the three-axis vertical
    recovered from the rotation: within 1 % per channel; the raw g or mm would be off by
    orders of magnitude)."""
    from modelgen.io.csv import read_measurement_csv
    from modelgen.io.metadata import decode_metadata

    f = corpus[kind]
    gaps = []
    for path, sensors in ((f.path, f.sensors), (f.clean, None)):
        out = tmp_path / f"{Path(path).stem}.csv"
        args = [*lc.estimate_args(path, "sta", out, sensors, f.vehicle, f.params), "--score"]
        assert main(args) == 0, capsys.readouterr().err
        gaps.append(decode_metadata(read_measurement_csv(out).metadata)["sensor_gap"])
    logger, clean = gaps
    assert set(logger["channels"]) == set(clean["channels"])
    for name, ref in clean["channels"].items():
        assert logger["channels"][name]["rms"] == pytest.approx(ref["rms"], rel=0.01), name


#: Road seed offsets the ``gaps`` kind is also scored at (:func:`logger_corpus.generate`), so
#: that its ratio cannot hold on one lucky road only. Measured (akf-rts / sta-implicit, x the
#: clean file's band-passed error) with ``python tests/logger_corpus.py DIR --table --kinds
#: gaps --seed-offset N``: offset 0 1.11 / 1.15, 100 1.54 / 1.32, 200 3.76 / 3.25, 300 2.20 /
#: 1.90, 400 2.51 / 2.26. The 0.5 s accelerometer gap alone (filled from the deflection) is
#: 0.99x on every offset; the error is the 1 s gap in every channel: each piece's double
#: integral is drift high-passed on its own, and near the piece's end that high-pass does not
#: know the long waves' continuation (the body height off by up to 11 mm at the start of the
#: not-valid margin on offset 200), see docs/robustness.md. Not reached yet: strict xfail, so
#: the day a design reaches it the marker must go.
GAP_SEED_OFFSETS = (100, 200)


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="a gap in every channel: 1.3-3.8x the clean file's error on other "
                   "roads (docs/robustness.md)")
@pytest.mark.parametrize("offset", GAP_SEED_OFFSETS)
def test_gaps_kind_within_the_ratio_on_other_roads(offset, tmp_path, capsys):
    f, = lc.generate(tmp_path, ["gaps"], seed_offset=offset)
    ratios = []
    for estimator in lc.kind_estimators("gaps"):
        clean_out, out = tmp_path / f"clean-{estimator}.csv", tmp_path / f"{estimator}.csv"
        assert main(lc.estimate_args(f.clean, estimator, clean_out, None, f.vehicle,
                                     f.params)) == 0
        code, err = _estimate(f, estimator, out, capsys)
        assert code == 0, err
        ratios.append(lc.score(out, f.clean).rms_mm / lc.score(clean_out, f.clean).rms_mm)
    assert max(ratios) <= RATIO, (offset, ratios)
