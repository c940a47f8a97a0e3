"""SIMD lanes (modelgen/codegen/emit_lanes.py, cext/mg_lanes_loop.h, Observer.run_many): every
lane equals the scalar core bit for bit, for every built-in vehicle, observer, scheme and
precision, on real scenario drives of different lengths (groups of L, a padded last group, a
group of one), in the widest build the machine runs and in the narrower ones (AVX2, baseline),
written in place and streamed; the scalar helpers' min/max selects equal the C library's
fmin/fmax on every special case; bad arguments to run_lanes are refused."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
from functools import cache

import numpy as np
import pytest

import modelgen
from modelgen.codegen.emit_lanes import LANES
from modelgen.errors import DivergenceError, SpecError
from modelgen.estimation.observer import Observer
from modelgen.observers.methods import METHODS, SCHEMES
from modelgen.runtime.aligned import aligned_empty
from modelgen.world.scenarios import SCENARIOS

VEHICLES = ("full_car", "half_tractor", "quarter_car", "full_car_7dof")


def _piece(m, start: int, length: int):
    part = slice(start, start + length)
    return dataclasses.replace(
        m, time=m.time[part] - m.time[start], distance=m.distance[part] - m.distance[start],
        speed=m.speed[part], channels={k: v[part] for k, v in m.channels.items()}, truth=None)


@cache
def drives(vehicle: str) -> tuple:
    """Fourteen drives: ten of 1500 samples (shifted pieces of one drive), three of 1000 from
    another seed and one of 700. In double (L = 8) a full group of 1500 and a group of
    1500, 1500, 1000, 1000, 1000 and 700 (padded, two empty lanes); in float (L = 16) one
    group of all fourteen."""
    sc = next((s for s in SCENARIOS.values() if s.vehicle == vehicle), None)
    if sc is None:
        sc = modelgen.Scenario("lanes", vehicle, None, 72.0, 1000.0, 60.0, "C")
    first = dataclasses.replace(sc, length_m=60.0, seed=1).simulate()
    other = dataclasses.replace(sc, length_m=60.0, seed=2).simulate()
    pieces = [_piece(first, 97 * k, 1500) for k in range(10)]
    return (*pieces, *(_piece(other, 150 * k, 1000) for k in range(3)),
            _piece(other, 450, 700))


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_every_lane_equals_the_scalar_core(vehicle, precision):
    ms = drives(vehicle)
    for method in METHODS:
        for scheme in SCHEMES:
            obs = Observer(vehicle, method, scheme, precision=precision)
            info = obs.core.info(obs.core_name)
            assert info["lanes"] == LANES[precision]
            assert info["lanes_isa"] in ("avx512", "avx2", "sse2", "base")
            many = obs.run_many(ms, check=False)
            for m, est in zip(ms, many, strict=True):
                one = obs.run(m, check=False)
                for name in ("states", "u", "zeta", "q_hat", "qd_hat"):
                    np.testing.assert_array_equal(getattr(est, name), getattr(one, name),
                                                  err_msg=f"{obs.core_name} {name}")
                for name, values in one.diagnostics.items():
                    np.testing.assert_array_equal(est.diagnostics[name], values)
                assert est.metadata["design"] == one.metadata["design"]
            if precision == "f32":  # float32 arrays end to end: run()'s values rounded
                for m, est in zip(ms, obs.run_many(ms, check=False, dtype=np.float32),
                                  strict=True):
                    one = obs.run(m, check=False)
                    for name in ("states", "u", "zeta", "q_hat", "qd_hat"):
                        got = getattr(est, name)
                        assert got.dtype == np.float32, name
                        np.testing.assert_array_equal(
                            got, getattr(one, name).astype(np.float32),
                            err_msg=f"{obs.core_name} float32 {name}")
                    for name, values in one.diagnostics.items():
                        np.testing.assert_array_equal(est.diagnostics[name],
                                                      values.astype(np.float32))


@pytest.mark.parametrize("vehicle", ["full_car", "half_tractor"])
@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_road_only_lanes_equal_the_scalar_core(vehicle, precision):
    """run_roads (the lanes writing the road, the residual and the last state only) gives
    run(m).u bit for bit, latency removed likewise, for every observer; checked (the residual
    read too) where run's check passes, and a divergence raises what run raises."""
    ms = drives(vehicle)
    for method in METHODS:
        for scheme in SCHEMES:
            obs = Observer(vehicle, method, scheme, precision=precision)
            float_roads = (obs.run_roads(ms, check=False, dtype=np.float32)
                           if precision == "f32" else [None] * len(ms))
            for m, road, road32 in zip(ms, obs.run_roads(ms, check=False), float_roads,
                                       strict=True):
                u = obs.run(m, check=False).u
                np.testing.assert_array_equal(road, u, err_msg=obs.core_name)
                if road32 is not None:
                    assert road32.dtype == np.float32
                    np.testing.assert_array_equal(road32, u.astype(np.float32),
                                                  err_msg=f"{obs.core_name} float32")
            try:
                expected = [obs.run(m).u for m in ms]
            except DivergenceError as error:  # explicit smo1 on the tractor's drives
                with pytest.raises(DivergenceError, match=str(error).split(" at sample")[0]):
                    obs.run_roads(ms)
                continue
            for road, u in zip(obs.run_roads(ms), expected, strict=True):
                np.testing.assert_array_equal(road, u, err_msg=f"{obs.core_name} checked")


