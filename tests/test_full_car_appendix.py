"""The full car's linearization against the VSD 2006 paper's appendix and a hand derivation.

H. Imine, Y. Delanne, N. K. M'Sirdi, "Road profile input estimation in vehicle dynamics
simulation", Vehicle System Dynamics 44(4):285-303, 2006, appendix A.1, prints the K and damping
matrices of the 8-DOF car. The stored copies of the paper we could search return the start of the
paper only; of the appendix, one fragment of the *damping* matrix survives (the hosting page's
description of the PDF), see ``docs/full_car_appendix.md``. That fragment is transcribed below as
data, entry by entry, and compared with our B; every entry that differs is listed with its reason.

Because the rest of the appendix is not readable, the full set M, B, K, C, D is also checked
against small-angle matrices derived BY HAND from the geometry in the docstring of
:mod:`modelgen.model.vehicles.full_car` (written out below, not computed by our code):

    d_i  = z - x_i phi + y_i theta - z_i            (suspension extension, small angles)
    x    = (-r2, -r2, r1, r1),  y = (p_r, -p_r, p_f, -p_f)   (1 RL, 2 RR, 3 FL, 4 FR)
    V2   = sum k_i d_i^2/2 + sum kt_i z_i^2/2 + k_arr (d1 - d2)^2/2 + k_arf (d3 - d4)^2/2
    R    = sum B_i d_i'^2/2 + sum Bt_i (z_i' - u_i')^2/2 + C88 psi'^2/2

The static preloads F_i and gravity add nothing to K: their terms are linear in the exact
heights h_i = z - x_i sin(phi) + y_i cos(phi) sin(theta), whose second derivatives all carry a
sin(theta) or sin(phi) and vanish at rest. The same argument removes every cos(theta), cos(phi)
factor a nonlinear matrix entry may carry: at rest they are 1.

Paper symbols -> ours: k_i -> k_i (spring i), B_i -> B_i (damper i), k_r1, k_r2, k_f1, k_f2 ->
same names (tyre stiffness of wheels 1-4), B_r1 ... B_f2 -> same names (tyre damping), p_r, p_f
-> p_r, p_f (half-tracks), r1, r2 -> r1 (CG to front axle), r2 (CG to rear axle), k_arf,
k_arr -> same names (anti-roll bars), C_yf, C_yr, v -> same names. Matrix indices are the
paper's, 1-based, in its coordinate order q = [z1, z2, z3, z4, z, theta, phi, psi].
"""

from __future__ import annotations

import pytest
import sympy as sp

from modelgen.model.vehicle import load_model

S = {n: sp.Symbol(n, real=True) for n in (
    "m I_x I_y I_z C_yf C_yr v r1 r2 p_f p_r k_arf k_arr "
    "m_w1 m_w2 m_w3 m_w4 k_1 k_2 k_3 k_4 B_1 B_2 B_3 B_4 "
    "k_r1 k_r2 k_f1 k_f2 B_r1 B_r2 B_f1 B_f2").split()}
k1, k2, k3, k4 = (S[f"k_{i}"] for i in range(1, 5))
B1, B2, B3, B4 = (S[f"B_{i}"] for i in range(1, 5))
r1, r2, pf, pr = S["r1"], S["r2"], S["p_f"], S["p_r"]
karf, karr = S["k_arf"], S["k_arr"]
C88 = 2 * (S["C_yf"] * r1**2 + S["C_yr"] * r2**2) / S["v"]


def _symmetric(n: int, upper: dict[tuple[int, int], sp.Expr]) -> sp.Matrix:
    """An n x n symmetric matrix from its 1-based upper-triangle entries (others zero)."""
    out = sp.zeros(n, n)
    for (i, j), value in upper.items():
        assert i <= j
        out[i - 1, j - 1] = out[j - 1, i - 1] = value
    return out


