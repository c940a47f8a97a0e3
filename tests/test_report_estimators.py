"""`modelgen report` takes every estimator's estimate file and shows each number in the unit its
header names (issue 30).

References: the IRI of the estimate file's own road (ASTM E1926 through
:func:`modelgen.analysis.roughness.wheel_roughness`, as `modelgen iri`), and the sensor gap of
the same road computed directly (:func:`modelgen.analysis.sensor_gap.sensor_gap`).
"""

from __future__ import annotations

import html
import re

import numpy as np
import pytest

from modelgen.cli import main


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    folder = tmp_path_factory.mktemp("drive")
    meas = folder / "m.csv"
    assert main(["simulate", "--scenario", "quarter-car", "--sensors", "instrumented",
                 "--length", "400", "--out", str(meas)]) == 0
    return folder, meas


def _cells(page, cls):
    """The body rows of the table of class ``cls``, each a list of cell texts."""
    table = re.search(rf'<table class="{cls}">(.*?)</table>', page, re.S).group(1)
    body = table.split("<tbody>")[1]
    return [[html.unescape(c) for c in re.findall(r"<td>(.*?)</td>", row)]
            for row in re.findall(r"<tr>(.*?)</tr>", body)]


@pytest.mark.parametrize("estimator", ["akf", "akf-rts", "inertial"])
def test_report_takes_a_baseline_estimate(drive, estimator):
    """Today: "is a akf estimate: reading it back as an Estimate (for `modelgen report`)
    takes an observer's estimate file"."""
    from modelgen.analysis.roughness import wheel_roughness
    from modelgen.analysis.sensor_gap import sensor_gap
    from modelgen.estimation.estimate_files import read_estimate
    from modelgen.world.measurement_files import load_measurement

    folder, meas = drive
    est_file = folder / f"{estimator}.csv"
    assert main(["estimate", str(meas), "--estimator", estimator, "--out", str(est_file)]) == 0
    out = folder / f"report-{estimator}"
    assert main(["report", str(est_file), "--measurement", str(meas), "--segment", "50",
                 "--out", str(out)]) == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    est, _ = read_estimate(est_file)
    assert est.method == estimator
    # the IRI per segment is the estimate file's road's
    expected = wheel_roughness(est.distance, est.u, [("wheel", "left", 0.0)], segment_m=50.0)
    overall = f"{expected[0].iri.overall_m_per_km:.2f}"
    assert f">{overall}<" in page
    # the sensor gap per channel, each row in its unit (mm for the lengths, m/s^2 for the
    # accelerations), equal to the gap computed directly from the same road
    gap = sensor_gap(est, load_measurement(meas))
    rows = {r[1]: r for r in _cells(page, "gap-channels")}
    assert set(rows) == set(gap.channels)
    for name, c in gap.channels.items():
        unit = rows[name][2]
        factor = {"mm": 1e3, "m/s^2": 1.0}[unit]
        assert unit == ("m/s^2" if name.startswith("acc_") else "mm")
        assert float(rows[name][3]) == pytest.approx(factor * c.rms, rel=1e-3)
        assert float(rows[name][5]) == pytest.approx(factor * c.noise, rel=1e-3)


def test_report_takes_speed_for_a_recording_without_one(drive, tmp_path):
    """A recording with the channels alone (no speed, no distance): the estimate and the
    report both take --speed."""
    _, meas = drive
    lines = meas.read_text(encoding="utf-8").splitlines()
    header = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    names = lines[header].split(",")
    keep = [i for i, n in enumerate(names)
            if n not in ("speed_mps", "distance_m") and not n.startswith("true_road_")]
    recording = tmp_path / "rec.csv"
    recording.write_text("\n".join(lines[:header] + [",".join(
        line.split(",")[i] for i in keep) for line in lines[header:]]) + "\n", encoding="utf-8")
    est_file = tmp_path / "e.csv"
    assert main(["estimate", str(recording), "--speed", "72", "--estimator", "akf-rts",
                 "--out", str(est_file)]) == 0
    out = tmp_path / "r"
    assert main(["report", str(est_file), "--measurement", str(recording), "--speed", "72",
                 "--out", str(out)]) == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "gap-channels" in page
    # the drive's distance from the stated speed: 72 km/h over its 20 s
    rows = dict(r[:2] for r in _cells(page, "input") if len(r) >= 2)
    assert float(rows["distance (m)"]) == pytest.approx(20.0 * 72 / 3.6, rel=1e-3)
    assert np.isclose(float(rows["mean speed (km/h)"]), 72.0)
