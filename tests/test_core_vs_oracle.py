"""The compiled core (generated C) against the NumPy oracle, and its baked variant.

Metric, used throughout: for each channel (one column of the outputs or of the state),
``max_k |a_k - b_k| / max_k |b_k|`` over the compared samples, b the oracle; a channel whose
oracle value is identically zero must be exactly zero. Outputs and states are compared.

Data: the first 3000 samples of each built-in vehicle's first named scenario (lcpc-plates for
full_car, tractor-roll for half_tractor, quarter-car for quarter_car; a class C road at
72 km/h for a vehicle without one), a 1000-sample window around the largest road event (the
10 mm plate of lcpc-plates; the steepest road slope elsewhere), started from the core's state
there for both, and 1000 samples of seeded random motion with randomly scaled gains.

Tolerances, with the figures measured when they were set (seed 1):

* One step from the same state (``test_one_step_equals_reference``): 1e-12 for every
  variant; measured at most 6.3e-14. This is the comparison of the arithmetic itself: the C and
  NumPy compute the model matrices differently (CasADi's graph and symbolic inverse vs lambdified
  SymPy, numpy.linalg.inv and BLAS summation order), a few ulps apart.
* Whole trajectories (``test_trajectory_equals_reference``): the observer's own error dynamics
  carry those ulps along. 1e-12 for implicit sta, implicit smo1 and hosm (measured at most
  1.1e-13; hosm's differentiator states are bit-identical and its outputs within 3e-15
  because the oracle takes cube roots with libm's pow as the C does, and multiplies by the
  reciprocals 1 / (h k2) and 1 / h where the cores do: numpy's own cbrt differs in the last
  bit, which the differentiator amplified to 4e-11, and so did w / (h k2)). Explicit smo1:
  1e-11 (measured 1.0e-12, on the residual y - x1 over the tractor's first 3000 samples; the
  states agree to 5e-14: the chattering error dynamics are neutrally stable, so x1's last-bit
  differences accumulate, and the residual is about 1e-3 of x1). Explicit sta: 1e-11 for the
  same reason (measured 1.07e-12, full_car_7dof's residual on random inputs, once the cores
  multiply by reciprocals of the model's masses and tyre stiffnesses where the oracle applies
  numpy's inverse of M). Explicit hosm-model: 1e-9 (measured 3e-11 to 7e-11, on the tractor;
  the model drift f enters the differentiator, whose |sigma|^(1/3) terms amplify the drift's
  ulps). Implicit hosm-model: 1e-9 too (measured 7.5e-14 to 5.0e-13, and 1.3e-10 on the
  tractor's injection: the same drift ulps through the sign's selection). Its map contracts
  (the differentiators' linear terms, :mod:`modelgen.observers.oracle.hosm`), so those ulps
  are forgotten: a one-ulp change of the core's own state fades
  (``test_implicit_differentiators_forget_their_own_last_bit``). Before the linear terms it
  was chaotic and could be compared over its first 50 samples only.
* baked (vehicle parameters compiled in) vs f64: one step along the f64 trajectory 1e-14
  (measured at most 2e-15) except implicit hosm-model, 1e-13 (measured 1.4e-14: the predicted
  error w = z0 + dt z1 + dt^2 (z2 + f) - y cancels to 1e-5 of its terms, magnifying the last-bit
  differences of the folded model constants; CasADi re-associates products of constants when it
  folds them). Over a whole scenario, baked equals f64 to 1e-14 for hosm, whose dynamics do not
  involve the folded model (measured 2e-16).
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from modelgen import _core
from modelgen.codegen.verify import TRAJECTORY_RTOL
from modelgen.estimation.observer import Observer
from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model
from modelgen.observers.methods import METHODS, SCHEMES
from modelgen.observers.oracle import run_oracle, step
from modelgen.world.scenarios import SCENARIOS, Scenario

CASES = [(v, m, s) for v in VEHICLES for m in METHODS for s in SCHEMES]
HEAD, WINDOW, RANDOM = 3000, 1000, 1000  # samples compared

ONE_STEP_RTOL = 1e-12
BAKED_RTOL = {("hosm-model", "implicit"): 1e-13}  # default 1e-14


def vehicle_scenario(vehicle: str) -> Scenario:
    """The vehicle's first named scenario, else a class C road at 72 km/h (seed 1)."""
    sc = next((s for s in SCENARIOS.values() if s.vehicle == vehicle),
              Scenario("class-c", vehicle, None, 72.0, 1000.0, 1000.0, "C"))
    return replace(sc, seed=1)


