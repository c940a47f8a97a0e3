"""A tractor-semitrailer in roll and pitch: steer, drive and semitrailer axles, 11 DOF.

The 2008 paper's stated future work (Imine et al., IJVD 47): the whole articulated vehicle, so
that the road inputs under every axle give its vertical tyre forces and the load transfer ratio
of each axle, the rollover indicator. A user vehicle file, built through ``modelgen build``
like any other (it is not a built-in: the package ships it as an example).

Bodies (coordinates are deviations from static equilibrium):

* the tractor's sprung mass: heave ``z`` at its centre of gravity (m), pitch ``theta`` (rad,
  positive lowers the front) and roll ``phi`` (rad, positive lifts the left side);
* the semitrailer's sprung mass, resting on the tractor's fifth wheel (x_5 behind the
  tractor's CG) and on its axle group: pitch ``theta_s`` and roll ``phi_s``. Its kingpin moves
  with the fifth wheel (a holonomic constraint: the trailer has no heave of its own); it may
  pitch freely about it and rolls against the tractor through the fifth wheel's roll stiffness
  k_5 (and damping c_5);
* three solid axles (steer, drive, the semitrailer's group lumped into one axle, as roll-plane
  models of articulated vehicles usually do): the left and right wheel heights ``z1l``,
  ``z1r``, ... (m) of each; the axle's heave is their mean, its roll their difference over the
  track width T_w.

Heights of body points, exact in the angles (the kinematics the simulator integrates):

    tractor point x ahead of the CG, y left:  z - x sin(theta) + y sin(phi) cos(theta)
    fifth wheel (the kingpin):                h_k = z + x_5 sin(theta)
    trailer point xi behind the kingpin, y:   h_k + xi sin(theta_s) + y sin(phi_s) cos(theta_s)

Each axle carries its body on two springs (k_i, c_i per side) b_i apart, and an auxiliary roll
stiffness kr_i (anti-roll bar, air-suspension links) between body roll and axle roll; each
side's tyres (duals on the drive axle, the group's tyres on the trailer side) are one vertical
spring-damper (kt_i, ct_i) on the road under that wheel track. The sprung masses' centres of
gravity sit h_t and h_s above their roll axes, so gravity destabilizes roll (and pitch):
m g h (cos(phi) cos(theta) - 1), the term that makes heavy vehicles roll over. Roll inertias
are about the roll axes.

Static loads (q = 0 is the static equilibrium): the trailer's weight splits between its axle
group, F_3 = m_s g a_s / l_3, and the kingpin, F_k = m_s g - F_3; the tractor carries its own
weight and F_k on its steer and drive axles, F_1 = (a_2 (m_t g + F_k) - x_5 F_k) / (a_1 + a_2),
F_2 = m_t g + F_k - F_1; each tyre side carries half its axle's suspension load plus half the
axle's weight.

Body points for channels declared ``at = [x, y]`` are on the tractor (x ahead of its CG);
the semitrailer's sensors are placed above its tyres (``at = "trailer_left"``).
"""

from modelgen.mechanics import (
    STANDARD_GRAVITY,
    Parameter,
    Tyre,
    VehicleDefinition,
    make_symbols,
)

NAME = "tractor_semitrailer"
AXLES = ("steer", "drive", "trailer")
COORDINATES = ("z1l", "z1r", "z2l", "z2r", "z3l", "z3r", "z", "theta", "phi", "theta_s",
               "phi_s")
COORDINATE_UNITS = ("m",) * 7 + ("rad",) * 4
INPUTS = tuple(f"{axle}_{side}" for axle in AXLES for side in ("left", "right"))
PARAMETERS = (
    Parameter("m_t", "kg", "tractor sprung mass"),
    Parameter("I_xt", "kg*m^2", "tractor sprung mass's roll inertia about its roll axis"),
    Parameter("I_yt", "kg*m^2", "tractor sprung mass's pitch inertia about its CG"),
    Parameter("h_t", "m", "tractor CG height above its roll axis", "nonnegative"),
    Parameter("a_1", "m", "tractor CG to the steer axle (ahead)"),
    Parameter("a_2", "m", "tractor CG to the drive axle (behind)"),
    Parameter("x_5", "m", "tractor CG to the fifth wheel (behind)", "any"),
    Parameter("m_s", "kg", "semitrailer sprung mass (with its payload)"),
    Parameter("I_xs", "kg*m^2", "semitrailer's roll inertia about its roll axis"),
    Parameter("I_ys", "kg*m^2", "semitrailer's pitch inertia about its CG"),
    Parameter("h_s", "m", "semitrailer CG height above its roll axis", "nonnegative"),
    Parameter("a_s", "m", "kingpin to the semitrailer's CG (behind)"),
    Parameter("l_3", "m", "kingpin to the semitrailer's axle group (behind)"),
    Parameter("k_5", "N*m/rad", "fifth wheel's roll stiffness"),
    Parameter("c_5", "N*m*s/rad", "fifth wheel's roll damping", "nonnegative"),
    Parameter("T_w", "m", "track width (lateral distance between the tyre tracks)"),
    *(p for i, axle in enumerate(AXLES, start=1) for p in (
        Parameter(f"m_a{i}", "kg", f"{axle} axle's mass (axle, wheels, brakes)"),
        Parameter(f"I_a{i}", "kg*m^2", f"{axle} axle's roll inertia"),
        Parameter(f"k_{i}", "N/m", f"{axle} suspension stiffness per side"),
        Parameter(f"c_{i}", "N*s/m", f"{axle} suspension damping per side", "nonnegative"),
        Parameter(f"b_{i}", "m", f"{axle} suspension's spring track (lateral spacing)"),
        Parameter(f"kr_{i}", "N*m/rad", f"{axle} auxiliary roll stiffness", "nonnegative"),
        Parameter(f"kt_{i}", "N/m", f"{axle} tyre stiffness per side"),
        Parameter(f"ct_{i}", "N*s/m", f"{axle} tyre damping per side", "nonnegative"),
    )),
)


