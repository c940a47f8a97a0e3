"""The Lagrangian engine against an independent derivation, and the physics of its results.

Each vehicle is set up a second time with ``sympy.physics.mechanics``: bodies and particles in
frames and points, the body frame oriented with yaw-pitch-roll ('Body', 'ZYX'), the suspension
attachment points at (x_i, y_i, 0) in the body frame (exact kinematics), and every spring,
preload, damper, anti-roll bar, tyre and the gravity acting as a *force on a point* (the yaw
damping as a torque on the heading frame). ``LagrangesMethod`` then builds the equations from the
kinetic energy and those forces' partial velocities, so neither the potential energy V nor the
Rayleigh function R of :mod:`modelgen.model.vehicles` is reused. The reference is linearized about
rest (q = q' = u = u' = 0) and compared with ``load_model(name).equations`` by
``sympy.simplify(reference - ours) == 0`` entry by entry.

The geometry is the one written in each vehicle module's docstring, not taken from its code.
Tolerances of the numeric checks are stated where they are used.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp
from scipy.linalg import eigh
from sympy.physics import mechanics as me

from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model

G = 9.80665  # m/s^2, standard gravity: the value the vehicle modules must use
T = me.dynamicsymbols._t
FULL_CAR_INPUTS = ("rear_left", "rear_right", "front_left", "front_right")


# --------------------------------------------------------------------------- reference
def _symbols(*names: str) -> list[sp.Symbol]:
    """Real parameter symbols, named as ``modelgen.model.mechanics.make_symbols`` names them."""
    return [sp.Symbol(n, real=True) for n in names]


def _plain_equations(
    lm: me.LagrangesMethod, q: list, u: list, coordinates: tuple, inputs: tuple
) -> dict[str, sp.Matrix]:
    """Map dynamicsymbols to the plain symbols of the engine and linearize about rest.

    ``q_i(t) -> q_i``, ``q_i'(t) -> q_i_d``, ``u_i(t) -> u_<input>``, ``u_i'(t) -> u_<input>_d``.
    """
    qs = _symbols(*coordinates)
    qds = _symbols(*(f"{n}_d" for n in coordinates))
    us = _symbols(*(f"u_{n}" for n in inputs))
    uds = _symbols(*(f"u_{n}_d" for n in inputs))
    rates = {**{a.diff(T): b for a, b in zip(q, qds, strict=True)},
             **{a.diff(T): b for a, b in zip(u, uds, strict=True)}}
    values = {**dict(zip(q, qs, strict=True)), **dict(zip(u, us, strict=True))}
    mass_matrix = me.msubs(lm.mass_matrix, rates, values)
    forcing = me.msubs(lm.forcing, rates, values)
    rest = {s: 0 for s in [*qs, *qds, *us, *uds]}
    return {
        "mass_matrix": mass_matrix,
        "forcing": forcing,
        "M": mass_matrix.subs(rest),
        "B": (-forcing.jacobian(qds)).subs(rest),
        "K": (-forcing.jacobian(qs)).subs(rest),
        "C": forcing.jacobian(us).subs(rest),
        "D": forcing.jacobian(uds).subs(rest),
    }


def _fixed_point(frame: me.ReferenceFrame, origin: me.Point, name: str, pos) -> me.Point:
    point = origin.locatenew(name, pos)
    point.set_vel(frame, point.pos_from(origin).dt(frame))
    return point


def _reference_quarter_car() -> dict[str, sp.Matrix]:
    """Two masses on a vertical line: wheel z_u under the body z_s, tyre on the road u."""
    z_u, z_s = q = me.dynamicsymbols("z_u z_s")
    (u,) = me.dynamicsymbols("u1:2")
    m_s, m_u, k_s, c_s, k_t, c_t = _symbols("m_s", "m_u", "k_s", "c_s", "k_t", "c_t")
    N = me.ReferenceFrame("N")
    ground = me.Point("O")
    ground.set_vel(N, 0)
    wheel = _fixed_point(N, ground, "W", z_u * N.z)
    body = _fixed_point(N, ground, "S", z_s * N.z)
    L = me.Lagrangian(N, me.Particle("wheel", wheel, m_u), me.Particle("body", body, m_s))
    # Preloads that hold q = 0 in equilibrium: suspension carries m_s g, tyre (m_s + m_u) g.
    push = m_s * G - k_s * (z_s - z_u) - c_s * (z_s - z_u).diff(T)  # on the body, upward
    tyre = (m_s + m_u) * G - k_t * (z_u - u) - c_t * (z_u - u).diff(T)
    forces = [(body, (push - m_s * G) * N.z), (wheel, (tyre - push - m_u * G) * N.z)]
    lm = me.LagrangesMethod(L, q, forcelist=forces, frame=N)
    lm.form_lagranges_equations()
    return _plain_equations(lm, q, [u], ("z_u", "z_s"), ("wheel",))


def _reference_half_tractor() -> dict[str, sp.Matrix]:
    """A rolling body on two suspensions at +-T_w/2 (left +y), wheels moving vertically."""
    q = me.dynamicsymbols("z_l z_r z theta")
    z_l, z_r, z, th = q
    u = me.dynamicsymbols("u1:3")
    m, I_x, m_w1, m_w2, k_1, k_2, c_1, c_2, kt_1, kt_2, ct_1, ct_2, T_w = _symbols(
        "m", "I_x", "m_w1", "m_w2", "k_1", "k_2", "c_1", "c_2", "kt_1", "kt_2", "ct_1", "ct_2",
        "T_w",
    )
    N = me.ReferenceFrame("N")
    Bf = me.ReferenceFrame("B")
    Bf.orient_axis(N, N.x, th)
    ground = me.Point("O")
    ground.set_vel(N, 0)
    cg = _fixed_point(N, ground, "G", z * N.z)
    body = me.RigidBody("body", cg, Bf, m, (me.inertia(Bf, I_x, 0, 0), cg))
    sides = ((T_w / 2, z_l, m_w1, k_1, c_1, kt_1, ct_1, u[0]),
             (-T_w / 2, z_r, m_w2, k_2, c_2, kt_2, ct_2, u[1]))
    particles, forces = [], [(cg, -m * G * N.z)]
    for i, (y, zw, mw, k, c, kt, ct, road) in enumerate(sides):
        top = cg.locatenew(f"P{i}", y * Bf.y)
        top.v2pt_theory(cg, N, Bf)
        wheel = _fixed_point(N, ground, f"W{i}", y * N.y + zw * N.z)
        particles.append(me.Particle(f"wheel{i}", wheel, mw))
        deflection = top.pos_from(ground).dot(N.z) - zw
        push = m * G / 2 - k * deflection - c * deflection.diff(T)
        tyre = m * G / 2 + mw * G - kt * (zw - road) - ct * (zw - road).diff(T)
        forces += [(top, push * N.z), (wheel, (tyre - push - mw * G) * N.z)]
    lm = me.LagrangesMethod(me.Lagrangian(N, body, *particles), q, forcelist=forces, frame=N)
    lm.form_lagranges_equations()
    return _plain_equations(lm, q, u, ("z_l", "z_r", "z", "theta"), ("left", "right"))


def _reference_full_car(with_yaw: bool) -> dict[str, sp.Matrix]:
    """The VSD 2006 full car: body yaw-pitch-roll ('Body', 'ZYX'), four vertical wheels."""
    names = ("z1", "z2", "z3", "z4", "z", "theta", "phi") + (("psi",) if with_yaw else ())
    q = me.dynamicsymbols(" ".join(names))
    u = me.dynamicsymbols("u1:5")
    wheels, z, th, ph = q[:4], q[4], q[5], q[6]
    ps = q[7] if with_yaw else sp.Integer(0)
    m, I_x, I_y, I_z, C_yf, C_yr, v = _symbols("m", "I_x", "I_y", "I_z", "C_yf", "C_yr", "v")
    r1, r2, p_f, p_r, k_arf, k_arr = _symbols("r1", "r2", "p_f", "p_r", "k_arf", "k_arr")
    m_w = _symbols(*(f"m_w{i}" for i in range(1, 5)))
    k = _symbols(*(f"k_{i}" for i in range(1, 5)))
    b = _symbols(*(f"B_{i}" for i in range(1, 5)))
    k_t = _symbols("k_r1", "k_r2", "k_f1", "k_f2")
    b_t = _symbols("B_r1", "B_r2", "B_f1", "B_f2")

    N = me.ReferenceFrame("N")
    Bf = me.ReferenceFrame("B")
    Bf.orient_body_fixed(N, (ps, ph, th), "ZYX")  # yaw psi, pitch phi, roll theta
    ground = me.Point("O")
    ground.set_vel(N, 0)
    cg = _fixed_point(N, ground, "G", z * N.z)
    inertia = me.inertia(Bf, I_x, I_y, I_z if with_yaw else 0)
    body = me.RigidBody("body", cg, Bf, m, (inertia, cg))
    x = (-r2, -r2, r1, r1)  # wheels 1 rear left, 2 rear right, 3 front left, 4 front right
    y = (p_r, -p_r, p_f, -p_f)
    tops, particles = [], []
    for i in range(4):
        top = cg.locatenew(f"P{i}", x[i] * Bf.x + y[i] * Bf.y)
        top.v2pt_theory(cg, N, Bf)
        wheel = _fixed_point(N, ground, f"W{i}", x[i] * N.x + y[i] * N.y + wheels[i] * N.z)
        tops.append(top)
        particles.append(me.Particle(f"wheel{i}", wheel, m_w[i]))
    deflection = [tops[i].pos_from(ground).dot(N.z) - wheels[i] for i in range(4)]
    # Lever rule: each rear suspension carries m g r1 / (2 (r1 + r2)), each front m g r2 / ...
    rear, front = m * G * r1 / (2 * (r1 + r2)), m * G * r2 / (2 * (r1 + r2))
    preload = (rear, rear, front, front)
    # Anti-roll bars: a force k_ar (d_left - d_right) pulling the two deflections together.
    bar = (k_arr * (deflection[0] - deflection[1]), -k_arr * (deflection[0] - deflection[1]),
           k_arf * (deflection[2] - deflection[3]), -k_arf * (deflection[2] - deflection[3]))
    forces = [(cg, -m * G * N.z)]
    for i in range(4):
        push = preload[i] - k[i] * deflection[i] - b[i] * deflection[i].diff(T) - bar[i]
        tyre = (preload[i] + m_w[i] * G - k_t[i] * (wheels[i] - u[i])
                - b_t[i] * (wheels[i] - u[i]).diff(T))
        forces += [(tops[i], push * N.z),
                   (particles[i].point, (tyre - push - m_w[i] * G) * N.z)]
    if with_yaw:
        # Lateral tyre forces of a linear bicycle model oppose the yaw rate in the road plane:
        # a torque -C88 psi' about the vertical, on the heading (yaw-only) frame.
        heading = me.ReferenceFrame("A")
        heading.orient_axis(N, N.z, ps)
        c88 = 2 * (C_yf * r1**2 + C_yr * r2**2) / v
        forces.append((heading, -c88 * ps.diff(T) * N.z))
    lm = me.LagrangesMethod(me.Lagrangian(N, body, *particles), q, forcelist=forces, frame=N)
    lm.form_lagranges_equations()
    return _plain_equations(lm, q, u, names, FULL_CAR_INPUTS)


#: The independent derivation of each built-in vehicle.
REFERENCES = {
    "quarter_car": _reference_quarter_car,
    "half_tractor": _reference_half_tractor,
    "full_car": functools.partial(_reference_full_car, True),
    "full_car_7dof": functools.partial(_reference_full_car, False),
}


@functools.cache
def reference(name: str) -> dict[str, sp.Matrix]:
    """The independent equations of vehicle ``name`` (derived once per test session)."""
    return REFERENCES[name]()


def _differences(a: sp.Matrix, b: sp.Matrix) -> list[tuple[int, int, sp.Expr]]:
    """Entries where ``simplify(a - b)`` is not zero: (row, column, difference)."""
    assert a.shape == b.shape
    out = []
    for i in range(a.rows):
        for j in range(a.cols):
            d = sp.simplify(a[i, j] - b[i, j])
            if d != 0:
                out.append((i, j, d))
    return out


# --------------------------------------------------------------------------- symbolic checks
def test_every_vehicle_has_a_reference():
    assert set(VEHICLES) == set(REFERENCES)


@pytest.mark.parametrize("name", VEHICLES)
@pytest.mark.parametrize("matrix", ["M", "B", "K", "C", "D"])
def test_linearization_matches_independent_derivation(name, matrix):
    ours = getattr(load_model(name).equations, matrix)
    assert _differences(reference(name)[matrix], ours) == []


def test_full_car_nonlinear_mass_matrix_matches():
    ours = load_model("full_car").equations.mass_matrix
    assert _differences(reference("full_car")["mass_matrix"], ours) == []


def test_full_car_nonlinear_forcing_matches():
    """The whole right side f(q, q', u, u'): exact kinematics, preloads, bars, yaw damping."""
    ours = load_model("full_car").equations.forcing
    ref = reference("full_car")["forcing"]
    assert [i for i in range(ref.rows) if sp.simplify(sp.expand(ref[i] - ours[i])) != 0] == []


@pytest.mark.parametrize("name", VEHICLES)
def test_matrices_are_symmetric_symbolically(name):
    e = load_model(name).equations
    for matrix in (e.M, e.B, e.K):
        assert (matrix - matrix.T).applyfunc(sp.simplify) == sp.zeros(*matrix.shape)


@pytest.mark.parametrize("name", VEHICLES)
def test_static_equilibrium_solves_nonlinear_equations(name):
    e = load_model(name).equations
    assert e.static_residual.applyfunc(sp.simplify) == sp.zeros(*e.static_residual.shape)
    # And independently: the reference forcing vanishes at rest too.
    ref = reference(name)["forcing"]
    rest = {s: 0 for s in ref.free_symbols if s.name not in _parameter_names(name)}
    assert ref.subs(rest).applyfunc(sp.simplify) == sp.zeros(*ref.shape)


def _parameter_names(name: str) -> set[str]:
    return set(load_model(name).parameter_names)


# --------------------------------------------------------------------------- numeric physics
def _builtin(name: str):
    model = load_model(name)
    return [(model, model.load_parameters(s)) for s in model.parameter_sets()]


@pytest.mark.parametrize("name", VEHICLES)
def test_accelerations_vanish_at_rest(name):
    for model, params in _builtin(name):
        n_q, n_u = len(model.coordinates), len(model.inputs)
        acc = model.accelerations(np.zeros(n_q), np.zeros(n_q), np.zeros(n_u), np.zeros(n_u),
                                  params)
        # Weights and preloads of up to ~4e4 N cancel in float64; the rounding left over,
        # divided by the smallest mass, stays far below 1e-9 m/s^2 (measured: < 1e-15).
        np.testing.assert_allclose(acc, 0.0, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", VEHICLES)
def test_mass_spd_damping_and_stiffness_psd(name):
    for model, params in _builtin(name):
        lin = model.linear(params)
        for label, matrix in (("M", lin.M), ("B", lin.B), ("K", lin.K)):
            # Symmetric to the bit: the matrices are evaluated from symmetric expressions.
            np.testing.assert_array_equal(matrix, matrix.T, err_msg=f"{label} of {params.name}")
            lam = np.linalg.eigvalsh(matrix)
            # eigvalsh is backward stable: eigenvalue errors are below n * eps * ||A||, so a
            # zero eigenvalue (yaw stiffness) may come out as -1e-15 ||A||; allow 1e-13 ||A||.
            floor = -1e-13 * np.abs(lam).max()
            assert lam.min() >= floor, f"{label} of {name}/{params.name} not PSD: {lam}"
        assert np.linalg.eigvalsh(lin.M).min() > 0, "mass matrix must be positive definite"


def test_full_car_natural_frequencies_in_passenger_car_bands():
    """Body heave, pitch, roll 1-2 Hz; four wheel-hop modes 10-15 Hz; yaw a 0 Hz rigid mode.

    Bands: T. D. Gillespie, Fundamentals of Vehicle Dynamics (SAE 1992), ch. 5. Each mode is
    named by the coordinate holding the largest share of its kinetic energy.
    """
    model = load_model("full_car")
    lin = model.linear(model.load_parameters("passenger"))
    lam, vectors = eigh(lin.K, lin.M)
    freq = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    np.testing.assert_allclose(freq, lin.natural_frequencies_hz(), rtol=1e-12, atol=1e-9)
    energy = vectors**2 * np.diag(lin.M)[:, None]  # M is diagonal at rest
    energy /= energy.sum(axis=0)
    coords = model.coordinates
    for coordinate in ("z", "theta", "phi"):
        mode = int(np.argmax(energy[coords.index(coordinate)]))
        assert energy[coords.index(coordinate), mode] > 0.9
        assert 1.0 <= freq[mode] <= 2.0, f"{coordinate} mode at {freq[mode]:.3f} Hz"
    yaw = int(np.argmax(energy[coords.index("psi")]))
    assert energy[coords.index("psi"), yaw] > 0.999
    # A rigid mode: lam = 0 up to rounding (|lam| < 1e-9 s^-2 against wheel modes ~ 6e3 s^-2).
    assert abs(lam[yaw]) < 1e-9 and freq[yaw] < 1e-4
    wheel_share = energy[:4].sum(axis=0)
    hop = np.flatnonzero(wheel_share > 0.9)
    assert len(hop) == 4
    assert np.all((freq[hop] >= 10.0) & (freq[hop] <= 15.0)), freq[hop]


def test_half_tractor_natural_frequencies_in_heavy_vehicle_bands():
    """Body bounce and roll 1.5-3 Hz, axle hop 8-15 Hz (Cebon 1999, the tractor set's source)."""
    freq = load_model("half_tractor").linear().natural_frequencies_hz()
    assert np.all((freq[:2] >= 1.5) & (freq[:2] <= 3.0)), freq
    assert np.all((freq[2:] >= 8.0) & (freq[2:] <= 15.0)), freq


@pytest.mark.parametrize("set_name", ["golden", "passenger"])
def test_quarter_car_frequency_response_equals_closed_form(set_name):
    """Body / road and wheel / road of a quarter car with tyre damping, derived by hand.

    With S_s = k_s + c_s s and S_t = k_t + c_t s (s = i w), the body and wheel equations
    m_s s^2 Z_s = S_s (Z_u - Z_s) and m_u s^2 Z_u = S_s (Z_s - Z_u) + S_t (U - Z_u) give

        Z_s / U = S_s S_t / den,    Z_u / U = S_t (m_s s^2 + S_s) / den,
        den = m_s m_u s^4 + ((m_s + m_u) S_s + m_s S_t) s^2 + S_s S_t.
    """
    model = load_model("quarter_car")
    params = model.load_parameters(set_name)
    p = params.values
    f = np.logspace(-2, 3, 400)  # 0.01 Hz to 1 kHz: well below and far above wheel hop
    s = 2j * np.pi * f
    s_s = p["k_s"] + p["c_s"] * s
    s_t = p["k_t"] + p["c_t"] * s
    den = p["m_s"] * p["m_u"] * s**4 + ((p["m_s"] + p["m_u"]) * s_s + p["m_s"] * s_t) * s**2
    den += s_s * s_t
    H = model.linear(params).frequency_response(f)
    body, wheel = model.coordinates.index("z_s"), model.coordinates.index("z_u")
    # Both sides are a few dozen float64 operations on a 2x2 system whose condition number
    # stays below 1e3 over this range: agreement to 1e-12 relative (measured: < 1e-15).
    np.testing.assert_allclose(H[:, body, 0], s_s * s_t / den, rtol=1e-12, atol=0)
    np.testing.assert_allclose(H[:, wheel, 0], s_t * (p["m_s"] * s**2 + s_s) / den,
                               rtol=1e-12, atol=0)


_TOTAL_MASS = {
    "quarter_car": ("m_s", "m_u"),
    "half_tractor": ("m", "m_w1", "m_w2"),
    "full_car": ("m", "m_w1", "m_w2", "m_w3", "m_w4"),
    "full_car_7dof": ("m", "m_w1", "m_w2", "m_w3", "m_w4"),
}


@pytest.mark.parametrize("name", VEHICLES)
def test_static_tyre_loads_sum_to_weight(name):
    for model, params in _builtin(name):
        loads = model.static_loads(params)
        weight = G * sum(params.values[k] for k in _TOTAL_MASS[name])
        assert np.all(loads > 0)
        # A sum of a few float64 products: 1e-12 relative is generous rounding headroom.
        np.testing.assert_allclose(loads.sum(), weight, rtol=1e-12)


def test_full_car_static_loads_follow_the_lever_rule():
    model = load_model("full_car")
    p = model.load_parameters("passenger").values
    body = p["m"] * G / (2 * (p["r1"] + p["r2"]))
    expected = [body * p["r1"] + p["m_w1"] * G, body * p["r1"] + p["m_w2"] * G,
                body * p["r2"] + p["m_w3"] * G, body * p["r2"] + p["m_w4"] * G]
    np.testing.assert_allclose(model.static_loads(), expected, rtol=1e-12)


def test_linear_model_tyres_are_the_tyre_parameters():
    model = load_model("full_car")
    params = model.load_parameters()
    kt, ct = model.linear(params).tyres()
    tags = ("r1", "r2", "f1", "f2")
    assert kt.tolist() == [params.values[f"k_{t}"] for t in tags]
    assert ct.tolist() == [params.values[f"B_{t}"] for t in tags]
