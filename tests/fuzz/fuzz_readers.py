"""Fuzz every reader of field files with mutated copies of real ones; run as a script in a
subprocess (tests/test_fuzz.py).

Seeds: a simulated measurement (CSV and MDF4), an estimate (CSV and ERD), a road profile
text, a parameter set (TOML), a sensor file (TOML) and, when the shared data are present, an
OpenCRG file. Mutations: truncation, flipped bytes, a deleted, duplicated or swapped line, a
number made huge or non-numeric, a changed unit suffix, a duplicated header. Acceptable: the
reader returns, or raises one of modelgen's errors with a one-line message. Prints a JSON
summary; exit 1 with the failing examples otherwise.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import warnings
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modelgen.errors import ModelgenError

EXAMPLES = int(os.environ.get("MG_FUZZ_EXAMPLES", "300"))
SHARED = Path(__file__).resolve().parents[3] / "shared" / "data"
COUNTS: dict[str, dict[str, int]] = {}
FAILURES: list[str] = []


def seeds(folder: Path) -> dict[str, tuple[Path, object]]:
    """name -> (seed file, reader)."""
    from modelgen.estimation.estimate_files import save_estimate
    from modelgen.estimation.observer import Observer
    from modelgen.io.crg import read_crg
    from modelgen.io.erd import read_erd
    from modelgen.io.profile_text import read_profile
    from modelgen.model.vehicle import load_model
    from modelgen.world.measurement_files import load_measurement, save_measurement
    from modelgen.world.scenarios import scenario
    from modelgen.world.sensors import load_sensor_file

    meas = scenario("quarter-car", length_m=12.0).simulate()
    save_measurement(folder / "m.csv", meas)
    save_measurement(folder / "m.mf4", meas)
    est = Observer("quarter_car", "sta").run(meas)
    save_estimate(folder / "e.erd", est, ("m", "m"))
    (folder / "p.txt").write_text("# distance elevation\n" + "".join(
        f"{0.05 * k:.3f} {0.001 * (k % 7):.4f}\n" for k in range(400)))
    model = load_model("quarter_car")
    params = Path(model.load_parameters().path)
    (folder / "params.toml").write_text(params.read_text())
    (folder / "sensors.toml").write_text(
        'name = "mine"\n[[channel]]\nname = "acc_body_mps2"\nkind = "acceleration"\n'
        'of = "z_s"\nsigma = 0.02\n[[channel]]\nname = "z_u_m"\nkind = "displacement"\n'
        'of = "z_u"\n')
    out = {
        "measurement_csv": (folder / "m.csv", load_measurement),
        "measurement_mdf": (folder / "m.mf4", load_measurement),
        "erd": (folder / "e.erd", read_erd),
        "profile_text": (folder / "p.txt", read_profile),
        "parameters_toml": (folder / "params.toml", model.load_parameters),
        "sensor_toml": (folder / "sensors.toml", lambda p: load_sensor_file(model, p)),
    }
    crg = SHARED / "opencrg"
    files = sorted(crg.glob("*.crg")) if crg.is_dir() else []
    if files:
        small = min(files, key=lambda p: p.stat().st_size)
        out["opencrg"] = (small, read_crg)
    return out


@st.composite
def mutation(draw, data: bytes):
    kind = draw(st.sampled_from(["truncate", "flip", "delete_line", "duplicate_line",
                                 "swap_lines", "huge", "word", "suffix", "header_twice"]))
    lines = data.split(b"\n")
    if kind == "truncate":
        return kind, data[:draw(st.integers(0, max(0, len(data) - 1)))]
    if kind == "flip":
        b = bytearray(data)
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(b) - 1))
            b[i] ^= 1 << draw(st.integers(0, 7))
        return kind, bytes(b)
    i = draw(st.integers(0, len(lines) - 1))
    j = draw(st.integers(0, len(lines) - 1))
    if kind == "delete_line":
        del lines[i]
    elif kind == "duplicate_line":
        lines.insert(i, lines[i])
    elif kind == "swap_lines":
        lines[i], lines[j] = lines[j], lines[i]
    elif kind == "huge":
        lines[i] = lines[i].replace(b"0", b"9e999", 1) if b"0" in lines[i] else lines[i] + b"1e400"
    elif kind == "word":
        lines[i] = lines[i].replace(b"1", b"x", 1) + b",,"
    elif kind == "suffix":
        lines[i] = lines[i].replace(b"_m", b"_mm", 1).replace(b"= ", b"= -", 1)
    elif kind == "header_twice":
        lines.insert(i, lines[min(j, len(lines) - 1)])
    return kind, b"\n".join(lines)


def run(name: str, seed: Path, reader, folder: Path) -> None:
    data = seed.read_bytes()

    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(mutation(data))
    def target(mut):
        kind, content = mut
        path = folder / f"fuzz{seed.suffix}"
        path.write_bytes(content)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                reader(path)
        except ModelgenError as exc:
            text = str(exc)
            if "\n" in text.strip() or not text.strip():
                FAILURES.append(f"{name}/{kind}: message not one line: {text[:300]!r}")
            COUNTS.setdefault(name, {}).setdefault(type(exc).__name__, 0)
            COUNTS[name][type(exc).__name__] += 1
            return
        except Exception as exc:  # noqa: BLE001 - the defect being looked for
            if len(FAILURES) < 40:
                FAILURES.append(f"{name}/{kind}: {type(exc).__name__}: {str(exc)[:300]}")
            COUNTS.setdefault(name, {}).setdefault("unexpected", 0)
            COUNTS[name]["unexpected"] += 1
            return
        COUNTS.setdefault(name, {}).setdefault("read", 0)
        COUNTS[name]["read"] += 1

    target()


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, (seed, reader) in seeds(folder).items():
            run(name, seed, reader, folder)
    print(json.dumps({"examples_per_reader": EXAMPLES, "outcomes": COUNTS,
                      "failures": FAILURES}))
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
