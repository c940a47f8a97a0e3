"""OpenCRG surfaces (modelgen.io.crg): the shared files, synthetic binaries, wheel tracks.

The shared data hold the Belgian block twice (``../shared/data/README.md``):
``belgian_block_intact.crg``, the intact surface (fixture ``belgian_block_crg``), read on the
binary path; and ``belgian_block.crg``, the upstream copy whose binary data lost six CR bytes
(0x0D before 0x0A, the signature of a text-mode CR LF -> LF copy), which the reader must refuse.
"""

from __future__ import annotations

import hashlib
import os

import numpy as np
import pytest
from _shared import data_file

from modelgen.errors import DataError
from modelgen.io.crg import read_crg, track

BELGIAN_RECORDS = -(-1001 * 342 // 20)  # 1001 sections x (phi + 341 long sections), 20 per record
#: sha256 of the intact upstream file (c-api/demo/bin/belgian_block.crg), as the README gives it.
INTACT_SHA256_PREFIX = "52efddd9"


def test_intact_belgian_block_is_whole_records(belgian_block_crg):
    """The intact copy is the upstream file and holds whole 80-byte records."""
    raw = belgian_block_crg.read_bytes()
    assert hashlib.sha256(raw).hexdigest().startswith(INTACT_SHA256_PREFIX)
    head = raw.index(b"\n", raw.index(b"$$$$")) + 1
    assert len(raw) - head == 80 * BELGIAN_RECORDS


def test_damaged_belgian_block_is_refused():
    path = data_file("opencrg/belgian_block.crg")
    with pytest.raises(DataError, match=r"belgian_block\.crg: the binary data are 1369435 bytes, "
                                        r"not a whole number of 80-byte records.*text-mode copy"):
        read_crg(path)


def test_belgian_block_grid_as_header_states(belgian_block_crg):
    s = read_crg(belgian_block_crg)
    assert s.data_format == "KRBI" and s.z.shape == (1001, 341)
    np.testing.assert_allclose(s.u, 730.0 + 0.01 * np.arange(1001), rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.v, -1.7 + 0.01 * np.arange(341), rtol=0, atol=1e-12)
    # the heading channel reproduces the header's end heading exactly (float32 data)
    assert s.phi[0] == s.header["reference_line_start_phi"]
    assert np.float32(s.phi[-1]) == np.float32(s.header["reference_line_end_phi"])
    # the integrated reference line ends where the header says: the writer integrated the same
    # float32 headings in float64, so only summation rounding remains (1000 terms of ~0.01 m)
    assert abs(s.x[-1] - s.header["reference_line_end_x"]) < 1e-9
    assert abs(s.y[-1] - s.header["reference_line_end_y"]) < 1e-9
    valid = ~np.isnan(s.z)
    assert valid[:, 33:].all() and not valid[:, :9].any()  # no data at the right-hand edge
    z = s.z[valid]
    assert 2.0 < z.min() < z.max() < 2.25  # absolute elevation of the measured blocks [m]


def test_belgian_block_roughness_is_plausible(belgian_block_crg):
    s = read_crg(belgian_block_crg)
    for offset in (-0.8, 0.8):  # two wheel tracks, 1.6 m apart
        distance, elev = track(s, offset)
        assert distance.shape == (1001,) and distance[-1] == pytest.approx(10.0)
        residual = elev - np.polyval(np.polyfit(distance, elev, 1), distance)
        rms = residual.std()
        assert 2e-3 < rms < 5e-2, rms  # cobblestones: mm- to cm-level roughness
        high_pass = elev[50:-50] - np.convolve(elev, np.ones(101) / 101, "valid")
        assert 2e-3 < high_pass.std() < rms  # the block texture itself, below 1 m wavelength


def test_handmade_straight():
    s = read_crg(data_file("opencrg/handmade_straight.crg"))
    assert s.data_format == "LRFI" and s.z.shape == (23, 7)
    np.testing.assert_array_equal(s.u, np.arange(23.0))
    np.testing.assert_array_equal(s.v, np.linspace(-1.5, 1.5, 7))
    assert np.argwhere(np.isnan(s.z)).tolist() == [[7, 0], [7, 6], [8, 0]]  # '*missing*'
    assert np.nanmax(s.z) == 0.0333333 and np.nanmin(s.z) == -0.0333333
    assert s.z[1, 3] == 0.0111111 and s.z[1, 2] == 0.0
    np.testing.assert_array_equal(s.elevation, s.z)  # straight, flat reference line
    np.testing.assert_array_equal(s.x, np.arange(23.0))
    np.testing.assert_array_equal(s.y, 0.0)


def test_minimalist_file_equals_commented_one():
    full = read_crg(data_file("opencrg/handmade_straight.crg"))
    mini = read_crg(data_file("opencrg/handmade_straight_minimalist.crg"))
    for name in ("u", "v", "z", "x", "y", "ref_z"):
        np.testing.assert_array_equal(getattr(mini, name), getattr(full, name), err_msg=name)


def test_handmade_sloped():
    s = read_crg(data_file("opencrg/handmade_sloped.crg"))
    np.testing.assert_array_equal(s.v, [-1.5, -1.25, -1.0, 0.0, 1.0, 1.25, 1.5])
    assert not np.isnan(s.z).any()
    assert s.slope[0] == 0.0 and s.slope[2] == 0.011 and s.slope[12] == 0.11
    # ref_z integrates the slope over 1 m steps: 0.011 * (1 + ... + 10 + 10 + ... + 1)
    np.testing.assert_allclose(s.ref_z[-1], 1.21, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.elevation[-1], 1.21 + s.z[-1], rtol=0, atol=1e-12)


def _binary_crg(tmp_path, fmt, values, nc, extra=b"", name="b.crg"):
    size = 4 if fmt == "KRBI" else 8
    per = 80 // size
    flat = np.asarray(values, dtype=float).ravel()
    padded = np.concatenate([flat, np.full(-flat.size % per, np.nan)])
    header = ["$ROAD_CRG", "REFERENCE_LINE_INCREMENT = 0.5", "$", "$KD_DEFINITION",
              f"#:{fmt}", "U:reference line u,m,10.0,0.5"]
    header += [f"D:long section {k + 1},m" for k in range(nc)] + ["$", "$$$$"]
    raw = ("\n".join(header) + "\n").encode() + padded.astype(f">f{size}").tobytes() + extra
    path = tmp_path / name
    path.write_bytes(raw)
    return path


@pytest.mark.parametrize("fmt", ["KRBI", "KDBI"])
def test_synthetic_binary(tmp_path, fmt):
    grid = np.arange(21.0 * 3).reshape(21, 3) / 7.0  # 63 values: not a whole record
    s = read_crg(_binary_crg(tmp_path, fmt, grid, 3))
    expect = grid.astype(np.float32) if fmt == "KRBI" else grid
    np.testing.assert_array_equal(s.z, expect)
    np.testing.assert_array_equal(s.u, 10.0 + 0.5 * np.arange(21))
    np.testing.assert_array_equal(s.v, [-0.01, 0.0, 0.01])  # default increment 0.01, centred
    read_crg(_binary_crg(tmp_path, fmt, grid, 3, extra=b"\n", name="lf.crg"))


def test_damaged_binaries_are_refused(tmp_path):
    grid = np.full((21, 3), 0.5)
    good = _binary_crg(tmp_path, "KRBI", grid, 3).read_bytes()
    (tmp_path / "short.crg").write_bytes(good[:-3])
    with pytest.raises(DataError, match=r"short\.crg: the binary data .*80-byte records"):
        read_crg(tmp_path / "short.crg")
    shifted = good.replace(b"$$$$\n", b"$$$$\n\x00\x00")[:-2]  # misaligned by two bytes
    (tmp_path / "shifted.crg").write_bytes(shifted)
    with pytest.raises(DataError, match=r"shifted\.crg: .*(plausible|padding)"):
        read_crg(tmp_path / "shifted.crg")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("$ROAD_CRG\nREFERENCE_LINE_INCREMENT = 1\n$\n", r"no '\$\$\$\$' line"),
        ("$\n$$$$\n", r"line 1: block end marker '\$' outside a block"),
        ("$ROAD_CRG\n$KD_DEFINITION\n$\n$$$$\n", r"line 2: '\$KD_DEFINITION' inside block"),
        ("$ROAD_CRG\nREFERENCE_LINE_INCREMENT : 1\n$\n$$$$\n", r"line 2: expected 'NAME = "),
        ("$KD_DEFINITION\n#:XXXX\nD:long section 1,m\n$\n$$$$\n",
         r"format '#:' out of LRFI, .* \(found 'XXXX'\)"),
        ("$KD_DEFINITION\n#:LRFI\nD:long section 1,m\nD:long section 2,m\n$\n$$$$\n"
         " 0.0000000 abc\n 1.0 2.0\n", r"line 7, field 2: 'abc' is not a number"),
        ("$KD_DEFINITION\n#:LRFI\nD:long section 1,mm\nD:long section 2,m\n$\n$$$$\n"
         " 0.0000000 0.0000000\n 0.0000000 0.0000000\n", r"line 3: long section unit 'mm'"),
        ("$ROAD_CRG\nREFERENCE_LINE_END_U = 5\n$\n$KD_DEFINITION\n#:LRFI\nD:long section 1,m\n"
         "D:long section 2,m\n$\n$$$$\n 0.0000000 0.0000000\n 0.0000000 0.0000000\n",
         r"2 rows from u = 0.0 by 0.01 end at 0.01, the header says reference_line_end_u = 5"),
    ],
)
def test_unreadable_files_name_file_and_problem(tmp_path, text, match):
    path = tmp_path / "bad.crg"
    path.write_text(text, encoding="latin-1")
    with pytest.raises(DataError, match=match) as info:
        read_crg(path)
    assert str(path) in str(info.value)


