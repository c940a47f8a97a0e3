"""Tests of ``modelgen iri`` / ``modelgen psd`` and the profile reader
(:mod:`modelgen.io.profile_text`).

The commands' outputs are checked value by value against the Python API (to the printed
precision for the text tables), not by looking for substrings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _shared import data_file

from modelgen.cli import main
from modelgen.errors import DataError, SpecError
from modelgen.io.profile_text import ProfileWarning, read_profile
from modelgen.metrics import spectrum
from modelgen.metrics.iri import iri_segments


def road(n=2001, spacing=0.25, seed=0):
    x = np.arange(n) * spacing
    return x, 100.0 + 0.01 * x + np.cumsum(np.random.default_rng(seed).normal(0, 1e-3, n))


def write(path: Path, x, z, header=None, sep=" ", comment=True) -> Path:
    lines = ["# test profile", "# distance m, elevation m"] if comment else []
    if header:
        lines.append(header)
    lines += [f"{a:.4f}{sep}{b:.6f}" for a, b in zip(x, z, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def iri_table(out: str, expected) -> None:
    """The text output of ``modelgen iri`` is the API's result, row by row as printed."""
    lines = out.splitlines()
    assert lines[1].split() == ["start_m", "end_m", "iri_m_per_km"]
    assert lines[2:-1] == [f"{a:12.3f} {b:12.3f} {v:13.5f}" for a, b, v in
                           zip(expected.start_m, expected.end_m, expected.iri_m_per_km,
                               strict=True)]
    assert lines[-1] == f"{'all':>12} {'':>12} {expected.overall_m_per_km:13.5f}"


def warnings_of(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]


# ---------------------------------------------------------------- modelgen iri

def test_iri_json_matches_the_api(tmp_path, capsys):
    x, z = road()
    path = write(tmp_path / "p.csv", x, z, header="distance_m,elevation_m", sep=",")
    code, out, _ = run(capsys, "iri", str(path), "--segment", "100", "--json")
    assert code == 0
    doc = json.loads(out)
    expected = iri_segments(x, np.round(z, 6), 100.0)
    assert [s["start_m"] for s in doc["segments"]] == list(expected.start_m)
    assert [s["end_m"] for s in doc["segments"]] == list(expected.end_m)
    np.testing.assert_allclose([s["iri_m_per_km"] for s in doc["segments"]],
                               expected.iri_m_per_km, rtol=1e-12)
    assert doc["iri_m_per_km"] == pytest.approx(expected.overall_m_per_km, rel=1e-12)


def test_iri_text_with_start_and_step(tmp_path, capsys):
    x, z = road()
    path = write(tmp_path / "p.txt", x, z)
    code, out, _ = run(capsys, "iri", str(path), "--segment", "20", "--start", "10",
                       "--step", "10")
    assert code == 0
    expected = iri_segments(x, np.round(z, 6), 20.0, start=10.0, step=10.0)
    assert out.splitlines()[0] == (f"# {path}: column 2, 2001 samples, 0 to 500 m; moving "
                                   "average off, samples integration")
    assert (expected.moving_average, expected.integration) == (False, "samples")
    rows = [line.split() for line in out.splitlines()[2:-1]]
    assert len(rows) == 48 and float(rows[0][0]) == 10.0 and float(rows[1][0]) == 20.0
    assert [(float(a), float(b)) for a, b, _ in rows] == [(10.0 * k, 10.0 * k + 20.0)
                                                          for k in range(1, 49)]
    iri_table(out, expected)


def test_iri_profile_1_as_published(capsys):
    path = data_file("iri/profile_1.txt")
    code, out, _ = run(capsys, "iri", str(path), "--integration", "samples", "--json")
    assert code == 0
    values = [s["iri_m_per_km"] for s in json.loads(out)["segments"]]
    np.testing.assert_allclose(values, [3.29852, 2.44211, 3.55511, 4.08554, 2.70789], atol=1e-4)


def test_iri_sparse_profile_warns(tmp_path, capsys, caplog):
    x, z = road(n=801, spacing=0.5)
    code, out, _ = run(capsys, "iri", str(write(tmp_path / "p.txt", x, z)))
    assert code == 0
    assert warnings_of(caplog) == [
        "modelgen iri: warning: 800 of 800 sample intervals exceed 0.25 m (largest 0.5 m): "
        "ASTM E1926 assumes profiles sampled at 0.25 m or finer, so short waves are missed and "
        "the IRI is less accurate"]
    with pytest.warns(ProfileWarning, match="800 of 800 sample intervals exceed 0.25 m"):
        expected = iri_segments(x, np.round(z, 6), 100.0)
    iri_table(out, expected)  # computed all the same