# --------------------------------------------------------------------------- hand derivation
# Stiffness: the Hessian of V2. Rows 1-4 wheels, 5 heave, 6 roll, 7 pitch, 8 yaw (no stiffness).
HAND_K = _symmetric(8, {
    (1, 1): k1 + S["k_r1"] + karr, (2, 2): k2 + S["k_r2"] + karr,
    (3, 3): k3 + S["k_f1"] + karf, (4, 4): k4 + S["k_f2"] + karf,
    (1, 2): -karr, (3, 4): -karf,
    (1, 5): -k1, (2, 5): -k2, (3, 5): -k3, (4, 5): -k4,
    (1, 6): -(k1 + 2 * karr) * pr, (2, 6): (k2 + 2 * karr) * pr,
    (3, 6): -(k3 + 2 * karf) * pf, (4, 6): (k4 + 2 * karf) * pf,
    (1, 7): -k1 * r2, (2, 7): -k2 * r2, (3, 7): k3 * r1, (4, 7): k4 * r1,
    (5, 5): k1 + k2 + k3 + k4,
    (5, 6): (k1 - k2) * pr + (k3 - k4) * pf,
    (5, 7): (k1 + k2) * r2 - (k3 + k4) * r1,
    (6, 6): (k1 + k2) * pr**2 + (k3 + k4) * pf**2 + 4 * (karr * pr**2 + karf * pf**2),
    (6, 7): (k1 - k2) * pr * r2 - (k3 - k4) * pf * r1,
    (7, 7): (k1 + k2) * r2**2 + (k3 + k4) * r1**2,
})
# Damping: the Hessian of R in q'; the same pattern without the bars, plus the yaw term.
HAND_B = _symmetric(8, {
    (1, 1): B1 + S["B_r1"], (2, 2): B2 + S["B_r2"], (3, 3): B3 + S["B_f1"],
    (4, 4): B4 + S["B_f2"],
    (1, 5): -B1, (2, 5): -B2, (3, 5): -B3, (4, 5): -B4,
    (1, 6): -B1 * pr, (2, 6): B2 * pr, (3, 6): -B3 * pf, (4, 6): B4 * pf,
    (1, 7): -B1 * r2, (2, 7): -B2 * r2, (3, 7): B3 * r1, (4, 7): B4 * r1,
    (5, 5): B1 + B2 + B3 + B4,
    (5, 6): (B1 - B2) * pr + (B3 - B4) * pf,
    (5, 7): (B1 + B2) * r2 - (B3 + B4) * r1,
    (6, 6): (B1 + B2) * pr**2 + (B3 + B4) * pf**2,
    (6, 7): (B1 - B2) * pr * r2 - (B3 - B4) * pf * r1,
    (7, 7): (B1 + B2) * r2**2 + (B3 + B4) * r1**2,
    (8, 8): C88,
})
# At rest the body's angular velocity is (theta', phi', psi') exactly: M is diagonal.
HAND_M = sp.diag(S["m_w1"], S["m_w2"], S["m_w3"], S["m_w4"], S["m"], S["I_x"], S["I_y"],
                 S["I_z"])
# Road inputs push on the wheel rows only, through the tyre spring and the tyre damper.
HAND_C = sp.zeros(8, 4)
HAND_D = sp.zeros(8, 4)
for _i, (_kt, _bt) in enumerate((("k_r1", "B_r1"), ("k_r2", "B_r2"), ("k_f1", "B_f1"),
                                 ("k_f2", "B_f2"))):
    HAND_C[_i, _i], HAND_D[_i, _i] = S[_kt], S[_bt]

HAND = {"M": HAND_M, "B": HAND_B, "K": HAND_K, "C": HAND_C, "D": HAND_D}


@pytest.fixture(scope="module")
def equations():
    return load_model("full_car").equations


@pytest.mark.parametrize("matrix", ["M", "B", "K", "C", "D"])
def test_linearization_equals_hand_derived_small_angle_matrices(equations, matrix):
    ours = getattr(equations, matrix)
    diff = (ours - HAND[matrix]).applyfunc(sp.simplify)
    bad = [(i + 1, j + 1, diff[i, j]) for i in range(diff.rows) for j in range(diff.cols)
           if diff[i, j] != 0]
    assert bad == []


def test_seven_dof_car_is_the_eight_dof_car_without_yaw():
    e7 = load_model("full_car_7dof").equations
    for matrix in ("M", "B", "K", "C", "D"):
        hand = HAND[matrix][:7, :] if matrix in ("C", "D") else HAND[matrix][:7, :7]
        diff = (getattr(e7, matrix) - hand).applyfunc(sp.simplify)
        assert diff == sp.zeros(*hand.shape), matrix


# --------------------------------------------------------------------------- the appendix
# The recovered fragment of the paper's damping matrix (the paper calls it C; entries C16 ...
# C88): its lower-left block, rows 5-8 (z, theta, phi, psi) x columns 1-4 (wheels), as printed.
# Row 5 survives only in its last entry. Row 8 is printed as names c81, C82, C83, C84 whose
# definitions are not in the recovered text. ``None`` marks what we could not read.
_c81, _c82, _c83, _c84 = sp.symbols("c81 C82 C83 C84")
PRINTED_DAMPING = {
    (5, 4): -B4,
    (6, 1): B1 * pr, (6, 2): -B2 * pr, (6, 3): B3 * pf, (6, 4): -B2 * pf,
    (7, 1): B1 * r2, (7, 2): B2 * r2, (7, 3): -B3 * r1, (7, 4): -B4 * r1,
    (8, 1): _c81, (8, 2): _c82, (8, 3): _c83, (8, 4): _c84,
}
# The paper's roll and pitch coupling carry the opposite sign to ours in every readable entry:
# the paper counts both angles the other way round (theta, phi) -> (-theta, -phi). Under that
# change of coordinates q_paper = T q with T = diag(1, 1, 1, 1, 1, -1, -1, 1) every matrix maps
# to T X T (T C, T D for the input matrices); the physics is the same.
CONVENTION = sp.diag(1, 1, 1, 1, 1, -1, -1, 1)

