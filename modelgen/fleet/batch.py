"""Run a batch: every drive once per configuration, in parallel, resumable.

Layout of the output folder DIR::

    estimates/<stem>-<hash8>.csv   each drive's estimate (byte for byte ``modelgen estimate``'s)
    drives/<hash16>-<config16>.json  each drive's result: its summary rows and status
    summary.parquet, summary.csv   every row of every drive
    manifest.json                  the configuration and, per drive, its file, hash and status

A drive's key is its content hash and the configuration's digest, so a rerun skips every drive
whose result file exists with status ``ok`` (a failed drive is tried again; ``force`` redoes
all). Each result is written atomically when its drive finishes: a batch interrupted at any
point leaves finished drives and no partial file, and resumes where it stopped.

Scheduling: ``workers`` local processes (``concurrent.futures``; 1: in this process), or the
drives submitted to a running ``dask.distributed`` scheduler at ``scheduler`` (the same
function, so a cluster computes the same bits).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from modelgen.fleet.config import BatchConfig
from modelgen.fleet.drive import DriveResult, process_drive
from modelgen.fleet.inputs import content_hash
from modelgen.fleet.summary import write_geojson, write_summary
from modelgen.io.atomic import atomic_open

MANIFEST = "manifest.json"


@dataclass
class BatchReport:
    """What a batch did."""

    out_dir: Path
    done: int = 0
    skipped: int = 0
    failed: list[tuple[str, str]] = field(default_factory=list)
    rows: int = 0
    streamed: int = 0
    #: (drive, the one line on its gaps, restarts or standstill) of the drives that had some
    warnings: list[tuple[str, str]] = field(default_factory=list)


def _task(path: str, digest: str, config: dict[str, Any], estimate: str,
          result: str) -> dict[str, Any]:
    """One drive, as a picklable task: process it and write its result file atomically."""
    res = process_drive(Path(path), digest, BatchConfig(**config), Path(estimate))
    record = {"file": path, "input_hash": digest, "status": res.status,
              "message": res.message, "streamed": res.streamed, "estimate": res.estimate,
              "rows": res.rows, "paths": res.paths}
    with atomic_open(result, "w", force=True) as fh:
        json.dump(record, fh, allow_nan=True)
    return {k: v for k, v in record.items() if k not in ("rows", "paths")}


def run_batch(inputs: list[Path], config: BatchConfig, out_dir: Path, *, workers: int = 1,
              scheduler: str | None = None, force: bool = False,
              progress: Callable[[int, int], None] | None = None,
              geojson: Path | None = None) -> BatchReport:
    """Process ``inputs`` into ``out_dir`` (module doc); returns the report.

    Parameters
    ----------
    workers : int
        Local processes (1: in this process).
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler (``tcp://host:8786``); overrides workers.
    progress : callable, optional
        Called with (drives finished, drives to run).
    geojson : Path, optional
        Also write the segments of the drives with GPS channels as a GeoJSON map.
    """
    out_dir = Path(out_dir)
    (out_dir / "drives").mkdir(parents=True, exist_ok=True)
    (out_dir / "estimates").mkdir(parents=True, exist_ok=True)
    cfg = config.digest()
    plan, report = [], BatchReport(out_dir)
    entries = []
    for path in inputs:
        digest = content_hash(path)
        result = out_dir / "drives" / f"{digest[:16]}-{cfg}.json"
        estimate = out_dir / "estimates" / f"{Path(path).stem}-{digest[:8]}.csv"
        entries.append((path, digest, result))
        if not force and _finished(result):
            report.skipped += 1
            continue
        plan.append((str(path), digest, asdict(config), str(estimate), str(result)))
    for record in _execute(plan, workers, scheduler, progress):
        report.done += 1
        report.streamed += bool(record["streamed"])
        if record["status"] != "ok":
            report.failed.append((Path(record["file"]).name, record["message"]))
    rows, drives, records = [], [], []
    for path, digest, result in entries:
        record = json.loads(result.read_text())
        records.append(record)
        rows += record["rows"]
        drives.append({"file": str(path), "input_hash": digest, "status": record["status"],
                       "message": record["message"], "estimate": record["estimate"],
                       "result": result.name})
    report.failed = [(Path(d["file"]).name, d["message"]) for d in drives
                     if d["status"] != "ok"]
    report.warnings = [(Path(d["file"]).name, d["message"]) for d in drives
                       if d["status"] == "ok" and d["message"]]
    write_summary(out_dir, rows)
    if geojson is not None:
        write_geojson(Path(geojson), records)
    report.rows = len(rows)
    manifest = {"config": asdict(config), "config_digest": cfg, "drives": drives}
    with atomic_open(out_dir / MANIFEST, "w", force=True) as fh:
        json.dump(manifest, fh, indent=2, allow_nan=True)
    return report


def _finished(result: Path) -> bool:
    try:
        return json.loads(result.read_text()).get("status") == "ok"
    except (OSError, ValueError):
        return False


def _execute(plan: list[tuple[Any, ...]], workers: int, scheduler: str | None,
             progress: Callable[[int, int], None] | None) -> Any:
    total = len(plan)
    if not plan:
        return
    if scheduler:
        from distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = [client.submit(_task, *args, pure=False) for args in plan]
            for k, fut in enumerate(as_completed(futures), 1):
                yield fut.result()
                if progress:
                    progress(k, total)
        return
    if workers <= 1:
        for k, args in enumerate(plan, 1):
            yield _task(*args)
            if progress:
                progress(k, total)
        return
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures import as_completed as done_first

    with ProcessPoolExecutor(max_workers=workers, initializer=_one_thread_each) as pool:
        futures = [pool.submit(_task, *args) for args in plan]
        for k, fut in enumerate(done_first(futures), 1):
            yield fut.result()
            if progress:
                progress(k, total)


def _one_thread_each() -> None:
    """A pool worker parses and formats CSV on its own thread: the workers already use the
    cores, and Arrow's thread pool in each would only contend for them."""
    import pyarrow

    pyarrow.set_cpu_count(1)


def default_workers() -> int:
    """The cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)


__all__ = ["BatchReport", "DriveResult", "default_workers", "run_batch"]
