"""A logger's filter stages (modelgen.world.logger_filters): design, simulation, compensation.

References: scipy.signal's direct designs and ``sosfilt`` (the sections and the simulated
channel), the design specifications themselves (gain at the cut-off), a sine's amplitude and
phase fitted by least squares (the compensation), and the simulated truth (the estimate's
band-passed error, as ``modelgen bench accuracy`` scores it).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from modelgen.analysis.bench.accuracy import run_accuracy
from modelgen.errors import SpecError
from modelgen.estimation.inputs import parameters_of, vehicle_of
from modelgen.estimation.preprocess import checked_plan
from modelgen.model.vehicle import load_model
from modelgen.world.logger_filters import (
    apply,
    compensate,
    describe,
    design,
    half_power_band,
    parse,
)
from modelgen.world.scenarios import scenario
from modelgen.world.sensors import channel_catalog, describe_channels, load_sensor_file

FS = 1000.0
ELLIPTIC = {"type": "elliptic", "order": 4, "cutoff_hz": 20.0, "ripple_db": 0.5,
            "attenuation_db": 60.0}
AC = {"type": "first-order", "btype": "highpass", "cutoff_hz": 0.1}
BANDPASS = {"type": "butterworth", "btype": "bandpass", "order": 2, "cutoff_hz": [0.1, 30.0]}
BODY = '[[channel]]\nkind = "acceleration"\nat = "wheel"\n'


def toml_stage(stage: dict) -> str:
    def value(v):
        return f'"{v}"' if isinstance(v, str) else repr(list(v) if isinstance(v, tuple) else v)
    return "{" + ", ".join(f"{k} = {value(v)}" for k, v in stage.items()) + "}"


def sensor_file(tmp_path, stages, name="s.toml"):
    path = tmp_path / name
    text = BODY if not stages else BODY + "prefilter = [" + ", ".join(
        toml_stage(s) for s in stages) + "]\n"
    path.write_text(text, encoding="utf-8")
    return path


DIRECT = [
    ({"type": "first-order", "cutoff_hz": 30.0},
     lambda: signal.butter(1, 30.0, fs=FS, output="sos")),
    ({"type": "butterworth", "order": 4, "cutoff_hz": 40.0},
     lambda: signal.butter(4, 40.0, fs=FS, output="sos")),
    ({"type": "butterworth", "btype": "highpass", "order": 2, "cutoff_hz": 0.2},
     lambda: signal.butter(2, 0.2, btype="highpass", fs=FS, output="sos")),
    ({"type": "butterworth", "btype": "bandpass", "order": 3, "cutoff_hz": [0.5, 60.0]},
     lambda: signal.butter(3, [0.5, 60.0], btype="bandpass", fs=FS, output="sos")),
    ({"type": "chebyshev1", "order": 5, "cutoff_hz": 30.0, "ripple_db": 1.0},
     lambda: signal.cheby1(5, 1.0, 30.0, fs=FS, output="sos")),
    ({"type": "chebyshev2", "order": 6, "cutoff_hz": 40.0, "attenuation_db": 50.0},
     lambda: signal.cheby2(6, 50.0, 40.0, fs=FS, output="sos")),
    (ELLIPTIC, lambda: signal.ellip(4, 0.5, 60.0, 20.0, fs=FS, output="sos")),
    ({"type": "elliptic", "btype": "highpass", "order": 3, "cutoff_hz": 1.0, "ripple_db": 1.0,
      "attenuation_db": 40.0},
     lambda: signal.ellip(3, 1.0, 40.0, 1.0, btype="highpass", fs=FS, output="sos")),
]


@pytest.mark.parametrize(("stage", "direct"), DIRECT,
                         ids=[f"{s['type']}-{s.get('btype', 'lowpass')}" for s, _ in DIRECT])
def test_designed_sections_are_scipys_direct_design(stage, direct):
    stages = parse(stage, "s.toml channel 0")
    np.testing.assert_array_equal(design(stages, 1.0 / FS), direct())
    assert parse(describe(stages), "again") == stages


@pytest.mark.parametrize(("stage", "edge_db"), [
    ({"type": "butterworth", "order": 3, "cutoff_hz": 25.0}, -10 * np.log10(2.0)),
    ({"type": "chebyshev1", "order": 4, "cutoff_hz": 25.0, "ripple_db": 1.0}, -1.0),
    ({"type": "chebyshev2", "order": 4, "cutoff_hz": 25.0, "attenuation_db": 40.0}, -40.0),
    ({**ELLIPTIC, "cutoff_hz": 25.0}, -0.5),
    ({"type": "first-order", "btype": "highpass", "cutoff_hz": 25.0}, -10 * np.log10(2.0)),
])
def test_designs_meet_their_specification_at_the_cut_off(stage, edge_db):
    """The specification itself as the reference: Butterworth -3 dB, Chebyshev I and elliptic
    -ripple at the pass-band edge, Chebyshev II -attenuation at the stop-band edge (the
    bilinear transform is pre-warped at the cut-off, so the digital filter meets it too)."""
    sos = design(parse(stage, "x"), 1.0 / FS)
    _, h = signal.sosfreqz(sos, worN=[25.0], fs=FS)
    assert 20 * np.log10(abs(h[0])) == pytest.approx(edge_db, abs=1e-6)


def test_sos_stage_is_taken_as_given_and_normalized():
    sos = signal.ellip(3, 0.3, 40.0, 25.0, fs=FS, output="sos")
    scaled = sos * 2.0  # a0 = 2: the same filter
    stages = parse({"sos": scaled.tolist(), "rate_hz": FS}, "x")
    np.testing.assert_allclose(design(stages, 1.0 / FS), sos, rtol=0, atol=1e-15)
    # the logger's rate within the time base's tolerance (0.5 us + 0.1 % of the step)
    design(stages, 1.0 / FS * (1 + 5e-4))
    with pytest.raises(SpecError, match="rate_hz = 1000 differs from the file's rate 500"):
        design(stages, 1.0 / 500.0)


def test_simulated_channel_is_sosfilt_of_the_noise_free_signal(tmp_path):
    stages = [ELLIPTIC, AC, {"type": "chebyshev2", "order": 4, "cutoff_hz": 80.0,
                             "attenuation_db": 40.0}]
    clean = scenario("quarter-car", sensors=sensor_file(tmp_path, []), noise=0.0,
                     length_m=60.0).simulate()
    logged = scenario("quarter-car", sensors=sensor_file(tmp_path, stages, "f.toml"),
                      noise=0.0, length_m=60.0).simulate()
    name = "acc_body_wheel_mps2"
    x = clean.channels[name]
    sos = np.vstack([signal.ellip(4, 0.5, 60.0, 20.0, fs=FS, output="sos"),
                     signal.butter(1, 0.1, btype="highpass", fs=FS, output="sos"),
                     signal.cheby2(4, 40.0, 80.0, fs=FS, output="sos")])
    expected = signal.sosfilt(sos, x, zi=signal.sosfilt_zi(sos) * x[0])[0]
    np.testing.assert_allclose(logged.channels[name], expected, rtol=0,
                               atol=1e-12 * np.abs(x).max())
    # the file's description gives the same stages back (metadata round trip)
    model = load_model("quarter_car")
    ch = channel_catalog(model, logged.metadata["channels"])[name]
    assert ch.prefilter == load_sensor_file(model, tmp_path / "f.toml").channels[0].prefilter


SINES = [
    (ELLIPTIC, [0.5, 3.0, 10.0, 19.0], 1e-3),
    ({"type": "chebyshev1", "order": 5, "cutoff_hz": 30.0, "ripple_db": 1.0}, [1.0, 10.0, 25.0],
     1e-3),
    ({"type": "chebyshev2", "order": 6, "cutoff_hz": 40.0, "attenuation_db": 50.0},
     [1.0, 10.0, 20.0], 1e-3),
    (AC, [0.25, 0.5, 3.0, 20.0], 1e-3),
    ({"type": "butterworth", "btype": "highpass", "order": 2, "cutoff_hz": 0.2},
     [0.5, 3.0, 20.0], 1e-3),
    ({"type": "chebyshev1", "btype": "highpass", "order": 3, "cutoff_hz": 0.2,
      "ripple_db": 0.5}, [0.5, 3.0, 20.0], 1e-3),
    ({"type": "butterworth", "btype": "bandpass", "order": 2, "cutoff_hz": [0.2, 40.0]},
     [0.5, 3.0, 20.0], 1e-3),
    ({"sos": signal.ellip(3, 0.3, 40.0, 25.0, fs=FS, output="sos").tolist(), "rate_hz": FS},
     [1.0, 10.0, 20.0], 1e-3),
]


@pytest.mark.parametrize(("stage", "freqs", "amp_tol"), SINES,
                         ids=[s.get("type", "sos") + "-" + s.get("btype", "lowpass")
                              for s, _, _ in SINES])
def test_compensation_gives_a_pass_band_sine_back(stage, freqs, amp_tol):
    """A sine in the pass band (at least 2.5 times a high-pass corner, below a low-pass
    cut-off), through the logger's filter and back: over the last three quarters of a 60 s
    record, its end included, its amplitude is within 0.1 % of the original's (the ripples
    here are 0.3-1 dB: 3.5-12 %) and its phase within 0.1 deg (uncompensated: degrees to tens
    of degrees; a mirror at the record's end instead of its continuation fails the bounds for
    the elliptic and Chebyshev low-passes). The first quarter is left out: the simulated
    filter starts from rest, a kink the sine's inverse cannot give back."""
    stages = parse(stage, "x")
    t = np.arange(60000) / FS
    mid = slice(15000, 60000)
    raw_off = []
    for f in freqs:
        x = np.sin(2 * np.pi * f * t + 0.3)
        logged = apply(x, stages, 1.0 / FS)
        back = compensate(logged, stages, 1.0 / FS)
        basis = np.column_stack([np.sin(2 * np.pi * f * t[mid] + 0.3),
                                 np.cos(2 * np.pi * f * t[mid] + 0.3)])
        a, b = np.linalg.lstsq(basis, back[mid], rcond=None)[0]
        assert abs(np.hypot(a, b) - 1.0) < amp_tol, (f, np.hypot(a, b))
        assert abs(np.degrees(np.arctan2(b, a))) < 0.1, (f, np.degrees(np.arctan2(b, a)))
        a0, b0 = np.linalg.lstsq(basis, logged[mid], rcond=None)[0]
        raw_off.append(abs(np.degrees(np.arctan2(b0, a0))) > 0.1
                       or abs(np.hypot(a0, b0) - 1) > amp_tol)
    assert any(raw_off)  # uncompensated, the bounds fail: the test can fail

