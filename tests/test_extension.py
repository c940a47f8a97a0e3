"""The compiled extension ``modelgen._core`` and the
:class:`~modelgen.estimation.observer.Observer` over it.

* The CasADi step function as the cores run it (``setup(p, dt)`` once, ``fast(x, y, c)`` per
  sample: :func:`~modelgen.codegen.render.composed_step`), evaluated by CasADi's own virtual
  machine (``mapaccum`` over the samples), equals the compiled core BIT FOR BIT (measured:
  identical, every variant): the generated C performs CasADi's operations in CasADi's order.
* Chunked runs continuing from ``X[-1]`` equal one long run bit for bit (f64, f32 and
  f64-baked).
* float32 against float64, over a scenario (measured figures in the tests' docstrings).
* Argument validation: every bad argument raises TypeError or ValueError naming it, and the
  interpreter survives a battery of them (checked in a subprocess too).
* The compiled model (linear model, static loads, geometry) equals the SymPy one to 1e-14.
* Observer raises SpecError, DataError and DivergenceError with messages naming what is wrong.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import textwrap
from functools import cache

import numpy as np
import pytest

import modelgen
from modelgen import _core
from modelgen.errors import DataError, DivergenceError, SpecError
from modelgen.estimation.observer import Observer
from modelgen.model.flat import model_output_length, split_model_output
from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model

METHODS = ("smo1", "sta", "hosm", "hosm-model")
SCHEMES = ("explicit", "implicit")
#: The generated variants, as the registry names them: double, float, double baked.
VARIANTS = ("f64", "f32", "f64-baked")
CASES = [(v, m, s) for v in VEHICLES for m in METHODS for s in SCHEMES]
# Shortened benchmark scenarios (seed 1): lcpc-plates to 450 m keeps the 10 mm plate at 400 m.
SCENARIOS = {"quarter_car": ("quarter-car", 200.0), "half_tractor": ("tractor-roll", 200.0),
             "full_car": ("lcpc-plates", 450.0)}
EPS32 = float(np.finfo(np.float32).eps)  # 1.19e-7


@cache
def observer(vehicle, method, scheme, variant="f64"):
    """The Observer of a registry variant: ``f64``, ``f32`` or ``f64-baked``."""
    return Observer(vehicle, method, scheme, precision=variant.removesuffix("-baked"),
                    baked=variant.endswith("-baked"))


def variant_of(ob):
    return f"{ob.precision}-baked" if ob.baked else ob.precision


def gain_vector(ob, dt, speed):
    """The flat p of ``ob`` with the automatic gains designed for dt and speed."""
    return ob.parameter_vector(ob.design(dt, speed)["gains"], speed)


@cache
def _parameters(vehicle, method, scheme, variant, dt, speed):
    return gain_vector(observer(vehicle, method, scheme, variant), dt, speed)


def parameters(ob, dt, speed):
    """gain_vector(ob, dt, speed), memoized (the automatic gain design takes 0.2 s)."""
    p = _parameters(ob.model.name, ob.method, ob.scheme, variant_of(ob), dt, speed)
    return p.copy()


@pytest.fixture(scope="module")
def measurements():
    return {v: modelgen.scenario(name, seed=1, length_m=length).simulate()
            for v, (name, length) in SCENARIOS.items()}


@pytest.fixture(scope="module")
def coordinates(measurements):
    """Measured coordinates Y per vehicle (full_car_7dof: full_car's without psi), dt, speed."""
    out = {}
    for vehicle in VEHICLES:
        m = measurements["full_car" if vehicle == "full_car_7dof" else vehicle]
        Y = observer("full_car" if vehicle == "full_car_7dof" else vehicle, "sta",
                     "implicit").measured(m)
        if vehicle == "full_car_7dof":
            Y = np.ascontiguousarray(Y[:, :7])
        out[vehicle] = (Y, m.dt, float(np.mean(m.speed)))
    return out


# ------------------------------------------------------------------ CasADi VM vs compiled core
@pytest.mark.parametrize(("vehicle", "method", "scheme"), CASES)
def test_casadi_function_equals_core_bit_for_bit(vehicle, method, scheme, coordinates):
    """``step_function``, split as the cores run it, mapped over 2000 scenario samples by
    CasADi == the core, both the f64 variant and the baked one (default parameters folded in
    by CasADi)."""
    from modelgen.codegen.observers.step import step_function
    from modelgen.codegen.render import composed_step

    Y, dt, speed = coordinates[vehicle]
    Y = Y[:2000]
    N = len(Y)
    for variant in ("f64", "f64-baked"):
        ob = observer(vehicle, method, scheme, variant)
        p = parameters(ob, dt, speed)
        baked = load_model(vehicle).parameter_vector() if ob.baked else None
        f = composed_step(step_function(vehicle, method, scheme, baked))
        x0 = ob.initial_state(Y[0])
        X_ca, OUT_ca = f.mapaccum("run", N)(x0, Y.T, np.tile(p[:, None], (1, N)),
                                            np.full((1, N), dt))
        X, OUT = ob.run_arrays(Y, p, dt, x0)
        np.testing.assert_array_equal(X, np.array(X_ca).T, err_msg=f"{ob.core_name} states")
        np.testing.assert_array_equal(OUT, np.array(OUT_ca).T, err_msg=f"{ob.core_name} outputs")


# ------------------------------------------------------------------ chunked runs
@pytest.mark.parametrize("variant", VARIANTS)
def test_chunked_runs_equal_one_run(variant, coordinates):
    """Split at several points (chunks of 1 sample included), each chunk continuing from the
    previous chunk's last state: identical to one call, for every observer and vehicle."""
    for vehicle, method, scheme in CASES:
        Y, dt, speed = coordinates[vehicle]
        Y = Y[:3000]
        ob = observer(vehicle, method, scheme, variant)
        p = parameters(ob, dt, speed)
        x0 = ob.initial_state(Y[0])
        X, OUT = ob.run_arrays(Y, p, dt, x0)
        cuts = [0, 1, 2, 777, 2000, len(Y) - 1, len(Y)]
        parts, state = [], x0
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            Xc, OUTc = ob.run_arrays(Y[a:b], p, dt, state)
            parts.append((Xc, OUTc))
            state = Xc[-1]
        np.testing.assert_array_equal(np.vstack([x for x, _ in parts]), X,
                                      err_msg=f"{ob.core_name} states")
        np.testing.assert_array_equal(np.vstack([o for _, o in parts]), OUT,
                                      err_msg=f"{ob.core_name} outputs")


# ------------------------------------------------------------------ float32
# Float32 follows float64 where the observer's discrete map is contracting (sta, every
# implicit observer): rounding every state, measurement and constant to a relative EPS32
# each sample perturbs the road estimate by a few EPS32 of its scale max|u|, and the filters
# (tau_eq, the tyre inversion, the differentiators' linear terms) keep about 10-30 samples of
# such perturbations. Bound: rms of
# u_f32 - u_f64 <= 100 EPS32 max|u| (3e-4 to 2e-3 mm here, far inside the 0.05 mm one would
# accept of a road profiler). Measured (seed 1): 3e-6 to 6.3e-5 mm rms, at least 14x inside.
FLOAT_FOLLOWS = [(v, m, s) for v in SCENARIOS
                 for m, s in (("sta", "explicit"), ("sta", "implicit"), ("smo1", "implicit"),
                              ("hosm", "implicit"), ("hosm-model", "implicit"))]


def road_estimate(vehicle, method, scheme, precision, coordinates):
    """The estimated road under each tyre, (N, n_u) m, over the vehicle's scenario."""
    Y, dt, speed = coordinates[vehicle]
    ob = observer(vehicle, method, scheme, precision)
    _, OUT = ob.run_arrays(Y, parameters(ob, dt, speed), dt)
    n_u = len(ob.layout.inputs)
    assert [g for g, _ in ob.layout.outputs[:2]] == ["zeta", "u"]
    return OUT[:, n_u:2 * n_u]


@pytest.mark.parametrize(("vehicle", "method", "scheme"), FLOAT_FOLLOWS)
def test_float_follows_double(vehicle, method, scheme, measurements, coordinates):
    m = measurements[vehicle]
    u64 = road_estimate(vehicle, method, scheme, "f64", coordinates)
    u32 = road_estimate(vehicle, method, scheme, "f32", coordinates)
    skip = int(round(1.0 / m.dt))  # the first second: convergence from the initial state
    diff = u32[skip:] - u64[skip:]
    rms = float(np.sqrt(np.mean(diff**2)))
    bound = 100 * EPS32 * float(np.abs(u64).max())
    assert rms <= bound, (f"{vehicle}/{method}/{scheme}: f32 road estimate differs from f64 by "
                          f"{rms * 1e3:.3g} mm rms > {bound * 1e3:.3g} mm")
    assert rms < 5e-5  # 0.05 mm


@pytest.mark.parametrize(("vehicle", "method", "scheme"),
                         [(v, m, s) for v in SCENARIOS for m in METHODS for s in SCHEMES])
def test_float_as_accurate_as_double(vehicle, method, scheme, measurements, coordinates):
    """Every variant: the f32 road estimate's rms error against the simulated truth is within 5%
    of the f64 one's. The explicit HOSM variants and explicit smo1 do not FOLLOW f64 sample by
    sample (their chattering amplifies last-bit differences: explicit smo1 chatters over
    58-65 mm) but are as accurate: measured ratio of the errors 0.995-1.017."""
    m = measurements[vehicle]
    skip = int(round(1.0 / m.dt))
    errors = []
    for precision in ("f64", "f32"):
        u = road_estimate(vehicle, method, scheme, precision, coordinates)
        errors.append(float(np.sqrt(np.mean((u[skip:] - m.truth.u[skip:]) ** 2))))
    assert abs(errors[1] - errors[0]) <= 0.05 * errors[0], (
        f"{vehicle}/{method}/{scheme}: rms road error f64 {errors[0] * 1e3:.3f} mm, "
        f"f32 {errors[1] * 1e3:.3f} mm")


# ------------------------------------------------------------------ argument validation
NAME = "quarter_car/sta/implicit/f64"


@pytest.fixture
def good():
    """Valid arguments of _core.run for NAME, N = 5, as a dict."""
    info = _core.info(NAME)
    ob = observer("quarter_car", "sta", "implicit")
    N = 5
    return {"name": NAME, "x0": np.zeros(info["nx"]), "Y": np.zeros((N, info["ny"])),
            "p": gain_vector(ob, 1e-3, 20.0), "dt": 1e-3,
            "X": np.empty((N, info["nx"])), "OUT": np.empty((N, info["nout"]))}


def call(args, **changes):
    a = {**args, **changes}
    return _core.run(a["name"], a["x0"], a["Y"], a["p"], a["dt"], a["X"], a["OUT"])


def test_good_arguments_run(good):
    assert call(good) is None
    assert np.all(np.isfinite(good["X"])) and np.all(np.isfinite(good["OUT"]))


def test_info_and_names():
    names = _core.names()
    assert NAME in names
    assert len(names) == len(set(names)) == len(VEHICLES) * len(METHODS) * len(SCHEMES) * len(
        VARIANTS)
    assert {n.rsplit("/", 1)[1] for n in names} == set(VARIANTS)
    info = _core.info(NAME)
    layout = observer("quarter_car", "sta", "implicit").layout
    assert (info["nx"], info["ny"], info["np"]) == (layout.nx, layout.ny, layout.np)
    assert info["layout_hash"] == layout.layout_hash() and info["precision"] == "double"
    assert _core.info("quarter_car/sta/implicit/f32")["precision"] == "float"
    with pytest.raises(ValueError, match="no compiled observer named 'nope'"):
        _core.info("nope")
    with pytest.raises(TypeError, match="'name' must be str"):
        _core.info(3)


@pytest.mark.parametrize("arg", ["x0", "Y", "p", "X", "OUT"])
@pytest.mark.parametrize("dtype", [np.float32, np.int64])
def test_wrong_dtype_is_a_type_error_naming_the_argument(good, arg, dtype):
    with pytest.raises(TypeError, match=f"argument '{arg}' must"):
        call(good, **{arg: good[arg].astype(dtype)})


@pytest.mark.parametrize("arg", ["x0", "Y", "p", "X", "OUT"])
def test_non_contiguous_is_a_type_error(good, arg):
    a = good[arg]
    strided = np.repeat(a, 2, axis=-1)[..., ::2]  # same shape and values, every other element
    assert strided.shape == a.shape and not strided.flags.c_contiguous
    with pytest.raises(TypeError, match=f"argument '{arg}' must be a .*C-contiguous"):
        call(good, **{arg: strided})


def test_fortran_order_and_lists_are_type_errors(good):
    with pytest.raises(TypeError, match="argument 'Y'"):
        call(good, Y=np.asfortranarray(np.zeros((5, 2))))
    with pytest.raises(TypeError, match="argument 'x0'"):
        call(good, x0=list(good["x0"]))
    with pytest.raises(TypeError, match="argument 'OUT'"):
        call(good, OUT=None)


@pytest.mark.parametrize(("arg", "shape", "match"), [
    ("x0", (6,), r"'x0' must have shape \(7,\)"),
    ("x0", (1, 7), r"'x0' must have shape \(7,\)"),
    ("Y", (10,), r"'Y' must be 2-D \(N, 2\)"),
    ("Y", (5, 3), r"'Y' must have shape \(5, 2\)"),
    ("p", (3,), r"'p' must have shape"),
    ("X", (4, 7), r"'X' must have shape \(5, 7\)"),
    ("X", (5, 8), r"'X' must have shape \(5, 7\)"),
    ("OUT", (5, 1), r"'OUT' must have shape \(5, "),
    ("OUT", (6, 14), r"'OUT' must have shape \(5, "),
])
def test_wrong_shape_is_a_value_error(good, arg, shape, match):
    assert good["x0"].shape == (7,) and good["Y"].shape == (5, 2)  # quarter_car/sta layout
    with pytest.raises(ValueError, match=match):
        call(good, **{arg: np.zeros(shape)})


@pytest.mark.parametrize("arg", ["x0", "p"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_x0_or_p_is_a_value_error(good, arg, bad):
    value = good[arg].copy()
    value[1] = bad
    with pytest.raises(ValueError, match=f"argument '{arg}' holds a non-finite value at index 1"):
        call(good, **{arg: value})


@pytest.mark.parametrize("bad", [np.nan, -np.nan, np.inf, -np.inf])
def test_the_first_non_finite_measurement_is_named_wherever_it_is(bad):
    """The measurement check scans eight values at a time and then value by value: the first
    inf or NaN is named at its exact sample and column (against the index NumPy finds) in
    every position of a step of eight and of the tail, with a second one after it, and the
    largest finite values and subnormals pass."""
    name = "full_car/sta/implicit/f64"
    info = _core.info(name)
    n, ny = 7, info["ny"]  # 56 values: seven steps of eight
    x0, p = np.zeros(info["nx"]), np.ones(info["np"])
    X, OUT = np.zeros((n, info["nx"])), np.zeros((n, info["nout"]))
    edge = np.array([np.finfo(float).max, -np.finfo(float).max, 5e-324, -0.0])
    Y = np.resize(edge, (n, ny)) * 1e-300  # finite, subnormal and tiny values
    Y[0, :4] = edge
    _core.run(name, x0, Y, p, 1e-3, X, OUT)
    for flat in range(n * ny):
        bad_y = Y.copy()
        bad_y.flat[flat] = bad
        bad_y.flat[min(flat + 9, n * ny - 1)] = np.nan  # a later one is not reported
        first = int(np.flatnonzero(~np.isfinite(bad_y))[0])
        with pytest.raises(ValueError, match=f"at sample {first // ny}, column {first % ny}$"):
            _core.run(name, x0, bad_y, p, 1e-3, X, OUT)


@pytest.mark.parametrize("dt", [0.0, -1e-3, np.nan, np.inf])
def test_bad_dt_is_a_value_error(good, dt):
    with pytest.raises(ValueError, match="argument 'dt' must be a finite positive number"):
        call(good, dt=dt)


def test_dt_and_name_of_wrong_type_are_type_errors(good):
    with pytest.raises(TypeError, match="argument 'dt' must be a number"):
        call(good, dt="0.001")
    with pytest.raises(TypeError, match="argument 'name' must be str"):
        call(good, name=b"quarter_car/sta/implicit/f64")
    with pytest.raises(ValueError, match="no compiled observer named 'quarter_car/sta'"):
        call(good, name="quarter_car/sta")
    with pytest.raises(ValueError, match="NUL"):
        call(good, name=NAME + "\0junk")


def test_read_only_outputs_are_type_errors(good):
    for arg in ("X", "OUT"):
        frozen = good[arg].copy()
        frozen.setflags(write=False)
        with pytest.raises(TypeError, match=f"argument '{arg}' must be a writable"):
            call(good, **{arg: frozen})


def test_zero_samples_is_a_no_op(good):
    info = _core.info(NAME)
    X, OUT = np.empty((0, info["nx"])), np.empty((0, info["nout"]))
    assert call(good, Y=np.zeros((0, info["ny"])), X=X, OUT=OUT) is None


def test_bad_calls_do_not_crash_the_interpreter():
    """A battery of bad calls in a fresh interpreter: each raises, the process exits 0."""
    script = textwrap.dedent("""
        import numpy as np
        from modelgen import _core
        name = "full_car/hosm-model/implicit/f32"
        i = _core.info(name)
        ok = dict(x0=np.zeros(i["nx"]), Y=np.zeros((3, i["ny"])), p=np.ones(i["np"]),
                  X=np.empty((3, i["nx"])), OUT=np.empty((3, i["nout"])))
        bad = [dict(x0=None), dict(Y=np.zeros((3, i["ny"]), np.float32)),
               dict(Y=np.zeros((3, 2 * i["ny"]))[:, ::2]), dict(p=np.ones(i["np"] + 1)),
               dict(X=np.empty((2, i["nx"]))), dict(OUT=np.empty((3, i["nout"]))[:, ::-1]),
               dict(dt=float("nan")), dict(dt=-1.0), dict(dt=None), dict(name=None),
               dict(name="x" * 100000), dict(p=np.full(i["np"], np.inf)),
               dict(Y=np.zeros((0, i["ny"])), X=np.empty((1, 1))),
               dict(x0=memoryview(b"12345678"))]
        raised = 0
        for change in bad:
            a = {**ok, "name": name, "dt": 1e-3, **change}
            try:
                _core.run(a["name"], a["x0"], a["Y"], a["p"], a["dt"], a["X"], a["OUT"])
            except (TypeError, ValueError):
                raised += 1
        for args in [(), (name,), (name, 1, 2, 3, 4, 5, 6, 7)]:
            try:
                _core.run(*args)
            except TypeError:
                raised += 1
        try:
            _core.model("full_car", np.ones(3), np.empty(3))
        except ValueError:
            raised += 1
        print("raised", raised, "of", len(bad) + 4)
    """)
    done = subprocess.run([sys.executable, "-I", "-c", script], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert "raised 18 of 18" in done.stdout, done.stdout + done.stderr


# ------------------------------------------------------------------ compiled model
def _relative(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max()) if np.abs(b).max() else float(
        np.abs(a).max())


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_compiled_model_equals_sympy(vehicle):
    """_core.model (SymPy -> CasADi -> C) vs VehicleModel.linear, static_loads and geometry
    (SymPy lambdified): each of M, B, K, C, D, the loads, the tyre offsets, the track width and
    the deflection Jacobian to 1e-14 of its largest entry, the tracks and wheel rows exactly, at
    the default parameters and at three random sets (each value scaled by 0.8-1.25)."""
    model = load_model(vehicle)
    default = model.load_parameters()
    rng = np.random.default_rng(7)
    sets = [default] + [default.replace(**{k: v * rng.uniform(0.8, 1.25)
                                           for k, v in default.values.items()})
                        for _ in range(3)]
    for params in sets:
        out = np.empty(model_output_length(model))
        _core.model(vehicle, model.parameter_vector(params), out)
        linear, static, geometry = split_model_output(model, out)
        lin, geo = model.linear(params), model.geometry(params)
        got = [linear.M, linear.B, linear.K, linear.C, linear.D, static, geometry.offsets,
               np.array([geometry.track_width]), geometry.deflection_jacobian]
        expected = [lin.M, lin.B, lin.K, lin.C, lin.D, model.static_loads(params), geo.offsets,
                    np.array([geo.track_width]), geo.deflection_jacobian]
        names = ["M", "B", "K", "C", "D", "static loads", "offsets", "track width",
                 "deflection Jacobian"]
        for name, have, want in zip(names, got, expected, strict=True):
            assert have.shape == want.shape, f"{vehicle} {name}: shape {have.shape}"
            err = _relative(have, want)
            assert err <= 1e-14, f"{vehicle} {name}: relative difference {err:.3g}"
        assert linear.wheel_rows == lin.wheel_rows == geometry.wheel_rows == geo.wheel_rows
        assert geometry.tracks == geo.tracks and geometry.inputs == geo.inputs == model.inputs


def test_model_validates_its_arguments():
    model = load_model("quarter_car")
    n, nout = len(model.parameter_names), model_output_length(model)
    with pytest.raises(ValueError, match="no compiled model for vehicle 'bicycle'"):
        _core.model("bicycle", np.ones(n), np.empty(3))
    with pytest.raises(TypeError, match="'vehicle' must be str"):
        _core.model(None, np.ones(n), np.empty(3))
    with pytest.raises(ValueError, match="argument 'p' must have shape"):
        _core.model("quarter_car", np.ones(n + 1), np.empty(3))
    with pytest.raises(ValueError, match="argument 'out' must have shape"):
        _core.model("quarter_car", np.ones(n), np.empty(3))
    with pytest.raises(ValueError, match="argument 'out' must have shape"):
        _core.model("quarter_car", np.ones(n), np.empty(nout - 1))
    with pytest.raises(ValueError, match="argument 'p' holds a non-finite value at index 0"):
        _core.model("quarter_car", np.full(n, np.nan), np.empty(nout))


# ------------------------------------------------------------------ Observer errors
@pytest.mark.parametrize(("kwargs", "match"), [
    ({"method": "kalman"}, "unknown observer method 'kalman'; valid: smo1, sta, hosm, "
                           "hosm-model"),
    ({"scheme": "rk4"}, "unknown scheme 'rk4'; valid: explicit, implicit"),
    ({"precision": "f16"}, "unknown precision 'f16'; valid: f64, f32$"),
    ({"precision": "fixed"}, r"precision='fixed' is no longer a precision.*"
                             r"use precision='f64', baked=True"),
    ({"baked": "yes"}, "baked must be True or False"),
    ({"gains": "fast"}, "gains must be 'auto', 'paper' or a mapping"),
])
def test_observer_spec_errors(kwargs, match):
    with pytest.raises(SpecError, match=match):
        Observer("quarter_car", **kwargs)


def test_unknown_or_bad_gains_are_spec_errors():
    with pytest.raises(SpecError, match=r"unknown gain\(s\) \['alpha_wheel'\]; valid: "
                                        r"lambda_z_u, lambda_z_s, alpha_z_u, alpha_z_s, tau_eq"):
        Observer("quarter_car", "sta", "implicit", gains={"alpha_wheel": 1.0})
    with pytest.raises(SpecError, match="gain alpha_z_u must be a positive finite number"):
        Observer("quarter_car", "sta", "implicit", gains={"alpha_z_u": -5.0})


def test_baked_variant_needs_the_default_parameters():
    with pytest.raises(SpecError, match="baked=True runs the variant with the parameter set "
                                        "'passenger' compiled in; use baked=False for 'golden'"):
        Observer("quarter_car", "sta", "implicit", params="golden", baked=True)


def test_infinite_measurement_is_a_data_error_naming_channel_and_sample(measurements):
    """A NaN is a gap the observer bridges (tests/test_robustness.py); an infinity is broken."""
    m = measurements["quarter_car"]
    channel = next(iter(m.channels))
    values = m.channels[channel].copy()
    values[1234] = np.nan
    ob = observer("quarter_car", "sta", "implicit")
    bridged = ob.run(dataclasses.replace(m, channels={**m.channels, channel: values}))
    assert not bridged.valid[1234] and bridged.valid.sum() == len(m) - 1
    values[1234] = np.inf
    broken = dataclasses.replace(m, channels={**m.channels, channel: values})
    with pytest.raises(DataError, match=f"channel '{channel}' is NaN or infinite at sample 1234"):
        ob.run(broken)
    Y = ob.measured(m)[:50].copy()
    Y[17, 1] = np.inf
    with pytest.raises(DataError, match="measurement 'z_s' is inf at sample 17"):
        ob.run_arrays(Y, gain_vector(ob, m.dt, 20.0), m.dt)
    with pytest.raises(DataError, match="measurement is of vehicle 'quarter_car'"):
        observer("half_tractor", "sta", "implicit").run(m)


def test_absurd_gains_diverge(measurements):
    """lambda = 1e4 m^(1/2)/s with the explicit STA: dt lambda = 10, so the Euler step of the
    sqrt(|e|) injection overshoots more the larger |e| is; the residual passes 1 m within a few
    samples and the estimate settles into a 2-cycle of +-(dt lambda)^2 / 4 = 25 m about the
    measurement: a real divergence, far beyond any road."""
    m = measurements["quarter_car"]
    ob = Observer("quarter_car", "sta", "explicit", gains={"lambda_z_u": 1e4, "lambda_z_s": 1e4})
    with pytest.raises(DivergenceError, match=r"diverged at sample \d+ \(t = .*\): residual of "
                                              r"'z_\w+' is .*, beyond 1.0 "):
        ob.run(m)
    est = ob.run(m, check=False)
    assert np.abs(est.diagnostics["residual"][100:]).min() > 10.0
