"""Write an exported package (``modelgen export``): the files, the golden data, the manifest.

Layout of DIR::

    include/mg_<vehicle>_<observer>.h   the API (calling sequence, sizes, indices, units)
    src/mg_<vehicle>_<observer>.c       core, gain schedule, causal preprocessing, step
    src/mg_math.h                       deterministic float math (same bits on every libm)
    example/main.c                      a firmware loop at the sample rate, static buffers
    test/golden.h, test/test_golden.c   recorded inputs and the host run's outputs, the check
    test/mg_io.h                        text and exit: stdio on a host, semihosting on target
    tools/replay.c                      a recording through the step on a host (binary I/O)
    bench/bench_step.c                  stack and instruction measurement on the target
    target/startup.c, target/mps2_an386.ld   bare-metal start-up for QEMU's MPS2 AN386
    Makefile, README.md, export.json    build, documentation, what the export was made from

Every file starts with the licence notice. The golden outputs come from the package itself,
built and run on the host (:mod:`modelgen.ecu.toolchain`), so ``make test-qemu`` checks the
target against the host bit for bit.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from modelgen import __version__
from modelgen.codegen.ecu_core import ExportCore, export_core
from modelgen.ecu.bridging import GapCounts, prediction_matrix
from modelgen.ecu.causal import CausalPlan, channel_matrix
from modelgen.ecu.csource import ExportSpec, c_comment, header, source
from modelgen.ecu.mirror import EcuConfig, pipeline
from modelgen.errors import SpecError

TEMPLATES = Path(__file__).parent / "templates"
MANIFEST = "export.json"
#: Samples in the golden test (the issue's floor is 2,000 including an obstacle).
GOLDEN_SAMPLES = 3000
#: Speed wobble (m/s amplitude, Hz) added to the golden drive's speed so that the golden test
#: also covers the coefficient renewal of the gain schedule.
GOLDEN_WOBBLE = (0.3, 0.5)


@dataclass
class ExportResult:
    """What :func:`export_package` made."""

    out_dir: Path
    prefix: str
    spec: ExportSpec
    golden: dict[str, Any]
    files: list[str] = field(default_factory=list)


def notice(vehicle: str, method: str, scheme: str, what: str) -> str:
    """The licence and provenance notice at the top of every file."""
    return (f"{what}\n"
            f"Exported by modelgen {__version__}: the {method} observer ({scheme} scheme) of "
            f"{vehicle}.\n"
            "SPDX-License-Identifier: MIT-0\n"
            "This generated file may be used, copied, modified and distributed for any purpose,\n"
            "without conditions and without warranty. It contains no code of CasADi's runtime\n"
            "templates: the core is written by modelgen from the observer's CasADi expression\n"
            "graph (CasADi claims no copyright on generated code, casadi/casadi#3015).\n"
            "Regenerate with `modelgen export` rather than editing.")


def golden_scenario(model: Any, sensors: str | Path, rate_hz: float) -> Any:
    """The drive the golden data are cut from: the vehicle's built-in scenario (its first
    obstacle inside the window), else a class C road at 60 km/h."""
    from modelgen.world.scenarios import SCENARIOS, Scenario, scenario

    for sc in SCENARIOS.values():
        if sc.vehicle == model.name or (not model.builtin and Path(str(sc.vehicle)).stem
                                        == model.name):
            starts = [getattr(o, "start", None) for o in sc.obstacles]
            starts = [s for s in starts if s is not None]
            speed = sc.speed_kmh / 3.6
            # end one second after the first obstacle (else after the golden samples), the
            # window being the drive's last GOLDEN_SAMPLES samples
            length = (GOLDEN_SAMPLES + 10) * speed / rate_hz
            if starts:
                length = max(length, min(starts) + 1.0 * speed)
            length = min(sc.length_m, length)
            return scenario(sc.name, sensors=sensors, rate_hz=rate_hz, length_m=length)
    vehicle = str(model.source.path) if not model.builtin else model.name
    length = (GOLDEN_SAMPLES + 10) * (60.0 / 3.6) / rate_hz
    return Scenario("export-golden", vehicle, None, 60.0, rate_hz, length, "C",
                    sensors=sensors)


def export_package(vehicle: Any, method: str, scheme: str, out_dir: Path, *,
                   params: Any = None, sensors: str | Path = "paper", rate_hz: float = 1000.0,
                   config: EcuConfig | None = None, precision: str = "f32",
                   force: bool = False, measure: bool = True) -> ExportResult:
    """Export ``method`` on ``vehicle`` as a C package in ``out_dir`` (module doc).

    Parameters
    ----------
    vehicle : str, Path or VehicleModel
    method, scheme : str
    out_dir : Path
        Written atomically: the package is made in a sibling temporary folder and renamed.
        An existing folder is replaced only when it holds an earlier export (its
        ``export.json``) or ``force`` is given; otherwise SpecError.
    params : str, Path or ParameterSet, optional
        The vehicle's parameters baked into the package (default set).
    sensors : str or Path
        The sensor suite the package reads (a suite name or a sensor file).
    rate_hz : float
        The sample rate the package runs at.
    config : EcuConfig
        Speed range, node spacing and the causal high-pass's longest wave.
    precision : str
        ``"f32"`` (the only one: ECUs with a single-precision FPU).
    force : bool
        Replace a non-empty ``out_dir`` that holds no earlier export.
    measure : bool
        Measure the package on the emulated target for its README (when arm-none-eabi-gcc and
        qemu-system-arm are installed; cppcheck adds the MISRA report).
    """
    from modelgen.ecu import toolchain
    from modelgen.ecu.measure import target_figures
    from modelgen.ecu.readme import readme
    from modelgen.ecu.toolchain import host_golden
    from modelgen.estimation.observer import Observer
    from modelgen.model.vehicle import as_vehicle

    if precision != "f32":
        raise SpecError(f"the ECU export writes single precision only (--precision f32), got "
                        f"{precision!r}")
    if not (isinstance(rate_hz, int | float) and np.isfinite(rate_hz) and rate_hz > 0):
        raise SpecError(f"rate must be a positive number of Hz, got {rate_hz!r}")
    out_dir = Path(out_dir)
    _check_target(out_dir, force)
    config = config or EcuConfig()
    model = as_vehicle(vehicle)
    observer = Observer(model, method, scheme, params=params, precision="f32")
    sc = golden_scenario(model, sensors, rate_hz)
    if model.speed_parameter is None:
        sc = replace(sc, params=None)
    meas = sc.simulate()
    plan, schedule = pipeline(observer, meas, config)
    core = export_core(model, observer.method, observer.scheme, observer.params, meas.dt)
    spec = ExportSpec(model.name, observer.method, observer.scheme, core, schedule, plan,
                      _channel_rows(model, meas, plan), tuple(model.inputs), meas.dt, "",
                      prediction_matrix(observer, meas.dt, config.reference_speed),
                      GapCounts.at(meas.dt))
    prefix = spec.prefix
    files = _files(spec, model)
    window = _golden_window(meas)
    inputs = _golden_inputs(meas, plan, window)
    parent = out_dir.parent if str(out_dir.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=parent))
    try:
        _write(tmp, files)
        road, loads, status = host_golden(tmp, prefix, inputs, len(spec.channels),
                                          len(spec.inputs))
        golden: dict[str, Any] = {"samples": len(inputs), "first_sample": int(window.start),
                  "scenario": sc.name, "status_bits": int(np.bitwise_or.reduce(status))}
        _write(tmp, {"test/golden.h": _golden_header(spec, inputs, road, loads, status, golden)})
        manifest = _manifest(spec, observer, config, sc, golden, rate_hz)
        figures = None
        if measure and toolchain.available("arm-none-eabi-gcc", "qemu-system-arm"):
            figures = target_figures(tmp, prefix)
            manifest["target"] = {k: v for k, v in figures.items() if k != "misra"}
            if "misra" in figures:
                manifest["misra"] = {k: figures["misra"][k] for k in ("total", "per_rule")}
        text = notice(model.name, spec.method, spec.scheme, "README.md of the exported observer.")
        _write(tmp, {MANIFEST: json.dumps(manifest, indent=2, sort_keys=True) + "\n",
                     "README.md": readme(manifest, spec, figures, text)})
        shutil.rmtree(tmp / "build", ignore_errors=True)
        _replace(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    names = sorted(str(p.relative_to(out_dir)) for p in out_dir.rglob("*") if p.is_file())
    return ExportResult(out_dir, prefix, spec, golden, names)


def _check_target(out_dir: Path, force: bool) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise SpecError(f"--out {out_dir}: exists and is not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not (out_dir / MANIFEST).is_file() \
            and not force:
        raise SpecError(f"--out {out_dir}: the folder is not empty and holds no earlier "
                        f"export ({MANIFEST}); choose another folder or pass --force to "
                        "replace it")


def _replace(tmp: Path, out_dir: Path) -> None:
    """Move the finished package into place; an earlier one is removed only afterwards."""
    old = None
    if out_dir.exists():
        old = out_dir.with_name(f".{out_dir.name}.old")
        shutil.rmtree(old, ignore_errors=True)
        out_dir.rename(old)
    tmp.rename(out_dir)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def _channel_rows(model: Any, meas: Any, plan: CausalPlan) -> list[tuple[str, str, str]]:
    from modelgen.world.sensors import channel_catalog

    catalog = channel_catalog(model, meas.metadata.get("channels") or ())
    rows = []
    for name in plan.channels:
        ch = catalog[name]
        unit = {"acceleration": "m/s^2", "deflection": "m"}.get(ch.kind)
        if unit is None:
            coord = model.coordinate_units[model.coordinates.index(ch.of)] if ch.of in \
                model.coordinates else "m"
            unit = coord
            if ch.kind == "acceleration":
                unit = f"{coord}/s^2"
        where = f" of {ch.of}" if ch.of else ""
        at = f" at {ch.at}" if ch.at is not None else ""
        rows.append((name, unit, f"{ch.kind}{where}{at}"))
    return rows


def _files(spec: ExportSpec, model: Any) -> dict[str, str]:
    P, M = spec.prefix, spec.macro

    def stamped(what: str) -> ExportSpec:
        return replace(spec, notice=notice(model.name, spec.method, spec.scheme, what))

    def template(name: str, what: str, hash_comment: bool = False) -> str:
        text = (TEMPLATES / name).read_text().replace("@P@", P).replace("@M@", M)
        head = notice(model.name, spec.method, spec.scheme, what)
        if hash_comment:
            return "".join(f"# {ln}".rstrip() + "\n" for ln in head.split("\n")) + "\n" + text
        return c_comment(head) + text

    return {
        f"include/{P}.h": header(stamped(f"{P}.h: the observer's API.")),
        f"src/{P}.c": source(stamped(f"{P}.c: the observer, its gain schedule and its "
                                     "causal preprocessing.")),
        "src/mg_math.h": template("mg_math.h", "mg_math.h: deterministic float math."),
        "example/main.c": template("main.c", "main.c: an example firmware loop."),
        "test/test_golden.c": template("test_golden.c", "test_golden.c: the golden test."),
        "test/mg_io.h": template("mg_io.h", "mg_io.h: text output and exit for tests."),
        "tools/replay.c": template("replay.c", "replay.c: a recording through the step."),
        "bench/bench_step.c": template("bench_step.c", "bench_step.c: target measurements."),
        "target/startup.c": template("startup.c", "startup.c: bare-metal start-up."),
        "target/mps2_an386.ld": template("mps2_an386.ld", "mps2_an386.ld: memory map."),
        "Makefile": template("Makefile.in", "Makefile of the exported observer.", True),
    }


def _golden_window(meas: Any) -> slice:
    n = len(meas.time)
    count = min(GOLDEN_SAMPLES, n)
    return slice(n - count, n)


def _golden_inputs(meas: Any, plan: CausalPlan, window: slice) -> np.ndarray:
    """(N, n_channels + 1) float32: the channels and the speed (with the wobble)."""
    b = channel_matrix(meas, plan)[window]
    t = meas.time[window] - meas.time[window][0]
    amp, freq = GOLDEN_WOBBLE
    speed = meas.speed[window] + amp * np.sin(2 * np.pi * freq * t)
    return np.column_stack([b, speed]).astype(np.float32)


def _hex_rows(a: np.ndarray) -> str:
    bits = np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)
    if bits.ndim == 1:
        return ",\n".join("    " + ", ".join(f"0x{v:08x}U" for v in bits[i:i + 8])
                          for i in range(0, len(bits), 8))
    return ",\n".join("    {" + ", ".join(f"0x{v:08x}U" for v in row) + "}" for row in bits)


def _golden_header(spec: ExportSpec, inputs: np.ndarray, road: np.ndarray, loads: np.ndarray,
                   status: np.ndarray, golden: dict[str, Any]) -> str:
    M = spec.macro
    n_y = len(spec.channels)
    head = notice(spec.vehicle, spec.method, spec.scheme,
                  f"golden.h: {golden['samples']} samples of scenario {golden['scenario']} "
                  f"(from sample {golden['first_sample']}) as float bits, and the outputs of\n"
                  "this package built and run on the host.")
    parts = [c_comment(head), "#ifndef MG_GOLDEN_H\n#define MG_GOLDEN_H\n",
             "#include <stdint.h>\n", f"#define GOLDEN_N {len(inputs)}U\n",
             f"static const uint32_t golden_y[GOLDEN_N][{M}_NY] = {{\n"
             f"{_hex_rows(inputs[:, :n_y])}\n}};\n",
             f"static const uint32_t golden_speed[GOLDEN_N] = {{\n"
             f"{_hex_rows(inputs[:, n_y])}\n}};\n",
             f"static const uint32_t golden_road[GOLDEN_N][{M}_NU] = {{\n{_hex_rows(road)}\n}};\n",
             f"static const uint32_t golden_loads[GOLDEN_N][{M}_NU] = {{\n"
             f"{_hex_rows(loads)}\n}};\n",
             "static const uint32_t golden_status[GOLDEN_N] = {\n" + ",\n".join(
                 "    " + ", ".join(f"{int(v)}U" for v in status[i:i + 16])
                 for i in range(0, len(status), 16)) + "\n};\n",
             "#endif /* MG_GOLDEN_H */\n"]
    return "\n".join(parts)


def _manifest(spec: ExportSpec, observer: Any, config: EcuConfig, sc: Any,
              golden: dict[str, Any], rate_hz: float) -> dict[str, Any]:
    core: ExportCore = spec.core
    plan = spec.plan
    return {
        "generator": f"modelgen {__version__}", "vehicle": spec.vehicle,
        "observer": spec.method, "scheme": spec.scheme, "precision": "f32",
        "prefix": spec.prefix, "params": observer.params.name,
        "param_values": dict(observer.params.values), "rate_hz": float(rate_hz),
        "speed_range_kmh": list(config.speed_range_kmh),
        "speed_step_kmh": config.speed_step_kmh, "longest_wave_m": config.longest_wave_m,
        "schedule": {"speeds_mps": [float(v) for v in spec.schedule.speeds],
                     "names": list(spec.schedule.names)},
        "sensors": str(sc.sensors), "channels": [c[0] for c in spec.channels],
        "direct": plan.direct, "highpass_hz": plan.cutoff_hz,
        "core": {"coef_instructions": core.coef.n_instructions(),
                 "fast_instructions": core.fast.n_instructions(),
                 "nc": core.fast.size1_in(2), "nx": core.fast.size1_in(0)},
        "layout_hash": observer.layout.layout_hash(), "golden": golden,
    }
