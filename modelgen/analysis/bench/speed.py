"""``modelgen bench speed``: nanoseconds per sample of the compiled core, side by side.

For each observer of one vehicle (default ``full_car``, every method and scheme) five ways of
running the same generated step function over the same samples are timed, each the best of
``--repeat`` runs:

``extension_run``    ``modelgen._core.run`` over N samples (the batch call ``Observer`` makes),
                     alternating with the C loop so both see the same machine state.
``extension_lanes``  ``modelgen._core.run_lanes`` over L drives of N / L samples (shifted copies
                     of the samples), ns per sample-lane, every state and output written: the
                     SIMD lanes variant a fleet batch runs (``Observer.run_many``).
``extension_lanes_in_place``
                     the same with the rows written in place (``run_lanes(..., stream=False)``):
                     each line is read for ownership before it is written, which the streamed
                     (non-temporal) writes ``extension_lanes`` makes past the last-level
                     cache avoid.
``extension_lanes_road``
                     the same lanes writing only the road per sample and the state once at the
                     end (``Observer.run_roads``), ns per sample-lane: under the memory cap.
``extension_run_cached``, ``extension_lanes_cached``
                     the same two over :data:`CACHED_SAMPLES` samples per drive, repeated, so
                     that every state and output stays in the cache: the arithmetic alone (the
                     streaming figures above are capped by the memory's write bandwidth once
                     the lanes write 608 bytes per sample-lane).
``extension_lanes_float``, ``extension_lanes_float_cached``
                     (``--precision f32``) ``extension_lanes`` and ``..._cached`` over float32
                     arrays end to end (``Observer.run_many(..., dtype="float32")``): the
                     all-float build reads and writes them directly, no conversion, half the
                     bytes.
``c_loop``           a plain C loop (``benchmarks/c_loop.c``) over the same generated file,
                     compiled now with the extension's flags (Python's CFLAGS and CCSHARED, then
                     cext/flags.txt) and timed inside C: the floor.
``c_loop_legacy``    the same C loop over the file as the generator wrote it before its helpers
                     were inlined (exported ``casadi_fmax/fmin/sq/fabs/sign`` functions, libm
                     fmin/fmax): the baseline of the inlining.
``c_loop_baseline``  with ``--baseline REV``: the same C loop over the observer's generated file
                     at git revision REV of the checkout (its own setup and fast), e.g. the
                     commit before a change to the generator: what the change gained.
``casadi_vm``        the CasADi Function's ``mapaccum`` over the samples, in CasADi's virtual
                     machine (inputs converted to DM before timing).
``numpy_oracle``  the NumPy oracle's step (:mod:`modelgen.observers.oracle`), one Python call
                     per sample, over a few thousand samples.
``python_step``      ``_core.run`` called from Python with N = 1, per sample.

The samples are the vehicle's benchmark scenario's measured coordinates (lcpc-plates for the
cars, simulated over 200 m, then mirrored end to end up to N samples so the signal stays
continuous). Per observer also: the lanes' floors, ``floor_ns`` (their divides and square
roots at the measured throughput of 32-byte vector divides and roots), ``arithmetic_floor_ns``
(that plus every other operation at the measured vector multiply-add throughput) and
``memory_floor_ns`` (the bytes written per sample-lane at the measured write bandwidth;
``memory_floor_float_ns`` the same for float32 arrays, ``--precision f32``); the
machine's ``simd_ceiling`` (a vector's multiply-adds over scalar ones: what the lanes can gain
over the scalar core at most when both are bound by arithmetic); and the lanes against today's
pre-inlining file (``c_loop_legacy_vs_lanes``, ``..._cached``). Ratios are reported against
the goals:
the batch run within 1.2x of the C loop, at least 40x faster than CasADi's VM and 500x faster
than the oracle, and about 150 ns or less per full-car sample. Timings are measured, never
asserted: compare ratios from one run on one machine.
"""

from __future__ import annotations

import argparse
import ctypes
import functools
import json
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.observers.methods import METHODS, SCHEMES

ROOT = Path(__file__).resolve().parents[3]
#: The C loop: the checkout's, else the copy shipped in the package (setup.py).
C_LOOP = next((p for p in (ROOT / "benchmarks" / "c_loop.c",
                           Path(__file__).resolve().parents[2] / "_cext" / "c_loop.c")
               if p.is_file()), ROOT / "benchmarks" / "c_loop.c")
GENERATED = ROOT / "generated"
#: Samples per drive of the in-cache timings: the states and outputs of L = 8 full-car
#: drives (1.2 MB) stay in the last-level cache and the Python call is 2-3 % of the time.
CACHED_SAMPLES = 256
GOALS = {"extension_vs_c_loop_max": 1.2, "casadi_vm_vs_extension_min": 40.0,
         "numpy_oracle_vs_extension_min": 500.0, "extension_ns_full_car_max": 150.0}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``modelgen bench speed``."""
    parser = subparsers.add_parser(
        "speed", help="ns per sample: batch run, C loop, CasADi VM, NumPy oracle, per call",
        description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=1_000_000,
                        help="samples of the batch run and the C loop (default 1e6)")
    parser.add_argument("--vm-samples", type=int, default=20_000,
                        help="samples of CasADi's VM (default 2e4)")
    parser.add_argument("--oracle-samples", type=int, default=2_000,
                        help="samples of the NumPy oracle (default 2000)")
    parser.add_argument("--vehicle", default="full_car")
    parser.add_argument("--observer", action="append", metavar="METHOD/SCHEME",
                        help="only these (repeatable), e.g. sta/implicit; default all")
    parser.add_argument("--repeat", type=int, default=5, help="best of this many (default 5)")
    parser.add_argument("--precision", choices=("f64", "f32"), default="f64",
                        help="the double (default) or float variants")
    parser.add_argument("--baseline", metavar="REV",
                        help="also time the C loop over the generated files of this git "
                             "revision of the checkout (c_loop_baseline)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Measure and print; returns the exit code."""
    from modelgen.errors import SpecError

    observers = args.observer or [f"{m}/{s}" for m in METHODS for s in SCHEMES]
    for name in observers:
        method, _, scheme = name.partition("/")
        if method not in METHODS or scheme not in SCHEMES:
            raise SpecError(f"--observer {name!r}: expected METHOD/SCHEME with METHOD in "
                            f"{', '.join(METHODS)} and SCHEME in {', '.join(SCHEMES)}")
    for flag in ("samples", "vm_samples", "oracle_samples", "repeat"):
        if getattr(args, flag) < 1:
            raise SpecError(f"--{flag.replace('_', '-')} must be >= 1")
    results = measure(args.vehicle, observers, args.samples, args.vm_samples,
                      args.oracle_samples, args.repeat, args.precision, args.baseline)
    print(json.dumps(results, indent=2) if args.json else table(results))
    return 0


