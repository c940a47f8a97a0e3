"""Fuzz modelgen._core (run, run_lanes, model, truth) with hypothesis; run as a script in a
subprocess (tests/test_fuzz.py), so a crash fails the test instead of killing pytest.

Every call gets arguments drawn from valid and broken variants (shapes, dtypes, strides,
read-only and aliased buffers, zero-length and large N, NaN/inf/denormal values, bad dt,
unknown names; for run_lanes also float32 arrays, mixed dtypes, output columns and the
streaming choice). Acceptable: a result equal to a call with clean copies of the same valid
arguments, or TypeError/ValueError/RuntimeError whose message names the argument. Prints a
JSON summary; exit 1 on anything else.
"""

from __future__ import annotations

import json
import os
import sys

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modelgen import _core
from modelgen.model.flat import model_output_length, truth_output_sizes
from modelgen.model.vehicle import load_model

EXAMPLES = int(os.environ.get("MG_FUZZ_EXAMPLES", "300"))
OBSERVERS = sorted(_core.names())
MODELS = sorted({n.split("/")[0] for n in OBSERVERS})
TRUTHS = sorted(_core.truth_names())
COUNTS: dict[str, dict[str, int]] = {}
NAMED = ("argument", "no compiled", "failed")


def record(target: str, outcome: str) -> None:
    COUNTS.setdefault(target, {}).setdefault(outcome, 0)
    COUNTS[target][outcome] += 1


