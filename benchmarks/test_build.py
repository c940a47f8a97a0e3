"""pytest-benchmark of building a user's vehicle: run with ``pytest benchmarks --benchmark-enable``.

The vehicle is tests/data/tandem_trailer.py (4 DOF, 2 inputs). ``test_cold_build`` builds it
into an empty cache (derive, generate, compile on the machine's cores, verify against the
oracle), ``test_cached_call`` times ``modelgen build`` on the built cache as a user meets it: a
fresh interpreter, the command line, the cache lookup and the module load. Goals (issue: user
vehicles): a cold build within 60 s on 2 cores, a cached call within 2 s. Nothing asserts a
timing; under ``--benchmark-disable`` each runs once, as a smoke test.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"


@pytest.fixture
def vehicle(tmp_path):
    for name in ("tandem_trailer.py", "tandem_trailer.toml"):
        shutil.copy(DATA / name, tmp_path / name)
    return tmp_path


def _build(folder: Path, cache: Path) -> None:
    env = {**os.environ, "MODELGEN_CACHE": str(cache)}
    subprocess.run([sys.executable, "-m", "modelgen", "-q", "build", "tandem_trailer.py"],
                   cwd=folder, env=env, check=True, capture_output=True, timeout=900)


def test_cold_build(benchmark, vehicle):
    caches = iter(range(1000))
    benchmark.pedantic(lambda: _build(vehicle, vehicle / f"cache{next(caches)}"), rounds=1,
                       iterations=1)


def test_cached_call(benchmark, vehicle):
    cache = vehicle / "cache"
    _build(vehicle, cache)
    benchmark.pedantic(lambda: _build(vehicle, cache), rounds=5, iterations=1)
