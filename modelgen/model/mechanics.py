"""Lagrangian mechanics: from the energies of a vehicle to its equations of motion.

A vehicle is described by generalized coordinates q, road inputs u, parameters, the kinetic energy
T(q, q'), the potential energy V(q, u) (springs, tyres, gravity, static preloads) and the Rayleigh
dissipation function R(q', u') (dampers, tyre damping). Lagrange's equations

    d/dt (dT/dq') - dT/dq + dV/dq + dR/dq' = 0

give the nonlinear equations of motion M(q) q'' = f(q, q', u, u') with

    M(q) = d^2 T / dq'^2,
    f    = dT/dq - (d/dq (dT/dq')) q' - dV/dq - dR/dq'.

The time derivative d/dt (dT/dq') is expanded by the chain rule on plain symbols, so the
derivation does not depend on ``sympy.physics.mechanics`` (the tests use that package as the
independent check). Linearizing about the static equilibrium q = 0, q' = 0, u = 0, u' = 0 gives

    M q'' + B q' + K q = C u + D u',
    M = M(0), B = d^2 R / dq'^2, K = d^2 V / dq^2 + (geometric terms of T, zero at rest),
    C = -d^2 V / (dq du), D = -d^2 R / (dq' du').

The parameter and tyre declarations import without SymPy; :func:`make_symbols` and
:func:`derive` import it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # SymPy is imported where it is used, so vehicle metadata imports cheaply.
    import sympy as sp


STANDARD_GRAVITY = 9.80665  # m/s^2, the conventional value (CGPM 1901)


@dataclass(frozen=True)
class Parameter:
    """One physical parameter of a vehicle definition.

    Parameters
    ----------
    name : str
        Identifier, used as the SymPy symbol name and the TOML key.
    unit : str
        The SI unit string a parameter file must state (e.g. ``"N/m"``).
    description : str
        What the parameter is.
    bound : {"positive", "nonnegative", "any"}
        Admissible values: masses, stiffnesses and lengths are positive, dampings may be zero.
    role : {"", "speed"}
        ``"speed"``: the forward speed (m/s), which a drive sets to its own mean speed (the
        full car's yaw damping depends on it).
    """

    name: str
    unit: str
    description: str
    bound: str = "positive"
    role: str = ""

    def __post_init__(self) -> None:
        if self.bound not in ("positive", "nonnegative", "any"):
            raise ValueError(f"Parameter {self.name!r}: bound must be 'positive', "
                             f"'nonnegative' or 'any', got {self.bound!r}")
        if self.role not in ("", "speed"):
            raise ValueError(f"Parameter {self.name!r}: role must be '' or 'speed', got "
                             f"{self.role!r}")


@dataclass(frozen=True)
class Tyre:
    """A tyre linking a road input to the wheel coordinate it pushes on.

    Attributes
    ----------
    input : str
        The road input (one of the vehicle's ``INPUTS``).
    coordinate : str
        The wheel coordinate the tyre pushes on.
    stiffness, damping : str
        The names of the tyre's vertical stiffness (N/m) and damping (N s/m) parameters.
    static_load : sympy.Expr
        The tyre's static vertical load (N) as an expression of the parameters.
    track : {"left", "right"}
        The wheel track the tyre runs in.
    offset : float or sympy.Expr
        How far (m) the tyre runs behind the front axle (>= 0): the simulator delays its road
        by offset / speed.
    """

    input: str
    coordinate: str
    stiffness: str
    damping: str
    static_load: sp.Expr
    track: str = "left"
    offset: float | sp.Expr = 0.0


@dataclass
class VehicleDefinition:
    """What a vehicle module's ``define()`` returns: names, symbols and the three energies.

    Attributes
    ----------
    name, description : str
    coordinates : tuple of str, length n_q
        Generalized coordinates, deviations from static equilibrium (m or rad).
    coordinate_units : tuple of str, length n_q
    inputs : tuple of str, length n_u
        Road inputs: road heights under the tyres (m).
    parameters : tuple of Parameter
    symbols : SimpleNamespace
        ``q``, ``qd``, ``u``, ``ud`` (lists of symbols) and ``p`` (name -> symbol).
    kinetic, potential, dissipation : sympy.Expr
        T(q, q'), V(q, u) and R(q', u') in J, J and W.
    tyres : tuple of Tyre
    deflections : tuple of sympy.Expr, length n_u
        The suspension deflection (extension positive, m) above each tyre, as a function of q:
        the body point above wheel i is at height (wheel height + deflection).
    gravity : float
        Gravitational acceleration used in ``potential`` (m/s^2).
    track_width : float or sympy.Expr
        Lateral distance (m) between the left and right wheel tracks of the road the vehicle
        drives on (the two tracks' coherence depends on it).
    body_point : callable (x, y) -> sympy.Expr, optional
        The height (m, from static equilibrium) of the body point x m ahead of and y m left of
        the body's reference point, as an expression of q; affine in x and y (a rigid body's
        kinematics are). Sensors placed at body points (``at = [x, y]``) need it.
    """

    name: str
    description: str
    coordinates: tuple[str, ...]
    coordinate_units: tuple[str, ...]
    inputs: tuple[str, ...]
    parameters: tuple[Parameter, ...]
    symbols: SimpleNamespace
    kinetic: sp.Expr
    potential: sp.Expr
    dissipation: sp.Expr
    tyres: tuple[Tyre, ...]
    deflections: tuple[sp.Expr, ...] = ()
    gravity: float = STANDARD_GRAVITY
    notes: dict[str, str] = field(default_factory=dict)
    track_width: float | sp.Expr = 1.5
    body_point: Callable[[Any, Any], Any] | None = None


def make_symbols(
    coordinates: tuple[str, ...], inputs: tuple[str, ...], parameters: tuple[Parameter, ...]
) -> SimpleNamespace:
    """Create the real symbols a vehicle definition writes its energies with.

    Returns a namespace with ``q``, ``qd`` (coordinates and their rates), ``u``, ``ud`` (road
    heights and their rates, named ``u_<input>``) as lists, and ``p`` mapping each parameter
    name to its symbol.
    """
    import sympy as sp

    return SimpleNamespace(
        q=[sp.Symbol(n, real=True) for n in coordinates],
        qd=[sp.Symbol(f"{n}_d", real=True) for n in coordinates],
        u=[sp.Symbol(f"u_{n}", real=True) for n in inputs],
        ud=[sp.Symbol(f"u_{n}_d", real=True) for n in inputs],
        p={par.name: sp.Symbol(par.name, real=True) for par in parameters},
    )


@dataclass
class Equations:
    """The derived equations of one vehicle (all SymPy objects).

    Attributes
    ----------
    mass_matrix : sympy.Matrix, (n_q, n_q)
        M(q), configuration dependent.
    forcing : sympy.Matrix, (n_q, 1)
        f(q, q', u, u') of M(q) q'' = f.
    M, B, K : sympy.Matrix, (n_q, n_q)
        The linearization about the static equilibrium.
    C, D : sympy.Matrix, (n_q, n_u)
        Road-input matrices: stiffness and damping terms.
    static_residual : sympy.Matrix, (n_q, 1)
        f at rest (q = q' = u = u' = 0); zero when q = 0 is the static equilibrium.
    """

    mass_matrix: sp.Matrix
    forcing: sp.Matrix
    M: sp.Matrix
    B: sp.Matrix
    K: sp.Matrix
    C: sp.Matrix
    D: sp.Matrix
    static_residual: sp.Matrix


def derive(vehicle: VehicleDefinition) -> Equations:
    """Derive the nonlinear equations of motion and their linearization.

    Parameters
    ----------
    vehicle : VehicleDefinition

    Returns
    -------
    Equations
        M(q), f and the constant matrices M, B, K, C, D.
    """
    import sympy as sp

    s = vehicle.symbols
    q, qd, u, ud = sp.Matrix(s.q), sp.Matrix(s.qd), sp.Matrix(s.u), sp.Matrix(s.ud)
    T, V, R = vehicle.kinetic, vehicle.potential, vehicle.dissipation

    dT_dqd = sp.Matrix([T]).jacobian(qd).T
    mass_matrix = dT_dqd.jacobian(qd)
    # d/dt (dT/dq') = M(q) q'' + (d/dq dT/dq') q'; the second part moves to the right side.
    forcing = (
        sp.Matrix([T]).jacobian(q).T
        - dT_dqd.jacobian(q) * qd
        - sp.Matrix([V]).jacobian(q).T
        - sp.Matrix([R]).jacobian(qd).T
    )
    mass_matrix = mass_matrix.applyfunc(sp.simplify)

    rest = {sym: 0 for sym in [*s.q, *s.qd, *s.u, *s.ud]}
    static_residual = forcing.subs(rest).applyfunc(sp.simplify)
    # Linearize M(q) q'' - f = 0 about rest: the q'' coefficient is M(0); at rest (f = 0 and
    # q'' = 0) the derivative of M(q) q'' with respect to q vanishes, leaving -df/dq etc.
    M = mass_matrix.subs(rest)
    K = (-forcing.jacobian(q)).subs(rest).applyfunc(sp.simplify)
    B = (-forcing.jacobian(qd)).subs(rest).applyfunc(sp.simplify)
    C = forcing.jacobian(u).subs(rest).applyfunc(sp.simplify)
    D = forcing.jacobian(ud).subs(rest).applyfunc(sp.simplify)
    return Equations(mass_matrix, forcing, M, B, K, C, D, static_residual)