def test_track_interpolates_across_v():
    s = read_crg(data_file("opencrg/handmade_straight.crg"))
    d, e = track(s, 0.0)
    np.testing.assert_array_equal(d, np.arange(23.0))
    np.testing.assert_array_equal(e, s.z[:, 3])
    _, e = track(s, 0.25)  # halfway between long sections 4 and 5: exact mean in binary
    np.testing.assert_array_equal(e, 0.5 * s.z[:, 3] + 0.5 * s.z[:, 4])
    d, e = track(s, 0.0, spacing=0.5)
    assert d.size == 45 and d[-1] == 22.0
    np.testing.assert_allclose(e[1::2], 0.5 * (s.z[:-1, 3] + s.z[1:, 3]), rtol=0, atol=1e-17)
    with pytest.raises(ValueError, match=r"within the surface .* from -1.5 to 1.5 m"):
        track(s, 1.6)


def test_track_nan_policy():
    s = read_crg(data_file("opencrg/handmade_straight.crg"))
    with pytest.raises(DataError, match=r"v = -1.4 m crosses 2 cells without data \(NaN\) "
                                        r"from u = 7.0 m"):
        track(s, -1.4)
    _, e = track(s, -1.5, nan_policy="interpolate")
    assert not np.isnan(e).any()
    # rows 7 and 8 filled on the line from row 6 (0.0111111) to row 9 (0.0111111)
    np.testing.assert_allclose(e[7:9], 0.0111111, rtol=0, atol=1e-17)


