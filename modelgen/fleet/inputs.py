"""The drives of a batch: files, globs and folders of measurements, and their content hashes."""

from __future__ import annotations

import glob
import hashlib
from pathlib import Path

from modelgen.errors import DataError

#: Measurement file suffixes a batch takes.
SUFFIXES = (".csv", ".mf4", ".mdf")


def expand_inputs(specs: list[str]) -> list[Path]:
    """Every measurement named by ``specs`` (files, glob patterns, folders searched
    recursively), sorted and without duplicates; DataError naming a spec that matches none."""
    found: dict[str, Path] = {}
    for spec in specs:
        path = Path(spec)
        if path.is_dir():
            hits = [p for p in sorted(path.rglob("*")) if p.suffix.lower() in SUFFIXES]
        elif any(ch in spec for ch in "*?["):
            hits = [Path(p) for p in sorted(glob.glob(spec, recursive=True))
                    if Path(p).suffix.lower() in SUFFIXES]
        elif path.is_file():
            hits = [path]
        else:
            raise DataError(f"{spec}: no such file or folder")
        if not hits:
            raise DataError(f"{spec}: matches no measurement file ({', '.join(SUFFIXES)})")
        for p in hits:
            found.setdefault(str(p.resolve()), p)
    return [found[k] for k in sorted(found)]


def content_hash(path: Path, chunk: int = 1 << 20) -> str:
    """sha256 of a file's bytes (read in 1 MiB chunks)."""
    h = hashlib.sha256()
    with Path(path).open("rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()