_BASELINE_CHECK = """
import sys
sys.path.append(sys.argv[1])  # after site-packages: the installed modelgen, this tests package
import numpy as np
from modelgen.estimation.observer import Observer
from tests.test_lanes import drives
ms = drives("full_car")
for method in ("sta", "smo1", "hosm"):
    for precision in ("f64", "f32"):
        obs = Observer("full_car", method, "implicit", precision=precision)
        isa = obs.core.info(obs.core_name)["lanes_isa"]
        assert isa in sys.argv[2].split(","), isa
        ones = [obs.run(m, check=False) for m in ms]
        for est, one in zip(obs.run_many(ms, check=False), ones, strict=True):
            assert np.array_equal(est.states, one.states) and np.array_equal(est.zeta, one.zeta)
        for road, one in zip(obs.run_roads(ms, check=False), ones, strict=True):
            assert np.array_equal(road, one.u)
        if precision == "f32":  # the all-float build over float32 arrays
            for est, one in zip(obs.run_many(ms, check=False, dtype=np.float32), ones,
                                strict=True):
                assert np.array_equal(est.states, one.states.astype(np.float32))
                assert np.array_equal(est.u, one.u.astype(np.float32))
print("ok")
"""


@pytest.mark.parametrize(("cap", "builds"), [("base", "sse2,base"),
                                             ("avx2", "avx2,sse2,base")])
