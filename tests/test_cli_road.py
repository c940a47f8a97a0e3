"""``modelgen road``: the written profile's spectrum, reproducibility, errors and exit codes."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from modelgen.cli import main

G0 = {"A": 16e-6, "C": 256e-6}  # m^3, ISO 8608 Gd(n0 = 0.1 cycles/m), class geometric means


def run(*args: str) -> int:
    return main(["-q", "road", *args])


def read(path: Path) -> tuple[dict[str, str], np.ndarray]:
    """The ``# key: value`` metadata and the (N, 3) data of a road file."""
    lines = path.read_text(encoding="utf-8").splitlines()
    meta = dict(line[2:].split(": ", 1) for line in lines if line.startswith("# "))
    body = [line for line in lines if not line.startswith("#")]
    assert body[0] == "distance_m,left_m,right_m"
    return meta, np.loadtxt(body[1:], delimiter=",", ndmin=2)


@pytest.fixture(scope="module")
def class_c(tmp_path_factory):
    out = tmp_path_factory.mktemp("road") / "road.csv"
    assert run("--class", "C", "--length", "2000", "--dx", "0.05", "--seed", "1",
               "--out", str(out)) == 0
    return out


def test_file_layout(class_c):
    meta, data = read(class_c)
    assert data.shape == (40_000, 3)
    np.testing.assert_allclose(data[:, 0], 0.05 * np.arange(40_000), rtol=1e-15, atol=0)
    assert meta["format"] == "modelgen.road/1"
    assert (meta["road_class"], meta["level"], meta["seed"]) == ("C", "mean", "1")
    assert float(meta["track_width_m"]) == 1.52 and float(meta["dx_m"]) == 0.05
    assert np.isfinite(data).all()


def test_psd_matches_the_class(class_c):
    # Welch (Hann, 204.8 m segments, 50 % overlap: ~18 averages) against Gd(n) = Gd0 (n/0.1)^-2
    # in octave bands inside the synthesis band (0.011-2.83 cycles/m), away from its edges and
    # from the few-bin lowest octaves. Over 20 seeds the worst band deviates 13 % (right track,
    # whose per-line amplitudes are random); 20 % is the loose bound.
    _, data = read(class_c)
    n, psd = scipy.signal.welch(data[:, 1:].T, fs=1 / 0.05, nperseg=4096)
    for lo, hi in ((0.05, 0.1), (0.1, 0.2), (0.2, 0.4), (0.4, 0.8), (0.8, 1.6), (1.6, 2.5)):
        band = (n >= lo) & (n < hi)
        iso = np.mean(G0["C"] * (n[band] / 0.1) ** -2)
        for track in (0, 1):
            assert np.mean(psd[track, band]) / iso == pytest.approx(1.0, rel=0.2), (lo, track)


def test_same_seed_reproduces_the_file(class_c, tmp_path):
    again, other = tmp_path / "again.csv", tmp_path / "other.csv"
    assert run("--class", "C", "--length", "2000", "--dx", "0.05", "--seed", "1",
               "--out", str(again)) == 0
    assert again.read_bytes() == class_c.read_bytes()
    assert run("--class", "C", "--length", "2000", "--dx", "0.05", "--seed", "2",
               "--out", str(other)) == 0
    assert not np.array_equal(read(other)[1][:, 1], read(class_c)[1][:, 1])


def test_level_and_track_width(tmp_path):
    # Same seed: same phases. The upper level scales Gd0 by 2, so every elevation by sqrt(2);
    # the left track does not depend on the track width, the right one does (coherence).
    base, upper, wide = (tmp_path / f"{n}.csv" for n in ("base", "upper", "wide"))
    common = ("--class", "b", "--length", "300", "--dx", "0.1", "--seed", "4")
    assert run(*common, "--out", str(base)) == 0
    assert run(*common, "--level", "upper", "--out", str(upper)) == 0
    assert run(*common, "--track-width", "3.0", "--out", str(wide)) == 0
    _, zb = read(base)
    _, zu = read(upper)
    _, zw = read(wide)
    # Each elevation is a sum of ~800 cosines: rounding ~1e-15 of the track's peak (entries
    # near zero lose their relative accuracy by cancellation, hence atol, not rtol).
    np.testing.assert_allclose(zu[:, 1:], np.sqrt(2) * zb[:, 1:], rtol=0,
                               atol=1e-13 * np.abs(zb[:, 1:]).max())
    np.testing.assert_array_equal(zw[:, 1], zb[:, 1])
    assert np.abs(zw[:, 2] - zb[:, 2]).max() > 1e-4
    assert read(base)[0]["road_class"] == "B"  # case-insensitive, stored upper case