@st.composite
def values(draw, shape):
    n = int(np.prod(shape))
    base = draw(st.sampled_from(["zeros", "small", "wide"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    a = {"zeros": np.zeros(n), "small": rng.normal(0, 1e-3, n),
         "wide": rng.normal(0, 1.0, n) * 10.0 ** rng.integers(-300, 300, n)}[base]
    if n and draw(st.integers(0, 3)) == 0:
        special = draw(st.sampled_from([np.nan, np.inf, -np.inf, 5e-324, 1e308, -0.0]))
        a[draw(st.integers(0, n - 1))] = special
    return a.reshape(shape)


@st.composite
def array_arg(draw, shape, writable=False, valid=False):
    """(kind, object): a valid float64 C-contiguous array, or (unless ``valid``) a broken
    variant."""
    kind = "ok" if valid else draw(st.sampled_from(
        ["ok"] * 3 + ["shape", "dtype", "strided", "fortran", "list", "none", "readonly",
                      "scalar", "3d"]))
    a = draw(values(shape))
    if kind == "shape":
        a = np.zeros(tuple(s + draw(st.integers(1, 3)) for s in shape) or (2,))
    elif kind == "dtype":
        a = a.astype(draw(st.sampled_from([np.float32, np.int64, np.complex128, object])))
    elif kind == "strided":
        a = np.repeat(a, 2, axis=-1)[..., ::2] if a.size else a[..., ::1]
        kind = "strided" if not a.flags.c_contiguous else "ok"
    elif kind == "fortran":
        a = np.asfortranarray(a)
        kind = "ok" if a.flags.c_contiguous else "fortran"
    elif kind == "list":
        a = a.tolist()
    elif kind == "none":
        a = None
    elif kind == "readonly":
        a = a.copy()
        a.flags.writeable = False
        kind = "readonly" if writable else "ok"
    elif kind == "scalar":
        a = 1.0
    elif kind == "3d":
        a = a.reshape((1, *a.shape))
    return kind, a


def finite_ok(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


def check_error(target: str, exc: BaseException) -> None:
    if not isinstance(exc, TypeError | ValueError | RuntimeError | OverflowError):
        raise AssertionError(f"{target}: unexpected {type(exc).__name__}: {exc}") from exc
    if not any(w in str(exc) for w in NAMED):
        raise AssertionError(f"{target}: message names no argument: {exc!r}") from exc
    record(target, type(exc).__name__)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(st.data())
def fuzz_run(data):
    name = data.draw(st.sampled_from([*OBSERVERS, "nope/sta/implicit/f64", "", "x" * 300]))
    info = _core.info(name) if name in OBSERVERS else {"nx": 3, "ny": 2, "np": 2, "nout": 2}
    nx, ny, npar, nout = info["nx"], info["ny"], info["np"], info["nout"]
    n = data.draw(st.sampled_from([0, 1, 2, 7, 64, 20_000]))
    kinds, args = {}, {}
    valid = data.draw(st.booleans())  # half the calls with every array well-formed
    for arg, shape, writable in (("x0", (nx,), False), ("Y", (n, ny), False),
                                 ("p", (npar,), False), ("X", (n, nx), True),
                                 ("OUT", (n, nout), True)):
        kinds[arg], args[arg] = data.draw(array_arg(shape, writable, valid))
    alias = data.draw(st.sampled_from(["none"] * 4 + ["X=OUT", "X in Y", "OUT=x0"]))
    if alias == "X=OUT" and nx == nout:
        args["OUT"] = args["X"] = np.zeros((n, nx))
        kinds["alias"] = "alias"
    elif alias == "X in Y" and nx <= ny and kinds["Y"] == "ok":
        args["X"] = args["Y"][:, :nx] if nx == ny else args["X"]
        kinds["alias"] = "alias" if nx == ny else "ok"
    dt = data.draw(st.sampled_from([1e-3, 0.0, -1e-3, float("nan"), float("inf"), 1e300,
                                    5e-324, "0.001", None]))
    try:
        _core.run(name, args["x0"], args["Y"], args["p"], dt, args["X"], args["OUT"])
    except BaseException as exc:  # noqa: BLE001 - classified below
        check_error("run", exc)
        return
    valid = name in OBSERVERS and all(k == "ok" for k in kinds.values()) and \
        isinstance(dt, float) and np.isfinite(dt) and dt > 0
    if not valid:
        raise AssertionError(f"run accepted invalid arguments: {kinds}, dt={dt!r}, {name!r}")
    if not finite_ok(args["x0"], args["Y"], args["p"]):
        raise AssertionError("run accepted a non-finite input")
    X2, O2 = np.empty((n, nx)), np.empty((n, nout))
    _core.run(name, np.array(args["x0"]), np.array(args["Y"]), np.array(args["p"]), dt, X2, O2)
    same = np.array_equal(args["X"], X2, equal_nan=True) and \
        np.array_equal(args["OUT"], O2, equal_nan=True)
    if not same:
        raise AssertionError("run's result differs from a call with clean copies")
    record("run", "ok")


LANES = [n for n in OBSERVERS if _core.info(n)["lanes"]]
#: What a run_lanes refusal names: an argument, a dt or columns entry, or why the observer
#: cannot take the call.
LANES_NAMED = (*NAMED, "dt[", "columns", "no SIMD lanes", "float32 arrays")


@st.composite
def lanes_arg(draw, shape, real, writable=False, valid=False):
    """:func:`array_arg` in ``real`` (float64 or float32): a float32 array is valid only
    where the call is in float32."""
    kind, a = draw(array_arg(shape, writable, valid))
    if not isinstance(a, np.ndarray) or a.dtype == object or kind == "dtype":
        return ("ok" if kind == "dtype" and a.dtype == real else kind), a
    if a.dtype == real:
        return kind, a
    if kind in ("strided", "fortran"):  # the same layout again, in `real`
        a = np.ascontiguousarray(a, real)
        a = np.repeat(a, 2, axis=-1)[..., ::2] if kind == "strided" else np.asfortranarray(a)
        return (kind if not a.flags.c_contiguous else "ok"), a
    writeable = a.flags.writeable
    a = a.astype(real)
    a.flags.writeable = writeable
    return kind, a


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(st.data())
def fuzz_run_lanes(data):
    name = data.draw(st.sampled_from([*LANES, *[n for n in OBSERVERS if n.endswith("baked")][:2],
                                      "nope/sta/implicit/f64"]))
    info = _core.info(name) if name in OBSERVERS else {"nx": 3, "ny": 2, "np": 2, "nout": 2,
                                                       "lanes": 8, "precision": "double"}
    nx, ny, npar, nout = info["nx"], info["ny"], info["np"], info["nout"]
    L = info["lanes"] or 8
    # float32 mostly where it fits (a float variant), now and then where it does not
    fits32 = info.get("precision") == "float"
    real = np.float32 if data.draw(st.integers(0, 7)) < (5 if fits32 else 1) else np.float64
    g, n = data.draw(st.sampled_from([1, 2])), data.draw(st.sampled_from([1, 3, 40]))
    columns = data.draw(st.sampled_from([None, None, [0], [nout - 1, 0, 0], [], [nout],
                                         [-1], ["u"], 3]))
    sel = len(columns) if isinstance(columns, list) else 0
    valid = data.draw(st.booleans())
    kinds, args = {}, {}
    out_shape = (g, n, nout, L) if columns is None else (g, n, sel, L)
    x_shape = (g, n, nx, L) if columns is None else (g, nx, L)
    for arg, shape, writable, kind in (("x0", (g, nx, L), False, real),
                                       ("Y", (g, n, ny, L), False, real),
                                       ("p", (g * L, npar), False, np.float64),
                                       ("dt", (g * L, 1), False, np.float64),
                                       ("X", x_shape, True, real),
                                       ("OUT", out_shape, True, real)):
        kinds[arg], args[arg] = data.draw(lanes_arg(shape, kind, writable, valid))
    if isinstance(args["dt"], np.ndarray) and args["dt"].dtype == np.float64 and \
            args["dt"].size and kinds["dt"] in ("ok", "readonly"):
        args["dt"] = np.full(args["dt"].shape, 1e-3)
        bad = data.draw(st.sampled_from([None] * 4 + [0.0, -1e-3, np.nan, np.inf]))
        if bad is not None:
            args["dt"][data.draw(st.integers(0, args["dt"].shape[0] - 1)), 0] = bad
    if data.draw(st.integers(0, 5)) == 0 and kinds["X"] == kinds["OUT"] == "ok":
        block = np.zeros(args["X"].size + args["OUT"].size, real)  # OUT overlapping X
        args["X"] = block[:args["X"].size].reshape(args["X"].shape)
        args["OUT"] = block[args["X"].size // 2:][:args["OUT"].size].reshape(out_shape)
        kinds["alias"] = "alias"
    stream = data.draw(st.sampled_from([None, True, False, "yes"]))
    try:
        _core.run_lanes(name, args["x0"], args["Y"], args["p"], args["dt"], args["X"],
                        args["OUT"], columns, stream=stream)
    except BaseException as exc:  # noqa: BLE001 - classified below
        if not isinstance(exc, TypeError | ValueError | RuntimeError | OverflowError):
            raise AssertionError(f"run_lanes: unexpected {type(exc).__name__}: {exc}") from exc
        if not any(w in str(exc) for w in LANES_NAMED):
            raise AssertionError(f"run_lanes: message names no argument: {exc!r}") from exc
        record("run_lanes", type(exc).__name__)
        return
    fits = name in LANES and (real == np.float64 or info["precision"] == "float") and \
        (columns is None or (0 < sel <= nout and all(isinstance(c, int) and 0 <= c < nout
                                                     for c in columns)))
    if not (fits and all(k == "ok" for k in kinds.values())):
        raise AssertionError(f"run_lanes accepted invalid arguments: {kinds}, {name!r}, "
                             f"{real.__name__}, columns={columns!r}")
    if not (finite_ok(args["x0"], args["Y"], args["p"]) and np.all(args["dt"] > 0)
            and np.all(np.isfinite(args["dt"]))):
        raise AssertionError("run_lanes accepted a non-finite input or dt")
    X2, O2 = np.empty(x_shape, real), np.empty(out_shape, real)
    _core.run_lanes(name, np.array(args["x0"]), np.array(args["Y"]), np.array(args["p"]),
                    np.array(args["dt"]), X2, O2, columns, stream=not stream)
    if not (np.array_equal(args["X"], X2, equal_nan=True)
            and np.array_equal(args["OUT"], O2, equal_nan=True)):
        raise AssertionError("run_lanes' result differs from a call with clean copies")
    record("run_lanes", "ok")
    if real == np.float32:
        record("run_lanes", "ok float32")


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(st.data())
def fuzz_model_and_truth(data):
    valid = data.draw(st.booleans())
    if data.draw(st.booleans()):
        vehicle = data.draw(st.sampled_from([*MODELS, "none", 3]))
        model = load_model(vehicle) if vehicle in MODELS else None
        n_p = len(model.parameter_names) if model else 5
        n_out = model_output_length(model) if model else 5
        kinds = {}
        kinds["p"], p = data.draw(array_arg((n_p,), False, valid))
        kinds["out"], out = data.draw(array_arg((n_out,), True, valid))
        try:
            _core.model(vehicle, p, out)
        except BaseException as exc:  # noqa: BLE001
            check_error("model", exc)
            return
        if model is None or any(k != "ok" for k in kinds.values()) or not finite_ok(p):
            raise AssertionError(f"model accepted invalid arguments: {kinds}, {vehicle!r}")
        record("model", "ok")
        return
    name = data.draw(st.sampled_from([*TRUTHS, "nope"]))
    model = load_model(name.split("/")[0]) if name in TRUTHS else None
    nq, nu = (len(model.coordinates), len(model.inputs)) if model else (2, 1)
    n_p = len(model.parameter_names) if model else 3
    n_out = sum(truth_output_sizes(nq, nu).values())
    n = data.draw(st.sampled_from([1, 2, 9]))
    kinds, a = {}, {}
    for arg, shape, w in (("x0", (2 * nq,), False), ("U", (n, nu), False),
                          ("V", (n, nu), False), ("p", (n_p,), False),
                          ("X", (n, 2 * nq), True), ("OUT", (n, n_out), True)):
        kinds[arg], a[arg] = data.draw(array_arg(shape, w, valid))
    dt = data.draw(st.sampled_from([1e-3, 1e-3, 0.0, -1.0, float("nan")]))
    try:
        _core.truth(name, a["x0"], a["U"], a["V"], a["p"], dt, a["X"], a["OUT"])
    except BaseException as exc:  # noqa: BLE001
        check_error("truth", exc)
        return
    if model is None or any(k != "ok" for k in kinds.values()) or not dt > 0:
        raise AssertionError(f"truth accepted invalid arguments: {kinds}, {name!r}, {dt}")
    record("truth", "ok")


def main() -> int:
    failures = []
    for target in (fuzz_run, fuzz_run_lanes, fuzz_model_and_truth):
        try:
            target()
        except BaseException as exc:  # noqa: BLE001 - reported, then exit 1
            failures.append(f"{target.__name__}: {type(exc).__name__}: {exc}")
    print(json.dumps({"examples": EXAMPLES, "outcomes": COUNTS, "failures": failures}))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