def test_the_narrower_lanes_builds_equal_the_scalar_core_too(tmp_path, cap, builds):
    """MODELGEN_LANES_ISA=base runs the lanes' baseline build (SSE2 on x86-64), =avx2 the AVX2
    build (or the baseline on a CPU without AVX2), instead of the widest one a test machine
    picks (AVX-512 where it has it): their every lane, full and road-only (a float variant's
    all-float build), equals the scalar core bit for bit as well. (A child process: the
    choice is read once per process. Run outside the checkout, so that `modelgen` is the
    installed package, as in this process, not the source tree without its compiled core.)"""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "MODELGEN_LANES_ISA": cap}
    done = subprocess.run([sys.executable, "-c", _BASELINE_CHECK, root, builds], env=env,
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_streamed_rows_equal_the_rows_written_in_place(vehicle, precision):
    """run_lanes' non-temporal path (the lanes writing cache-resident rows, copied past the
    caches; chosen by size, forced here) against the rows written in place, for every
    observer and scheme on the real drives: the same bits in X and OUT, and an X that is not
    32-byte aligned falls back to the in-place writes."""
    ms = drives(vehicle)
    for method in METHODS:
        for scheme in SCHEMES:
            obs = Observer(vehicle, method, scheme, precision=precision)
            core, name = obs.core, obs.core_name
            info = core.info(name)
            nx, ny, nout, L = info["nx"], info["ny"], info["nout"], info["lanes"]
            picked = [ms[k % len(ms)] for k in range(L)]
            n = min(len(m.time) for m in picked) // 2
            Y = aligned_empty((1, n, ny, L))
            x0, p = np.empty((1, nx, L)), np.empty((L, info["np"]))
            for lane, m in enumerate(picked):
                y = obs.measured(m)
                Y[0, :, :, lane] = y[:n]
                x0[0, :, lane] = obs.initial_state(y[0])
                design = obs._design_for(m, y)
                p[lane] = obs.parameter_vector(design["gains"], design["speed_mps"])
            dt = np.full((L, 1), float(np.median(np.diff(picked[0].time))))
            rows = {}
            for stream in (False, True, None):
                X, OUT = aligned_empty((1, n, nx, L)), aligned_empty((1, n, nout, L))
                core.run_lanes(name, x0, Y, p, dt, X, OUT, stream=stream)
                rows[stream] = X, OUT
            X_off = aligned_empty((X.size + 1,))[1:].reshape(X.shape)  # 8 bytes past a line
            OUT = aligned_empty((1, n, nout, L))
            core.run_lanes(name, x0, Y, p, dt, X_off, OUT, stream=True)
            rows["unaligned"] = X_off, OUT
            if precision == "f32":  # float32 arrays: the float values of the double rows
                Yf = aligned_empty(Y.shape, np.float32)
                Yf[...] = Y
                want = {}
                for stream in (False, True):
                    X, OUT = aligned_empty((1, n, nx, L)), aligned_empty((1, n, nout, L))
                    core.run_lanes(name, x0, Yf.astype(np.float64), p, dt, X, OUT,
                                   stream=False)
                    Xf = aligned_empty(X.shape, np.float32)
                    OUTf = aligned_empty(OUT.shape, np.float32)
                    core.run_lanes(name, x0.astype(np.float32), Yf, p, dt, Xf, OUTf,
                                   stream=stream)
                    want[f"float32 stream={stream}"] = (Xf, OUTf), (X, OUT)
                for key, (got, expected) in want.items():
                    for a, b in zip(got, expected, strict=True):
                        np.testing.assert_array_equal(a.astype(np.float64), b,
                                                      err_msg=f"{name} {key}")
            assert np.isfinite(rows[False][1]).any()
            for key in (True, None, "unaligned"):
                for got, want in zip(rows[key], rows[False], strict=True):
                    np.testing.assert_array_equal(got, want, err_msg=f"{name} stream={key}")


def _last_level_cache() -> int:
    """The size of cpu0's highest-level unified cache from Linux's sysfs (one instance), else
    sysconf's L3, else L2, else 32 MiB: what one core can keep in its caches."""
    best, level = 0, 0
    root = "/sys/devices/system/cpu/cpu0/cache"
    for entry in sorted(os.listdir(root)) if os.path.isdir(root) else []:
        def field(name, entry=entry):
            with open(os.path.join(root, entry, name)) as f:
                return f.read().strip()
        try:
            kind, lvl, size = field("type"), int(field("level")), field("size")
        except (OSError, ValueError):
            continue
        scale = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30}.get(size[-1:], 1)
        value = int(size.rstrip("KMG")) * scale
        if kind == "Unified" and lvl > level and value > 0:
            best, level = value, lvl
    for name in ("SC_LEVEL3_CACHE_SIZE", "SC_LEVEL2_CACHE_SIZE"):
        if best <= 0 and name in os.sysconf_names:
            best = max(os.sysconf(name), 0)
    return best or 32 << 20


def test_the_streaming_threshold_is_the_cache_one_core_reaches():
    """run_lanes streams by default past the last-level cache instance of the core (sysfs),
    not past what sysconf may report for the whole socket."""
    obs = Observer("quarter_car", "sta", "implicit")
    assert obs.core.info(obs.core_name)["stream_bytes"] == _last_level_cache()


def test_run_lanes_with_columns_keeps_the_last_state_and_the_columns():
    """The columns mode against the full mode of the same call: the selected outputs of every
    sample and the last row of X."""
    obs = Observer("full_car", "sta", "implicit")
    core, name = obs.core, obs.core_name
    info = core.info(name)
    nx, ny, nout, L = info["nx"], info["ny"], info["nout"], info["lanes"]
    rng = np.random.default_rng(5)
    Y = np.ascontiguousarray(0.01 * rng.standard_normal((2, 40, ny, L)))
    x0 = np.zeros((2, nx, L))
    d = drives("full_car")[0]
    design = obs._design_for(d, obs.measured(d))
    p = np.tile(obs.parameter_vector(design["gains"], design["speed_mps"]), (2 * L, 1))
    dt = np.full((2 * L, 1), 1e-3)
    X, OUT = np.empty((2, 40, nx, L)), np.empty((2, 40, nout, L))
    core.run_lanes(name, x0, Y, p, dt, X, OUT)
    columns = [nout - 1, 0, 5, 5]  # any order, repeats allowed
    X_last, SEL = np.empty((2, nx, L)), np.empty((2, 40, len(columns), L))
    core.run_lanes(name, x0, Y, p, dt, X_last, SEL, columns)
    np.testing.assert_array_equal(X_last, X[:, -1])
    np.testing.assert_array_equal(SEL, OUT[:, :, columns])
    with pytest.raises(ValueError, match="'X' must be float64 of shape \\(2, "):
        core.run_lanes(name, x0, Y, p, dt, X, SEL, columns)
    with pytest.raises(ValueError, match=f"columns\\[1\\] = {nout} is not an output index"):
        core.run_lanes(name, x0, Y, p, dt, X_last, SEL, [0, nout, 1, 2])
    with pytest.raises(ValueError, match="1 to"):
        core.run_lanes(name, x0, Y, p, dt, X_last, SEL[:, :, :0], [])
    with pytest.raises(TypeError, match="columns\\[0\\] must be an integer"):
        core.run_lanes(name, x0, Y, p, dt, X_last, SEL, ["u", 1, 2, 3])