@pytest.mark.parametrize("args, message", [
    (("--class", "Z"), r"road class 'Z' unknown; valid: A-H"),
    (("--class", "A", "--level", "lower"), r"class A has no lower bound"),
    (("--class", "C", "--seed", "-1"), r"seed must be a non-negative int, got -1"),
    (("--class", "C", "--dx", "0"), r"dx\b.*> 0, got 0\.0"),
    (("--class", "C", "--dx", "150"), r"--dx 150.0 m leaves 1 sample"),
    (("--class", "C", "--track-width", "-1"), r"--track-width must\b.*> 0, got -1"),
])
def test_bad_values_exit_1_with_the_message(args, message, tmp_path, capsys):
    out = tmp_path / "road.csv"
    assert run(*args, "--length", "100", "--out", str(out)) == 1
    err = capsys.readouterr().err
    assert err.startswith("modelgen road: error: ")
    assert re.search(message, err), err
    assert not out.exists()
    assert os.listdir(tmp_path) == []  # no temporary file left behind


@pytest.mark.parametrize("args", [
    ("--length", "100", "--out", "x.csv"),  # --class missing
    ("--class", "C", "--out", "x.csv"),  # --length missing
    ("--class", "C", "--length", "100"),  # --out missing
    ("--class", "C", "--length", "abc", "--out", "x.csv"),
    ("--class", "C", "--length", "100", "--seed", "1.5", "--out", "x.csv"),
    ("--class", "C", "--length", "100", "--level", "median", "--out", "x.csv"),
])
def test_bad_usage_exits_2(args, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        run(*args)
    assert exc.value.code == 2
    assert "usage: modelgen road" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


def test_existing_file_is_kept_without_force(tmp_path, capsys):
    out = tmp_path / "road.csv"
    out.write_text("precious\n", encoding="utf-8")
    before = out.stat().st_mtime_ns
    assert run("--class", "C", "--length", "100", "--out", str(out)) == 1
    err = capsys.readouterr().err
    assert "road.csv already exists" in err and "--force" in err
    assert out.read_text(encoding="utf-8") == "precious\n"
    assert out.stat().st_mtime_ns == before
    assert sorted(os.listdir(tmp_path)) == ["road.csv"]
    assert run("--class", "C", "--length", "100", "--out", str(out), "--force") == 0
    assert read(out)[1].shape == (2000, 3)


def test_help_and_real_exit_codes(tmp_path):
    # Through the package's entry module (``python -m modelgen``), as a user runs it.
    cmd = [sys.executable, "-m", "modelgen"]
    help_text = subprocess.run([*cmd, "road", "--help"], capture_output=True, text=True,
                               check=True).stdout
    for option in ("--class", "--length", "--dx", "--seed", "--track-width", "--level",
                   "--out", "--force"):
        assert option in help_text
    assert "ISO 8608" in help_text
    top = subprocess.run([*cmd, "--help"], capture_output=True, text=True, check=True).stdout
    assert "road" in top
    bad = subprocess.run([*cmd, "road", "--class", "C"], capture_output=True, text=True)
    assert bad.returncode == 2
    data = subprocess.run([*cmd, "road", "--class", "Q", "--length", "10",
                           "--out", str(tmp_path / "r.csv")], capture_output=True, text=True)
    assert data.returncode == 1
    assert "road class 'Q' unknown" in data.stderr