# ------------------------------------------------------------------ inputs
def samples(vehicle: str, n: int) -> tuple[np.ndarray, float, float]:
    """The benchmark's measurement: a scenario's coordinates, mirrored end to end.

    Parameters
    ----------
    vehicle : str
        A vehicle: its first named scenario (lcpc-plates for the full car), else a class C
        road at 72 km/h; seed 1, 200 m.
    n : int
        Samples wanted.

    Returns
    -------
    Y : ndarray, (n, n_q)
        Measured coordinates, m or rad, C-contiguous.
    dt : float
        Sample interval, s.
    speed : float
        Mean speed, m/s.
    """
    from dataclasses import replace

    from modelgen.estimation.observer import Observer
    from modelgen.world.scenarios import SCENARIOS, Scenario

    sc = next((s for s in SCENARIOS.values() if s.vehicle == vehicle),
              Scenario("bench", vehicle, None, 72.0, 1000.0, 200.0, "C"))
    m = replace(sc, seed=1, length_m=200.0).simulate()
    Y = Observer(vehicle, "sta", "implicit").measured(m)
    period = np.vstack([Y, Y[-2:0:-1]])
    reps = -(-n // len(period))
    return np.ascontiguousarray(np.tile(period, (reps, 1))[:n]), m.dt, float(np.mean(m.speed))


# ------------------------------------------------------------------ the C loop
def observer_source(vehicle: str, symbol: str, workdir: Path) -> Path:
    """The generated C of one observer: the checkout's ``generated/`` file, else rendered
    from the model into ``workdir`` (an installed package ships no generated tree)."""
    stem = symbol.removeprefix("mg_")
    source = GENERATED / vehicle / f"{stem}.c"
    if source.is_file():
        return source
    rendered = workdir / f"{stem}.c"
    if not rendered.is_file():
        from modelgen.codegen.render import render_vehicle
        from modelgen.model.vehicle import load_model

        files = render_vehicle(load_model(vehicle), baked=False).files
        for name in (f"{stem}.c", f"{stem}.h"):
            (workdir / name).write_text(files[name])
    return rendered



#: The generated helpers as the generator wrote them before inlining (exported functions, libm
#: fmin/fmax), from which :func:`legacy_source` rebuilds the baseline file.
_LEGACY_HELPERS = {
    "casadi_sq": "casadi_real casadi_sq(casadi_real x) { return x*x;}",
    "casadi_fmax": "casadi_real casadi_fmax(casadi_real x, casadi_real y) { return fmax(x, y); }",
    "casadi_fmin": "casadi_real casadi_fmin(casadi_real x, casadi_real y) { return fmin(x, y); }",
    "casadi_fabs": "casadi_real casadi_fabs(casadi_real x) { return fabs(x); }",
    "casadi_sign": "casadi_real casadi_sign(casadi_real x) { return x<0 ? -1 : x>0 ? 1 : x;}",
}


def baseline_source(rev: str, vehicle: str, symbol: str, workdir: Path,
                    repo: Path | None = None) -> tuple[Path, int]:
    """An observer's generated ``.c`` and ``.h`` at git revision ``rev`` of a checkout,
    written to ``workdir``, and its number of setup values (the header's ``_NC``).

    ``repo`` is the checkout: by default the one modelgen runs from (an editable install),
    else the current directory's (an installed package is in no checkout).

    Raises
    ------
    SpecError
        When there is no git checkout or the revision has no such file.
    """
    import re

    from modelgen.errors import SpecError

    if repo is None:
        repo = ROOT if (ROOT / ".git").exists() else Path.cwd()
    stem = symbol.removeprefix("mg_")
    out = workdir / f"{stem}.c"
    for suffix in (".c", ".h"):
        name = f"generated/{vehicle}/{stem}{suffix}"
        try:
            done = subprocess.run(["git", "-C", str(repo), "show", f"{rev}:{name}"],
                                  check=True, capture_output=True, text=True)
        except (OSError, subprocess.CalledProcessError) as exc:
            detail = getattr(exc, "stderr", "") or str(exc)
            raise SpecError(f"--baseline {rev}: cannot read {name} from the checkout at "
                            f"{repo} ({detail.strip()}); run from a git checkout of modelgen "
                            "and give a revision that has the file") from None
        (workdir / f"{stem}{suffix}").write_text(done.stdout, encoding="utf-8")
    header = (workdir / f"{stem}.h").read_text(encoding="utf-8")
    found = re.search(rf"#define {symbol.upper()}_NC (\d+)", header)
    if found is None:
        raise SpecError(f"--baseline {rev}: {stem}.h defines no {symbol.upper()}_NC")
    return out, int(found.group(1))


def legacy_source(source: Path, workdir: Path) -> Path:
    """The generated file with its helpers as before inlining: the benchmark's baseline."""
    import re

    text = source.read_text(encoding="utf-8")
    single = source.stem.endswith("_f32")
    for name, legacy in _LEGACY_HELPERS.items():
        if single:  # the float file called the float functions
            legacy = re.sub(r"\b(fmax|fmin|fabs)\(", r"\1f(", legacy)
        text = re.sub(rf"static inline casadi_real {name}\([^)]*\) \{{[^\n]*\}}", legacy,
                      text)
    out = workdir / f"{source.stem}_legacy.c"
    out.write_text(text, encoding="utf-8")
    return out


def build_flags() -> list[str]:
    """The extension's compile flags: Python's CFLAGS and CCSHARED, then ``cext/flags.txt``."""
    from modelgen.codegen.compile import compile_flags

    return compile_flags()


def c_loop_library(symbol: str, source: Path, workdir: Path, single: bool) -> ctypes.CDLL:
    """Compile benchmarks/c_loop.c with one generated observer file into a shared library.

    Parameters
    ----------
    symbol : str
        The step function's symbol, e.g. ``mg_full_car_sta_implicit``.
    source : Path
        Its generated ``.c`` file.
    workdir : Path
        Where the library is written.
    single : bool
        A float (``_f32``) file.

    Returns
    -------
    ctypes.CDLL
        With ``mg_c_loop`` returning the elapsed ns (see benchmarks/c_loop.c).
    """
    from modelgen.codegen.compile import compiler

    out = workdir / f"lib{symbol}.so"
    cmd = [*compiler(), *build_flags(), "-shared", f"-DMG_STEP={symbol}",
           *(["-DMG_FLOAT"] if single else []), str(C_LOOP), str(source), "-o", str(out), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(out))
    lib.mg_c_loop.restype = ctypes.c_double
    return lib


def time_c_loop(lib: ctypes.CDLL, x0, Y, p, dt, X, OUT, nc: int, repeat: int) -> float:
    """Best of ``repeat`` C loops over Y (N, ny) into X (N, nx) and OUT (N, nout), ns/sample.

    The arrays' dtype (float64, or float32 for a float library) sets the C types; the inputs
    are converted to it first, as the extension's float run converts them."""
    single = X.dtype == np.float32
    real = ctypes.c_float if single else ctypes.c_double
    ptr = ctypes.POINTER(real)
    inputs = [np.ascontiguousarray(a, dtype=X.dtype) for a in (x0, Y, p)]
    args = [a.ctypes.data_as(ptr) for a in inputs]
    best = np.inf
    for _ in range(repeat):
        elapsed = lib.mg_c_loop(*args, real(dt), ctypes.c_longlong(len(Y)),
                                X.shape[1], Y.shape[1], OUT.shape[1], nc,
                                X.ctypes.data_as(ptr), OUT.ctypes.data_as(ptr))
        if elapsed < 0:
            raise RuntimeError(f"the C loop failed ({elapsed})")
        best = min(best, elapsed)
    return best / len(Y)


# ------------------------------------------------------------------ the measurements
def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def measure(vehicle: str, observers: list[str], n: int, n_vm: int, n_ref: int,
            repeat: int, precision: str = "f64", baseline: str | None = None
            ) -> dict[str, Any]:
    """Every timing of every observer, ns per sample, with the ratios and the goals.

    Parameters
    ----------
    vehicle : str
    observers : list of str
        ``"method/scheme"`` names.
    n, n_vm, n_ref : int
        Samples of the batch run and C loop, of CasADi's VM, of the NumPy oracle.
    repeat : int
        Each timing is the best of this many runs.
    precision : {"f64", "f32"}
        The variants timed (the CasADi VM and the oracle compute in double either way).
    baseline : str, optional
        A git revision of the checkout: its generated files are timed too (c_loop_baseline).

    Returns
    -------
    dict
        The JSON layout of benchmarks/README.md.
    """
    Y, dt, speed = samples(vehicle, max(n, n_vm, n_ref))
    results: dict[str, Any] = {"vehicle": vehicle, "samples": n, "vm_samples": n_vm,
                               "oracle_samples": n_ref, "repeat": repeat,
                               "precision": precision, "c_flags": build_flags(),
                               "goals": GOALS, "observers": {}}
    with tempfile.TemporaryDirectory(prefix="modelgen-bench-") as tmp:
        for name in observers:
            method, _, scheme = name.partition("/")
            results["observers"][name] = measure_observer(
                vehicle, method, scheme, Y, dt, speed, (n, n_vm, n_ref), repeat, Path(tmp),
                precision, baseline)
    return results


def measure_observer(vehicle: str, method: str, scheme: str, Y: np.ndarray, dt: float,
                     speed: float, counts: tuple[int, int, int], repeat: int,
                     workdir: Path, precision: str = "f64", baseline: str | None = None
                     ) -> dict[str, Any]:
    """The timings of one observer (ns per sample), its ratios and operation counts."""
    from modelgen.codegen.observers.step import step_function, vm_runner
    from modelgen.estimation.observer import Observer
    from modelgen.model.vehicle import load_model
    from modelgen.observers.oracle import step as oracle_step

    n, n_vm, n_ref = counts
    ob = Observer(vehicle, method, scheme, dt=dt, speed=speed, precision=precision)
    _core = ob.core
    info = _core.info(ob.core_name)
    p = ob.parameter_vector(ob.design(dt, speed)["gains"], speed)
    Yn = Y[:n]
    x0 = ob.initial_state(Yn[0])
    X, OUT = np.empty((n, info["nx"])), np.empty((n, info["nout"]))
    ns: dict[str, float | None] = {"extension_run": np.inf, "c_loop": None,
                                   "c_loop_legacy": None, "c_loop_baseline": None,
                                   "extension_lanes": None, "extension_lanes_in_place": None,
                                   "extension_lanes_road": None,
                                   "extension_run_cached": None,
                                   "extension_lanes_cached": None,
                                   "extension_lanes_float": None,
                                   "extension_lanes_float_cached": None}
    f = step_function(vehicle, method, scheme)
    single = precision == "f32"
    symbol = f.name() + ("_f32" if single else "")
    source = observer_source(vehicle, symbol, workdir)
    lib = legacy = None
    if C_LOOP.is_file() and source.is_file():
        lib = c_loop_library(symbol, source, workdir, single=single)
        legacy_dir = workdir / "legacy"
        legacy_dir.mkdir(exist_ok=True)
        legacy = c_loop_library(symbol, legacy_source(source, legacy_dir), legacy_dir,
                                single=single)
        real = np.float32 if single else np.float64
        Xc, OUTc = np.zeros(X.shape, real), np.zeros(OUT.shape, real)
        ns["c_loop"] = ns["c_loop_legacy"] = np.inf
        if baseline is not None:
            base_dir = workdir / "baseline"
            base_dir.mkdir(exist_ok=True)
            base_src, base_nc = baseline_source(baseline, vehicle, symbol, base_dir)
            base = c_loop_library(symbol, base_src, base_dir, single=single)
            Xb, OUTb = np.zeros(X.shape, real), np.zeros(OUT.shape, real)
            ns["c_loop_baseline"] = np.inf
    X.fill(0.0)  # touch every page before timing
    OUT.fill(0.0)
    # The batch run and the C loop alternate, so that both see the same machine state.
    for _ in range(repeat):
        ns["extension_run"] = min(ns["extension_run"], _best(
            lambda: _core.run(ob.core_name, x0, Yn, p, dt, X, OUT), 1) / n * 1e9)
        if lib is not None:
            ns["c_loop"] = min(ns["c_loop"],
                               time_c_loop(lib, x0, Yn, p, dt, Xc, OUTc, info["nc"], 1))
            ns["c_loop_legacy"] = min(ns["c_loop_legacy"], time_c_loop(
                legacy, x0, Yn, p, dt, Xc, OUTc, info["nc"], 1))
            if baseline is not None:
                ns["c_loop_baseline"] = min(ns["c_loop_baseline"], time_c_loop(
                    base, x0, Yn, p, dt, Xb, OUTb, base_nc, 1))
    if lib is not None and not (np.array_equal(Xc, X) and np.array_equal(OUTc, OUT)):
        raise RuntimeError(f"{ob.core_name}: the C loop and the extension disagree")
    lanes = info.get("lanes", 0)
    if lanes:
        (ns["extension_lanes"], ns["extension_lanes_in_place"], ns["extension_lanes_road"],
         ns["extension_lanes_float"]) = _time_lanes(ob, info, Yn, p, dt, repeat)
        (ns["extension_run_cached"], ns["extension_lanes_cached"],
         ns["extension_lanes_float_cached"]) = _time_cached(ob, info, Yn, p, dt, repeat)
    floats = ns["extension_lanes_float"] is not None

    Yv = Y[:n_vm]
    ns["casadi_vm"] = _best(vm_runner(f, ob.initial_state(Yv[0]), Yv, p, dt), repeat) / n_vm * 1e9

    model = load_model(vehicle)

    def oracle() -> None:
        x = ob.initial_state(Y[0])
        for k in range(n_ref):
            x, _ = oracle_step(method, scheme, x, Y[k], p, dt, model)

    oracle()  # fill the model-matrix caches first
    ns["numpy_oracle"] = _best(oracle, repeat) / n_ref * 1e9

    X1, OUT1 = np.empty((1, info["nx"])), np.empty((1, info["nout"]))
    n_py = min(n, 20_000)

    def per_call() -> None:
        run, core = _core.run, ob.core_name
        for k in range(n_py):
            run(core, x0, Y[k:k + 1], p, dt, X1, OUT1)

    ns["python_step"] = _best(per_call, repeat) / n_py * 1e9
    ext = ns["extension_run"]
    ratios = {"extension_vs_c_loop": ext / ns["c_loop"] if ns["c_loop"] else None,
              "c_loop_legacy_vs_c_loop": (ns["c_loop_legacy"] / ns["c_loop"]
                                          if ns["c_loop"] else None),
              "c_loop_baseline_vs_c_loop": (ns["c_loop_baseline"] / ns["c_loop"]
                                            if ns["c_loop"] and ns["c_loop_baseline"]
                                            else None),
              "extension_vs_lanes": ext / ns["extension_lanes"] if lanes else None,
              "extension_vs_lanes_road": ext / ns["extension_lanes_road"] if lanes else None,
              "extension_vs_lanes_cached": (ns["extension_run_cached"]
                                            / ns["extension_lanes_cached"] if lanes else None),
              "extension_vs_lanes_float": ext / ns["extension_lanes_float"] if floats else None,
              "extension_vs_lanes_float_cached": (ns["extension_run_cached"]
                                                  / ns["extension_lanes_float_cached"]
                                                  if floats else None),
              # the basis: lanes against today's (pre-inlining) file in a plain C loop
              "c_loop_legacy_vs_lanes": (ns["c_loop_legacy"] / ns["extension_lanes"]
                                         if lanes and ns["c_loop_legacy"] else None),
              "c_loop_legacy_vs_lanes_cached": (ns["c_loop_legacy"]
                                                / ns["extension_lanes_cached"]
                                                if lanes and ns["c_loop_legacy"] else None),
              "c_loop_legacy_vs_lanes_float": (ns["c_loop_legacy"] / ns["extension_lanes_float"]
                                               if floats and ns["c_loop_legacy"] else None),
              "c_loop_legacy_vs_lanes_float_cached": (
                  ns["c_loop_legacy"] / ns["extension_lanes_float_cached"]
                  if floats and ns["c_loop_legacy"] else None),
              "casadi_vm_vs_extension": ns["casadi_vm"] / ext,
              "numpy_oracle_vs_extension": ns["numpy_oracle"] / ext,
              "python_step_vs_extension": ns["python_step"] / ext}
    n_c, fast_ops, lane_ops = _split_counts(f)
    return {"ns_per_sample": ns, "ratios": ratios, "ops_per_step": f.n_instructions(),
            "ops_per_fast_step": fast_ops, "setup_values": n_c,
            "lanes": {"L": lanes, "isa": info.get("lanes_isa"), "ops_per_sample_lane": lane_ops,
                      "floor_ns": _floor_ns(lane_ops, lanes, precision, info.get("lanes_isa")),
                      "arithmetic_floor_ns": _arithmetic_floor_ns(lane_ops, lanes, precision,
                                                                  info.get("lanes_isa")),
                      "simd_ceiling": simd_ceiling(precision, info.get("lanes_isa"))
                      if lanes else None,
                      "memory_floor_ns": _memory_floor_ns(info) if lanes else None,
                      "memory_floor_float_ns": (_memory_floor_ns(info, 4) if floats
                                                else None),
                      "write_bandwidth_gb_s": write_bandwidth() / 1e9,
                      "divider": divider_probe(precision, info.get("lanes_isa"))}}


def _lanes_block(ob: Any, info: dict[str, Any], drives: list[np.ndarray], p: np.ndarray,
                 dt: float) -> tuple[np.ndarray, ...]:
    """run_lanes' arguments for L drives of equal length: Y, X and OUT 64-byte aligned (as
    ``Observer.run_many`` allocates them), in the lanes layout."""
    from modelgen.runtime.aligned import aligned_empty

    lanes, n = info["lanes"], len(drives[0])
    Yl = aligned_empty((1, n, info["ny"], lanes))
    Yl[0] = np.moveaxis(np.stack(drives), 0, -1)
    x0 = np.ascontiguousarray(np.stack([ob.initial_state(d[0]) for d in drives]).T)[None]
    P = np.tile(np.asarray(p, dtype=np.float64), (lanes, 1))
    DT = np.full((lanes, 1), float(dt))
    Xl, OUTl = aligned_empty((1, n, info["nx"], lanes)), aligned_empty((1, n, info["nout"], lanes))
    Xl.fill(0.0)  # touch every page before timing
    OUTl.fill(0.0)
    return x0, Yl, P, DT, Xl, OUTl


def _float_block(block: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """A float variant's run_lanes arguments (:func:`_lanes_block`) as float32 arrays end to
    end: x0, Y, X and OUT float32 (64-byte aligned), p and dt as they are."""
    from modelgen.runtime.aligned import aligned_empty

    x0, Yl, P, DT, Xl, OUTl = block
    Yf, Xf, OUTf = (aligned_empty(a.shape, np.float32) for a in (Yl, Xl, OUTl))
    Yf[...] = Yl
    Xf.fill(0.0)  # touch every page before timing
    OUTf.fill(0.0)
    return x0.astype(np.float32), Yf, P, DT, Xf, OUTf


def _time_lanes(ob: Any, info: dict[str, Any], Y: np.ndarray, p: np.ndarray, dt: float,
                repeat: int) -> tuple[float, float, float, float | None]:
    """Best of ``repeat`` run_lanes over L drives of len(Y) // L samples (shifted copies of Y),
    ns per sample-lane, writing every state and output (as run_many does, then in place),
    then writing the road only (the u outputs and the last state), then (a float variant)
    every state and output again over float32 arrays (None for a double one); lane 0 (the
    first rows of Y) must equal the scalar run's bits in all of them (the float32 run's
    against the scalar run of the same y rounded to float)."""
    lanes = info["lanes"]
    n = len(Y) // lanes
    shift = max(1, n // lanes)
    drives = [np.roll(Y[:n], -k * shift, axis=0) for k in range(lanes)]
    x0, Yl, P, DT, Xl, OUTl = _lanes_block(ob, info, drives, p, dt)
    single = info.get("precision") == "float"
    if single:
        x0f, Yf, _, _, Xf, OUTf = _float_block((x0, Yl, P, DT, Xl, OUTl))
    from modelgen.runtime.aligned import aligned_empty

    n_u = len(ob.layout.inputs)
    road = list(range(n_u, 2 * n_u))  # the outputs are zeta, then u
    X_last, U = aligned_empty((1, info["nx"], lanes)), aligned_empty((1, n, n_u, lanes))
    U.fill(0.0)
    best = best_in_place = best_road = best_float = np.inf
    Xi, OUTi = aligned_empty(Xl.shape), aligned_empty(OUTl.shape)
    Xi.fill(0.0)
    OUTi.fill(0.0)
    for _ in range(repeat):  # alternating, so that all see the same machine state
        best = min(best, _best(lambda: ob.core.run_lanes(ob.core_name, x0, Yl, P, DT, Xl, OUTl),
                               1))
        best_in_place = min(best_in_place, _best(lambda: ob.core.run_lanes(
            ob.core_name, x0, Yl, P, DT, Xi, OUTi, stream=False), 1))
        best_road = min(best_road, _best(lambda: ob.core.run_lanes(
            ob.core_name, x0, Yl, P, DT, X_last, U, road), 1))
        if single:
            best_float = min(best_float, _best(lambda: ob.core.run_lanes(
                ob.core_name, x0f, Yf, P, DT, Xf, OUTf), 1))
    Xs, OUTs = np.empty((n, info["nx"])), np.empty((n, info["nout"]))
    ob.core.run(ob.core_name, x0[0, :, 0].copy(), np.ascontiguousarray(drives[0]), p, dt, Xs,
                OUTs)
    if not (np.array_equal(Xs, Xl[0, :, :, 0]) and np.array_equal(OUTs, OUTl[0, :, :, 0])
            and np.array_equal(Xi, Xl) and np.array_equal(OUTi, OUTl)
            and np.array_equal(OUTs[:, road], U[0, :, :, 0])
            and np.array_equal(Xs[-1], X_last[0, :, 0])):
        raise RuntimeError(f"{ob.core_name}: the lanes and the scalar core disagree")
    if single:
        ob.core.run(ob.core_name, x0f[0, :, 0].astype(np.float64),
                    np.ascontiguousarray(Yf[0, :, :, 0], np.float64), p, dt, Xs, OUTs)
        if not (np.array_equal(Xs, Xf[0, :, :, 0]) and np.array_equal(OUTs, OUTf[0, :, :, 0])):
            raise RuntimeError(f"{ob.core_name}: the float32 lanes and the scalar core disagree")
    per = lanes * n / 1e9
    return (best / per, best_in_place / per, best_road / per,
            best_float / per if single else None)


def _time_cached(ob: Any, info: dict[str, Any], Y: np.ndarray, p: np.ndarray, dt: float,
                 repeat: int) -> tuple[float, float, float | None]:
    """ns per sample of the scalar run and per sample-lane of the lanes over L drives of
    :data:`CACHED_SAMPLES` samples (consecutive pieces of Y), each call repeated until about
    4e5 samples are done: states and outputs stay in the cache; then (a float variant) the
    lanes over float32 arrays (None for a double one)."""
    lanes, n = info["lanes"], CACHED_SAMPLES
    drives = [np.ascontiguousarray(Y[k * n:(k + 1) * n]) for k in range(lanes)]
    x0, Yl, P, DT, Xl, OUTl = _lanes_block(ob, info, drives, p, dt)
    starts = [x0[0, :, k].copy() for k in range(lanes)]
    X, OUT = np.zeros((n, info["nx"])), np.zeros((n, info["nout"]))
    calls = max(1, 400_000 // (n * lanes))
    run, run_lanes, name = ob.core.run, ob.core.run_lanes, ob.core_name

    def scalar() -> None:
        for _ in range(calls):
            for k in range(lanes):
                run(name, starts[k], drives[k], p, dt, X, OUT)

    def lanes_calls() -> None:
        for _ in range(calls):
            run_lanes(name, x0, Yl, P, DT, Xl, OUTl)

    single = info.get("precision") == "float"
    if single:
        float_args = _float_block((x0, Yl, P, DT, Xl, OUTl))

    def float_calls() -> None:
        for _ in range(calls):
            run_lanes(name, *float_args)

    per = calls * lanes * n / 1e9
    best_scalar = best_lanes = best_float = np.inf
    for _ in range(repeat):  # alternating, as the streaming figures
        best_scalar = min(best_scalar, _best(scalar, 1) / per)
        best_lanes = min(best_lanes, _best(lanes_calls, 1) / per)
        if single:
            best_float = min(best_float, _best(float_calls, 1) / per)
    return best_scalar, best_lanes, best_float if single else None


def _memory_floor_ns(info: dict[str, Any], size: int = 8) -> float:
    """ns per sample-lane to write one sample's states and outputs at :func:`write_bandwidth`
    (the lanes stream X and OUT out: (nx + nout) values of ``size`` bytes per sample-lane:
    8 for float64 arrays, whichever the precision, 4 for a float variant's float32 arrays)."""
    return (info["nx"] + info["nout"]) * size / write_bandwidth() * 1e9


@functools.cache
def write_bandwidth() -> float:
    """Bytes per second one core writes to memory: the best of 5 fills of a 256 MB array
    (far beyond any cache)."""
    a = np.empty(32 * 2 ** 20)
    a.fill(1.0)  # fault the pages in first
    best = np.inf
    for k in range(5):
        t = time.perf_counter()
        a.fill(float(k))
        best = min(best, time.perf_counter() - t)
    return a.nbytes / best


#: Throughput probe of the divider, the floor of the observers' steps: independent vector
#: (32-byte) divides and square roots, and scalar pow calls, timed inside C; and of multiply-add
#: pairs, scalar and vector, for the arithmetic floor and the SIMD ceiling.
_DIVIDER_PROBE = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <time.h>
typedef REAL v __attribute__((vector_size(32)));
static double now(void) { struct timespec t; clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
                          return t.tv_sec * 1e9 + t.tv_nsec; }
ATTR static double divides(long n) {
    v a = {0}, b = {0}; v x0, x1, x2, x3, x4, x5, x6, x7;
    for (int l = 0; l < (int)(32 / sizeof(REAL)); ++l) { a[l] = 1.0 + l; b[l] = 1.5; }
    x0 = a; x1 = a + 1; x2 = a + 2; x3 = a + 3;  /* distinct: eight independent chains */
    x4 = a + 4; x5 = a + 5; x6 = a + 6; x7 = a + 7;
    double t = now();
    for (long i = 0; i < n; ++i) { x0 = b / x0; x1 = b / x1; x2 = b / x2; x3 = b / x3;
                                   x4 = b / x4; x5 = b / x5; x6 = b / x6; x7 = b / x7; }
    t = now() - t;
    v s = x0 + x1 + x2 + x3 + x4 + x5 + x6 + x7;
    return s[0] == 12345.0 ? -1.0 : t / (8.0 * n);
}
#ifdef VSQRT
#define ROOT(r, a) r = VSQRT(a)  /* the instruction the lanes' sqrt loops compile to */
#else
#define ROOT(r, a) for (int l = 0; l < (int)(32 / sizeof(REAL)); ++l) r[l] = SQRT(a[l])
#endif
ATTR static double roots(long n) {
    v one = {0}, x0, x1, x2, x3, r0, r1, r2, r3;
    one += 1;
    x0 = one + 1; x1 = one + 2; x2 = one + 3; x3 = one + 4;
    double t = now();
    for (long i = 0; i < n; ++i) {
        ROOT(r0, x0); ROOT(r1, x1); ROOT(r2, x2); ROOT(r3, x3);
        x0 = r0 + 2; x1 = r1 + 2; x2 = r2 + 2; x3 = r3 + 2;
    }
    t = now() - t;
    v s = x0 + x1 + x2 + x3;
    return s[0] == 12345.0 ? -1.0 : t / (4.0 * n);
}
/* Multiply-add pairs (no contraction under ISO C: a multiply then an add) in independent
 * chains, enough of them that the pipes, not the chain latency, set the pace on common cores
 * (14 scalar, 12 vector: at most 16 registers with b and c): the throughput of the steps'
 * bulk arithmetic, scalar and as 32-byte vectors. The scalar chains sit behind an empty asm
 * per iteration so the compiler cannot pack them into vectors itself. */
#if defined(__x86_64__) || defined(__i386__)
#define KEEP(a, b) __asm__ volatile("" : "+x"(a), "+x"(b))
#elif defined(__aarch64__)
#define KEEP(a, b) __asm__ volatile("" : "+w"(a), "+w"(b))
#else
#define KEEP(a, b) (void)0
#endif
#define MUL_ADD(x) x = x * b + c
static double scalar_mul_adds(long n) {
    volatile REAL vb = (REAL)0.999999, vc = (REAL)1e-7; REAL b = vb, c = vc;
    REAL x[14];
    for (int j = 0; j < 14; ++j) x[j] = (REAL)(1 + j);
    REAL x0 = x[0], x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4], x5 = x[5], x6 = x[6];
    REAL x7 = x[7], x8 = x[8], x9 = x[9], x10 = x[10], x11 = x[11], x12 = x[12], x13 = x[13];
    double t = now();
    for (long i = 0; i < n; ++i) {
        MUL_ADD(x0); MUL_ADD(x1); MUL_ADD(x2); MUL_ADD(x3); MUL_ADD(x4); MUL_ADD(x5);
        MUL_ADD(x6); MUL_ADD(x7); MUL_ADD(x8); MUL_ADD(x9); MUL_ADD(x10); MUL_ADD(x11);
        MUL_ADD(x12); MUL_ADD(x13);
        KEEP(x0, x1); KEEP(x2, x3); KEEP(x4, x5); KEEP(x6, x7); KEEP(x8, x9); KEEP(x10, x11);
        KEEP(x12, x13);
    }
    t = now() - t;
    REAL s = x0 + x1 + x2 + x3 + x4 + x5 + x6 + x7 + x8 + x9 + x10 + x11 + x12 + x13;
    return s == 12345.0 ? -1.0 : t / (14.0 * n);
}
/* In registers of the instruction set (32 bytes with AVX2, 64 with AVX-512, 16 without: GCC
 * keeps a generic vector wider than the registers in memory), the time scaled to 32 bytes. */
typedef REAL vm __attribute__((vector_size(VBYTES)));
ATTR static double vector_mul_adds(long n) {
    volatile REAL vb = (REAL)0.999999, vc = (REAL)1e-7; vm b = {0}, c = {0};
    b += vb; c += vc;
    vm x0 = b + 1, x1 = b + 2, x2 = b + 3, x3 = b + 4, x4 = b + 5, x5 = b + 6, x6 = b + 7,
       x7 = b + 8, x8 = b + 9, x9 = b + 10, x10 = b + 11, x11 = b + 12;
    double t = now();
    for (long i = 0; i < n; ++i) {
        MUL_ADD(x0); MUL_ADD(x1); MUL_ADD(x2); MUL_ADD(x3); MUL_ADD(x4); MUL_ADD(x5);
        MUL_ADD(x6); MUL_ADD(x7); MUL_ADD(x8); MUL_ADD(x9); MUL_ADD(x10); MUL_ADD(x11);
    }
    t = now() - t;
    vm s = x0 + x1 + x2 + x3 + x4 + x5 + x6 + x7 + x8 + x9 + x10 + x11;
    return s[0] == 12345.0 ? -1.0 : t / (12.0 * n) * (32.0 / VBYTES);
}
static double powers(long n) {
    volatile REAL x = (REAL)1.7, e = (REAL)(1.0 / 3.0); REAL s = 0;
    double t = now();
    for (long i = 0; i < n; ++i) s += POW(x + (REAL)(i & 7), e);
    t = now() - t;
    return s == 12345.0 ? -1.0 : t / n;
}
double mg_divider_probe(int which) {
    double best = 1e300;
    for (int r = 0; r < 5; ++r) {
        double t = which == 0 ? divides(200000) : which == 1 ? roots(200000)
                   : which == 2 ? powers(200000) : which == 3 ? scalar_mul_adds(1000000)
                   : vector_mul_adds(1000000);
        if (t < best) best = t;
    }
    return best;
}
"""


@functools.cache
def divider_probe(precision: str, isa: str | None) -> dict[str, float] | None:
    """Measured ns per 32-byte vector divide and square root and per scalar pow, in the
    variant's precision and instruction set (``isa`` ``avx2`` or the build's): what the lanes'
    floor is computed from. None without a C compiler."""
    from modelgen.codegen.compile import compiler

    single = precision == "f32"
    target = {"avx2": "avx2", "avx512": "avx512f,avx512dq"}.get(isa or "")
    vbytes = {"avx2": 32, "avx512": 64}.get(isa or "", 16)  # the lanes' registers
    defines = [f"-DREAL={'float' if single else 'double'}",
               f"-DSQRT={'sqrtf' if single else 'sqrt'}", f"-DPOW={'powf' if single else 'pow'}",
               f"-DATTR=__attribute__((target(\"{target}\")))" if target else "-DATTR=",
               f"-DVBYTES={vbytes}"]
    if target:  # GCC and Clang name AVX's vector square roots so
        defines.append(f"-DVSQRT=__builtin_ia32_sqrtp{'s' if single else 'd'}256")
    with tempfile.TemporaryDirectory(prefix="modelgen-probe-") as tmp:
        src, lib = Path(tmp) / "probe.c", Path(tmp) / "libprobe.so"
        src.write_text(_DIVIDER_PROBE, encoding="utf-8")
        try:
            subprocess.run([*compiler(), *build_flags(), *defines, "-shared", str(src), "-o",
                            str(lib), "-lm"], check=True, capture_output=True, text=True)
        except (OSError, subprocess.CalledProcessError):
            return None
        probe = ctypes.CDLL(str(lib))
        probe.mg_divider_probe.restype = ctypes.c_double
        return {"vector_divide_ns": probe.mg_divider_probe(0),
                "vector_sqrt_ns": probe.mg_divider_probe(1),
                "pow_ns": probe.mg_divider_probe(2),
                "scalar_mul_add_ns": probe.mg_divider_probe(3),
                "vector_mul_add_ns": probe.mg_divider_probe(4)}


def _floor_ns(ops: dict[str, int], lanes: int, precision: str = "f64",
              isa: str | None = None) -> float | None:
    """The divider's floor per sample-lane (ns): the step's divides and square roots at the
    measured throughput of 32-byte vector divides and roots on this machine
    (:func:`divider_probe`), shared by the lanes of a vector, plus its pow calls lane by lane.
    Everything else in the step (multiplies, adds, selects) is left out: a bound, not a
    prediction."""
    if not lanes or not ops:
        return None
    probe = divider_probe(precision, isa)
    if probe is None:
        return None
    width = 8 if precision == "f32" else 4
    return ((ops["divides"] * probe["vector_divide_ns"] + ops["sqrt"] * probe["vector_sqrt_ns"])
            / width + ops["pow"] * probe["pow_ns"])


def _arithmetic_floor_ns(ops: dict[str, int], lanes: int, precision: str = "f64",
                         isa: str | None = None) -> float | None:
    """The lanes' arithmetic floor per sample-lane (ns): every operation of the step other than
    the divides, roots and pows at the measured throughput of a 32-byte vector multiply or add
    (half a multiply-add pair of :func:`divider_probe`), shared by the lanes of a vector, plus
    :func:`_floor_ns`. Loads, stores and selects are left out: a bound, not a prediction."""
    divider = _floor_ns(ops, lanes, precision, isa)
    probe = divider_probe(precision, isa)
    if divider is None or probe is None:
        return None
    width = 8 if precision == "f32" else 4
    plain = ops["operations"] - ops["divides"] - ops["sqrt"] - ops["pow"]
    return plain * probe["vector_mul_add_ns"] / 2 / width + divider


def simd_ceiling(precision: str, isa: str | None) -> float | None:
    """How many times faster than scalar code the lanes' vectors can do multiply-adds on this
    machine: elements per 32 bytes times scalar over vector ns per pair, the vector time
    measured in the lanes' registers and scaled to 32 bytes (:func:`divider_probe`). It bounds
    the lanes' gain over the scalar core when both are bound by arithmetic: 4 (double) and 8
    (float) on a core with full-width AVX2 units, half that where a 32-byte operation is split
    into two 16-byte ones (AMD Zen 1), up to twice that with full-width AVX-512 units."""
    probe = divider_probe(precision, isa)
    if probe is None or probe["vector_mul_add_ns"] <= 0:
        return None
    width = 8 if precision == "f32" else 4
    return width * probe["scalar_mul_add_ns"] / probe["vector_mul_add_ns"]


def _split_counts(f: Any) -> tuple[int, int, dict[str, int]]:
    from modelgen.codegen.emit_lanes import LaneSupportError, emit_lanes_body
    from modelgen.codegen.render import split_parametric

    setup, fast = split_parametric(f)
    try:
        _, counts = emit_lanes_body(fast, "mg_bench", "f64")
    except LaneSupportError:
        counts = {}
    return setup.size1_out(0), fast.n_instructions(), counts


def _ratio_cells(q: dict[str, Any]) -> str:
    """The float32-array lanes' two ratio cells of :func:`table`."""
    a, b = q.get("extension_vs_lanes_float"), q.get("extension_vs_lanes_float_cached")
    return (f"{a:10.2f}" if a else f"{'n/a':>10s}") + (f"{b:9.2f}" if b else f"{'n/a':>9s}")


def table(results: dict[str, Any]) -> str:
    """The results as an aligned text table, with the goals below."""
    with_base = any(r["ns_per_sample"].get("c_loop_baseline")
                    for r in results["observers"].values())
    with_float = any(r["ns_per_sample"].get("extension_lanes_float")
                     for r in results["observers"].values())
    cols = ("extension_run", "extension_lanes", "extension_lanes_in_place",
            "extension_lanes_road", "extension_run_cached",
            "extension_lanes_cached",
            *(("extension_lanes_float", "extension_lanes_float_cached") if with_float else ()),
            "c_loop", "c_loop_legacy",
            *(("c_loop_baseline",) if with_base else ()), "casadi_vm", "numpy_oracle",
            "python_step")
    short = {c: c.replace("extension_", "ext_").replace("_in_place", "_inpl")
             .replace("_float_cached", "_f_cached") for c in cols}
    head = (f"{'observer':20s}" + "".join(f"{short[c]:>16s}" for c in cols)
            + f"{'ops':>7s}{'ext/C':>8s}{'legacy/C':>9s}{'ext/lanes':>10s}{'ext/road':>9s}"
            f"{'cached':>8s}" + (f"{'ext/float':>10s}{'f_cached':>9s}" if with_float else "")
            + f"{'leg/lanes':>10s}{'leg/cached':>11s}"
            f"{'floor':>7s}{'arith':>7s}{'memory':>7s}{'VM/ext':>8s}{'oracle/ext':>11s}")
    lines = [f"modelgen bench speed: {results['vehicle']}, ns per sample "
             f"({results['samples']} samples; VM {results['vm_samples']}, oracle "
             f"{results['oracle_samples']}; best of {results['repeat']})", head]
    for name, r in results["observers"].items():
        ns, q = r["ns_per_sample"], r["ratios"]
        cells = "".join(f"{ns[c]:16.1f}" if ns[c] is not None else f"{'n/a':>16s}"
                        for c in cols)
        c_ratio = f"{q['extension_vs_c_loop']:8.2f}" if q["extension_vs_c_loop"] else \
            f"{'n/a':>8s}"
        legacy = q.get("c_loop_legacy_vs_c_loop")
        lanes, cached = q.get("extension_vs_lanes"), q.get("extension_vs_lanes_cached")
        road = q.get("extension_vs_lanes_road")
        floor, memory = r["lanes"].get("floor_ns"), r["lanes"].get("memory_floor_ns")
        arith = r["lanes"].get("arithmetic_floor_ns")
        leg_lanes, leg_cached = q.get("c_loop_legacy_vs_lanes"), q.get(
            "c_loop_legacy_vs_lanes_cached")
        lines.append(f"{name:20s}{cells}{r['ops_per_step']:7d}{c_ratio}"
                     + (f"{legacy:9.2f}" if legacy else f"{'n/a':>9s}")
                     + (f"{lanes:10.2f}" if lanes else f"{'n/a':>10s}")
                     + (f"{road:9.2f}" if road else f"{'n/a':>9s}")
                     + (f"{cached:8.2f}" if cached else f"{'n/a':>8s}")
                     + (_ratio_cells(q) if with_float else "")
                     + (f"{leg_lanes:10.2f}" if leg_lanes else f"{'n/a':>10s}")
                     + (f"{leg_cached:11.2f}" if leg_cached else f"{'n/a':>11s}")
                     + (f"{floor:7.1f}" if floor is not None else f"{'n/a':>7s}")
                     + (f"{arith:7.1f}" if arith is not None else f"{'n/a':>7s}")
                     + (f"{memory:7.1f}" if memory is not None else f"{'n/a':>7s}")
                     + f"{q['casadi_vm_vs_extension']:8.0f}"
                     f"{q['numpy_oracle_vs_extension']:11.0f}")
    first = next(iter(results["observers"].values()), {}).get("lanes", {})
    if first.get("L"):
        lines.append(f"lanes: L = {first['L']} per call ({results.get('precision', 'f64')}), "
                     f"{first['isa']}; "
                     "ext_lanes in ns per sample-lane, every state and output written "
                     "(streamed past the cache; _inpl: in place; _road: the road only; "
                     "_float: over float32 arrays) "
                     f"(_cached: {CACHED_SAMPLES} samples per drive, in cache); floor: the "
                     "lanes' divides and roots, arith: all their arithmetic, memory: their "
                     f"writes at {first.get('write_bandwidth_gb_s', 0.0):.1f} GB/s (ns per "
                     "sample-lane); leg/: today's pre-inlining file in a C loop over the lanes")
        if first.get("simd_ceiling"):
            lines.append(f"SIMD ceiling on this machine: {first['simd_ceiling']:.1f}x (a lanes "
                         "vector's multiply-adds over scalar ones: the lanes' most over the "
                         "scalar core when both are bound by arithmetic)")
    g = results["goals"]
    lines.append(f"goals: ext/C <= {g['extension_vs_c_loop_max']}, VM/ext >= "
                 f"{g['casadi_vm_vs_extension_min']:.0f}, oracle/ext >= "
                 f"{g['numpy_oracle_vs_extension_min']:.0f}, full car <= "
                 f"{g['extension_ns_full_car_max']:.0f} ns per sample")
    return "\n".join(lines)

