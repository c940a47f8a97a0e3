"""modelgen.analysis.report and modelgen.analysis.figures: PNGs, the self-contained HTML page,
escaping, no-clobber, no pyplot, real data without truth, and the figures' labels and zoom
resolution.

One simulated drive per module (lcpc-plates shortened to 700 m: both plates, at 400 m and 600 m,
stay on the road) and two observers.
"""

from __future__ import annotations

import dataclasses
import json
import re
import struct
import subprocess
import sys
from html.parser import HTMLParser

import numpy as np
import pytest

import modelgen
from modelgen.analysis.figures import (
    decimate,
    plot_error_histograms,
    plot_loads,
    plot_profiles,
    plot_psd,
    plot_states,
)
from modelgen.analysis.report import FIGURES, write_report
from modelgen.errors import DataError
from modelgen.estimation.observer import Observer
from modelgen.io.atomic import OutputExistsError
from modelgen.metrics.spectrum import displacement_psd
from modelgen.runtime.core import compiled_geometry

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DESCRIPTION = 'plates <script>alert("x")</script> & more'
UNIT = re.compile(r"\(.+\)\s*$")  # a label ending in "(unit)"


@pytest.fixture(scope="module")
def drive():
    m = modelgen.scenario("lcpc-plates", length_m=700.0).simulate()
    estimates = {name: Observer(m.vehicle, name).run(m) for name in ("smo1", "hosm")}
    return m, estimates


@pytest.fixture(scope="module")
def metrics(drive):
    _, estimates = drive
    values = {"smo1": (2.0134, 0.8765, -0.4321), "hosm": (2.3456, 0.8123, 1.2346)}
    return {"scenario": "lcpc-plates", "seed": 1, "sensors": "paper", "estimators": {
        name: {"rms_mm": rms, "corr": corr, "band_db": {"PO": po, "MO": 0.125, "GO": -0.0625},
               "plates_err_mm": [0.375, -0.625],
               "per_wheel": {"front_left": {"rms_mm": 1.875, "corr": 0.9375}}}
        for name, (rms, corr, po) in values.items()}}


@pytest.fixture(scope="module")
def report(drive, metrics, tmp_path_factory):
    m, estimates = drive
    out = tmp_path_factory.mktemp("report")
    path = write_report(out, m, estimates, metrics, description=DESCRIPTION)
    return path, path.read_text(encoding="utf-8")


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == PNG_SIGNATURE
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def without_data_uris(page: str) -> str:
    return re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", page)


class Structure(HTMLParser):
    """Collects tags, the title, image sources and link targets; checks nesting."""

    VOID = {"meta", "img", "br", "hr", "link", "input"}

    def __init__(self):
        super().__init__()
        self.stack, self.tags, self.sources, self.title, self.errors = [], [], [], "", []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        attrs = dict(attrs)
        self.sources += [attrs[k] for k in ("src", "href") if k in attrs]
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack.pop() != tag:
            self.errors.append(tag)

    def handle_data(self, data):
        if self.stack and self.stack[-1] == "title":
            self.title += data


# ------------------------------------------------------------------------------- files
def test_every_png_is_valid_with_the_figure_size(report):
    path, _ = report
    for name in FIGURES:
        data = (path.parent / name).read_bytes()
        width, height = png_size(data)
        # 100 dpi; every figure is 12 in wide except the histograms, 4 in per estimator + 0.5
        assert width == (850 if name == "errors.png" else 1200), name
        assert 300 <= height <= 2500, name
    assert not list(path.parent.glob(".*tmp*")), "temporary files were left behind"


def test_html_is_self_contained_and_parses(report):
    path, page = report
    parser = Structure()
    parser.feed(page)
    parser.close()
    assert parser.errors == [] and parser.stack == []
    assert parser.title.startswith("modelgen report: lcpc-plates")
    assert parser.tags.count("img") == len(FIGURES)
    assert all(src.startswith("data:image/png;base64,") for src in parser.sources)
    assert "http" not in without_data_uris(page).lower()  # no external reference
    for tag in ("link", "script", "iframe"):
        assert tag not in parser.tags
    # the embedded images are the PNG files
    import base64

    embedded = [base64.b64decode(s.split(",", 1)[1]) for s in parser.sources]
    assert embedded[0] == (path.parent / "iri.png").read_bytes()  # the IRI figure first
    assert embedded[1] == (path.parent / "profile.png").read_bytes()


