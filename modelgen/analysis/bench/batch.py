"""``modelgen bench batch``: throughput of ``modelgen batch`` on 1 and 2 local workers, and the
peak memory of streaming a long drive.

Throughput: ``--drives`` simulated full-car drives (lcpc-plates, ``--length`` m each, seeds
1..N) processed by :func:`modelgen.fleet.batch.run_batch` with 1 and then 2 worker processes
(``force``: every drive computed); samples per second of wall time and their ratio.

Streaming: a ``--minutes`` long full-car drive at 1 kHz, written as CSV piece by piece (the
lcpc-plates drive repeated, time and distance continued), then ``modelgen batch`` run on it in
a child process; its peak resident memory (``getrusage``) against the size the drive's
channels would take in memory as float64.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def register(suites: argparse._SubParsersAction) -> None:
    """Add ``modelgen bench batch``."""
    p = suites.add_parser("batch", help="batch throughput at 1 and 2 workers, streaming memory",
                          description=__doc__.split("\n\n")[0])
    p.add_argument("--drives", type=int, default=8, help="drives in the throughput set")
    p.add_argument("--length", type=float, default=1000.0,
                   help="length of each drive in m (default 1000)")
    p.add_argument("--minutes", type=float, default=60.0,
                   help="length of the streamed drive in minutes, i.e. 60 s units (default 60)")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=run)


def throughput(folder: Path, drives: int, length: float) -> dict[str, Any]:
    """Samples per second at 1 and 2 workers over the same drives."""
    from modelgen.fleet.batch import run_batch
    from modelgen.fleet.config import BatchConfig
    from modelgen.fleet.inputs import expand_inputs
    from modelgen.world.measurement_files import save_measurement
    from modelgen.world.scenarios import scenario

    inputs = folder / "drives"
    inputs.mkdir()
    samples = 0
    for seed in range(1, drives + 1):
        meas = scenario("lcpc-plates", seed=seed, length_m=length).simulate()
        save_measurement(inputs / f"drive{seed:03d}.csv", meas)
        samples += len(meas)
    paths = expand_inputs([str(inputs)])
    out: dict[str, Any] = {"drives": drives, "samples": samples}
    for workers in (1, 2):
        start = time.perf_counter()
        run_batch(paths, BatchConfig(), folder / f"out{workers}", workers=workers, force=True)
        wall = time.perf_counter() - start
        out[f"workers_{workers}"] = {"wall_s": wall, "samples_per_s": samples / wall}
    out["ratio_2_to_1"] = out["workers_2"]["samples_per_s"] / out["workers_1"]["samples_per_s"]
    return out


def long_drive(path: Path, minutes: float) -> tuple[int, int]:
    """Write a ``minutes`` long full-car CSV drive piece by piece; (samples, channels)."""
    from modelgen.io.atomic import atomic_open
    from modelgen.io.csv import TIME_COLUMN, csv_header, write_csv_rows
    from modelgen.io.metadata import encode_metadata
    from modelgen.world.scenarios import scenario

    base = scenario("lcpc-plates", length_m=1000.0).simulate()
    n = len(base) - 1  # one period without its repeated end sample
    total = int(round(minutes * 60.0 / base.dt))
    names = [TIME_COLUMN, "speed_mps", "distance_m", *base.channels]
    where = f"{path}: "
    with atomic_open(path, "w", force=True) as fh:
        meta = {k: v for k, v in base.metadata.items() if k != "source"}
        meta.update(vehicle=base.vehicle, sensors=base.sensors)
        fh.write(csv_header(names, encode_metadata(meta), where))
        done = 0
        while done < total:
            k = min(n, total - done)
            t = (done + np.arange(k)) * base.dt
            cols = {"speed_mps": base.speed[:k], "distance_m": t * float(base.speed[0]),
                    **{c: v[:k] for c, v in base.channels.items()}}
            write_csv_rows(fh, t, cols, names, done, where)
            done += k
    return total, len(base.channels) + 3


def streaming(folder: Path, minutes: float) -> dict[str, Any]:
    """Peak RSS of ``modelgen batch`` on a long drive, in a child process."""
    drive = folder / "long.csv"
    samples, columns = long_drive(drive, minutes)
    start = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    done = subprocess.run([sys.executable, "-m", "modelgen", "batch", str(drive), "--out",
                           str(folder / "long-out"), "--workers", "1", "--quiet"],
                          capture_output=True, text=True)
    wall = time.perf_counter() - start
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if done.returncode != 0:
        raise RuntimeError(f"modelgen batch failed: {done.stderr[-2000:]}")
    return {"minutes": minutes, "samples": samples, "file_mb": drive.stat().st_size / 1e6,
            "in_memory_float64_mb": samples * columns * 8 / 1e6,
            "peak_rss_mb": max(peak_kb, before) / 1024.0, "wall_s": wall,
            "samples_per_s": samples / wall}


def run(args: argparse.Namespace) -> int:
    """Measure and print; returns 0."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "t").mkdir()
        (root / "s").mkdir()
        results = {"throughput": throughput(root / "t", args.drives, args.length),
                   "streaming": streaming(root / "s", args.minutes)}
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    t, s = results["throughput"], results["streaming"]
    print(f"throughput: {t['drives']} drives, {t['samples']} samples: 1 worker "
          f"{t['workers_1']['samples_per_s']:.0f} samples/s, 2 workers "
          f"{t['workers_2']['samples_per_s']:.0f} samples/s, ratio {t['ratio_2_to_1']:.2f}")
    print(f"streaming: {s['minutes']:g} min at 1 kHz ({s['samples']} samples, "
          f"{s['file_mb']:.0f} MB CSV, {s['in_memory_float64_mb']:.0f} MB as float64): peak "
          f"RSS {s['peak_rss_mb']:.0f} MB, {s['wall_s']:.1f} s")
    return 0