def define() -> VehicleDefinition:
    """Return the articulated vehicle's coordinates, parameters and energies."""
    import sympy as sp

    s = make_symbols(COORDINATES, INPUTS, PARAMETERS)
    p, g = s.p, STANDARD_GRAVITY
    wheels = s.q[:6]
    z, theta, phi, theta_s, phi_s = s.q[6:]
    rates = dict(zip(s.q, s.qd, strict=True))

    def rate(expr: sp.Expr) -> sp.Expr:
        return sum(sp.diff(expr, q) * v for q, v in rates.items())

    def tractor(x: sp.Expr, y: sp.Expr) -> sp.Expr:
        """Height of the tractor body point x ahead of its CG and y left of it."""
        return z - x * sp.sin(theta) + y * sp.sin(phi) * sp.cos(theta)

    kingpin = tractor(-p["x_5"], 0)

    def trailer(xi: sp.Expr, y: sp.Expr) -> sp.Expr:
        """Height of the semitrailer point xi behind the kingpin and y left of it."""
        return kingpin + xi * sp.sin(theta_s) + y * sp.sin(phi_s) * sp.cos(theta_s)

    F_3 = p["m_s"] * g * p["a_s"] / p["l_3"]
    F_k = p["m_s"] * g - F_3
    F_1 = (p["a_2"] * (p["m_t"] * g + F_k) - p["x_5"] * F_k) / (p["a_1"] + p["a_2"])
    F_2 = p["m_t"] * g + F_k - F_1
    axles = (  # (body height function, body roll, longitudinal position, suspension load,
               #  how far behind the steer axle)
        (tractor, phi, p["a_1"], F_1, 0),
        (tractor, phi, -p["a_2"], F_2, p["a_1"] + p["a_2"]),
        (trailer, phi_s, p["l_3"], F_3, p["a_1"] + p["x_5"] + p["l_3"]),
    )
    trailer_cg = trailer(p["a_s"], 0)
    kinetic = (p["m_t"] * s.qd[6] ** 2 + p["I_yt"] * s.qd[7] ** 2 + p["I_xt"] * s.qd[8] ** 2
               + p["m_s"] * rate(trailer_cg) ** 2 + p["I_ys"] * s.qd[9] ** 2
               + p["I_xs"] * s.qd[10] ** 2) / 2
    potential = g * (p["m_t"] * z + p["m_s"] * trailer_cg)
    potential += g * p["m_t"] * p["h_t"] * (sp.cos(phi) * sp.cos(theta) - 1)
    potential += g * p["m_s"] * p["h_s"] * (sp.cos(phi_s) * sp.cos(theta_s) - 1)
    potential += p["k_5"] * (phi - phi_s) ** 2 / 2
    dissipation = p["c_5"] * (s.qd[8] - s.qd[10]) ** 2 / 2
    half = p["T_w"] / 2
    tyres, deflections = [], []
    for i, (height, roll, x, load, offset) in enumerate(axles):
        n = i + 1
        left, right = wheels[2 * i], wheels[2 * i + 1]
        heave, axle_roll = (left + right) / 2, (left - right) / p["T_w"]
        kinetic += (p[f"m_a{n}"] * rate(heave) ** 2 + p[f"I_a{n}"] * rate(axle_roll) ** 2) / 2
        potential += g * p[f"m_a{n}"] * heave
        potential += p[f"kr_{n}"] * (roll - axle_roll) ** 2 / 2
        for sign in (1, -1):
            y = sign * p[f"b_{n}"] / 2
            spring = height(x, y) - (heave + y * axle_roll)
            potential += p[f"k_{n}"] * spring**2 / 2 - load / 2 * spring
            dissipation += p[f"c_{n}"] * rate(spring) ** 2 / 2
        for j, (wheel, side, sign) in enumerate(((left, "left", 1), (right, "right", -1))):
            k = 2 * i + j
            tyre_load = load / 2 + p[f"m_a{n}"] * g / 2
            compression = wheel - s.u[k]
            potential += p[f"kt_{n}"] * compression**2 / 2 - tyre_load * compression
            dissipation += p[f"ct_{n}"] * (s.qd[k] - s.ud[k]) ** 2 / 2
            deflections.append(height(x, sign * half) - wheel)
            tyres.append(Tyre(INPUTS[k], COORDINATES[k], f"kt_{n}", f"ct_{n}", tyre_load,
                              track=side, offset=offset))
    return VehicleDefinition(
        name=NAME,
        description="tractor-semitrailer, roll and pitch, steer/drive/trailer axles, 11 DOF",
        coordinates=COORDINATES,
        coordinate_units=COORDINATE_UNITS,
        inputs=INPUTS,
        parameters=PARAMETERS,
        symbols=s,
        kinetic=kinetic,
        potential=potential,
        dissipation=dissipation,
        tyres=tuple(tyres),
        deflections=tuple(deflections),
        track_width=p["T_w"],
        body_point=tractor,
    )
