"""SymPy -> CasADi conversion checked against SymPy's own numeric evaluation.

The reference is SymPy evaluating the same expression: ``evalf(subs=...)`` for single nodes and
``lambdify(..., "mpmath")`` at 40 significant digits for the vehicle matrices, so the reference
carries no double rounding. The CasADi side evaluates in double precision: each result is a sum
of at most a few hundred rounded terms, so its error is a small multiple of eps = 2.2e-16 of the
largest term; 1e-14 of the result's magnitude leaves about 50 eps for that.
"""

from __future__ import annotations

import casadi as ca
import mpmath
import numpy as np
import pytest
import sympy as sp

from modelgen.codegen.casadi_model import casadi_model
from modelgen.codegen.sympy_casadi import ConversionError, SympyToCasadi
from modelgen.errors import SpecError
from modelgen.model.library import VEHICLES
from modelgen.model.vehicle import load_model

RTOL = 1e-14  # double evaluation of a short sum/product against a 30-40 digit reference

x = sp.Symbol("x", positive=True)
y = sp.Symbol("y", real=True)
z = sp.Symbol("z", real=True)


@pytest.fixture(scope="module")
def xyz():
    """CasADi symbols bound to x, y, z and a converter over them."""
    sx = ca.SX.sym("x"), ca.SX.sym("y"), ca.SX.sym("z")
    return sx, SympyToCasadi(dict(zip((x, y, z), sx, strict=True)))


def _points(n: int = 12) -> np.ndarray:
    """Seeded points (x > 0, y and z of both signs); y sweeps both Piecewise/sign branches."""
    rng = np.random.default_rng(20240611)
    pts = np.column_stack([rng.uniform(0.2, 2.0, n), rng.uniform(-2.0, 2.0, n),
                           rng.uniform(-2.0, 2.0, n)])
    pts[:4, 1] = (-1.5, -0.2, 0.2, 1.5)  # every Piecewise branch below is taken
    return pts


NODES = {
    "sin": sp.sin(x + y) + 2,
    "cos": sp.cos(x * y) + 2,
    "tan": sp.tan(x / 3),
    "asin-acos-atan": sp.asin(y / 3) + sp.acos(z / 3) + sp.atan(x),
    "sinh-cosh-tanh": sp.sinh(y) + sp.cosh(z) + sp.tanh(x) + 4,
    "exp": sp.exp(y - z),
    "log": sp.log(x + 3),
    "sqrt": sp.sqrt(x) + sp.sqrt(y**2 + 1),
    "Abs": sp.Abs(y) + sp.Abs(z) + x,
    "sign": sp.sign(y) * x + 3,
    "Piecewise-relations": sp.Piecewise((x**2 + 1, y > 1), (x + 3, y >= 0), (2 - y, True)),
    "Piecewise-And-Or-Not": sp.Piecewise(
        (x + 5, sp.And(y > -1, y < 1, z > 0)),
        (x + 7, sp.Or(y <= -1, sp.Not(z < 1))),
        (x + 11, True),
    ),
    "Piecewise-Eq-Ne": sp.Piecewise((x + 1, sp.Eq(y, 0.2)), (x + 2, sp.Ne(y, z)), (x + 3, True)),
    "Min": sp.Min(x, y, z, 1) + 5,
    "Max": sp.Max(x, y**2, sp.Rational(1, 2)),
    "atan2": sp.atan2(y, x - 1) + 4,  # x - 1 of both signs: every quadrant
    "rational-powers": x ** sp.Rational(1, 3) + x ** sp.Rational(-3, 2)
    + (x + 1) ** sp.Rational(5, 2) + (x + 2) ** sp.Rational(-1, 2),
    "negative-integer-powers": x**-1 + 2 * x**-2 + x**-7 + (x + y**2) ** -3,
    "symbolic-power": (x + 1) ** (y / 2),
    "floor-ceiling": sp.floor(3 * y) + sp.ceiling(2 * z) + 10 + x,
    "constants": sp.pi * x + sp.E + sp.Float("0.125") * y + sp.Rational(2, 7),
}


@pytest.mark.parametrize("name", list(NODES))
def test_node_matches_sympy_evaluation(name, xyz):
    sx, conv = xyz
    expr = NODES[name]
    fn = ca.Function("f", list(sx), [conv(expr)])
    for px, py, pz in _points().tolist():
        # sp.Float of a Python float keeps its exact binary value (plain floats trip SymPy's
        # evalf of floor/ceiling).
        point = {x: sp.Float(px, 30), y: sp.Float(py, 30), z: sp.Float(pz, 30)}
        expected = float(expr.evalf(30, subs=point))
        got = float(fn(px, py, pz))
        assert got == pytest.approx(expected, rel=RTOL, abs=0.0), (name, px, py, pz)


def test_sign_and_abs_at_zero_match_sympy(xyz):
    (cx, cy, cz), conv = xyz
    fn = ca.Function("f", [cy], [conv(sp.sign(y)), conv(sp.Abs(y))])
    assert [float(v) for v in fn(0.0)] == [0.0, 0.0]
    assert [float(v) for v in fn(-3.0)] == [-1.0, 3.0]


def test_matrix_keeps_its_shape(xyz):
    sx, conv = xyz
    mat = sp.Matrix([[x, y, 0], [sp.sin(z), 1, x * y]])
    out = conv(mat)
    assert out.shape == (2, 3)
    value = np.array(ca.Function("f", list(sx), [out])(0.5, 2.0, 0.0))
    np.testing.assert_array_equal(value, [[0.5, 2.0, 0.0], [0.0, 1.0, 1.0]])