def test_plain_low_pass_keeps_the_backward_run():
    """A Butterworth low-pass (the form before stages): the same filter run backward, exactly
    as scipy runs it (bit for bit), zero phase and the gain |H|^2."""
    stages = parse({"type": "butterworth", "order": 4, "cutoff_hz": 40.0}, "x")
    sos = signal.butter(4, 40.0, fs=FS, output="sos")
    rng = np.random.default_rng(3)
    y = rng.standard_normal(5000)
    rev = y[::-1]
    expected = signal.sosfilt(sos, rev, zi=signal.sosfilt_zi(sos) * rev[0])[0][::-1]
    np.testing.assert_array_equal(compensate(y, stages, 1.0 / FS), expected)


def test_half_power_band_and_lost_waves_in_the_sensors_record(tmp_path):
    stages = parse([ELLIPTIC, AC], "x")
    lo, hi = half_power_band(stages[1:], 1.0 / FS)
    assert lo == pytest.approx(0.1, rel=1e-6) and hi is None
    # the elliptic's -3 dB lies just above its 20 Hz pass-band edge
    lo, hi = half_power_band(stages[:1], 1.0 / FS)
    assert lo is None and 20.0 < hi < 23.0
    meas = scenario("quarter-car", sensors=sensor_file(tmp_path, [ELLIPTIC, AC]),
                    speed_kmh=18.0, length_m=60.0).simulate()
    model = vehicle_of(meas)
    _, record = checked_plan(meas, model, parameters_of(meas, model, None))
    lost = record["prefilters"]["acc_body_wheel_mps2"]
    assert lost["compensation"] == ["zero-phase", "inverse"]
    assert parse(BANDPASS, "x")[0].compensation == "inverse and zero-phase"
    assert lost["longest_wave_m"] == pytest.approx(5.0 / 0.1, rel=1e-6)  # v / f_c
    assert lost["shortest_wave_m"] == pytest.approx(5.0 / hi, rel=1e-6)
    # the AC coupling's 50 m is shorter than the integrators' 250 m: the band claimed
    assert record["longest_wave_m"] == pytest.approx(50.0, rel=1e-6)
    assert record["highpass_wave_m"] == 250.0


