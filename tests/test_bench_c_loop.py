"""``modelgen bench speed``'s C loop exists wherever modelgen is installed: without a
checkout's generated/ the observer's C is rendered from the model, and the loop's source is
shipped in the package (setup.py copies benchmarks/c_loop.c into modelgen/_cext)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from modelgen.analysis.bench import speed

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")


def test_c_loop_without_a_checkout(tmp_path, monkeypatch):
    from modelgen.codegen.observers.step import step_function
    from modelgen.estimation.observer import Observer

    monkeypatch.setattr(speed, "GENERATED", tmp_path / "no-checkout")
    symbol = step_function("quarter_car", "sta", "implicit").name()
    source = speed.observer_source("quarter_car", symbol, tmp_path)
    assert source.parent == tmp_path and source.is_file()
    checkout = Path(__file__).resolve().parents[1]  # the tests' checkout, not the install
    committed = (checkout / "generated" / "quarter_car" / source.name).read_text()
    # the committed code, rendered (the banner's input hash leaves out the parameter sets)
    assert source.read_text().split("*/\n", 1)[1] == committed.split("*/\n", 1)[1]
    lib = speed.c_loop_library(symbol, source, tmp_path, single=False)
    obs = Observer("quarter_car", "sta", dt=1e-3, speed=20.0)
    info = obs.core.info(obs.core_name)
    Y = np.zeros((100, info["ny"]))
    p = obs.parameter_vector(obs.design(1e-3, 20.0)["gains"], 20.0)
    X, OUT = np.zeros((100, info["nx"])), np.zeros((100, info["nout"]))
    ns = speed.time_c_loop(lib, obs.initial_state(Y[0]), Y, p, 1e-3, X, OUT, info["nc"], 1)
    assert ns > 0
    X2, OUT2 = obs.run_arrays(Y, p, 1e-3)
    assert np.array_equal(X, X2) and np.array_equal(OUT, OUT2)
