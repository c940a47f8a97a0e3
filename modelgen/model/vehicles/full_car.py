"""The full car of Imine, Delanne and M'Sirdi (Vehicle System Dynamics 44(4), 2006): 8 DOF.

Coordinates (deviations from static equilibrium), in the paper's order
q = [z1, z2, z3, z4, z, theta, phi, psi]: the wheel heights (m) of wheel 1 rear left, 2 rear right,
3 front left, 4 front right; the body heave at the centre of gravity (m); roll theta (rad, positive
lifts the left side), pitch phi (rad, positive lowers the front) and yaw psi (rad).
Inputs: the road heights under the four tyres (m), in the same wheel order.

Geometry (x forward, y left, z up, body frame at the centre of gravity): the suspension of wheel i
is attached at (x_i, y_i, 0) with x = -r2 at the rear, +r1 at the front, y = +-p_r at the rear
and +-p_f at the front. With the yaw-pitch-roll (Z-Y-X) rotation the attachment point's height is

    h_i = z - x_i sin(phi) + y_i cos(phi) sin(theta)              (exact kinematics)

and the suspension deflection (extension positive) is d_i = h_i - z_i. The body's angular velocity
in its own frame is [theta' - psi' sin(phi), phi' cos(theta) + psi' sin(theta) cos(phi),
-phi' sin(theta) + psi' cos(theta) cos(phi)].

    T = m z'^2/2 + sum m_wi z_i'^2/2 + (I_x w_x^2 + I_y w_y^2 + I_z w_z^2)/2
    V = sum [k_i d_i^2/2 - F_i d_i + kt_i (z_i - u_i)^2/2 - Ft_i (z_i - u_i)]
        + g (m z + sum m_wi z_i) + k_arr (d_1 - d_2)^2/2 + k_arf (d_3 - d_4)^2/2
    R = sum [B_i d_i'^2/2 + Bt_i (z_i' - u_i')^2/2] + C88 psi'^2/2,
    C88 = 2 (C_yf r1^2 + C_yr r2^2) / v                            (the paper's appendix)

The static preloads split the body weight by the lever rule, equally left and right:
F_front = m g r2 / (2 (r1 + r2)), F_rear = m g r1 / (2 (r1 + r2)), and Ft_i = F_i + m_wi g.
The anti-roll bars act on the difference of the two deflections of an axle (k_ar in N/m).
``full_car_7dof`` is the same vehicle without the yaw coordinate.
"""

from __future__ import annotations

from modelgen.model.mechanics import (
    STANDARD_GRAVITY,
    Parameter,
    Tyre,
    VehicleDefinition,
    make_symbols,
)

NAME = "full_car"
WHEELS = ("rear_left", "rear_right", "front_left", "front_right")
COORDINATES = ("z1", "z2", "z3", "z4", "z", "theta", "phi", "psi")
COORDINATE_UNITS = ("m", "m", "m", "m", "m", "rad", "rad", "rad")
INPUTS = WHEELS
_BODY = (
    Parameter("m", "kg", "sprung (body) mass"),
    Parameter("I_x", "kg*m^2", "roll moment of inertia of the body about its CG"),
    Parameter("I_y", "kg*m^2", "pitch moment of inertia of the body about its CG"),
)
_YAW = (
    Parameter("I_z", "kg*m^2", "yaw moment of inertia of the body about its CG"),
    Parameter("C_yf", "N/rad", "cornering stiffness of one front tyre"),
    Parameter("C_yr", "N/rad", "cornering stiffness of one rear tyre"),
    Parameter("v", "m/s", "forward speed (enters the yaw damping C88)", role="speed"),
)
_CORNERS = tuple(
    par
    for i in range(1, 5)
    for par in (
        Parameter(f"m_w{i}", "kg", f"unsprung mass of wheel {i}"),
        Parameter(f"k_{i}", "N/m", f"suspension stiffness at wheel {i}"),
        Parameter(f"B_{i}", "N*s/m", f"suspension damping at wheel {i}", "nonnegative"),
    )
)
_TYRES = tuple(
    par
    for tag in ("r1", "r2", "f1", "f2")
    for par in (
        Parameter(f"k_{tag}", "N/m", f"vertical stiffness of tyre {tag}"),
        Parameter(f"B_{tag}", "N*s/m", f"vertical damping of tyre {tag}", "nonnegative"),
    )
)
_GEOMETRY = (
    Parameter("r1", "m", "distance from the centre of gravity to the front axle"),
    Parameter("r2", "m", "distance from the centre of gravity to the rear axle"),
    Parameter("p_f", "m", "front half-track"),
    Parameter("p_r", "m", "rear half-track"),
    Parameter("k_arf", "N/m", "front anti-roll bar, per m of differential deflection",
              "nonnegative"),
    Parameter("k_arr", "N/m", "rear anti-roll bar, per m of differential deflection",
              "nonnegative"),
)
PARAMETERS = _BODY + _YAW + _CORNERS + _TYRES + _GEOMETRY
TYRE_TAGS = ("r1", "r2", "f1", "f2")  # the paper's tyre names for wheels 1-4
TRACKS = ("left", "right", "left", "right")