@pytest.fixture(scope="module")
def drives(tmp_path_factory):
    """A quarter car at 18 km/h (the 0.5-50 m band is 0.1-10 Hz, inside the 20 Hz elliptic's
    pass band: at 36 km/h its cut-off is the band's 0.5 m edge and removes the road there),
    with a body accelerometer plain and through the logger's filters (an elliptic anti-alias
    low-pass, an AC coupling, both, a Butterworth band-pass 0.1-30 Hz)."""
    tmp = tmp_path_factory.mktemp("filters")
    out = {}
    for label, stages in (("plain", []), ("elliptic", [ELLIPTIC]), ("ac", [AC]),
                          ("both", [ELLIPTIC, AC]), ("bandpass", [BANDPASS])):
        out[label] = scenario("quarter-car", sensors=sensor_file(tmp, stages, f"{label}.toml"),
                              speed_kmh=18.0, length_m=300.0).simulate()
    return out


ESTIMATORS = ["sta-implicit", "akf-rts"]


@pytest.fixture(scope="module")
def clean(drives):
    return run_accuracy(drives["plain"], estimators=ESTIMATORS)


@pytest.mark.parametrize("label", ["elliptic", "ac", "both", "bandpass"])
def test_estimate_through_the_logger_filters_within_1_2x(drives, clean, label):
    estimators = ESTIMATORS
    logged = run_accuracy(drives[label], estimators=estimators)
    for name in estimators:
        assert logged[name].rms_mm <= 1.2 * clean[name].rms_mm, (name, logged[name],
                                                                 clean[name])
    # the same file with its filter unstated is far off: the test can fail
    model = load_model("quarter_car")
    bare = describe_channels(drives[label], model, drives["plain"].metadata["sensors"])
    blind = run_accuracy(bare, estimators=["akf-rts"])["akf-rts"]
    assert blind.rms_mm > 2.0 * clean["akf-rts"].rms_mm, blind


