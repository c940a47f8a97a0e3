"""pytest-benchmark suite of the compiled core: run with ``pytest benchmarks --benchmark-enable``.

For every full-car observer, five ways of running the same generated step function (see
:mod:`modelgen.analysis.bench.speed`, which ``modelgen bench speed`` runs with more samples and
prints as a table): the extension's batch run, the plain C loop over the same generated file
compiled with the extension's flags, CasADi's VM (``mapaccum``), the NumPy oracle
(:func:`modelgen.observers.oracle.step`), and one ``_core.run`` call per sample from Python;
then the SIMD lanes (``_core.run_lanes``, L drives of N / L samples) next to the scalar run
of the same variant: double, float over double arrays and float over float32 arrays.
Each benchmark records ``samples`` in its extra_info (sample-lanes for the lanes), so
nanoseconds per sample are ``stats.min / samples``; ``test_ratios`` (last) puts the ratios of
the minima into its extra_info and prints them. Nothing here asserts a timing: under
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


#: The lanes' variants: (precision, array dtype).
LANES_KINDS = {"f64": ("f64", np.float64), "f32": ("f32", np.float64),
               "f32-float32": ("f32", np.float32)}


@pytest.fixture(scope="module")
def lanes_blocks(inputs):
    """Per (observer, lanes kind): the Observer and run_lanes' arguments over L drives of
    N_RUN / L samples (consecutive pieces of the samples), 64-byte aligned."""
    from modelgen.runtime.aligned import aligned_empty

    Y, dt, v = inputs
    cache = {}

    def block(name: str, kind: str):
        if (name, kind) not in cache:
            precision, real = LANES_KINDS[kind]
            method, _, scheme = name.partition("/")
            ob = Observer(VEHICLE, method, scheme, precision=precision)
            info = _core.info(ob.core_name)
            lanes, n = info["lanes"], N_RUN // info["lanes"]
            p = ob.parameter_vector(ob.design(dt, v)["gains"], v)
            Yl = aligned_empty((1, n, info["ny"], lanes), real)
            Yl[0] = np.moveaxis(np.stack([Y[k * n:(k + 1) * n] for k in range(lanes)]), 0, -1)
            x0 = np.stack([ob.initial_state(Y[k * n]) for k in range(lanes)]).T[None]
            X = aligned_empty((1, n, info["nx"], lanes), real)
            OUT = aligned_empty((1, n, info["nout"], lanes), real)
            cache[name, kind] = ob, (np.ascontiguousarray(x0, real), Yl,
                                     np.tile(p, (lanes, 1)), np.full((lanes, 1), dt), X, OUT)
        return cache[name, kind]

    return block


@pytest.mark.parametrize("kind", list(LANES_KINDS))
@pytest.mark.parametrize("name", OBSERVERS)
def test_lanes(benchmark, name, kind, lanes_blocks):
    ob, args = lanes_blocks(name, kind)
    benchmark.group = name
    benchmark(_core.run_lanes, ob.core_name, *args)
    X, Y = args[4], args[1]
    _record(benchmark, name, f"lanes_{kind}", X.shape[1] * X.shape[3])
    # lane 0 is the scalar run of its drive (float32 y: the same values widened)
    Xs, OUTs = np.empty(X.shape[1:3]), np.empty(args[5].shape[1:3])
    _core.run(ob.core_name, args[0][0, :, 0].astype(np.float64),
              np.ascontiguousarray(Y[0, :, :, 0], np.float64), args[2][0], float(args[3][0, 0]),
              Xs, OUTs)
    assert np.array_equal(X[0, :, :, 0], Xs) and np.array_equal(args[5][0, :, :, 0], OUTs)


@pytest.mark.parametrize("name", OBSERVERS)
def test_extension_run_float(benchmark, name, inputs):
    """The scalar run of the float variant: the basis of the float lanes' ratios."""
    Y, dt, v = inputs
    method, _, scheme = name.partition("/")
    ob = Observer(VEHICLE, method, scheme, precision="f32")
    info = _core.info(ob.core_name)
    p = ob.parameter_vector(ob.design(dt, v)["gains"], v)
    X, OUT = np.empty((N_RUN, info["nx"])), np.empty((N_RUN, info["nout"]))
    benchmark.group = name
    benchmark(_core.run, ob.core_name, ob.initial_state(Y[0]), Y, p, dt, X, OUT)
    _record(benchmark, name, "extension_run_f32", N_RUN)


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
            for kind in LANES_KINDS:  # the lanes against the scalar run of their variant
                basis = ns.get("extension_run_f32" if kind.startswith("f32") else
                               "extension_run")
                if basis and ns.get(f"lanes_{kind}"):
                    ratios[name][f"extension_vs_lanes_{kind}"] = basis / ns[f"lanes_{kind}"]
    if not ratios:
        pytest.skip("no timings collected (run with --benchmark-enable)")
    benchmark.extra_info["ratios"] = ratios
    for name, r in ratios.items():
        print(f"{name:20s} ext {r['ns_per_sample']['extension_run']:8.1f} ns  "
              f"ext/C {r['extension_vs_c_loop']:5.2f}  VM/ext {r['casadi_vm_vs_extension']:5.1f}"
              f"  oracle/ext {r['numpy_oracle_vs_extension']:6.0f}"
              + "".join(f"  {k.removeprefix('extension_vs_')} {v:5.2f}" for k, v in r.items()
                        if k.startswith("extension_vs_lanes")))