def channel_errors(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per column: max|a - b| / max|b| (inf where b is all zero and a is not)."""
    scale = np.abs(b).max(axis=0)
    diff = np.abs(a - b).max(axis=0)
    safe = np.where(scale > 0, scale, 1.0)
    return np.where(scale > 0, diff / safe, np.where(diff > 0, np.inf, 0.0))


def assert_channels_close(a, b, names, rtol, what):
    err = channel_errors(np.asarray(a), np.asarray(b))
    worst = int(np.argmax(err))
    assert err[worst] <= rtol, (f"{what}: channel {names[worst]!r} differs by "
                                f"{err[worst]:.3g} (max|a-b|/max|b|) > {rtol:g}")


@cache
def _observer(vehicle, method, scheme, baked=False):
    return Observer(vehicle, method, scheme, baked=baked)


@pytest.fixture(scope="module")
def data():
    """Per vehicle: measured coordinates Y, dt, speed, and the start of the event window."""
    out = {}
    for vehicle in VEHICLES:
        sc = vehicle_scenario(vehicle)
        m = sc.simulate()
        Y = _observer(vehicle, "sta", "implicit").measured(m)
        speed = float(np.mean(m.speed))
        if sc.obstacles:  # the first plate, under the front wheel first
            event = int(round(sc.obstacles[0].start / speed / m.dt))
        else:  # the steepest road slope under any wheel, away from both ends
            slope = np.abs(m.truth.ud).max(axis=1)
            event = HEAD + int(np.argmax(slope[HEAD:-2 * WINDOW]))
        out[vehicle] = {"Y": Y, "dt": m.dt, "speed": speed, "window": event - WINDOW // 5}
    return out


def random_inputs(n_q: int, seed: int) -> np.ndarray:
    """Seeded random motion (N, n_q): a random walk scaled to 5 mm (or mrad) plus 50 um noise."""
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.normal(size=(RANDOM, n_q)), axis=0)
    walk -= walk.mean(axis=0)
    walk *= 5e-3 / np.abs(walk).max(axis=0)
    return walk + rng.normal(0.0, 5e-5, walk.shape)


def oracle_arrays(ob: Observer, result: dict) -> tuple[np.ndarray, np.ndarray]:
    """(X, OUT) of an oracle run: X[k] is the state after sample k, as the core's."""
    return result["states"], np.hstack([result[g] for g, _ in ob.layout.outputs])


@pytest.fixture(scope="module")
def runs(data):
    """Every case: the core's run over the whole scenario, parameters, and the random inputs."""
    out = {}
    for vehicle, method, scheme in CASES:
        d = data[vehicle]
        ob = _observer(vehicle, method, scheme)
        p = ob.parameter_vector(ob.design(d["dt"], d["speed"])["gains"], d["speed"])
        X, OUT = ob.run_arrays(d["Y"], p, d["dt"])
        seed = CASES.index((vehicle, method, scheme))
        rng = np.random.default_rng(1000 + seed)
        p_rand = p.copy()
        n_v = ob.layout.n_vehicle_parameters
        p_rand[n_v:] *= rng.uniform(0.7, 1.4, p.size - n_v)
        Y_rand = random_inputs(ob.layout.ny, seed)
        out[vehicle, method, scheme] = {"ob": ob, "p": p, "X": X, "OUT": OUT,
                                        "p_rand": p_rand, "Y_rand": Y_rand}
    return out


def _names(ob: Observer) -> tuple[list[str], list[str]]:
    return [n for _, names in ob.layout.outputs for n in names], list(ob.layout.state)


@pytest.mark.parametrize(("vehicle", "method", "scheme"), CASES)
def test_trajectory_equals_oracle(vehicle, method, scheme, data, runs):
    """Oracle and core run freely from the same state over the same samples."""
    r, d = runs[vehicle, method, scheme], data[vehicle]
    ob, p, dt = r["ob"], r["p"], d["dt"]
    out_names, state_names = _names(ob)
    rtol = TRAJECTORY_RTOL.get((method, scheme), 1e-12)
    w0 = d["window"]
    segments = [  # (what, x0, Y, core X, core OUT)
        ("scenario start", ob.initial_state(d["Y"][0]), d["Y"][:HEAD], r["X"][:HEAD],
         r["OUT"][:HEAD]),
        ("event window", r["X"][w0 - 1], d["Y"][w0:w0 + WINDOW], r["X"][w0:w0 + WINDOW],
         r["OUT"][w0:w0 + WINDOW]),
    ]
    Y_rand = r["Y_rand"]
    x0_rand = ob.initial_state(Y_rand[0])
    X_rand, OUT_rand = ob.run_arrays(Y_rand, r["p_rand"], dt, x0_rand)
    for what, x0, Y, X, OUT, pp in [(*s, p) for s in segments] + [
            ("random inputs", x0_rand, Y_rand, X_rand, OUT_rand, r["p_rand"])]:
        ref = run_oracle(vehicle, method, scheme, Y, pp, dt, x0=x0)
        X_ref, OUT_ref = oracle_arrays(ob, ref)
        label = f"{vehicle}/{method}/{scheme}, {what}, {len(Y)} samples"
        assert_channels_close(OUT, OUT_ref, out_names, rtol, f"outputs of {label}")
        assert_channels_close(X, X_ref, state_names, rtol, f"states of {label}")


@pytest.mark.parametrize(("vehicle", "method", "scheme"), CASES)
def test_one_step_equals_oracle(vehicle, method, scheme, data, runs):
    """Each oracle step from the core's state equals the core's step, over the event window
    and the random inputs."""
    r, d = runs[vehicle, method, scheme], data[vehicle]
    ob, dt = r["ob"], d["dt"]
    model = load_model(vehicle)
    out_names, state_names = _names(ob)
    w0 = d["window"]
    X_rand, OUT_rand = ob.run_arrays(r["Y_rand"], r["p_rand"], dt)
    cases = [("event window", r["X"][w0 - 1:w0 + WINDOW], d["Y"][w0:w0 + WINDOW], r["p"],
              r["OUT"][w0:w0 + WINDOW]),
             ("random inputs", np.vstack([ob.initial_state(r["Y_rand"][0]), X_rand]),
              r["Y_rand"], r["p_rand"], OUT_rand)]
    for what, X, Y, p, OUT in cases:  # X[k] is the state before sample k, X[k + 1] after
        steps = [step(method, scheme, X[k], Y[k], p, dt, model) for k in range(len(Y))]
        X_ref = np.array([s[0] for s in steps])
        OUT_ref = np.array([np.concatenate(s[1]) for s in steps])
        label = f"{vehicle}/{method}/{scheme}, one step, {what}"
        assert_channels_close(OUT, OUT_ref, out_names, ONE_STEP_RTOL, f"outputs of {label}")
        assert_channels_close(X[1:], X_ref, state_names, ONE_STEP_RTOL, f"states of {label}")


@pytest.mark.parametrize("method", ["hosm", "hosm-model"])
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_implicit_differentiators_forget_a_perturbation(vehicle, method, data, runs):
    """The core against ITSELF, one state entry moved by 1e-6 of its range at the event
    window's start: by the window's last 100 samples every state is back within 1e-10 of its
    range of the unperturbed run. The map contracts down to a floor of 1e-12 to 2e-11 (on the
    tractor), where the two runs differ in their last bits and the sign's selection amplifies
    those; a 1e-9 or 1e-12 change ends at the same floor. Without the linear terms the implicit
    hosm-model map was chaotic here: a one-ulp change grew past 1e-9 within the window, and
    core and oracle could be compared over 50 samples only."""
    r, d = runs[vehicle, method, "implicit"], data[vehicle]
    ob, w0 = r["ob"], d["window"]
    reference = r["X"][w0:w0 + WINDOW]
    scale = np.abs(reference).max(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    tail = []
    for i in range(ob.layout.nx):
        x0 = r["X"][w0 - 1].copy()
        x0[i] += 1e-6 * scale[i]
        X, _ = ob.run_arrays(d["Y"][w0:w0 + WINDOW], r["p"], d["dt"], x0)
        tail.append((np.abs(X - reference) / scale)[-100:].max())
    worst = int(np.argmax(tail))
    assert tail[worst] <= 1e-10, (
        f"moving state {ob.layout.state[worst]!r} by 1e-6 of its range still moves the states "
        f"by {tail[worst]:.3g} after {WINDOW} samples: the implicit {method} map does not "
        "contract")


@pytest.mark.parametrize(("vehicle", "method", "scheme"), CASES)
def test_baked_equals_f64(vehicle, method, scheme, data, runs):
    """The variant with the default parameter set folded in, one step at a time from the f64
    trajectory over the event window; hosm over the whole scenario."""
    r, d = runs[vehicle, method, scheme], data[vehicle]
    ob = r["ob"]
    fixed = _observer(vehicle, method, scheme, baked=True)
    p_fixed = r["p"][ob.layout.n_vehicle_parameters:]  # the gains only
    assert _core.info(fixed.core_name)["np"] == p_fixed.size
    out_names, state_names = _names(ob)
    rtol = BAKED_RTOL.get((method, scheme), 1e-14)
    w0, nx, nout = d["window"], ob.layout.nx, len(out_names)
    X1, OUT1 = np.empty((1, nx)), np.empty((1, nout))
    X_f, OUT_f = np.empty((WINDOW, nx)), np.empty((WINDOW, nout))
    for i, k in enumerate(range(w0, w0 + WINDOW)):
        _core.run(fixed.core_name, r["X"][k - 1], d["Y"][k:k + 1], p_fixed, d["dt"], X1, OUT1)
        X_f[i], OUT_f[i] = X1[0], OUT1[0]
    label = f"{vehicle}/{method}/{scheme} baked vs f64, one step"
    assert_channels_close(OUT_f, r["OUT"][w0:w0 + WINDOW], out_names, rtol, label)
    assert_channels_close(X_f, r["X"][w0:w0 + WINDOW], state_names, rtol, label)
    if method == "hosm":
        X, OUT = fixed.run_arrays(d["Y"], p_fixed, d["dt"])
        label = f"{vehicle}/{method}/{scheme} baked vs f64, whole scenario"
        assert_channels_close(OUT, r["OUT"], out_names, 1e-14, label)
        assert_channels_close(X, r["X"], state_names, 1e-14, label)