@pytest.mark.parametrize("expr, match", [
    (sp.gamma(x), r"node gamma in gamma\(x\)"),
    (sp.Function("f")(x) + 1, r"node f in f\(x\)"),
    (sp.besselj(0, x), r"node besselj"),
    (sp.I * x, r"ImaginaryUnit"),
    (sp.Piecewise((x, y > 0)), r"Piecewise without a final True branch"),
])
def test_unknown_node_raises_naming_it(expr, match, xyz):
    _, conv = xyz
    with pytest.raises(ConversionError, match=match):
        conv(expr)


def test_unbound_symbol_raises(xyz):
    _, conv = xyz
    w = sp.Symbol("w_unbound")
    with pytest.raises(ConversionError, match=r"symbol w_unbound .*not bound"):
        conv(sp.sin(x) + w)
    assert issubclass(ConversionError, SpecError) and issubclass(ConversionError, ValueError)


def test_shared_subexpressions_are_converted_once():
    # The logistic map e <- (5/2) e (1 - e), 20 times: the tree holds 2**20 copies of x but only
    # ~20 distinct nodes per level, so the SX graph must stay small (a tree walk without the
    # memo would build ~2**20 nodes and take minutes).
    depth = 20
    e = sp.Symbol("s")
    for _ in range(depth):
        e = sp.Rational(5, 2) * e * (1 - e)
    s = ca.SX.sym("s")
    conv = SympyToCasadi({sp.Symbol("s"): s})
    fn = ca.Function("f", [s], [conv(e)])
    assert fn.n_instructions() < 20 * depth
    # Value: the same recursion in 40-digit arithmetic (the map is contracting at r = 5/2).
    with mpmath.workdps(40):
        ref = mpmath.mpf("0.3")
        for _ in range(depth):
            ref = mpmath.mpf(5) / 2 * ref * (1 - ref)
        expected = float(ref)
    assert float(fn(0.3)) == pytest.approx(expected, rel=RTOL, abs=0.0)


def test_memo_reuses_nodes_across_calls(xyz):
    sx, conv = xyz
    shared = sp.exp(sp.sin(x) * y)
    a, b = conv(shared + 1), conv(shared * z)
    fn = ca.Function("f", list(sx), [a, b])
    # One exp, one sin, one mul for `shared`, then one add and one mul: the shared part is not
    # duplicated across the two outputs.
    assert fn.n_instructions() - fn.n_in() - fn.n_out() <= 6


# --------------------------------------------------------------------------- vehicles


@pytest.fixture(scope="module", params=VEHICLES)
def vehicle_case(request):
    """Symbolic expressions, their CasADi conversion and seeded random evaluation points.

    The geometry column is, in order, the tyre offsets, the track signs (+1 left, -1 right),
    the track width, the deflection Jacobian at rest (row-major), the body-point Jacobians
    (row-major), the body-point flag and the wheel rows (modelgen.model.flat)."""
    name = request.param
    model = load_model(name)
    d, e, g = model.definition, model.equations, model.symbolic_geometry
    s = d.symbols
    p = [s.p[n] for n in model.parameter_names]
    tyres = {t.input: t for t in d.tyres}
    signs = [{"left": 1, "right": -1}[track] for track in g["tracks"]]
    exprs = {
        "mass_matrix": e.mass_matrix, "forcing": e.forcing,
        "M": e.M, "B": e.B, "K": e.K, "C": e.C, "D": e.D,
        "deflections": sp.Matrix(list(d.deflections)),
        "static_loads": sp.Matrix([tyres[n].static_load for n in model.inputs]),
        "geometry": sp.Matrix([*g["offsets"], *signs, g["track_width"],
                               *g["deflection_jacobian"], *g["body_point_jacobians"],
                               int(g["body_point"] is not None), *model.wheel_rows]),
        "body_point": sp.Matrix(list(g["body_point"])),
    }
    cm = casadi_model(model)
    fn = ca.Function("all", [ca.vertcat(cm.q, cm.qd, cm.u, cm.ud, cm.p)],
                     [getattr(cm, k) for k in exprs])
    ref = sp.lambdify([*s.q, *s.qd, *s.u, *s.ud, *p], list(exprs.values()), "mpmath")
    rng = np.random.default_rng(sum(map(ord, name)))
    nominal = model.parameter_vector(model.load_parameters())
    n_q, n_u = len(s.q), len(s.u)
    points = [
        np.concatenate([rng.normal(0.0, 0.05, n_q), rng.normal(0.0, 0.5, n_q),
                        rng.normal(0.0, 0.05, n_u), rng.normal(0.0, 0.5, n_u),
                        nominal * rng.uniform(0.5, 1.5, nominal.size)])
        for _ in range(4)
    ]
    return name, list(exprs), fn, ref, points


def test_vehicle_expressions_match_sympy(vehicle_case):
    # Entries that cancel (forcing rows, cross-coupling terms) are compared against the scale of
    # their matrix, where double rounding lives; elementwise relative error means nothing for
    # an entry that is a difference of two large terms.
    name, keys, fn, ref, points = vehicle_case
    for point in points:
        with mpmath.workdps(40):
            expected = [np.array(m.tolist(), dtype=float) for m in ref(*map(mpmath.mpf, point))]
        got = [np.array(m) for m in fn(point)]
        for key, want, have in zip(keys, expected, got, strict=True):
            assert have.shape == want.shape, (name, key)
            scale = np.abs(want).max()
            np.testing.assert_allclose(have, want, rtol=0.0, atol=RTOL * scale,
                                       err_msg=f"{name}.{key}")