def test_run_many_returns_views_and_keeps_the_order():
    ms = drives("quarter_car")
    obs = Observer("quarter_car", "sta", "implicit")
    many = obs.run_many([ms[-1], *ms[:3], ms[-2]])
    assert [len(e.time) for e in many] == [700, 1500, 1500, 1500, 1000]
    # one group (6200 samples fill 0.52 of 8 lanes of 1500): views into one block, no copies
    blocks = {id(e.states.base) for e in many}
    assert len(blocks) == 1 and many[0].states.base is not None
    assert many[1].u.base is many[3].zeta.base
    for m, est in zip([ms[-1], *ms[:3], ms[-2]], many, strict=True):
        np.testing.assert_array_equal(est.u, obs.run(m).u)


def test_a_sparse_group_and_a_lone_drive_run_on_the_scalar_core():
    ms = drives("quarter_car")
    obs = Observer("quarter_car", "sta", "implicit")
    short = _piece(ms[0], 0, 100)
    # 1700 samples in 8 lanes of 1500: less than LANES_MIN_FILL, drive by drive
    for group in ([ms[0], short, short], [ms[0]]):
        for est, m in zip(obs.run_many(group), group, strict=True):
            assert est.states.base is None
            np.testing.assert_array_equal(est.states, obs.run(m).states)


def test_a_drive_with_gaps_is_bridged_alone():
    ms = list(drives("quarter_car")[:8])
    channels = {k: v.copy() for k, v in ms[1].channels.items()}
    for v in channels.values():
        v[300:310] = np.nan  # a 10-sample dropout in every channel
    ms[1] = dataclasses.replace(ms[1], channels=channels)
    obs = Observer("quarter_car", "sta", "implicit")
    many = obs.run_many(ms)
    one = obs.run(ms[1])
    np.testing.assert_array_equal(many[1].u, one.u)
    assert "gaps" in many[1].metadata and many[1].states.base is None
    assert many[0].states.base is many[2].states.base is not None


def test_a_baked_variant_runs_drive_by_drive():
    ms = drives("quarter_car")[:2]
    obs = Observer("quarter_car", "sta", "implicit", baked=True)
    assert obs.core.info(obs.core_name)["lanes"] == 0
    for est, m in zip(obs.run_many(ms), ms, strict=True):
        np.testing.assert_array_equal(est.u, obs.run(m).u)


def test_run_lanes_refuses_bad_arguments():
    obs = Observer("quarter_car", "sta", "implicit")
    core, name = obs.core, obs.core_name
    info = core.info(name)
    nx, ny, npar, nout, L = info["nx"], info["ny"], info["np"], info["nout"], info["lanes"]
    x0, Y = np.zeros((1, nx, L)), np.zeros((1, 20, ny, L))
    p, dt = np.ones((L, npar)), np.full((L, 1), 1e-3)
    X, OUT = np.empty((1, 20, nx, L)), np.empty((1, 20, nout, L))
    core.run_lanes(name, x0, Y, p, dt, X, OUT)
    with pytest.raises(ValueError, match="'Y' must be"):
        core.run_lanes(name, x0, Y[0], p, dt, X, OUT)
    with pytest.raises(ValueError, match="'X' must be float64 of shape \\(1, 20, "):
        core.run_lanes(name, x0, Y, p, dt, X[:, :19], OUT)
    bad = Y.copy()
    bad[0, 13, 1, 0] = np.nan
    with pytest.raises(ValueError, match="'Y'.*sample 13"):
        core.run_lanes(name, x0, bad, p, dt, X, OUT)
    with pytest.raises(ValueError, match="dt\\[1\\]"):
        core.run_lanes(name, x0, Y, p, np.array([[1e-3], [0.0]] + [[1e-3]] * (L - 2)), X, OUT)
    block = np.empty(X.size + OUT.size - 8)  # OUT overlapping the end of X
    with pytest.raises(ValueError, match="share"):
        core.run_lanes(name, x0, Y, p, dt, block[:X.size].reshape(X.shape),
                       block[-OUT.size:].reshape(OUT.shape))
    baked = Observer("quarter_car", "sta", "implicit", baked=True)
    with pytest.raises(ValueError, match="no SIMD lanes"):
        core.run_lanes(baked.core_name, x0, Y, p, dt, X, OUT)
    with pytest.raises(ValueError, match="computes in double: float32 arrays need its float"):
        core.run_lanes(name, x0, Y.astype(np.float32), p, dt, X, OUT)