@pytest.mark.parametrize(("stage", "fragments"), [
    ({"type": "bessel", "cutoff_hz": 10}, ["prefilter type", "elliptic", "sos"]),
    ({"type": "butterworth", "btype": "notch", "cutoff_hz": 10}, ["btype", "bandpass"]),
    ({"type": "butterworth", "order": 9, "cutoff_hz": 10}, ["order", "1..8"]),
    ({"type": "first-order", "order": 2, "cutoff_hz": 10}, ["order", "first-order", "1"]),
    ({"type": "butterworth", "btype": "bandpass", "cutoff_hz": 10}, ["cutoff_hz", "[lo, hi]"]),
    ({"type": "butterworth", "btype": "bandpass", "cutoff_hz": [20, 10]}, ["lo < hi"]),
    ({"type": "elliptic", "order": 4, "cutoff_hz": 20, "ripple_db": 0.5},
     ["attenuation_db", "missing"]),
    ({"type": "chebyshev1", "order": 4, "cutoff_hz": 20}, ["ripple_db", "missing"]),
    ({"type": "butterworth", "cutoff_hz": 20, "ripple_db": 1}, ["ripple_db", "do not apply"]),
    ({**ELLIPTIC, "attenuation_db": 0.2}, ["attenuation_db must exceed"]),
    ({"sos": [[1, 0, 0, 1, -2.5, 1.2]], "rate_hz": 1000}, ["sos[0]", "unstable"]),
    ({"sos": [[1, 0, 0, 1, 0]], "rate_hz": 1000}, ["sos", "b0, b1, b2, a0, a1, a2"]),
    ({"sos": [[1, 0, 0, 1, 0, 0]]}, ["rate_hz"]),
], ids=["type", "btype", "order", "first-order-order", "bandpass-cutoff", "lo-hi",
        "elliptic-attenuation", "chebyshev1-ripple", "extra-key", "attenuation-ripple",
        "unstable", "sos-shape", "sos-rate"])