def test_iri_column_choice_and_millimetres(tmp_path, capsys, caplog):
    x, z = road()
    lines = ["distance left_mm right_mm"] + [f"{a} {1000 * b:.3f} {1000 * b + 1:.3f}"
                                             for a, b in zip(x, z, strict=True)]
    path = tmp_path / "two.txt"
    path.write_text("\n".join(lines))
    code, _, err = run(capsys, "iri", str(path))
    assert code == 1
    assert err == (f"modelgen iri: error: {path}: 3 columns; a profile file has two (distance "
                   "m, elevation m), or choose the elevation column by name or number "
                   "(--column) among ['left_mm', 'right_mm']\n")
    code, out, _ = run(capsys, "iri", str(path), "--column", "left_mm", "--json")
    assert code == 0
    assert warnings_of(caplog) == [
        f"modelgen iri: warning: {path}: elevations change by a median of more than 0.5 m per "
        "metre of distance, which looks like millimetres; read with units='mm' (--units mm) if "
        "so"]
    # read as metres all the same (the warning only warns): the IRI of the numbers in the file
    as_metres = iri_segments(x, np.round(1000 * z, 3), 100.0).overall_m_per_km
    assert json.loads(out)["iri_m_per_km"] == pytest.approx(as_metres, rel=1e-9)
    caplog.clear()
    code, out, _ = run(capsys, "iri", str(path), "--column", "3", "--units", "mm", "--json")
    assert code == 0 and warnings_of(caplog) == []
    expected = iri_segments(x, np.round(1000 * z, 3) / 1000 + 1e-3, 100.0).overall_m_per_km
    assert json.loads(out)["iri_m_per_km"] == pytest.approx(expected, rel=1e-9)


BAD_FILES = {
    "empty": ("", "no data rows"),
    "comments only": ("# nothing\n\n# here\n", "no data rows"),
    "header only": ("distance elevation\n", "no data rows"),
    "one column": ("0\n1\n2\n", "1 columns; a profile file has two"),
    "ragged": ("0 1\n0.25 1\n0.5 1 2\n", "line 3: expected 2 columns, found 3"),
    "text in data": ("0 1\n0.25 x\n", "line 2: cannot read 'x'"),
    "two headers": ("a b\nc d\n0 1\n", "line 2: cannot read 'c'"),
    "nan": ("# c\n0 1\n0.25 nan\n0.5 1\n", "line 3: elevation is nan"),
    "duplicate": ("0 1\n0.25 1\n0.25 1\n", "line 3: distance 0.25 m repeats"),
    "unsorted": ("0 1\n0.5 1\n0.25 1\n", "line 3: distance 0.25 m is below 0.5 m on line 2"),
    "short": ("".join(f"{0.25 * i} 0\n" for i in range(30)), "at least 11 m"),
    "shorter than a segment": ("".join(f"{0.25 * i} 0\n" for i in range(200)),
                               "shorter than one 100.0 m segment"),
}


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_iri_bad_files_fail_with_one_line(tmp_path, capsys, name):
    text, message = BAD_FILES[name]
    path = tmp_path / "bad.txt"
    path.write_text(text)
    code, out, err = run(capsys, "iri", str(path))
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and err.startswith("modelgen iri: error: ")
    assert message in err
    if "line" in message or "no data" in message or "columns" in message:
        assert str(path) in err