def test_float32_arrays_are_refused_where_they_do_not_fit():
    """Float32 arrays run a float variant only, all four of x0, Y, X and OUT float32 (p and dt
    float64), finite; the first non-finite float is named; run_many's dtype is checked."""
    obs = Observer("quarter_car", "sta", "implicit", precision="f32")
    core, name = obs.core, obs.core_name
    info = core.info(name)
    nx, ny, npar, nout, L = info["nx"], info["ny"], info["np"], info["nout"], info["lanes"]
    x0, Y = np.zeros((1, nx, L), np.float32), np.zeros((1, 40, ny, L), np.float32)
    p, dt = np.ones((L, npar)), np.full((L, 1), 1e-3)
    X, OUT = np.empty((1, 40, nx, L), np.float32), np.empty((1, 40, nout, L), np.float32)
    core.run_lanes(name, x0, Y, p, dt, X, OUT)
    with pytest.raises(ValueError, match=r"'x0' must be float32 \(as Y is\)"):
        core.run_lanes(name, x0.astype(np.float64), Y, p, dt, X, OUT)
    with pytest.raises(ValueError, match="'OUT' must be float32"):
        core.run_lanes(name, x0, Y, p, dt, X, OUT.astype(np.float64))
    with pytest.raises(ValueError, match="'p' must be float64"):
        core.run_lanes(name, x0, Y, p.astype(np.float32), dt, X, OUT)
    for sample, column in ((0, 0), (17, 3), (39, ny * L - 1)):
        for value in (np.nan, np.inf, -np.inf):
            bad = Y.copy()
            bad.reshape(40, -1)[sample, column] = value
            bad.reshape(40, -1)[39, -1] = np.nan  # a later one is not the one named
            if (sample, column) == (39, ny * L - 1):
                bad.reshape(40, -1)[39, -1] = value
            with pytest.raises(ValueError, match=f"'Y'.*sample {sample}, column {column}$"):
                core.run_lanes(name, x0, bad, p, dt, X, OUT)
    huge = Y.copy()
    huge[...] = np.finfo(np.float32).max  # extreme but finite
    huge[0, 0, 0, 0] = -np.finfo(np.float32).tiny / 2  # a subnormal
    core.run_lanes(name, x0, huge, p, dt, X, OUT)
    ms = drives("quarter_car")[:2]
    with pytest.raises(SpecError, match="precision='f32'"):
        Observer("quarter_car", "sta", "implicit").run_many(ms, dtype=np.float32)
    with pytest.raises(SpecError, match="numpy.float64 or numpy.float32, got int64"):
        obs.run_many(ms, dtype=np.int64)
    with pytest.raises(SpecError, match="got 'double-ish'"):
        obs.run_roads(ms, dtype="double-ish")


def test_a_float32_estimate_saves_as_the_rounded_double_one(tmp_path):
    """save_estimate of a float32 estimate (CSV and ERD) writes the bytes of the double
    estimate rounded to float32: nothing in the files depends on the arrays' dtype."""
    import modelgen

    ms = drives("quarter_car")
    obs = Observer("quarter_car", "sta", "implicit", precision="f32")
    est = obs.run_many(list(ms[:8]), dtype=np.float32)[0]
    one = obs.run(ms[0])

    def r(a):
        return a.astype(np.float32).astype(np.float64)

    rounded = dataclasses.replace(one, states=r(one.states), zeta=r(one.zeta), u=r(one.u),
                                  q_hat=r(one.q_hat), qd_hat=r(one.qd_hat),
                                  diagnostics={k: r(v) for k, v in one.diagnostics.items()})
    units = obs.model.coordinate_units
    for suffix in ("csv", "erd"):
        a, b = tmp_path / f"float32.{suffix}", tmp_path / f"rounded.{suffix}"
        modelgen.save_estimate(a, est, units)
        modelgen.save_estimate(b, rounded, units)
        assert a.read_bytes() == b.read_bytes(), suffix