def test_bad_stages_name_the_file_channel_and_key(tmp_path, stage, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(BODY + f"prefilter = [{toml_stage({'type': 'butterworth', 'cutoff_hz': 40})}"
                    f", {toml_stage(stage)}]\n", encoding="utf-8")
    with pytest.raises(SpecError) as info:
        load_sensor_file(load_model("quarter_car"), path)
    message = str(info.value)
    assert str(path) in message and "channel 0 prefilter[1]" in message, message
    for fragment in fragments:
        assert fragment in message, message


def test_a_sections_rate_other_than_the_files_is_refused_naming_the_key(tmp_path):
    sos = signal.butter(2, 20.0, fs=500.0, output="sos").tolist()
    path = tmp_path / "s.toml"
    path.write_text(BODY + f"prefilter = {toml_stage({'sos': sos, 'rate_hz': 500.0})}\n",
                    encoding="utf-8")
    with pytest.raises(SpecError) as info:
        scenario("quarter-car", sensors=path, length_m=20.0).simulate()
    message = str(info.value)
    assert str(path) in message and "rate_hz = 500" in message and "1000" in message, message


def test_estimate_cli_records_the_stages_and_refuses_a_wrong_rate(tmp_path, capsys):
    """A recording through the command line: its stages come back from the file's metadata and
    land in the estimate's sensors record; sections at another rate, given by --sensors, are
    refused in one line that names the sensor file and the key, and nothing is written."""
    from modelgen.cli import main
    from modelgen.estimation.estimate_files import load_estimate

    meas_path, est_path = tmp_path / "m.csv", tmp_path / "e.csv"
    sensors = sensor_file(tmp_path, [ELLIPTIC, AC])
    assert main(["simulate", "--scenario", "quarter-car", "--sensors", str(sensors),
                 "--length", "100", "--out", str(meas_path)]) == 0
    assert main(["estimate", str(meas_path), "--out", str(est_path)]) == 0
    record = load_estimate(est_path)[0].metadata["sensors"]
    lost = record["prefilters"]["acc_body_wheel_mps2"]
    assert lost["stages"] == [ELLIPTIC, AC]
    assert lost["longest_wave_m"] == pytest.approx(20.0 / 0.1, rel=1e-6)  # 72 km/h / 0.1 Hz
    capsys.readouterr()
    wrong = tmp_path / "wrong.toml"
    sos = signal.butter(2, 20.0, fs=500.0, output="sos").tolist()
    wrong.write_text(BODY + f"prefilter = {toml_stage({'sos': sos, 'rate_hz': 500.0})}\n",
                     encoding="utf-8")
    out = tmp_path / "e2.csv"
    assert main(["estimate", str(meas_path), "--sensors", str(wrong), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(wrong) in err and "rate_hz" in err, err
    assert not out.exists()


def test_the_causal_chain_refuses_a_prefiltered_channel_in_one_line(tmp_path, capsys):
    """Undoing a filter's phase looks ahead: ``estimate --causal`` (the ECU chain's mirror)
    refuses the channel, exit 1, one line naming it, nothing written."""
    from modelgen.cli import main

    meas_path, out = tmp_path / "m.csv", tmp_path / "e.csv"
    sensors = sensor_file(tmp_path, [ELLIPTIC])
    # a deflection sensor beside it, so that the chain can take the channels at all
    sensors.write_text(sensors.read_text(encoding="utf-8")
                       + '[[channel]]\nkind = "deflection"\nof = "wheel"\n', encoding="utf-8")
    assert main(["simulate", "--scenario", "quarter-car", "--sensors", str(sensors),
                 "--length", "60", "--out", str(meas_path)]) == 0
    capsys.readouterr()
    assert main(["estimate", str(meas_path), "--causal", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "acc_body_wheel_mps2" in err, err
    assert "pre-filtered" in err and "offline" in err, err
    assert not out.exists()


END_STAGES = [
    ({**ELLIPTIC, "cutoff_hz": 60.0}, FS),  # the corpus's anti-alias filter
    (ELLIPTIC, FS),
    ({"type": "chebyshev1", "order": 5, "cutoff_hz": 30.0, "ripple_db": 1.0}, FS),
    ({"type": "chebyshev2", "order": 6, "cutoff_hz": 40.0, "attenuation_db": 50.0}, FS),
    ({"sos": signal.ellip(3, 0.3, 40.0, 25.0, fs=500.0, output="sos").tolist(),
      "rate_hz": 500.0}, 500.0),
]


@pytest.mark.parametrize(("stage", "fs"), END_STAGES,
                         ids=["elliptic-60", "elliptic-20", "chebyshev1", "chebyshev2", "sos"])
def test_compensation_has_no_end_effect(stage, fs):
    """The record's ends are compensated as well as its inside: a band-limited random signal
    (white noise low-passed zero-phase by scipy to 0.4 of the filter's half-power corner),
    through a logger that was running before the record began (its first 5 s dropped), back:
    the error's rms over the first and over the last second is within twice the interior's
    (measured: 0.8-1.4 times), or within 5e-5 of the signal's rms where the interior is better
    than that (the Chebyshev II: 1e-7 inside, 1e-5 at the end). A mirror at the ends (the
    former continuation) leaves 0.3-1.4 % of the signal's rms in the first second and
    0.1-4 % in the last: a causal filter's delay, reversed."""
    stages = parse(stage, "x")
    dt = 1.0 / fs
    _, hi = half_power_band(stages, dt)
    rng = np.random.default_rng(7)
    band = signal.butter(8, 0.4 * hi, fs=fs, output="sos")
    x = signal.sosfiltfilt(band, rng.standard_normal(int(35 * fs)))
    x /= x.std()
    logged = apply(x, stages, dt)
    skip, sec = int(5 * fs), int(fs)
    err = compensate(logged[skip:], stages, dt) - x[skip:]
    rms = {k: float(np.sqrt(np.mean(err[s] ** 2))) for k, s in
           (("first", slice(0, sec)), ("inside", slice(5 * sec, -5 * sec)),
            ("last", slice(-sec, None)))}
    bound = max(2.0 * rms["inside"], 5e-5)
    assert rms["first"] <= bound and rms["last"] <= bound, rms


def test_ac_coupling_undone_on_a_record_begun_mid_stream():
    """A logger's AC coupling runs before the record begins, so the record's first sample is
    not 0: the causal inverse starts from rest (not from the steady state for a constant first
    sample, which through an integrator leaking at f_c / 1000 is a ramp of several times the
    signal), its offset removed with the mean. A band-limited random signal (1-20 Hz, white
    noise through scipy's zero-phase Butterworth), the first 5 s of the logger's output
    dropped: the error's rms is within 5e-3 of the signal's (measured 2e-3: what is left of
    the offset leaking away), over the first and the last second within 1e-2 (from the steady
    state: 2.4 times the signal's rms)."""
    fs = 1000.0
    stages = parse(AC, "x")
    band = signal.butter(8, [1.0, 20.0], btype="bandpass", fs=fs, output="sos")
    x = signal.sosfiltfilt(band, np.random.default_rng(1).standard_normal(45000))
    x /= x.std()
    logged = apply(x, stages, 1.0 / fs)[5000:]
    assert abs(logged[0]) > 0.1  # the filter's state at the record's start is not rest
    err = compensate(logged, stages, 1.0 / fs) - x[5000:]
    assert np.sqrt(np.mean(err ** 2)) < 5e-3
    for part in (slice(0, 1000), slice(-1000, None)):
        assert np.sqrt(np.mean(err[part] ** 2)) < 1e-2
