"""The heavy tractor's front axle in the roll plane (Imine et al., IJVD 47, 2008): 4 DOF.

Coordinates (deviations from static equilibrium): ``z_l``, ``z_r`` the left and right wheel
heights (m), ``z`` the body heave at the centre of gravity (m), ``theta`` the body roll (rad,
positive lifts the left side). Inputs: ``left``, ``right``, the road heights under the tyres (m).
The suspensions and tyres sit at +-T_w/2 from the centre line (T_w the track width).

Exact kinematics: the body's suspension points are at height z +- (T_w/2) sin(theta), so the
suspension deflections (extension positive) are

    q1 = z + (T_w/2) sin(theta) - z_l,    q2 = z - (T_w/2) sin(theta) - z_r,

which are the paper's coordinates (q1, q2, theta); :func:`wheel_heights` and
:func:`body_heave_acceleration` give the relations between the two coordinate sets.

    T = m z'^2/2 + I_x theta'^2/2 + m_w1 z_l'^2/2 + m_w2 z_r'^2/2
    V = sum_i [k_i q_i^2/2 - F_i q_i + kt_i (z_i - u_i)^2/2 - Ft_i (z_i - u_i)] + g (m z + m_wi z_i)
    R = sum_i [c_i q_i'^2/2 + ct_i (z_i' - u_i')^2/2]

with the static preloads F_i = m g / 2 and Ft_i = m g / 2 + m_wi g.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modelgen.model.mechanics import (
    STANDARD_GRAVITY,
    Parameter,
    Tyre,
    VehicleDefinition,
    make_symbols,
)

NAME = "half_tractor"
COORDINATES = ("z_l", "z_r", "z", "theta")
COORDINATE_UNITS = ("m", "m", "m", "rad")
INPUTS = ("left", "right")
PARAMETERS = (
    Parameter("m", "kg", "sprung mass carried by the front axle"),
    Parameter("I_x", "kg*m^2", "roll moment of inertia of that sprung mass about its CG"),
    Parameter("m_w1", "kg", "left unsprung mass (wheel, hub, half axle)"),
    Parameter("m_w2", "kg", "right unsprung mass"),
    Parameter("k_1", "N/m", "left suspension stiffness"),
    Parameter("k_2", "N/m", "right suspension stiffness"),
    Parameter("c_1", "N*s/m", "left suspension damping", "nonnegative"),
    Parameter("c_2", "N*s/m", "right suspension damping", "nonnegative"),
    Parameter("kt_1", "N/m", "left tyre stiffness"),
    Parameter("kt_2", "N/m", "right tyre stiffness"),
    Parameter("ct_1", "N*s/m", "left tyre damping", "nonnegative"),
    Parameter("ct_2", "N*s/m", "right tyre damping", "nonnegative"),
    Parameter("T_w", "m", "track width (lateral distance between the two tyres)"),
)
#: The 2008 paper's outputs: the suspension deflections q1, q2, the roll angle and the body's
#: vertical acceleration at the centre of gravity.
SENSOR_SUITES = {
    "paper": (
        {"name": "q1_m", "kind": "deflection", "of": "left", "sigma": 5e-5},
        {"name": "q2_m", "kind": "deflection", "of": "right", "sigma": 5e-5},
        {"name": "theta_rad", "kind": "displacement", "of": "theta"},
        {"name": "acc_z_mps2", "kind": "acceleration", "of": "z"},
    ),
}


def define() -> VehicleDefinition:
    """Return the roll-plane tractor's coordinates, parameters and energies."""
    import sympy as sp

    s = make_symbols(COORDINATES, INPUTS, PARAMETERS)
    z_l, z_r, z, th = s.q
    p = s.p
    g = STANDARD_GRAVITY
    half = p["T_w"] / 2
    wheels = (z_l, z_r)

    def height(px: sp.Expr, py: sp.Expr) -> sp.Expr:
        """Height of the body point py left of the centre of gravity (roll plane: px plays no
        part)."""
        return z + py * sp.sin(th)

    deflections = (height(0, half) - z_l, height(0, -half) - z_r)
    rates = dict(zip(s.q, s.qd, strict=True))

    def rate(expr: sp.Expr) -> sp.Expr:
        return sum(sp.diff(expr, qi) * vi for qi, vi in rates.items())

    kinetic = (p["m"] * s.qd[2] ** 2 + p["I_x"] * s.qd[3] ** 2) / 2 + (
        p["m_w1"] * s.qd[0] ** 2 + p["m_w2"] * s.qd[1] ** 2
    ) / 2
    potential = g * (p["m"] * z + p["m_w1"] * z_l + p["m_w2"] * z_r)
    dissipation = sp.Integer(0)
    tyres = []
    for i, side in enumerate(INPUTS):
        n = i + 1
        f_susp = p["m"] * g / 2
        f_tyre = f_susp + p[f"m_w{n}"] * g
        tyre_deflection = wheels[i] - s.u[i]
        potential += p[f"k_{n}"] * deflections[i] ** 2 / 2 - f_susp * deflections[i]
        potential += p[f"kt_{n}"] * tyre_deflection**2 / 2 - f_tyre * tyre_deflection
        dissipation += p[f"c_{n}"] * rate(deflections[i]) ** 2 / 2
        dissipation += p[f"ct_{n}"] * (s.qd[i] - s.ud[i]) ** 2 / 2
        tyres.append(Tyre(side, COORDINATES[i], f"kt_{n}", f"ct_{n}", f_tyre, track=side,
                          offset=0.0))
    return VehicleDefinition(
        name=NAME,
        description="heavy tractor front axle, roll plane, 4 DOF (IJVD 2008)",
        coordinates=COORDINATES,
        coordinate_units=COORDINATE_UNITS,
        inputs=INPUTS,
        parameters=PARAMETERS,
        symbols=s,
        kinetic=kinetic,
        potential=potential,
        dissipation=dissipation,
        tyres=tuple(tyres),
        deflections=deflections,
        track_width=p["T_w"],
        body_point=height,
    )