def test_float32_runs_on_the_scalar_core_are_rounded_too():
    """The drives run_many leaves to the scalar core (a sparse group, a drive with gaps) come
    back float32 as well, run()'s values rounded."""
    ms = list(drives("quarter_car")[:3])
    channels = {k: v.copy() for k, v in ms[1].channels.items()}
    for v in channels.values():
        v[300:310] = np.nan
    ms[1] = dataclasses.replace(ms[1], channels=channels)
    obs = Observer("quarter_car", "sta", "implicit", precision="f32")
    for est, m in zip(obs.run_many(ms, dtype=np.float32), ms, strict=True):
        one = obs.run(m)
        assert est.states.base is None and est.u.dtype == np.float32
        np.testing.assert_array_equal(est.u, one.u.astype(np.float32))
        np.testing.assert_array_equal(est.diagnostics["residual"],
                                      one.diagnostics["residual"].astype(np.float32))


SELECT_PROBE = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
static double sel_max(double x, double y) { return MAX_BODY }
static double sel_min(double x, double y) { return MIN_BODY }
static float sel_maxf(float x, float y) { return MAX_BODY }
static float sel_minf(float x, float y) { return MIN_BODY }
static int same(double a, double b) {
    return (a != a && b != b) || memcmp(&a, &b, sizeof a) == 0; }
static int samef(float a, float b) {
    return (a != a && b != b) || memcmp(&a, &b, sizeof a) == 0; }
int main(void) {
    volatile double v[] = {0.0, -0.0, 1.0, -1.0, 2.5e-308, 4.9e-324, 1e308, INFINITY,
                           -INFINITY, NAN, -NAN};
    int n = sizeof v / sizeof v[0], bad = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double x = v[i], y = v[j];
            float xf = (float)x, yf = (float)y;
            bad += !same(sel_max(x, y), fmax(x, y)) + !same(sel_min(x, y), fmin(x, y));
            bad += !samef(sel_maxf(xf, yf), fmaxf(xf, yf)) +
                   !samef(sel_minf(xf, yf), fminf(xf, yf));
        }
    printf("%d %d\n", n * n * 4, bad);
    return 0;
}
"""


def test_min_max_selects_equal_libm_on_special_cases(tmp_path):
    cc = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")
    if cc is None:
        if os.environ.get("CI") == "true":
            pytest.fail("no C compiler on the CI machine")
        pytest.skip("no C compiler")
    from modelgen.codegen.render import _INLINE_HELPERS

    src, exe = tmp_path / "probe.c", tmp_path / "probe"
    # the generator's own expressions, as it writes them into every variant
    src.write_text(SELECT_PROBE.replace("MAX_BODY", _INLINE_HELPERS["casadi_fmax"]).replace(
        "MIN_BODY", _INLINE_HELPERS["casadi_fmin"]), encoding="utf-8")
    # -O0 and -fno-builtin: the library's fmax/fmin, not the compiler's folding of them
    subprocess.run([cc, "-std=c99", "-O0", "-fno-builtin", str(src), "-o", str(exe), "-lm"],
                   check=True)
    cases, bad = map(int, subprocess.run([str(exe)], capture_output=True, text=True,
                                         check=True).stdout.split())
    assert cases == 484 and bad == 0


def test_generated_helpers_are_the_selects():
    from pathlib import Path

    from modelgen.codegen.render import _INLINE_HELPERS

    checkout = Path(__file__).resolve().parents[1]  # the tests' checkout, not the install
    text = (checkout / "generated" / "full_car" / "full_car_sta_implicit.c").read_text(
        encoding="utf-8")
    import re

    assert not re.search(r"\bf(max|min)f?\(", text)  # no libm fmin/fmax call left
    for name in ("casadi_fmax", "casadi_fmin", "casadi_sq"):
        assert f"static inline casadi_real {name}(" in text
        assert _INLINE_HELPERS[name] in text
