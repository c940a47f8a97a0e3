"""``modelgen export``: the package builds and passes its golden test on the host and, bit for
bit, on an emulated Cortex-M4F (QEMU mps2-an386); its outputs follow the Python mirror; its
fault handling; its MISRA report.

The target tests need gcc-arm-none-eabi, libnewlib-arm-none-eabi and qemu-system-arm (and
cppcheck for MISRA), which .ci/run installs: outside CI they skip when the tools are missing,
under CI=true they fail.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from modelgen.ecu import toolchain
from modelgen.ecu.package import GOLDEN_SAMPLES, export_package
from modelgen.errors import SpecError

pytestmark = pytest.mark.skipif(shutil.which("cc") is None or shutil.which("make") is None,
                                reason="needs a host C compiler (cc) and make")


def need(*tools: str) -> None:
    """Skip without the tools, except under CI=true (then fail)."""
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true and {', '.join(missing)} missing (.ci/run installs them)")
        pytest.skip(f"{', '.join(missing)} not installed")


@pytest.fixture(scope="module")
def packages(tmp_path_factory):
    """Exports made once: name -> (folder, manifest)."""
    made = {}

    def get(vehicle: str, method: str, sensors: str = "paper"):
        key = f"{vehicle}_{method}_{sensors}"
        if key not in made:
            out = tmp_path_factory.mktemp("ecu") / key
            export_package(vehicle, method, "implicit", out, sensors=sensors, measure=False)
            made[key] = (out, json.loads((out / "export.json").read_text()))
        return made[key]

    return get


def test_package_layout_and_notice(packages):
    out, manifest = packages("full_car", "sta")
    prefix = manifest["prefix"]
    for name in (f"include/{prefix}.h", f"src/{prefix}.c", "src/mg_math.h", "Makefile",
                 "README.md", "example/main.c", "test/golden.h", "test/test_golden.c",
                 "tools/replay.c", "target/startup.c", "target/mps2_an386.ld"):
        head = "\n".join((out / name).read_text().splitlines()[:12])
        assert "SPDX-License-Identifier: MIT-0" in head, name
    header = (out / f"include/{prefix}.h").read_text()
    assert 'extern "C"' in header
    for macro in ("_NY 8U", "_NU 4U", "_RATE_HZ 1000U", "_Y_Z1_M 0", "_U_FRONT_LEFT",
                  "_STATUS_SLIDING_LOST"):
        assert macro in header, macro
    source = (out / f"src/{prefix}.c").read_text()
    assert "double" not in source.replace("double-buffered", "")
    # no runtime template: no casadi_* helpers, null checks or metadata functions
    assert "malloc" not in source and "casadi_" not in source and "CASADI" not in source
    assert "!=0) res" not in source.replace(" ", "") and "arg[" not in source
    assert manifest["golden"]["samples"] == GOLDEN_SAMPLES >= 2000


def test_header_compiles_as_cplusplus(packages, tmp_path):
    need("c++")
    out, manifest = packages("full_car", "sta")
    cpp = tmp_path / "use.cpp"
    prefix = manifest["prefix"]
    cpp.write_text(f'#include "{prefix}.h"\nint main() {{ {prefix}_state s; '
                   f'{prefix}_init(&s); return 0; }}\n')
    subprocess.run(["c++", "-c", f"-I{out / 'include'}", str(cpp), "-o", str(tmp_path / "u.o")],
                   check=True)


@pytest.mark.parametrize("vehicle,method", [("full_car", "sta"), ("half_tractor", "sta")])
def test_golden_passes_on_the_host_and_fails_when_an_output_changes(packages, vehicle, method,
                                                                   tmp_path):
    out, _ = packages(vehicle, method)
    done = toolchain.make(out, "test-host")
    assert "golden: PASS" in done.stdout
    copy = tmp_path / "tampered"
    shutil.copytree(out, copy, ignore=shutil.ignore_patterns("build"))
    golden = (copy / "test" / "golden.h").read_text()
    marker = "golden_road[GOLDEN_N]"
    head, tail = golden.split(marker, 1)
    first = tail.index("0x")
    digit = tail[first + 9]
    tail = tail[:first + 9] + ("1" if digit != "1" else "2") + tail[first + 10:]
    (copy / "test" / "golden.h").write_text(head + marker + tail)
    with pytest.raises(toolchain.ToolError, match="golden: FAIL|differ"):
        toolchain.make(copy, "test-host")


@pytest.mark.parametrize("vehicle,scenario_name,length", [("full_car", "lcpc-plates", 620.0),
                                                          ("half_tractor", "tractor-roll", 400.0)])
def test_package_follows_the_python_mirror(packages, vehicle, scenario_name, length):
    """The package replayed on the host against ``estimate --causal``'s pipeline: within
    0.1 mm (band 0.5-50 m) and, on lcpc-plates, within 1.5x the offline error."""
    from modelgen.analysis.bench.ecu import causal_accuracy

    out, manifest = packages(vehicle, "sta")
    acc = causal_accuracy(out, manifest, scenario_name, length_m=length)
    assert acc["package_vs_mirror_band_rms_mm"] < 0.1, acc
    assert acc["package_status_bits"] == 0
    if scenario_name == "lcpc-plates":
        assert acc["package_rms_mm"] <= 1.5 * acc["offline_rms_mm"], acc


def test_fault_handling(packages):
    """A NaN channel is bridged on the model (BRIDGED, then SETTLING for the recovery), an
    inf in the speed is rejected (outputs repeat, state held), a speed outside the range is
    clamped, and afterwards the run goes on."""
    out, manifest = packages("full_car", "sta")
    toolchain.make(out, "build/host/replay")
    n_y, n_u = len(manifest["channels"]), 4
    rng = np.random.default_rng(0)
    rows = np.zeros((400, n_y + 1), np.float32)
    rows[:, :n_y] = rng.normal(0, 1e-4, (400, n_y))
    rows[:, n_y] = 20.0
    rows[100, 2] = np.nan
    rows[200, n_y] = np.inf
    rows[300:, n_y] = 50.0  # 180 km/h: above the range
    road, loads, status = toolchain.replay(out / "build" / "host" / "replay", rows, n_u)
    bridged, settling, rejected = 16, 32, 2
    assert status[100] == bridged and status[200] == rejected
    assert np.all(status[101:200] == settling) and not np.any(status[:100])
    np.testing.assert_array_equal(loads[200], loads[199])
    assert np.all(status[300:] & 1) and not np.any(status[:100] & 1)
    assert np.all(np.isfinite(road)) and np.all(loads >= 0)


@pytest.mark.parametrize("sensors", ["paper", "instrumented"])
def test_gaps_follow_the_python_mirror(packages, sensors):
    """Dropouts (NaN runs of 50 ms, and of 200 ms: a restart) in the package replayed on the
    host against the mirror's bridging: the road within 0.01 mm (band) and the same samples
    flagged not valid; 50 ms dropouts every 5 s cost the paper suite under 30 % RMS (causal:
    no partner wheel's road from ahead, docs/robustness.md)."""
    from modelgen.analysis.evaluation import accuracy
    from modelgen.ecu.bridging import GapCounts
    from modelgen.ecu.mirror import EcuConfig, causal_estimate
    from modelgen.estimation.observer import Observer
    from modelgen.world.faults import SensorFaults
    from modelgen.world.scenarios import scenario

    out, manifest = packages("full_car", "sta", sensors)
    toolchain.make(out, "build/host/replay")
    observer = Observer("full_car", "sta", "implicit", precision="f32")
    config = EcuConfig(tuple(manifest["speed_range_kmh"]), manifest["speed_step_kmh"],
                       manifest["longest_wave_m"])
    rms = {}
    every_5s = SensorFaults(dropout_s=0.05, dropout_every_s=5.0)
    for label, faults in [("clean", None), ("50ms", every_5s),
                          ("200ms", SensorFaults(dropout_s=0.2, dropout_every_s=3.0))]:
        sc = scenario("lcpc-plates", seed=1, sensors=sensors, rate_hz=manifest["rate_hz"],
                      length_m=620.0,
                      **({} if faults is None else {"faults": faults}))
        meas = sc.simulate()
        mirror = causal_estimate(observer, meas, config, check=False)
        channels = np.column_stack([meas.channels[c] for c in manifest["channels"]])
        road, _, status = toolchain.replay(out / "build" / "host" / "replay",
                                           np.column_stack([channels, meas.speed]), 4)
        rms[label] = accuracy(road.astype(float), meas).rms_mm
        assert accuracy(road.astype(float), meas, truth_u=mirror.u).rms_mm < 0.01
        not_valid = (status & (2 | 4 | 8 | 16 | 32)) != 0
        if faults is None:
            assert mirror.valid is None and not not_valid.any()
            continue
        np.testing.assert_array_equal(not_valid, ~mirror.valid)
        gaps = mirror.metadata["gaps"]
        assert gaps["missing_samples"] == int(np.isnan(channels).any(axis=1).sum()) > 0
        counts = GapCounts.at(meas.dt)
        if label == "200ms":  # every gap restarts: settle samples flagged after each
            assert len(gaps["restarts_s"]) >= 6
            for t in gaps["restarts_s"]:
                k = int(round(t / meas.dt))
                assert np.all(status[k:k + counts.settle] & 32) and status[k - 1] & 16
        else:
            assert gaps["restarts_s"] == []
    if sensors == "paper":
        # measured: +20.4 %, 0.235 against 0.195 mm (seven 50 ms dropouts in 31 s, every
        # sample scored; +9.5 % when the metric's record ends turned about the last sample,
        # which inflated the clean drive's figure more)
        assert rms["50ms"] <= 1.30 * rms["clean"], rms


def test_step_masked_equals_a_missing_channel(packages, tmp_path):
    """The caller's ok flag 0 on a finite channel is the same gap as a NaN in it, bit for
    bit."""
    out, manifest = packages("full_car", "sta")
    prefix, n_y = manifest["prefix"], len(manifest["channels"])
    program = tmp_path / "masked.c"
    program.write_text(f"""#include <math.h>
#include <stdio.h>
#include <string.h>
#include "{prefix}.h"
static {prefix}_state a, b;
int main(void)
{{
    float y[{n_y}], z[{n_y}], ra[4], la[4], rb[4], lb[4];
    uint8_t ok[{n_y}];
    unsigned k, j, differ = 0U, sa = 0U, sb = 0U;
    {prefix}_init(&a);
    {prefix}_init(&b);
    for (k = 0U; k < 2000U; k++) {{
        for (j = 0U; j < {n_y}U; j++) {{
            y[j] = 0.002f * sinf(0.01f * (float)(k * (j + 1U)));
            z[j] = y[j];
            ok[j] = 1U;
        }}
        if ((k % 500U) >= 480U) {{
            ok[1] = 0U;
            z[1] = NAN;
        }}
        sa |= {prefix}_step_masked(&a, y, ok, 20.0f, ra, la);
        sb |= {prefix}_step(&b, z, 20.0f, rb, lb);
        differ += (memcmp(ra, rb, sizeof ra) != 0) || (memcmp(la, lb, sizeof la) != 0);
    }}
    printf("%u %u %u\\n", differ, sa, sb);
    return 0;
}}
""")
    exe = tmp_path / "masked"
    subprocess.run(["cc", "-std=c99", "-O2", f"-I{out / 'include'}", f"-I{out / 'src'}",
                    str(program), str(out / "src" / f"{prefix}.c"), "-lm", "-o", str(exe)],
                   check=True)
    differ, sa, sb = (int(v) for v in subprocess.run([str(exe)], capture_output=True,
                                                     text=True, check=True).stdout.split())
    assert differ == 0 and sa == sb and sa & 16 and sa & 32


def test_export_refuses_to_overwrite_a_foreign_folder(tmp_path):
    (tmp_path / "mine.txt").write_text("keep me")
    with pytest.raises(SpecError, match="not empty"):
        export_package("quarter_car", "sta", "implicit", tmp_path, measure=False)
    assert (tmp_path / "mine.txt").read_text() == "keep me"
    with pytest.raises(SpecError, match="single precision"):
        export_package("quarter_car", "sta", "implicit", tmp_path / "x", precision="f64")


def test_cli_export_and_estimate_causal(tmp_path):
    from modelgen.cli import main

    out = tmp_path / "pkg"
    assert main(["export", "quarter_car", "--observer", "smo1", "--speed-range", "30..110",
                 "--out", str(out), "--no-measure"]) == 0
    manifest = json.loads((out / "export.json").read_text())
    assert manifest["speed_range_kmh"] == [30.0, 110.0] and manifest["observer"] == "smo1"
    assert main(["export", "quarter_car", "--observer", "smo1", "--out", str(out),
                 "--no-measure"]) == 0  # an earlier export is replaced
    csv = tmp_path / "drive.csv"
    assert main(["simulate", "--scenario", "quarter-car", "--length", "80", "--out",
                 str(csv)]) == 0
    est = tmp_path / "est.csv"
    assert main(["estimate", str(csv), "--causal", "--precision", "f32", "--out",
                 str(est)]) == 0
    assert "causal" in est.read_text()[:4000]


# ------------------------------------------------------------------ on the emulated target
@pytest.mark.parametrize("vehicle,method", [("full_car", "sta"), ("full_car", "smo1"),
                                            ("full_car", "hosm"), ("half_tractor", "sta")])
def test_bit_identical_on_the_emulated_cortex_m4f(packages, vehicle, method):
    """Cross-compiled for a Cortex-M4F (hard float, -O2, -Werror) and run bare-metal on QEMU's
    mps2-an386 with semihosting: every output of the golden samples (a plate included for the
    full car) equals the host build's, bit for bit."""
    need("arm-none-eabi-gcc", "qemu-system-arm")
    out, manifest = packages(vehicle, method)
    text = toolchain.test_qemu(out)
    assert "golden: samples that differ 0" in text and "golden: PASS" in text
    if vehicle == "full_car":
        assert manifest["golden"]["scenario"] == "lcpc-plates"


def test_target_figures_and_misra(packages):
    """The measurements run on the emulator and the MISRA report stays within 40 findings,
    each rule with a deviation record."""
    need("arm-none-eabi-gcc", "qemu-system-arm", "cppcheck")
    from modelgen.ecu.measure import target_figures
    from modelgen.ecu.readme import DEVIATIONS

    out, manifest = packages("full_car", "sta")
    f = target_figures(out, manifest["prefix"])
    assert f["golden_qemu"] == "PASS" and f["lib_ram_bytes"] == 0
    assert f["steps_counted"] == 40 and f["instructions_per_step_mean"] > 100
    assert f["stack_usage_kind"] == "static" and f["stack_painted_bytes"] > 0
    misra = f["misra"]
    assert misra["total"] <= 40, misra["per_rule"]
    assert set(misra["per_rule"]) <= set(DEVIATIONS), misra["per_rule"]