def test_html_shows_metrics_input_and_versions(report):
    _, page = report
    # rounded to what they mean: mm to 0.01, dB to 0.1, correlation to 4 digits
    for value in ("2.01", "0.8765", "-0.4", "2.35", "0.8123", "+1.2", "+0.1", "-0.1",
                  "0.38 -0.62", "1.88", "0.9375"):
        assert f">{value}<" in page, value
    for raw in ("2.013", "-0.4321", "0.0625", "1.875"):
        assert f">{raw}" not in page, raw
    for text in ("full_car", "passenger", "paper", "1000", "72", "z1_m", "numpy",
                 "scipy", "matplotlib", "modelgen", "smo1", "hosm", "truth", "398.5 to 402.5"):
        assert text in page, text
    # the displacement sensors' 5e-05 m noise, in the mm its row names (issue 30)
    assert "<td>z1_m</td><td>displacement</td><td>z1</td><td>mm</td><td>0.05</td>" in page
    assert "5e-05" not in page


def test_html_escapes_text(report):
    _, page = report
    assert "<script" not in page.lower()
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; more" in page


def test_overwrite_is_refused_without_force(report, drive):
    path, page = report
    m, estimates = drive
    before = {p.name: p.read_bytes() for p in path.parent.iterdir()}
    with pytest.raises(OutputExistsError, match="report.html|iri.png"):
        write_report(path.parent, m, estimates)
    assert {p.name: p.read_bytes() for p in path.parent.iterdir()} == before


