"""Fuzzing, each target in a subprocess so that a crash fails the test (tests/fuzz/).

The default run draws a few hundred examples per target (about a minute in all);
``pytest tests/test_fuzz.py --hypothesis-profile=long`` draws 10,000 per target.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

FUZZ = Path(__file__).parent / "fuzz"
EXAMPLES = {"long": 10_000}


def _run(script: str, request) -> dict:
    profile = request.config.getoption("hypothesis_profile", default=None) or "default"
    env = {**os.environ, "MG_FUZZ_EXAMPLES": str(EXAMPLES.get(profile, 300))}
    done = subprocess.run([sys.executable, "-W", "ignore", str(FUZZ / script)],
                          capture_output=True, text=True, env=env, timeout=3600)
    assert done.returncode >= 0, f"{script} crashed (signal {-done.returncode}):\n" \
                                 f"{done.stderr[-3000:]}"
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    assert lines, f"{script} printed no summary (exit {done.returncode}):\n{done.stderr[-3000:]}"
    summary = json.loads(lines[-1])
    assert done.returncode == 0 and not summary["failures"], summary["failures"]
    return summary


def test_fuzz_the_compiled_core(request):
    """run/run_lanes/model/truth with broken and valid arguments: a correct result or a TypeError/
    ValueError/RuntimeError naming the argument, never a crash."""
    summary = _run("fuzz_core.py", request)
    outcomes = summary["outcomes"]
    assert outcomes["run"].get("ok", 0) > 0 and outcomes["run"].get("ValueError", 0) > 0
    assert outcomes["run_lanes"].get("ok float32", 0) > 0  # a float variant's float32 arrays
    assert outcomes["run_lanes"].get("ValueError", 0) > 0
    assert outcomes["model"].get("ok", 0) > 0 and outcomes["truth"].get("ok", 0) > 0


def test_fuzz_the_readers(request):
    """Mutated copies of real files through every reader: the file is read or one of
    modelgen's errors with a one-line message escapes, nothing else."""
    summary = _run("fuzz_readers.py", request)
    for reader, outcomes in summary["outcomes"].items():
        assert "unexpected" not in outcomes, reader
        assert sum(outcomes.values()) == summary["examples_per_reader"], reader


@pytest.mark.parametrize("alias", ["X=OUT", "X=Y"])
def test_core_refuses_shared_memory(alias):
    """Outputs that share memory with each other or with an input are refused (the loop
    would read what it already overwrote)."""
    import numpy as np

    from modelgen import _core

    name = "quarter_car/sta/implicit/f64"
    info = _core.info(name)
    n = 10
    Y = np.zeros((n, info["ny"]))
    X, OUT = np.zeros((n, info["nx"])), np.zeros((n, info["nout"]))
    if alias == "X=OUT":
        buf = np.zeros(n * (info["nx"] + info["nout"]))
        X = buf[: n * info["nx"]].reshape(n, info["nx"])
        OUT = buf[n * info["nx"] // 2: n * info["nx"] // 2 + n * info["nout"]].reshape(
            n, info["nout"])
    else:
        buf = np.zeros(n * max(info["nx"], info["ny"]) * 2)
        Y = buf[: n * info["ny"]].reshape(n, info["ny"])
        X = buf[: n * info["nx"]].reshape(n, info["nx"])
    with pytest.raises(ValueError, match="shares memory"):
        _core.run(name, np.zeros(info["nx"]), Y, np.ones(info["np"]), 1e-3, X, OUT)
    Y[3, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite value at sample 3, column 0"):
        _core.run(name, np.zeros(info["nx"]), np.array(Y), np.ones(info["np"]), 1e-3,
                  np.zeros((n, info["nx"])), np.zeros((n, info["nout"])))