def paper_suite(coordinates: tuple[str, ...]) -> tuple[dict[str, str], ...]:
    """The 2006 paper's outputs y = [x1, x22]: every coordinate, and the body's rates."""
    return tuple({"kind": "displacement", "of": c} for c in coordinates) + tuple(
        {"kind": "rate", "of": c} for c in coordinates[4:])


SENSOR_SUITES = {"paper": paper_suite(COORDINATES)}


def define(with_yaw: bool = True) -> VehicleDefinition:
    """Return the full car's coordinates, parameters and energies (8 DOF, or 7 without yaw)."""
    import sympy as sp

    coordinates = COORDINATES if with_yaw else COORDINATES[:-1]
    parameters = PARAMETERS if with_yaw else _BODY + _CORNERS + _TYRES + _GEOMETRY
    s = make_symbols(coordinates, INPUTS, parameters)
    p = s.p
    g = STANDARD_GRAVITY
    z, th, ph = s.q[4:7]
    zd, thd, phd = s.qd[4:7]
    psd = s.qd[7] if with_yaw else sp.Integer(0)
    wheels, wheel_rates = s.q[:4], s.qd[:4]

    x = (-p["r2"], -p["r2"], p["r1"], p["r1"])
    y = (p["p_r"], -p["p_r"], p["p_f"], -p["p_f"])
    rates = dict(zip(s.q, s.qd, strict=True))

    def height(px: sp.Expr, py: sp.Expr) -> sp.Expr:
        """Height of the body point px ahead of and py left of the centre of gravity."""
        return z - px * sp.sin(ph) + py * sp.cos(ph) * sp.sin(th)

    deflections = [height(x[i], y[i]) - wheels[i] for i in range(4)]
    deflection_rates = [sum(sp.diff(d, qi) * vi for qi, vi in rates.items()) for d in deflections]

    w_x = thd - psd * sp.sin(ph)
    w_y = phd * sp.cos(th) + psd * sp.sin(th) * sp.cos(ph)
    w_z = -phd * sp.sin(th) + psd * sp.cos(th) * sp.cos(ph)
    kinetic = (p["m"] * zd**2 + p["I_x"] * w_x**2 + p["I_y"] * w_y**2) / 2
    kinetic += sum(p[f"m_w{i + 1}"] * wheel_rates[i] ** 2 for i in range(4)) / 2
    if with_yaw:
        kinetic += p["I_z"] * w_z**2 / 2

    axle_load = {"front": p["m"] * g * p["r2"] / (2 * (p["r1"] + p["r2"])),
                 "rear": p["m"] * g * p["r1"] / (2 * (p["r1"] + p["r2"]))}
    potential = g * (p["m"] * z + sum(p[f"m_w{i + 1}"] * wheels[i] for i in range(4)))
    dissipation = sp.Integer(0)
    tyres = []
    for i, tag in enumerate(TYRE_TAGS):
        n = i + 1
        f_susp = axle_load["rear" if i < 2 else "front"]
        f_tyre = f_susp + p[f"m_w{n}"] * g
        tyre_deflection = wheels[i] - s.u[i]
        potential += p[f"k_{n}"] * deflections[i] ** 2 / 2 - f_susp * deflections[i]
        potential += p[f"k_{tag}"] * tyre_deflection**2 / 2 - f_tyre * tyre_deflection
        dissipation += p[f"B_{n}"] * deflection_rates[i] ** 2 / 2
        dissipation += p[f"B_{tag}"] * (wheel_rates[i] - s.ud[i]) ** 2 / 2
        offset = p["r1"] + p["r2"] if i < 2 else 0.0  # the rear axle runs a wheelbase behind
        tyres.append(Tyre(INPUTS[i], coordinates[i], f"k_{tag}", f"B_{tag}", f_tyre,
                          track=TRACKS[i], offset=offset))
    potential += p["k_arr"] * (deflections[0] - deflections[1]) ** 2 / 2
    potential += p["k_arf"] * (deflections[2] - deflections[3]) ** 2 / 2
    if with_yaw:
        c88 = 2 * (p["C_yf"] * p["r1"] ** 2 + p["C_yr"] * p["r2"] ** 2) / p["v"]
        dissipation += c88 * psd**2 / 2
    return VehicleDefinition(
        name=NAME if with_yaw else "full_car_7dof",
        description=("full car, 8 DOF with yaw (VSD 2006)" if with_yaw
                     else "full car, 7 DOF without yaw"),
        coordinates=coordinates,
        coordinate_units=COORDINATE_UNITS[: len(coordinates)],
        inputs=INPUTS,
        parameters=parameters,
        symbols=s,
        kinetic=kinetic,
        potential=potential,
        dissipation=dissipation,
        tyres=tuple(tyres),
        deflections=tuple(deflections),
        track_width=2 * p["p_f"],
        body_point=height,
    )