def suspension_deflections(
    z: ArrayLike, theta: ArrayLike, z_l: ArrayLike, z_r: ArrayLike, track_width: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The paper's coordinates q1, q2 (m) from the body heave, roll and wheel heights.

    All arrays share one shape (N,); ``track_width`` in m.
    """
    half = track_width / 2
    s = np.sin(np.asarray(theta, dtype=float))
    return np.asarray(z) + half * s - np.asarray(z_l), np.asarray(z) - half * s - np.asarray(z_r)


def wheel_heights(
    q1: ArrayLike, q2: ArrayLike, theta: ArrayLike, z: ArrayLike, track_width: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Wheel heights z_l, z_r (m) from the deflections, the roll and the body heave.

    The inverse of :func:`suspension_deflections` (the paper's wheel-height relations).
    """
    half = track_width / 2
    s = np.sin(np.asarray(theta, dtype=float))
    return np.asarray(z) + half * s - np.asarray(q1), np.asarray(z) - half * s - np.asarray(q2)


def body_heave_acceleration(
    q1_dd: ArrayLike,
    q2_dd: ArrayLike,
    z_l_dd: ArrayLike,
    z_r_dd: ArrayLike,
) -> NDArray[np.float64]:
    """Body heave acceleration z'' (m/s^2) from deflection and wheel accelerations.

    Adding the two deflection relations cancels the roll terms exactly:
    z = (q1 + q2 + z_l + z_r) / 2, hence z'' = (q1'' + q2'' + z_l'' + z_r'') / 2.
    """
    return (
        np.asarray(q1_dd) + np.asarray(q2_dd) + np.asarray(z_l_dd) + np.asarray(z_r_dd)
    ) / 2