def test_iri_missing_file_and_bad_usage(tmp_path, capsys):
    code, out, err = run(capsys, "iri", str(tmp_path / "absent.txt"))
    assert code == 1 and out == ""
    assert err == ("modelgen iri: error: [Errno 2] No such file or directory: "
                   f"{str(tmp_path / 'absent.txt')!r}\n")
    for argv in (["iri"], ["iri", "p.txt", "--segment", "abc"], ["iri", "p.txt", "--units", "km"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    capsys.readouterr()


def test_iri_bad_option_values_exit_1(tmp_path, capsys):
    x, z = road()
    path = write(tmp_path / "p.txt", x, z)
    code, out, err = run(capsys, "iri", str(path), "--segment", "-5")
    assert code == 1 and out == ""
    assert err == "modelgen iri: error: segment length and step must be positive, got -5.0 m, " \
        "-5.0 m\n"


# ---------------------------------------------------------------- modelgen psd

def iso_road(gd_n0, length=1000.0, dx=0.05, seed=3):
    count = int(round(length / dx))
    n = np.arange(count // 2 + 1) / length
    band = (n >= 0.011) & (n <= 2.83)
    amp = np.zeros(n.size)
    amp[band] = np.sqrt(2.0 * gd_n0 * (n[band] / 0.1) ** -2 / length)
    phase = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, n.size)
    return np.arange(count) * dx, np.fft.irfft(amp * np.exp(1j * phase) * count / 2, n=count)


def psd_of(x, z, bands="po-mo-go"):
    """What ``modelgen psd`` computes, by the API: the ISO 8608 fit and the band energies."""
    fit = spectrum.fit_iso8608(spectrum.displacement_psd(x, z))
    return fit, spectrum.waveband_energies(x, z, bands)


def check_psd_json(doc, fit, energies, bands="po-mo-go"):
    assert doc["gd_n0_m3"] == pytest.approx(fit.gd_n0, rel=1e-12)
    assert doc["iso8608_class"] == fit.iso_class
    assert doc["waviness"] == fit.waviness == 2.0
    assert doc["n0_cycles_per_m"] == 0.1 and doc["fit_band_cycles_per_m"] == list(fit.band)
    np.testing.assert_allclose([b["centre_cycles_per_m"] for b in doc["octave_bands"]],
                               fit.octave_centres, rtol=1e-15)
    np.testing.assert_allclose([b["psd_m3"] for b in doc["octave_bands"]], fit.octave_psd,
                               rtol=1e-12)
    assert [(b["name"], b["min_m"], b["max_m"]) for b in doc["wavebands"]] == \
        list(spectrum.WAVEBANDS[bands])
    np.testing.assert_allclose([b["energy_m2"] for b in doc["wavebands"]],
                               list(energies.values()), rtol=1e-12)
    np.testing.assert_allclose([b["rms_m"] for b in doc["wavebands"]],
                               np.sqrt(list(energies.values())), rtol=1e-12)


def test_psd_json(tmp_path, capsys):
    x, z = iso_road(256e-6)
    path = write(tmp_path / "road.txt", x, z)
    code, out, _ = run(capsys, "psd", str(path), "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["iso8608_class"] == "C"
    assert doc["gd_n0_m3"] == pytest.approx(256e-6, rel=0.15)
    assert [b["name"] for b in doc["wavebands"]] == ["PO", "MO", "GO"]
    assert len(doc["octave_bands"]) == 9
    check_psd_json(doc, *psd_of(x, np.round(z, 6)))
    code, out, _ = run(capsys, "psd", str(path), "--bands", "lcpc")
    assert code == 0
    fit, energies = psd_of(x, np.round(z, 6), "lcpc")
    lines = out.splitlines()
    assert lines[0] == f"# {path}: column 2, 20000 samples at 0.05 m"
    assert lines[1] == (f"ISO 8608: Gd(n0 = 0.1 cycles/m) = {fit.gd_n0 * 1e6:.4g}e-6 m^3, "
                        "w = 2, class C")
    assert lines[3:12] == [f"{c:27.4f} {g:12.4g}"
                           for c, g in zip(fit.octave_centres, fit.octave_psd, strict=True)]
    # the LCPC preset: 1-3.3-13-40 m
    assert [line.split()[:3] for line in lines[13:]] == [["PO", "1", "3.3"], ["MO", "3.3", "13"],
                                                         ["GO", "13", "40"]]
    assert lines[13:] == [f"{k:>6} {a:7.3g} {b:7.3g} {energies[k]:12.4g} "
                          f"{1e3 * energies[k] ** 0.5:9.4g}"
                          for k, a, b in spectrum.WAVEBANDS["lcpc"]]


def test_psd_irregular_profile_is_resampled_with_a_warning(tmp_path, capsys, caplog):
    x, z = iso_road(64e-6)
    keep = np.sort(np.random.default_rng(1).choice(x.size, x.size // 2, replace=False))
    path = write(tmp_path / "irregular.txt", x[keep], z[keep])
    code, out, _ = run(capsys, "psd", str(path), "--json")
    assert code == 0
    assert warnings_of(caplog) == [f"modelgen psd: warning: {path}: irregular sampling, "
                                   "interpolated linearly at the mean spacing 0.1 m"]
    doc = json.loads(out)
    assert doc["iso8608_class"] in ("A", "B")  # sparse interpolation loses short waves
    check_psd_json(doc, *psd_of(*spectrum.resample_regular(x[keep], np.round(z[keep], 6))))


# ---------------------------------------------------------------- the reader

@pytest.mark.parametrize("sep", [" ", ",", ";", "\t", "  "])
def test_reader_delimiters_comments_and_header(tmp_path, sep):
    x, z = road(n=50)
    path = write(tmp_path / "p.txt", x, z, header=f'"dist"{sep}"elev"', sep=sep)
    path.write_text(path.read_text() + "# trailing comment\n")
    profile = read_profile(path)
    assert profile.name == "elev" and profile.source == str(path)
    np.testing.assert_allclose(profile.elevation, np.round(z, 6))


def test_reader_trailing_comment_and_units(tmp_path):
    path = tmp_path / "p.txt"
    path.write_text("0 1000 # start\n0.25 1001\n0.5 1002\n")
    with pytest.warns(ProfileWarning, match="millimetres"):
        read_profile(path)
    profile = read_profile(path, units="mm")
    np.testing.assert_allclose(profile.elevation, [1.0, 1.001, 1.002])
    with pytest.raises(SpecError, match="units"):
        read_profile(path, units="inch")
    with pytest.raises(DataError, match="no elevation column 'z'"):
        read_profile(path, column="z")


def test_reader_byte_order_mark_mixed_delimiters_and_dispatch(tmp_path, monkeypatch):
    path = tmp_path / "p.csv"
    path.write_text("\ufeffdistance elevation\n0,1.0\n0.25,1.01\n", encoding="utf-8")
    profile = read_profile(path)  # BOM stripped, header by whitespace, data by commas
    assert profile.name == "elevation" and profile.elevation.tolist() == [1.0, 1.01]
    from modelgen.io import profile_text

    fake = profile_text.Profile(np.array([0.0, 1.0]), np.array([0.0, 0.0]), "left", "x.erd")
    monkeypatch.setitem(profile_text.READERS, ".erd", lambda p, column: fake)
    assert read_profile(tmp_path / "x.ERD") is fake
