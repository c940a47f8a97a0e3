"""The quarter car: one corner of a vehicle, 2 degrees of freedom.

Coordinates (deviations from static equilibrium, m): ``z_u`` the wheel (unsprung mass) height,
``z_s`` the body (sprung mass) height. Input: ``wheel``, the road height under the tyre (m).

    T = m_u z_u'^2 / 2 + m_s z_s'^2 / 2
    V = k_s (z_s - z_u)^2 / 2 - F_s (z_s - z_u) + k_t (z_u - u)^2 / 2 - F_t (z_u - u)
        + g (m_s z_s + m_u z_u)
    R = c_s (z_s' - z_u')^2 / 2 + c_t (z_u' - u')^2 / 2

with the static preloads F_s = m_s g (suspension) and F_t = (m_s + m_u) g (tyre), so that q = 0 is
the static equilibrium. The IRI golden car of ASTM E1926 is the parameter set ``golden``.
"""

from __future__ import annotations

from modelgen.model.mechanics import (
    STANDARD_GRAVITY,
    Parameter,
    Tyre,
    VehicleDefinition,
    make_symbols,
)

NAME = "quarter_car"
COORDINATES = ("z_u", "z_s")
COORDINATE_UNITS = ("m", "m")
INPUTS = ("wheel",)
PARAMETERS = (
    Parameter("m_s", "kg", "sprung (body) mass of the corner"),
    Parameter("m_u", "kg", "unsprung (wheel) mass"),
    Parameter("k_s", "N/m", "suspension spring stiffness"),
    Parameter("c_s", "N*s/m", "suspension damping", "nonnegative"),
    Parameter("k_t", "N/m", "tyre vertical stiffness"),
    Parameter("c_t", "N*s/m", "tyre vertical damping", "nonnegative"),
)


def define() -> VehicleDefinition:
    """Return the quarter car's coordinates, parameters and energies."""
    s = make_symbols(COORDINATES, INPUTS, PARAMETERS)
    z_u, z_s = s.q
    v_u, v_s = s.qd
    (u,), (ud,) = s.u, s.ud
    p = s.p
    g = STANDARD_GRAVITY
    f_s = p["m_s"] * g
    f_t = (p["m_s"] + p["m_u"]) * g
    kinetic = (p["m_u"] * v_u**2 + p["m_s"] * v_s**2) / 2
    potential = (
        p["k_s"] * (z_s - z_u) ** 2 / 2
        - f_s * (z_s - z_u)
        + p["k_t"] * (z_u - u) ** 2 / 2
        - f_t * (z_u - u)
        + g * (p["m_s"] * z_s + p["m_u"] * z_u)
    )
    dissipation = p["c_s"] * (v_s - v_u) ** 2 / 2 + p["c_t"] * (v_u - ud) ** 2 / 2
    return VehicleDefinition(
        name=NAME,
        description="quarter car, 2 DOF (wheel and body heights)",
        coordinates=COORDINATES,
        coordinate_units=COORDINATE_UNITS,
        inputs=INPUTS,
        parameters=PARAMETERS,
        symbols=s,
        kinetic=kinetic,
        potential=potential,
        dissipation=dissipation,
        tyres=(Tyre("wheel", "z_u", "k_t", "c_t", f_t, track="left", offset=0.0),),
        deflections=(z_s - z_u,),
        track_width=1.5,  # a passenger car's: only the left track is driven
        body_point=lambda x, y: z_s,  # the body is a point mass: every point moves with it
    )
