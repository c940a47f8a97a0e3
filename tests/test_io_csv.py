"""Measurement CSV schema (modelgen.io.csv): round trip, metadata, and every documented error."""

from __future__ import annotations

import io

import numpy as np
import pytest

from modelgen.errors import DataError
from modelgen.io.atomic import OutputExistsError
from modelgen.io.csv import (
    UNIT_SUFFIXES,
    Table,
    iter_measurement_csv,
    read_measurement_csv,
    require_channels,
    split_unit,
    write_measurement_csv,
)

HEADER = "# format: modelgen.measurement/1\n# vehicle: quarter_car\ntime_s,z_body_m,speed_mps\n"


@pytest.fixture
def measurement():
    rng = np.random.default_rng(8608)
    n = 500
    time = np.cumsum(rng.uniform(1e-4, 2e-3, n))
    channels = {
        "z_body_m": rng.normal(0.0, 0.01, n),
        "acc_body_z_mps2": rng.normal(0.0, 3.0, n) * 10.0 ** rng.integers(-300, 300, n),
        "theta_rad": np.concatenate([[-0.0, 5e-324], rng.normal(size=n - 2)]),
        "speed_mps": np.full(n, 20.0),
        "distance_m": 20.0 * time,
    }
    return time, channels


def _write(tmp_path, text, name="m.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_round_trip_is_bit_exact(tmp_path, measurement):
    time, channels = measurement
    meta = {"vehicle": "quarter_car", "scenario": "iso_c", "seed": 42, "sample_rate_hz": 1000}
    path = write_measurement_csv(tmp_path / "m.csv", time, channels, meta)
    table = read_measurement_csv(path)
    # bit-exact: the shortest round-trip text, including -0.0, subnormals and 1e+-300
    assert table.time.tobytes() == time.tobytes()
    assert list(table.columns) == list(channels)
    for name, values in channels.items():
        assert table.columns[name].tobytes() == values.tobytes(), name
    assert table.metadata == {k: str(v) for k, v in meta.items()}
    t, cols, md = table
    assert t is table.time and cols is table.columns and md is table.metadata
    assert table.unit("acc_body_z_mps2") == "m/s^2" and table["time_s"] is table.time


def _digits(text):
    """The significant digits of a number's text (no sign, point, exponent or padding)."""
    mantissa = text.lower().split("e")[0].lstrip("-").replace(".", "")
    return mantissa.strip("0")


def test_every_written_cell_is_its_value_as_python_reads_it(tmp_path, measurement):
    """Python's own float parser (an independent reference) reads every cell of the written
    text back to the array's exact value, NaN gaps as NaN, and no cell carries more significant
    digits than repr's shortest round-trip text: the writer neither rounds nor pads."""
    time, channels = measurement
    channels = dict(channels)
    gap = channels["z_body_m"].copy()
    gap[10:15] = np.nan
    channels["z_body_m"] = gap
    path = write_measurement_csv(tmp_path / "m.csv", time, channels)
    lines = path.read_text().splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("time_s"))
    rows = [line.split(",") for line in lines[header + 1:]]
    columns = [time, *channels.values()]
    assert len(rows) == len(time)
    for j, values in enumerate(columns):
        cells = [row[j] for row in rows]
        parsed = np.array([float(c) for c in cells])
        assert parsed.tobytes() == values.tobytes() or (
            np.array_equal(np.isnan(parsed), np.isnan(values))
            and parsed[~np.isnan(values)].tobytes() == values[~np.isnan(values)].tobytes()), j
        assert all(len(_digits(c)) <= len(_digits(repr(float(v))))
                   for c, v in zip(cells, values, strict=True)), j
    assert rows[10][1] == "nan"


def test_hand_written_text_reads_as_numpy_reads_it(tmp_path):
    """Hand-written text (blanks and tabs around numbers, CRLF line ends, signs, exponent and
    positional forms) reads, whole and chunk by chunk, to the values numpy's parser (the
    reference) gives for the same rows."""
    rows = ["0.0 , 0.1 , 20", "\t1e-3,-2.5E-7, +20.0", "0.002,1e300 ,20.", "3e-3,.5,2e1"]
    text = HEADER + "\r\n".join(rows) + "\r\n"
    values = np.loadtxt(io.StringIO("\n".join(rows)), delimiter=",", comments=None)
    path = _write(tmp_path, text)
    table = read_measurement_csv(path)
    assert table.time.tobytes() == values[:, 0].tobytes()
    assert table.columns["z_body_m"].tobytes() == values[:, 1].tobytes()
    chunks = list(iter_measurement_csv(path, 2))
    assert np.concatenate([c.columns["z_body_m"] for c in chunks]).tobytes() == \
        values[:, 1].tobytes()


def test_refuses_existing_file(tmp_path, measurement):
    time, channels = measurement
    path = write_measurement_csv(tmp_path / "m.csv", time, channels)
    before = path.read_bytes()
    with pytest.raises(OutputExistsError, match="use --force"):
        write_measurement_csv(path, time[:3], {k: v[:3] for k, v in channels.items()})
    assert path.read_bytes() == before
    write_measurement_csv(path, time[:3], {k: v[:3] for k, v in channels.items()}, force=True)
    assert read_measurement_csv(path).time.size == 3