def test_same_as_pycrg(belgian_block_crg):
    """The OpenCRG C library (pycrg bindings) reads the same grid: z to the last float32 bit.

    pycrg is in the test extras: under CI=true a missing pycrg fails the test."""
    try:
        import pycrg
    except ImportError:
        if os.environ.get("CI") == "true":
            pytest.fail("pycrg is not installed, and CI must run this cross-check "
                        "(pip install '.[test]')")
        pytest.skip("pycrg is not installed (install the test extras to run it)")
    files = [data_file(f"opencrg/{n}") for n in ("handmade_straight.crg", "handmade_sloped.crg",
                                                 "handmade_straight_minimalist.crg")]
    files.append(belgian_block_crg)
    for path in files:
        ours = read_crg(path)
        with pycrg.DataSet.open(path, apply_modifiers=False) as dataset:
            grid = dataset.grid()
        # the C library keeps z in float32; ours holds the file's values in float64
        np.testing.assert_array_equal(ours.z.astype(np.float32), grid.z, err_msg=str(path))
        np.testing.assert_array_equal(ours.u, grid.u)
        np.testing.assert_array_equal(ours.phi, grid.phi)
        np.testing.assert_array_equal(ours.ref_z, grid.ref_z)
        np.testing.assert_allclose(ours.x, grid.x, rtol=0, atol=1e-9)  # summation order only
        np.testing.assert_allclose(ours.y, grid.y, rtol=0, atol=1e-9)
        if "minimalist" not in path.name:  # the C library centres nothing: v = 0..3 there
            np.testing.assert_array_equal(ours.v, grid.v)