# Every printed entry that does not equal our T B T, with the reason. (Data for the doc table.)
DIFFERENCES = {
    (6, 4): ("-B2*p_f", "-B_4*p_f", "misprint: column 4 is the front-right wheel; its damper is "
             "B4 (as in C54 = -B4 and C74 = -B4 r1), and B2 (rear right) never multiplies the "
             "front half-track p_f"),
    (8, 1): ("c81", "0", "not comparable: c81 is named but its definition is not in the "
             "recovered text; in our model yaw rate and wheel rates are not coupled"),
    (8, 2): ("C82", "0", "not comparable: definition not recovered (see c81)"),
    (8, 3): ("C83", "0", "not comparable: definition not recovered (see c81)"),
    (8, 4): ("C84", "0", "not comparable: definition not recovered (see c81)"),
}
UNDEFINED = {_c81, _c82, _c83, _c84}


def _ours_in_paper_convention(equations) -> sp.Matrix:
    return CONVENTION * equations.B * CONVENTION


def test_printed_damping_fragment_agrees_except_listed_entries(equations):
    ours = _ours_in_paper_convention(equations)
    agree, differ = [], []
    for (i, j), printed in PRINTED_DAMPING.items():
        same = sp.simplify(ours[i - 1, j - 1] - printed) == 0
        (agree if same else differ).append((i, j))
    assert sorted(differ) == sorted(DIFFERENCES), "update DIFFERENCES and the doc table"
    assert len(agree) == len(PRINTED_DAMPING) - len(DIFFERENCES) == 8
    # What DIFFERENCES says ours is, really is ours.
    for (i, j), (_, ours_text, _) in DIFFERENCES.items():
        assert sp.simplify(ours[i - 1, j - 1] - sp.sympify(ours_text, locals=S)) == 0


def test_sign_convention_is_both_angles_reversed(equations):
    """Without T every readable roll/pitch coupling is exactly negated; z rows agree as is."""
    for (i, j), printed in PRINTED_DAMPING.items():
        if printed.free_symbols & UNDEFINED or (i, j) in DIFFERENCES:
            continue
        ours = equations.B[i - 1, j - 1]
        expected_sign = -1 if i in (6, 7) else 1
        assert sp.simplify(ours - expected_sign * printed) == 0, (i, j)


def test_listed_misprint_breaks_the_appendix_self_consistency():
    """A wheel column j couples to the body only through damper j: printed entries must hold
    no other suspension damper. The rule flags exactly the entries listed as misprints."""
    dampers = [B1, B2, B3, B4]
    flagged = set()
    for (i, j), printed in PRINTED_DAMPING.items():
        others = set(dampers) - {dampers[j - 1]}
        if printed.free_symbols & others:
            flagged.add((i, j))
    assert flagged == {key for key, row in DIFFERENCES.items() if row[2].startswith("misprint")}


def test_yaw_damping_is_the_quoted_c88(equations):
    """C88 = 2 (C_yf r1^2 + C_yr r2^2) / v as the module docstring quotes the appendix.

    Not in the recovered fragment: this pins our value to the quoted formula only.
    """
    assert sp.simplify(equations.B[7, 7] - C88) == 0
    assert all(equations.B[7, j] == 0 for j in range(7))


def test_alternative_reading_wheel_one_on_the_right(equations):
    """The fragment alone cannot tell which side wheel 1 is on. If the paper's wheel 1 were the
    rear RIGHT (and 3 the front right), only its pitch would be counted the other way (nose up
    positive): with wheels and dampers renumbered 1<->2, 3<->4 and phi -> -phi the same entries
    agree and the same ones differ. Either way the difference is a sign convention."""
    swap = {B1: B2, B2: B1, B3: B4, B4: B3}
    order = [1, 0, 3, 2, 4, 5, 6, 7]
    flip_pitch = sp.diag(1, 1, 1, 1, 1, 1, -1, 1)
    ours = (flip_pitch * equations.B * flip_pitch).extract(order, order).xreplace(swap)
    differ = {key for key, printed in PRINTED_DAMPING.items()
              if sp.simplify(ours[key[0] - 1, key[1] - 1] - printed) != 0}
    assert differ == set(DIFFERENCES)
