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


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_legacy_baseline_computes_the_same_bits(tmp_path, precision):
    """The benchmark's baseline (the helpers as exported functions calling libm fmax/fmin, as
    the generator wrote them before inlining) gives the inlined file's bits on a real drive."""
    import modelgen
    from modelgen.codegen.observers.step import step_function
    from modelgen.estimation.observer import Observer

    single = precision == "f32"
    symbol = step_function("quarter_car", "smo1", "implicit").name() + ("_f32" if single else "")
    source = speed.observer_source("quarter_car", symbol, tmp_path)
    legacy = speed.legacy_source(source, tmp_path)
    text = legacy.read_text()
    assert "static inline" not in text and ("fmaxf(x, y)" if single else "fmax(x, y)") in text
    m = modelgen.scenario("quarter-car", length_m=60.0).simulate()
    obs = Observer("quarter_car", "smo1", "implicit", precision=precision)
    Y = obs.measured(m)
    design = obs.design(m.dt, float(np.mean(m.speed)))
    p = obs.parameter_vector(design["gains"], design["speed_mps"])
    info = obs.core.info(obs.core_name)
    real = np.float32 if single else np.float64
    outs = []
    for path in (source, legacy):
        libdir = tmp_path / f"lib_{path.stem}"  # one library per file: the same symbols
        libdir.mkdir()
        lib = speed.c_loop_library(symbol, path, libdir, single=single)
        X, OUT = np.zeros((len(Y), info["nx"]), real), np.zeros((len(Y), info["nout"]), real)
        speed.time_c_loop(lib, obs.initial_state(Y[0]), Y, p, m.dt, X, OUT, info["nc"], 1)
        outs.append((X, OUT))
    assert np.array_equal(outs[0][0], outs[1][0]) and np.array_equal(outs[0][1], outs[1][1])
    X2, OUT2 = obs.run_arrays(Y, p, m.dt)
    assert np.array_equal(outs[0][0], X2) and np.array_equal(outs[0][1], OUT2)


def test_divider_floor_is_measured():
    floor = speed.divider_probe("f64", None)
    assert floor is not None and all(v > 0 for v in floor.values())
    ops = {"divides": 28, "sqrt": 8, "pow": 0}
    assert speed._floor_ns(ops, 8, "f64") == pytest.approx(
        (28 * floor["vector_divide_ns"] + 8 * floor["vector_sqrt_ns"]) / 4)


def test_arithmetic_floor_and_simd_ceiling_come_from_the_multiply_add_probe():
    probe = speed.divider_probe("f64", None)
    ops = {"operations": 412, "divides": 8, "sqrt": 8, "pow": 0}
    # 396 plain operations, each half a vector multiply-add pair shared by 4 lanes
    assert speed._arithmetic_floor_ns(ops, 8, "f64") == pytest.approx(
        396 * probe["vector_mul_add_ns"] / 8 + speed._floor_ns(ops, 8, "f64"))
    ceiling = speed.simd_ceiling("f64", None)
    assert ceiling == pytest.approx(4 * probe["scalar_mul_add_ns"] / probe["vector_mul_add_ns"])
    # a 4-double vector does the work of at most about 4 scalar operations, and no core runs
    # a vector slower than half a scalar one per element (loose: these are timings)
    assert 0.5 < ceiling < 8.0


def test_the_memory_floor_is_the_bytes_written_at_the_write_bandwidth():
    bandwidth = speed.write_bandwidth()
    assert 1e8 < bandwidth < 1e12  # bytes per second: 0.1 to 1000 GB/s
    info = {"nx": 28, "nout": 48}
    assert speed._memory_floor_ns(info) == pytest.approx(76 * 8 / bandwidth * 1e9)


def test_a_baseline_revision_is_read_from_the_checkout(tmp_path):
    from modelgen.errors import SpecError
    from modelgen.estimation.observer import Observer

    checkout = Path(__file__).resolve().parents[1]
    if not (checkout / ".git").exists() or shutil.which("git") is None:
        pytest.skip("needs the git checkout the tests run from")
    symbol = "mg_quarter_car_sta_implicit"
    source, nc = speed.baseline_source("HEAD", "quarter_car", symbol, tmp_path, checkout)
    assert source.read_text() == (checkout / "generated" / "quarter_car" /
                                  source.name).read_text()
    obs = Observer("quarter_car", "sta", "implicit")
    assert nc == obs.core.info(obs.core_name)["nc"]
    with pytest.raises(SpecError, match="--baseline no-such-rev: cannot read "
                                        "generated/quarter_car/quarter_car_sta_implicit.c"):
        speed.baseline_source("no-such-rev", "quarter_car", symbol, tmp_path, checkout)