def test_no_pyplot(tmp_path):
    """Drawing the figures and writing the report never import pyplot (no GUI backend, no
    global figure state). Checked in a fresh interpreter: this one may hold pyplot already
    (imported by another test module or a plugin), which would hide an import by the report."""
    code = (
        "import json, sys\n"
        "import modelgen\n"
        "from modelgen.analysis.report import FIGURES, write_report\n"
        "from modelgen.estimation.observer import Observer\n"
        "m = modelgen.scenario('lcpc-plates', length_m=700.0).simulate()\n"
        "estimates = {'smo1': Observer(m.vehicle, 'smo1').run(m)}\n"
        f"path = write_report({str(tmp_path)!r}, m, estimates)\n"
        "print(json.dumps({'pngs': sorted(p.name for p in path.parent.glob('*.png')),\n"
        "                  'figures': sorted(FIGURES),\n"
        "                  'pyplot': 'matplotlib.pyplot' in sys.modules,\n"
        "                  'figure': 'matplotlib.figure' in sys.modules}))\n"
    )
    result = subprocess.run([sys.executable, "-I", "-c", code], capture_output=True, text=True,
                            timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    seen = json.loads(result.stdout.strip().splitlines()[-1])
    assert seen["pngs"] == seen["figures"]  # the report was drawn ...
    assert seen["figure"]  # ... with matplotlib (the probe sees its modules) ...
    assert not seen["pyplot"]  # ... and without pyplot


# ------------------------------------------------------------------------------- real data
def test_no_truth_shows_the_estimates_alone(drive, tmp_path):
    m, estimates = drive
    real = dataclasses.replace(m, truth=None)
    path = write_report(tmp_path, real, estimates)
    page = path.read_text(encoding="utf-8")
    assert "nothing (no truth, no reference)" in page
    assert not (tmp_path / "errors.png").exists()
    assert "errors.png" not in page
    for name in ("profile.png", "psd.png", "states.png", "loads.png"):
        png_size((tmp_path / name).read_bytes())
    assert "No reference profile and no simulated truth" in page
    assert "the sensor gap is the only score of this estimate" in page
    assert "sensor gap (%)" in page


def test_no_truth_with_a_reference_profile_and_force(drive, tmp_path):
    m, estimates = drive
    real = dataclasses.replace(m, truth=None)
    # a profilometer-like reference per wheel track on a 5 cm grid of road position
    obs = Observer(m.vehicle)
    offsets = compiled_geometry(obs.model, obs.params).offsets
    x = np.arange(0.0, 690.0, 0.05)
    z = np.column_stack([np.interp(x, m.distance - offsets[j], m.truth.u[:, j])
                         for j in range(4)])
    (tmp_path / "report.html").write_text("old", encoding="utf-8")
    with pytest.raises(OutputExistsError):
        write_report(tmp_path, real, estimates, reference=(x, z))
    path = write_report(tmp_path, real, estimates, reference=(x, z), force=True)
    page = path.read_text(encoding="utf-8")
    assert page != "old" and ">reference<" in page
    png_size((tmp_path / "errors.png").read_bytes())


def test_bad_reference_is_rejected(drive, tmp_path):
    m, estimates = drive
    with pytest.raises(DataError, match="reference"):
        write_report(tmp_path, m, estimates, reference=(np.arange(10.0), np.zeros((10, 3))))
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------------------- figures
def _figures(m, estimates):
    est = next(iter(estimates.values()))
    inputs, d = est.inputs, m.distance
    psd = [displacement_psd(d, m.truth.u[:, j]) for j in range(4)]
    axles = [("rear axle", 0, 1), ("front axle", 2, 3)]
    return {
        "profile": plot_profiles(d, {k: e.u for k, e in estimates.items()}, inputs,
                                 reference=(d, m.truth.u), windows=[(398.5, 4.0, ["front_left"])]),
        "psd": plot_psd({"smo1": psd}, inputs, reference=psd),
        "errors": plot_error_histograms({k: e.u - m.truth.u for k, e in estimates.items()}),
        "states": plot_states(m.time, {k: e.q_hat[:, 4:7] for k, e in estimates.items()},
                              ["z", "theta", "phi"], ["m", "rad", "rad"],
                              truth=m.truth.q[:, 4:7], window=(19.0, 21.0)),
        "loads": plot_loads(m.time, {}, inputs, truth=m.truth.tyre_forces, axles=axles,
                            static=m.truth.tyre_forces[0]),
    }


def test_figures_have_titles_labels_with_units_and_legends(drive):
    m, estimates = drive
    for name, fig in _figures(m, estimates).items():
        assert fig._suptitle is not None and fig._suptitle.get_text(), name
        axes = fig.get_axes()
        assert axes, name
        for ax in axes:
            assert UNIT.search(ax.get_ylabel()), (name, ax.get_ylabel())
            label = ax.get_xlabel()
            assert label == "" or UNIT.search(label), (name, label)
        assert any(UNIT.search(ax.get_xlabel()) for ax in axes), name
        assert any(ax.get_legend() is not None for ax in axes), name
    states = _figures(m, estimates)["states"]
    assert [ax.get_ylabel() for ax in states.get_axes()] == ["z (mm)", "theta (mrad)",
                                                             "phi (mrad)"]


def test_zoom_panels_draw_every_sample_and_long_traces_are_thinned(drive):
    m, estimates = drive
    fig = _figures(m, estimates)["profile"]
    full, zoom = fig.get_axes()[2], fig.get_axes()[-1]
    inside = np.count_nonzero((m.distance >= 398.5) & (m.distance <= 402.5))
    for line in zoom.get_lines():
        assert line.get_xdata().size == inside + 2  # one sample beyond each edge
    for line in full.get_lines():
        assert line.get_xdata().size <= 5000
    # the 10 mm plate under the front-left wheel is visible in the zoom: truth steps by ~1 cm
    truth = zoom.get_lines()[0].get_ydata()
    assert truth.max() - truth.min() > 8.0


def test_decimate_keeps_the_envelope():
    y = np.sin(np.linspace(0, 30, 100_001))
    y[54_321] = 5.0
    y[7] = np.nan
    idx = decimate(y, 1000)
    assert idx.size <= 1000 and np.all(np.diff(idx) > 0)
    assert 54_321 in idx and idx[0] == 0 and idx[-1] == y.size - 1
    assert np.nanmin(y[idx]) == np.nanmin(y)
    np.testing.assert_array_equal(decimate(y[:500], 1000), np.arange(500))


# ------------------------------------------------------------------------------- the CLI
def _summary_text(page: str) -> str:
    start, end = page.index('<section class="summary"'), page.index("</section>")
    import html

    return html.unescape(re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", page[start:end])))


def test_cli_report_with_measurement_reference_or_recorded_score(tmp_path, capsys):
    """`modelgen report` gives the same summary as the demo: with the simulated measurement
    (truth and sensor gap), with only the recording (the sensor gap, said to be the only score),
    with a reference profile, and from the score `estimate --score` recorded."""
    from modelgen.analysis.roughness import wheel_roughness
    from modelgen.cli import main
    from modelgen.estimation.estimate_files import load_estimate
    from modelgen.world.measurement_files import true_road

    meas, est_file = tmp_path / "m.csv", tmp_path / "e.csv"
    assert main(["simulate", "--scenario", "tractor-roll", "--length", "400",
                 "--out", str(meas)]) == 0
    assert main(["estimate", str(meas), "--estimator", "smo1", "--score",
                 "--out", str(est_file)]) == 0
    est, _ = load_estimate(est_file)
    road = true_road(meas, est.inputs)

    assert main(["report", str(est_file), "--measurement", str(meas), "--segment", "50",
                 "--out", str(tmp_path / "a")]) == 0
    text = _summary_text((tmp_path / "a" / "report.html").read_text(encoding="utf-8"))
    assert "RMS error against the truth" in text and "median sensor gap" in text
    expected = wheel_roughness(est.distance, est.u, [("left", "left", 0.0),
                                                     ("right", "right", 0.0)],
                               segment_m=50.0, reference=road)
    for w in expected:  # the summary's IRI and the truth's, rounded to 0.01 m/km
        assert (f"{w.wheel} {w.iri.overall_m_per_km:.2f} {w.reference.overall_m_per_km:.2f}"
                in text)

    recording = tmp_path / "recording.csv"
    lines = meas.read_text(encoding="utf-8").splitlines()
    header = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    names = lines[header].split(",")
    keep = [i for i, n in enumerate(names) if not n.startswith("true_road_")]
    recording.write_text("\n".join(lines[:header] + [",".join(
        line.split(",")[i] for i in keep) for line in lines[header:]]) + "\n", encoding="utf-8")
    assert main(["report", str(est_file), "--measurement", str(recording),
                 "--out", str(tmp_path / "b")]) == 0
    text = _summary_text((tmp_path / "b" / "report.html").read_text(encoding="utf-8"))
    assert "the sensor gap is the only score of this estimate" in text
    assert "RMS error" not in text

    assert main(["report", str(est_file), "--out", str(tmp_path / "c")]) == 0
    recorded = est.metadata["sensor_gap"]["score"]
    text = _summary_text((tmp_path / "c" / "report.html").read_text(encoding="utf-8"))
    assert f"to within {100 * recorded:.1f} %" in text

    profile = tmp_path / "profile.txt"
    np.savetxt(profile, np.column_stack([est.distance, road[:, 0]]), fmt="%.10g")
    assert main(["report", str(est_file), "--reference", str(profile),
                 "--out", str(tmp_path / "d")]) == 0
    text = _summary_text((tmp_path / "d" / "report.html").read_text(encoding="utf-8"))
    assert "RMS error against the reference" in text

    other = tmp_path / "other.csv"
    assert main(["simulate", "--scenario", "tractor-roll", "--length", "300",
                 "--out", str(other)]) == 0
    capsys.readouterr()
    assert main(["report", str(est_file), "--measurement", str(other), "--out",
                 str(tmp_path / "e")]) == 1
    err = capsys.readouterr().err
    assert "other.csv has 18001 samples" in err and "e.csv has 24001" in err
    assert not (tmp_path / "e" / "report.html").exists()
