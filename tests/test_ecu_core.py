"""The exported core: the C emitted from the CasADi graph against CasADi's own evaluation, and
the package's deterministic float math against double-precision libm."""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from modelgen.codegen.ecu_core import export_core
from modelgen.codegen.emit_c import emit_function, float_literal
from modelgen.ecu.package import TEMPLATES
from modelgen.errors import SpecError
from modelgen.model.vehicle import load_model

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler (cc)")

FLAGS = ["-std=c99", "-O2", "-fno-math-errno", "-ffp-contract=off", "-Wall", "-Wextra",
         "-Werror", "-Wdouble-promotion", "-fPIC", "-shared"]


def _library(tmp_path, name, source):
    c = tmp_path / f"{name}.c"
    c.write_text('#include <stdint.h>\n#include "mg_math.h"\n' + source)
    so = tmp_path / f"{name}.so"
    subprocess.run(["cc", *FLAGS, f"-I{TEMPLATES}", "-o", str(so), str(c), "-lm"], check=True)
    return ctypes.CDLL(str(so))


def _f32(a):
    return np.ascontiguousarray(a, dtype=np.float32)


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_float))


@pytest.mark.parametrize("vehicle,method", [("full_car", "sta"), ("full_car", "smo1"),
                                            ("full_car", "hosm"), ("half_tractor", "sta"),
                                            ("quarter_car", "smo1")])
def test_emitted_core_equals_the_casadi_graph(tmp_path, vehicle, method):
    """fast(x, y, coef(s)) in float C against CasADi's double evaluation of the same step at
    states of a real run: agreement to float rounding (within 4x the committed f32 core's own
    one-step error from the same state)."""
    from modelgen.estimation.observer import Observer
    from modelgen.world.scenarios import SCENARIOS, scenario

    model = load_model(vehicle)
    name = next(n for n, s in SCENARIOS.items() if s.vehicle == vehicle)
    meas = scenario(name, length_m=60.0).simulate()
    obs = Observer(model, method, "implicit")
    est = obs.run(meas)
    core = export_core(model, method, "implicit", obs.params, meas.dt)
    design = obs.design(meas.dt, float(meas.speed[0]))
    s = np.array([meas.speed[0], *[design["gains"][n] for n in core.schedule_names[1:]]])
    coef, _ = emit_function(core.coef, "coef", ["s"], ["c"], qualifier="")
    fast, _ = emit_function(core.fast, "fast", ["x", "y", "c"],
                            ["x_next", "road", "loads", "residual"], qualifier="")
    lib = _library(tmp_path, "core", coef + fast)
    nx, nu, nc = core.fast.size1_in(0), len(model.inputs), core.fast.size1_in(2)
    c = np.zeros(nc, np.float32)
    lib.coef(_ptr(_f32(s)), _ptr(c))
    c_ref = np.asarray(core.coef(s)).ravel()
    np.testing.assert_allclose(c, c_ref, rtol=2e-6, atol=1e-30)
    Y = obs.measured(meas)
    f32 = Observer(model, method, "implicit", precision="f32")
    p = f32.parameter_vector(design["gains"], float(meas.speed[0]))
    worst = {"x": 0.0, "road_m": 0.0, "loads_N": 0.0, "x_f32_core": 0.0}
    # each state against its own size over the run (the blocks span m to m/s^3)
    size = np.max(np.abs(est.states), axis=0) + 1e-9
    for k in range(5, len(Y), 97):
        x, y = _f32(est.states[k - 1]), _f32(Y[k])
        xn, road, loads, res = (np.zeros(nx, np.float32), np.zeros(nu, np.float32),
                                np.zeros(nu, np.float32), np.zeros(1, np.float32))
        lib.fast(_ptr(x), _ptr(y), _ptr(c), _ptr(xn), _ptr(road), _ptr(loads), _ptr(res))
        ref = [np.asarray(r).ravel() for r in core.step(x.astype(float), y.astype(float), s)]
        worst["x"] = max(worst["x"], float(np.max(np.abs(xn - ref[0]) / size)))
        # the committed f32 core, one step from the same state: what float arithmetic gives
        X1, _ = f32.run_arrays(y[None, :].astype(float), p, meas.dt, x.astype(float))
        worst["x_f32_core"] = max(worst["x_f32_core"],
                                  float(np.max(np.abs(X1[0] - ref[0]) / size)))
        worst["road_m"] = max(worst["road_m"], float(np.max(np.abs(road - ref[1]))))
        worst["loads_N"] = max(worst["loads_N"], float(np.max(np.abs(loads - ref[2]))))
        assert abs(res[0] - ref[3][0]) <= 1e-6 + 1e-5 * abs(ref[3][0])
    assert worst["x"] < max(1e-5, 4.0 * worst["x_f32_core"]), worst
    assert worst["road_m"] < 1e-6, worst
    assert worst["loads_N"] < 0.05, worst