def test_free_comments_and_metadata(tmp_path):
    path = _write(tmp_path, "# a free comment\n# seed: 7\n#\n" + HEADER[33:] + "0,1,2\n1,1,2\n")
    table = read_measurement_csv(path)
    assert table.metadata == {"seed": "7", "vehicle": "quarter_car"}
    assert table.columns["speed_mps"].tolist() == [2.0, 2.0]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty file"),
        ("# only: metadata\n", "empty file"),
        ("z_body_m,speed_mps\n1,2\n", "no time column 'time_s'"),
        ("time_s,z_body_m,speed_mps\n", "no data rows"),
        ("time_s,z_body_mm,speed_mps\n0,1,2\n", r"column 'z_body_mm'.*one of: m, mps"),
        ("time_s,z_body_m,z_body_m,speed_mps\n0,1,1,2\n", "appears twice"),
        (HEADER + "0,1,2\n0.1,abc,2\n", r"line 5, column 'z_body_m': 'abc' is not a number"),
        (HEADER + "0,1,2\n0.1,,2\n", r"line 5, column 'z_body_m': '' is not a number"),
        (HEADER + "0,1,2\n0.1,1\n", "line 5 has 2 fields, the header has 3"),
        (HEADER + "0,1,2\n0.1,1,2,3\n", "line 5 has 4 fields"),
        (HEADER + "0,1,2\n\n0.1,1,2\n", "line 5 is empty"),
        (HEADER + "0,1,2\n0.2,1,2\n0.1,1,2\n", r"not strictly increasing at line 6"),
        (HEADER + "0,1,2\n0,1,2\n", r"not strictly increasing at line 5"),
        ("# format: other/9\n" + HEADER[33:] + "0,1,2\n", "format 'other/9' is not supported"),
    ],
)
def test_malformed_files(tmp_path, text, match):
    path = _write(tmp_path, text)
    with pytest.raises(DataError, match=match) as info:
        read_measurement_csv(path)
    assert str(path) in str(info.value)


def test_nan_run_reports_column_first_line_and_length(tmp_path):
    """A sensor channel's NaN is a gap and reads back as NaN; an infinity, or NaN in the
    speed, is an error naming the column, the line and the run."""
    rows = ["0,1,2", "1,1,2", "2,nan,2", "3,NaN,2", "4,inf,2", "5,1,nan"]
    path = _write(tmp_path, HEADER + "\n".join(rows) + "\n")
    with pytest.raises(DataError, match=r"column 'z_body_m': 1 non-finite .* from line 8 "
                                         r"\(1 in total\); also in speed_mps"):
        read_measurement_csv(path)
    rows[4], rows[5] = "4,nan,2", "5,1,2"
    table = read_measurement_csv(_write(tmp_path, HEADER + "\n".join(rows) + "\n"))
    assert np.isnan(table.columns["z_body_m"][2:5]).all()
    assert np.isfinite(table.columns["speed_mps"]).all()


def test_unknown_suffix_lists_valid_ones():
    with pytest.raises(DataError, match="'pitch_deg'") as info:
        split_unit("pitch_deg")
    for suffix in UNIT_SUFFIXES:
        assert suffix in str(info.value)
    assert split_unit("acc_body_z_mps2") == ("acc_body_z", "mps2")
    assert split_unit("lat_deg") == ("lat", "deg")  # the GPS position only
    with pytest.raises(DataError, match="angles are in rad"):
        split_unit("roll_deg")


def test_writer_validates(tmp_path):
    t = np.arange(3.0)
    with pytest.raises(DataError, match="speed or distance"):
        write_measurement_csv(tmp_path / "a.csv", t, {"z_body_m": t})
    with pytest.raises(DataError, match="'z_body_mm'"):
        write_measurement_csv(tmp_path / "a.csv", t, {"z_body_mm": t, "speed_mps": t})
    with pytest.raises(DataError, match=r"non-finite.*from sample 1 "):
        write_measurement_csv(tmp_path / "a.csv", t, {"speed_mps": [1.0, np.nan, 1.0]})
    with pytest.raises(DataError, match="shape"):
        write_measurement_csv(tmp_path / "a.csv", t, {"speed_mps": t[:2]})
    with pytest.raises(DataError, match="not strictly increasing"):
        write_measurement_csv(tmp_path / "a.csv", t[::-1], {"speed_mps": t})
    with pytest.raises(ValueError, match="metadata"):
        write_measurement_csv(tmp_path / "a.csv", t, {"speed_mps": t}, {"a:b": 1})
    assert not (tmp_path / "a.csv").exists()


def test_require_channels_lists_missing_and_present():
    table = Table(np.arange(2.0), {"z_body_m": np.zeros(2), "speed_mps": np.ones(2)},
                  source="run.csv")
    require_channels(table, ["time_s", "z_body_m"])
    with pytest.raises(DataError, match=r"run\.csv: missing channel\(s\) acc_body_z_mps2, "
                                        r"theta_rad; present: time_s, z_body_m, speed_mps"):
        require_channels(table, ["z_body_m", "acc_body_z_mps2", "theta_rad"])
