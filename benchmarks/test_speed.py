"""pytest-benchmark suite of the compiled core: run with ``pytest benchmarks --benchmark-enable``.

For every full-car observer, five ways of running the same generated step function (see
:mod:`modelgen.analysis.bench.speed`, which ``modelgen bench speed`` runs with more samples and
prints as a table): the extension's batch run, the plain C loop over the same generated file
compiled with the extension's flags, CasADi's VM (``mapaccum``), the NumPy oracle
(:func:`modelgen.observers.oracle.step`), and one ``_core.run`` call per sample from Python.
Each benchmark records ``samples`` in its extra_info, so nanoseconds per sample are
``stats.min / samples``; ``test_ratios`` (last) puts the ratios of the minima into its
extra_info and prints them. Nothing here asserts a timing: under
``--benchmark-disable`` (the default of this project's pytest configuration) every function
runs once, as a smoke test.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from modelgen import _core
from modelgen.analysis.bench import speed
from modelgen.estimation.observer import Observer
from modelgen.model.vehicle import load_model
from modelgen.observers.methods import METHODS, SCHEMES
from modelgen.observers.oracle import step as oracle_step

VEHICLE = "full_car"
OBSERVERS = [f"{m}/{s}" for m in METHODS for s in SCHEMES]
N_RUN, N_VM, N_REF, N_CALL = 100_000, 5_000, 300, 1_000
RESULTS: dict[str, dict[str, float]] = {}


@pytest.fixture(scope="module")
def inputs():
    return speed.samples(VEHICLE, N_RUN)


@pytest.fixture(scope="module")
def setups(inputs):
    """Per observer: Observer, p, x0, preallocated outputs, CasADi function."""
    from modelgen.codegen.observers.step import step_function

    Y, dt, v = inputs
    out = {}
    for name in OBSERVERS:
        method, _, scheme = name.partition("/")
        ob = Observer(VEHICLE, method, scheme)
        assert ob.core is _core  # a built-in vehicle runs in the installed extension
        info = _core.info(ob.core_name)
        p = ob.parameter_vector(ob.design(dt, v)["gains"], v)
        out[name] = {"ob": ob, "p": p, "x0": ob.initial_state(Y[0]),
                     "X": np.empty((N_RUN, info["nx"])), "OUT": np.empty((N_RUN, info["nout"])),
                     "nc": info["nc"], "f": step_function(VEHICLE, method, scheme)}
    return out


def _record(benchmark, name: str, kind: str, samples: int) -> None:
    benchmark.extra_info.update({"observer": name, "kind": kind, "samples": samples})
    stats = getattr(benchmark, "stats", None)
    if stats is not None and getattr(stats, "stats", None) is not None:
        RESULTS.setdefault(name, {})[kind] = stats.stats.min / samples * 1e9


@pytest.mark.parametrize("name", OBSERVERS)
def test_extension_run(benchmark, name, inputs, setups):
    Y, dt, _ = inputs
    s = setups[name]
    benchmark.group = name
    benchmark(_core.run, s["ob"].core_name, s["x0"], Y, s["p"], dt, s["X"], s["OUT"])
    _record(benchmark, name, "extension_run", N_RUN)


@pytest.mark.parametrize("name", OBSERVERS)
def test_c_loop(benchmark, name, inputs, setups, tmp_path_factory):
    Y, dt, _ = inputs
    s = setups[name]
    source = speed.GENERATED / VEHICLE / f"{s['f'].name().removeprefix('mg_')}.c"
    if not (speed.C_LOOP.is_file() and source.is_file()):
        pytest.skip("benchmarks/c_loop.c or generated/ not found (not a checkout)")
    lib = speed.c_loop_library(s["f"].name(), source, tmp_path_factory.mktemp("loop"), False)
    X, OUT = np.empty_like(s["X"]), np.empty_like(s["OUT"])
    ptr = ctypes.POINTER(ctypes.c_double)
    args = [a.ctypes.data_as(ptr) for a in (s["x0"], Y, s["p"])]

    def call():
        return lib.mg_c_loop(*args, ctypes.c_double(dt), ctypes.c_longlong(N_RUN), X.shape[1],
                             Y.shape[1], OUT.shape[1], s["nc"], X.ctypes.data_as(ptr),
                             OUT.ctypes.data_as(ptr))

    benchmark.group = name
    assert benchmark(call) > 0
    _record(benchmark, name, "c_loop", N_RUN)


@pytest.mark.parametrize("name", OBSERVERS)
def test_casadi_vm(benchmark, name, inputs, setups):
    import casadi as ca

    Y, dt, _ = inputs
    s = setups[name]
    vm = s["f"].mapaccum("vm", N_VM)
    args = [ca.DM(s["x0"]), ca.DM(Y[:N_VM].T), ca.DM(np.tile(s["p"][:, None], (1, N_VM))),
            ca.DM(np.full((1, N_VM), dt))]
    benchmark.group = name
    benchmark(vm, *args)
    _record(benchmark, name, "casadi_vm", N_VM)


@pytest.mark.parametrize("name", OBSERVERS)
def test_numpy_oracle(benchmark, name, inputs, setups):
    Y, dt, _ = inputs
    s = setups[name]
    method, _, scheme = name.partition("/")
    model = load_model(VEHICLE)

    def loop():
        x = s["x0"]
        for k in range(N_REF):
            x, _ = oracle_step(method, scheme, x, Y[k], s["p"], dt, model)

    loop()  # the model-matrix caches
    benchmark.group = name
    benchmark(loop)
    _record(benchmark, name, "numpy_oracle", N_REF)


@pytest.mark.parametrize("name", OBSERVERS)
def test_python_step(benchmark, name, inputs, setups):
    Y, dt, _ = inputs
    s = setups[name]
    X1, OUT1 = np.empty((1, s["X"].shape[1])), np.empty((1, s["OUT"].shape[1]))
    core = s["ob"].core_name

    def calls():
        for k in range(N_CALL):
            _core.run(core, s["x0"], Y[k:k + 1], s["p"], dt, X1, OUT1)

    benchmark.group = name
    benchmark(calls)
    _record(benchmark, name, "python_step", N_CALL)


def test_ratios(benchmark):
    """The ratios of the minima above (needs --benchmark-enable), printed and in extra_info."""
    benchmark(lambda: None)
    ratios = {}
    for name, ns in RESULTS.items():
        if {"extension_run", "c_loop", "casadi_vm", "numpy_oracle"} <= set(ns):
            ext = ns["extension_run"]
            ratios[name] = {"ns_per_sample": dict(ns),
                            "extension_vs_c_loop": ext / ns["c_loop"],
                            "casadi_vm_vs_extension": ns["casadi_vm"] / ext,
                            "numpy_oracle_vs_extension": ns["numpy_oracle"] / ext}
    if not ratios:
        pytest.skip("no timings collected (run with --benchmark-enable)")
    benchmark.extra_info["ratios"] = ratios
    for name, r in ratios.items():
        print(f"{name:20s} ext {r['ns_per_sample']['extension_run']:8.1f} ns  "
              f"ext/C {r['extension_vs_c_loop']:5.2f}  VM/ext {r['casadi_vm_vs_extension']:5.1f}"
              f"  oracle/ext {r['numpy_oracle_vs_extension']:6.0f}")
