"""A semitrailer on a tandem axle in the pitch plane: 4 DOF.

Coordinates: z1, z2 the heights of the tandem's front and rear axles (m), z the body heave at
its centre of gravity (m), phi its pitch (rad, positive lowers the front). The body rests on the
kingpin (a spring-damper, L_k ahead of the CG) and on the two axles' suspensions (a1, a2 behind
the CG). Inputs: the road under each axle, in one wheel track; the rear axle runs a2 - a1
behind the front one.
"""

from modelgen.mechanics import STANDARD_GRAVITY, Parameter, Tyre, VehicleDefinition, make_symbols

NAME = "tandem_trailer"
COORDINATES = ("z1", "z2", "z", "phi")
COORDINATE_UNITS = ("m", "m", "m", "rad")
INPUTS = ("front", "rear")
PARAMETERS = (
    Parameter("m", "kg", "sprung mass"),
    Parameter("I_y", "kg*m^2", "pitch inertia about the CG"),
    Parameter("m_w1", "kg", "front axle mass"),
    Parameter("m_w2", "kg", "rear axle mass"),
    Parameter("k_1", "N/m", "front axle suspension stiffness"),
    Parameter("k_2", "N/m", "rear axle suspension stiffness"),
    Parameter("c_1", "N*s/m", "front axle suspension damping", "nonnegative"),
    Parameter("c_2", "N*s/m", "rear axle suspension damping", "nonnegative"),
    Parameter("kt_1", "N/m", "front tyres' stiffness"),
    Parameter("kt_2", "N/m", "rear tyres' stiffness"),
    Parameter("ct_1", "N*s/m", "front tyres' damping", "nonnegative"),
    Parameter("ct_2", "N*s/m", "rear tyres' damping", "nonnegative"),
    Parameter("a1", "m", "CG to the front axle (behind the CG)"),
    Parameter("a2", "m", "CG to the rear axle (behind the CG)"),
    Parameter("L_k", "m", "CG to the kingpin (ahead of the CG)"),
    Parameter("k_k", "N/m", "kingpin vertical stiffness"),
    Parameter("c_k", "N*s/m", "kingpin vertical damping", "nonnegative"),
)


def define() -> VehicleDefinition:
    import sympy as sp

    s = make_symbols(COORDINATES, INPUTS, PARAMETERS)
    z1, z2, z, phi = s.q
    p, g = s.p, STANDARD_GRAVITY
    rates = dict(zip(s.q, s.qd, strict=True))

    def rate(e):
        return sum(sp.diff(e, q) * v for q, v in rates.items())

    axle_load = p["m"] * g / ((p["a1"] + p["a2"]) / p["L_k"] + 2)
    kingpin_load = axle_load * (p["a1"] + p["a2"]) / p["L_k"]
    kingpin = z - p["L_k"] * sp.sin(phi)
    deflections = (z + p["a1"] * sp.sin(phi) - z1, z + p["a2"] * sp.sin(phi) - z2)
    T = (p["m"] * s.qd[2] ** 2 + p["I_y"] * s.qd[3] ** 2 + p["m_w1"] * s.qd[0] ** 2
         + p["m_w2"] * s.qd[1] ** 2) / 2
    V = g * (p["m"] * z + p["m_w1"] * z1 + p["m_w2"] * z2)
    V += p["k_k"] * kingpin**2 / 2 - kingpin_load * kingpin
    R = p["c_k"] * rate(kingpin) ** 2 / 2
    tyres = []
    for i, (name, wheel) in enumerate(zip(INPUTS, (z1, z2), strict=True)):
        n = i + 1
        tyre_load = axle_load + p[f"m_w{n}"] * g
        V += p[f"k_{n}"] * deflections[i] ** 2 / 2 - axle_load * deflections[i]
        V += p[f"kt_{n}"] * (wheel - s.u[i]) ** 2 / 2 - tyre_load * (wheel - s.u[i])
        R += p[f"c_{n}"] * rate(deflections[i]) ** 2 / 2
        R += p[f"ct_{n}"] * (s.qd[i] - s.ud[i]) ** 2 / 2
        offset = 0 if i == 0 else p["a2"] - p["a1"]
        tyres.append(Tyre(name, COORDINATES[i], f"kt_{n}", f"ct_{n}", tyre_load,
                          track="left", offset=offset))
    return VehicleDefinition(
        name=NAME, description="tandem-axle semitrailer, pitch plane, 4 DOF",
        coordinates=COORDINATES, coordinate_units=COORDINATE_UNITS, inputs=INPUTS,
        parameters=PARAMETERS, symbols=s, kinetic=T, potential=V, dissipation=R,
        tyres=tuple(tyres), deflections=deflections, track_width=2.0,
        body_point=lambda x, y: z - x * sp.sin(phi))
