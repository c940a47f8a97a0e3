"""``modelgen bench ecu``: exported observers on an emulated Cortex-M4F.

Per observer: export the package (``modelgen export``, into a temporary folder), then flash
(text + rodata) and RAM (data + bss) of the library object with ``--gc-sections`` builds, the
step's stack (``-fstack-usage``, and a painted-stack run), instructions per step counted on
QEMU's mps2-an386 (one instruction per translation block, execution trace between markers),
estimated cycles and the CPU load of a 168 MHz Cortex-M4F at the package's rate (the cycle
model is :data:`modelgen.ecu.toolchain.EXTRA_CYCLES`), the golden test on the target and the
MISRA C:2012 findings; with ``--accuracy``, the causal pipeline's road error on the vehicle's
scenario against the truth (the package replayed on the host, its Python mirror, and the
offline estimate) and the package's difference from the mirror.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_OBSERVERS = ("sta/implicit", "smo1/implicit", "hosm/implicit")


def register(suites: argparse._SubParsersAction) -> None:
    """Add ``modelgen bench ecu``."""
    p = suites.add_parser("ecu", help="exported observers on an emulated Cortex-M4F: flash, "
                          "RAM, stack, instructions per step, CPU load, MISRA",
                          description=__doc__.split("\n\n")[1])
    p.add_argument("--vehicle", default="full_car", help="built-in vehicle or vehicle file")
    p.add_argument("--observer", action="append", metavar="METHOD/SCHEME",
                   help=f"repeatable; default {', '.join(DEFAULT_OBSERVERS)}")
    p.add_argument("--sensors", default="paper", help="sensor suite of the packages")
    p.add_argument("--accuracy", action="store_true",
                   help="also the causal pipeline's accuracy on the vehicle's scenario")
    p.add_argument("--keep", type=Path, metavar="DIR",
                   help="write the packages under DIR (default: a temporary folder)")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=run)


def measure(vehicle: str, observers: list[str], sensors: str, root: Path,
            with_accuracy: bool) -> dict[str, Any]:
    """Export and measure each observer under ``root``; results by ``METHOD/SCHEME``."""
    from modelgen.ecu.package import export_package, golden_scenario
    from modelgen.model.vehicle import as_vehicle

    results: dict[str, Any] = {}
    for name in observers:
        method, _, scheme = name.partition("/")
        out = root / f"{vehicle}_{method}_{scheme}".replace("-", "_")
        export_package(vehicle, method, scheme or "implicit", out, sensors=sensors,
                       force=True)
        manifest = json.loads((out / "export.json").read_text())
        row = {**manifest.get("target", {}), "misra": manifest.get("misra"),
               "package": str(out)}
        if with_accuracy:
            sc = golden_scenario(as_vehicle(vehicle), sensors, manifest["rate_hz"])
            row["accuracy"] = causal_accuracy(out, manifest, sc.name)
        results[name] = row
    return results


def causal_accuracy(package: Path, manifest: dict[str, Any], scenario_name: str,
                    seed: int = 1, length_m: float | None = None) -> dict[str, Any]:
    """On a scenario: the road error against the truth of the offline estimate (with the
    observer's latency kept, and removed), of the Python mirror of the package's pipeline and
    of the package built on the host (replay), and the difference between the package and the
    mirror (mm, band 0.5-50 m RMS and raw RMS beyond the first 100 m)."""
    from modelgen.analysis.evaluation import accuracy
    from modelgen.ecu import toolchain
    from modelgen.ecu.mirror import EcuConfig, causal_estimate
    from modelgen.estimation.observer import Observer
    from modelgen.world.scenarios import scenario

    changes = {} if length_m is None else {"length_m": float(length_m)}
    sc = scenario(scenario_name, seed=seed, sensors=manifest["sensors"],
                  rate_hz=manifest["rate_hz"], **changes)
    meas = sc.simulate()
    # offline with the latency kept: what the package differs from is its causal
    # preprocessing, not the look-ahead an offline estimate adds (offline_aligned_rms_mm)
    observer = Observer(manifest["vehicle"], manifest["observer"], manifest["scheme"],
                        params=manifest.get("params"), precision="f32", align=False)
    config = EcuConfig(tuple(manifest["speed_range_kmh"]), manifest["speed_step_kmh"],
                       manifest["longest_wave_m"])
    offline = observer.run(meas, check=False)
    mirror = causal_estimate(observer, meas, config, check=False)
    channels = np.column_stack([meas.channels[c] for c in manifest["channels"]])
    inputs = np.column_stack([channels, meas.speed]).astype(np.float32)
    toolchain.make(package, "build/host/replay")
    road, _, status = toolchain.replay(package / "build" / "host" / "replay", inputs,
                                       len(observer.model.inputs))
    road = road.astype(float)
    keep = meas.distance >= 100.0
    return {
        "scenario": scenario_name, "seed": seed, "samples": len(meas.time),
        "offline_rms_mm": accuracy(offline, meas).rms_mm,
        "offline_aligned_rms_mm": accuracy(Observer(
            manifest["vehicle"], manifest["observer"], manifest["scheme"],
            params=manifest.get("params"), precision="f32").run(meas, check=False),
            meas).rms_mm,
        "mirror_rms_mm": accuracy(mirror, meas).rms_mm,
        "package_rms_mm": accuracy(road, meas).rms_mm,
        "package_vs_mirror_band_rms_mm": accuracy(road, meas, truth_u=mirror.u).rms_mm,
        "package_vs_mirror_raw_rms_mm": float(np.sqrt(np.mean(
            (road[keep] - mirror.u[keep]) ** 2)) * 1e3),
        "package_status_bits": int(np.bitwise_or.reduce(status)),
    }


def table(vehicle: str, results: dict[str, Any]) -> str:
    """A fixed-width table, one line per observer."""
    head = (f"{'observer':16} {'flash B':>8} {'RAM B':>6} {'state B':>8} {'stack B':>8} "
            f"{'instr/step':>11} {'max':>6} {'cycles':>7} {'CPU %':>6} {'MISRA':>6} "
            f"{'golden':>7}")
    lines = [f"{vehicle} on qemu-system-arm -M mps2-an386 (Cortex-M4F, -O2, hard float)", head]
    for name, r in results.items():
        misra = r.get("misra") or {}
        lines.append(
            f"{name:16} {r['lib_flash_bytes']:8d} {r['lib_ram_bytes']:6d} "
            f"{r['state_bytes']:8d} {r['stack_usage_step_bytes']:8d} "
            f"{r['instructions_per_step_mean']:11.0f} {r['instructions_per_step_max']:6d} "
            f"{r['cycles_per_step_mean']:7.0f} {r['cpu_percent_at_1khz_168mhz']:6.2f} "
            f"{misra.get('total', '-'):>6} {r['golden_qemu']:>7}")
        if "accuracy" in r:
            a = r["accuracy"]
            lines.append(f"{'':16} road RMS mm on {a['scenario']}: offline "
                         f"{a['offline_rms_mm']:.3f}, causal mirror {a['mirror_rms_mm']:.3f}, "
                         f"package {a['package_rms_mm']:.3f}; package - mirror "
                         f"{a['package_vs_mirror_band_rms_mm']:.2g} mm")
    lines.append("stack: -fstack-usage of the step; CPU %: worst step at the package's rate "
                 "on a 168 MHz Cortex-M4F (cycle model in modelgen.ecu.toolchain)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Measure and print; returns 0."""
    from modelgen.ecu.toolchain import require
    from modelgen.errors import SpecError
    from modelgen.observers.methods import METHODS, SCHEMES

    observers = args.observer or list(DEFAULT_OBSERVERS)
    for name in observers:
        method, _, scheme = name.partition("/")
        if method not in METHODS or scheme not in SCHEMES:
            raise SpecError(f"--observer {name!r}: expected METHOD/SCHEME with METHOD in "
                            f"{', '.join(METHODS)} and SCHEME in {', '.join(SCHEMES)}")
    for tool in ("cc", "arm-none-eabi-gcc", "qemu-system-arm"):
        require(tool)
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
        results = measure(args.vehicle, observers, args.sensors, args.keep, args.accuracy)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            results = measure(args.vehicle, observers, args.sensors, Path(tmp), args.accuracy)
            for r in results.values():
                r.pop("package", None)
    print(json.dumps({"vehicle": args.vehicle, "observers": results}, indent=2) if args.json
          else table(args.vehicle, results))
    return 0