def test_exported_loads_are_the_tyre_forces():
    """loads = F_static + kt (u - z_w) + ct (u' - z_w') with the backward road rate, by hand."""
    model = load_model("quarter_car")
    params = model.load_parameters()
    core = export_core(model, "sta", "implicit", params, 1e-3)
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 1e-3, core.step.size1_in(0))
    y = rng.normal(0.0, 1e-3, core.step.size1_in(1))
    s = np.array([20.0, *np.full(core.step.size1_in(2) - 2, 50.0), 0.004])
    xn, road, loads, _ = (np.asarray(r).ravel() for r in core.step(x, y, s))
    lin, static = model.linear(params), model.static_loads(params)
    kt, ct = lin.tyres()
    row = lin.wheel_rows[0]
    layout = core.layout
    q_hat = xn[layout.slices("x")[layout.state_groups[0][0]]][row]
    u_prev = x[layout.slices("x")["u"]][0]
    # the wheel's estimated rate is the second state block of sta (x2)
    qd_hat = xn[layout.slices("x")[layout.state_groups[1][0]]][row]
    expected = static[0] + kt[0] * (road[0] - q_hat) + ct[0] * ((road[0] - u_prev) / 1e-3 - qd_hat)
    assert loads[0] == pytest.approx(max(expected, 0.0), rel=1e-9, abs=1e-9)


def test_float_literals_round_to_the_nearest_float():
    for v in (0.1, 1.0 / 3.0, 1e-30, 12345.678, -2.5, 3.0):
        text = float_literal(v)
        assert text.endswith("f") and np.float32(float(text[:-1])) == np.float32(v)
    with pytest.raises(SpecError, match="non-finite"):
        float_literal(float("nan"))


MATH_CHECK = r"""
#include <stdio.h>
static double ulps(float got, double exact) {
    float e = (float)exact;
    double step = (double)nextafterf(fabsf(e), INFINITY) - (double)fabsf(e);
    return fabs((double)got - exact) / step;
}
int main(void) {
    double w[3] = {0.0, 0.0, 0.0};
    int i;
    for (i = 0; i < 400000; i++) {
        float x = (float)exp(-85.0 + 170.0 * i / 400000.0);
        float xe = -87.0f + 175.0f * (float)i / 400000.0f;
        double a = ulps(mg_cbrtf(x), cbrt((double)x));
        double b = fabs(log((double)x)) > 1e-3 ? ulps(mg_logf(x), log((double)x)) : 0.0;
        double c = ulps(mg_expf(xe), exp((double)xe));
        if (a > w[0]) w[0] = a;
        if (b > w[1]) w[1] = b;
        if (c > w[2]) w[2] = c;
    }
    printf("%g %g %g\n", w[0], w[1], w[2]);
    printf("%g %g %g %g %g %g\n", (double)mg_cbrtf(0.0f), (double)mg_cbrtf(-1.0f),
           (double)mg_expf(-200.0f), (double)mg_logf(0.0f), (double)mg_fmaxf(NAN, 2.0f),
           (double)mg_fminf(3.0f, NAN));
    return 0;
}
"""


def test_deterministic_math_is_accurate(tmp_path):
    """mg_cbrtf, mg_logf and mg_expf against double-precision libm over their ranges (the
    accuracy mg_math.h states), and the special values of pow/fmax/fmin semantics."""
    c = tmp_path / "m.c"
    c.write_text('#include "mg_math.h"\n' + MATH_CHECK)
    exe = tmp_path / "m"
    subprocess.run(["cc", "-std=c99", "-O2", "-fno-math-errno", "-ffp-contract=off",
                    f"-I{TEMPLATES}", "-o", str(exe), str(c), "-lm"], check=True)
    lines = subprocess.run([str(exe)], capture_output=True, text=True,
                           check=True).stdout.split("\n")
    cbrt_ulp, log_ulp, exp_ulp = (float(v) for v in lines[0].split())
    assert cbrt_ulp <= 1.0 and exp_ulp <= 2.0 and log_ulp <= 3.0
    assert lines[1].split() == ["0", "nan", "0", "-inf", "2", "3"]
