"""The CasADi form of a vehicle model: SX functions built from its SymPy equations.

Used by the truth simulator and the code generator. Imports CasADi and SymPy: not on the
runtime path.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

from modelgen.codegen.sympy_casadi import SympyToCasadi
from modelgen.model.vehicle import VehicleModel


@dataclass(frozen=True)
class CasadiModel:
    """CasADi SX symbols and expressions of one vehicle.

    Attributes
    ----------
    q, qd, u, ud, p : casadi.SX
        Column symbols: coordinates (n_q), rates (n_q), road heights (n_u), road rates (n_u),
        the flat parameter vector (n_p) in the vehicle's layout.
    mass_matrix : casadi.SX, (n_q, n_q)
        M(q).
    forcing : casadi.SX, (n_q, 1)
        f(q, q', u, u').
    M, B, K, C, D : casadi.SX
        The linearization, functions of ``p`` only.
    deflections : casadi.SX, (n_u, 1)
        Suspension deflection above each tyre (m), a function of ``q`` (and ``p``).
    static_loads : casadi.SX, (n_u, 1)
        Static tyre loads (N), functions of ``p``, in input order.
    geometry : casadi.SX, column
        The geometry part of the flat model vector (:mod:`modelgen.model.flat`): tyre offsets,
        track signs, track width, deflection Jacobian, body-point Jacobians and their flag, and
        the wheel rows.
    body_point : casadi.SX, (3, 1)
        h0, hx, hy of q and p: the body point at (x, y) is at h0 + x hx + y hy (zeros when the
        vehicle declares no body points).
    """

    q: Any
    qd: Any
    u: Any
    ud: Any
    p: Any
    mass_matrix: Any
    forcing: Any
    M: Any
    B: Any
    K: Any
    C: Any
    D: Any
    deflections: Any
    static_loads: Any
    geometry: Any
    body_point: Any

    def accelerations(self) -> Any:
        """q'' = M(q)^-1 f, an SX column (n_q)."""
        import casadi as ca

        return ca.solve(self.mass_matrix, self.forcing)

    def linear_accelerations(self) -> Any:
        """q'' = M^-1 (C u + D u' - B q' - K q) of the linearization, an SX column (n_q)."""
        import casadi as ca

        rhs = self.C @ self.u + self.D @ self.ud - self.B @ self.qd - self.K @ self.q
        return ca.solve(self.M, rhs)


@cache
def casadi_model(model: VehicleModel) -> CasadiModel:
    """Build (once per process and model) the CasADi form of a vehicle."""
    import casadi as ca
    import sympy as sp

    d, e, g = model.definition, model.equations, model.symbolic_geometry
    s = d.symbols
    q = ca.SX.sym("q", len(s.q))
    qd = ca.SX.sym("qd", len(s.q))
    u = ca.SX.sym("u", len(s.u))
    ud = ca.SX.sym("ud", len(s.u))
    p = ca.SX.sym("p", len(model.parameter_names))
    bind: dict[Any, Any] = {}
    for syms, sx in ((s.q, q), (s.qd, qd), (s.u, u), (s.ud, ud)):
        bind.update({sym: sx[i] for i, sym in enumerate(syms)})
    bind.update({s.p[n]: p[i] for i, n in enumerate(model.parameter_names)})
    conv = SympyToCasadi(bind)
    tyres = {t.input: t for t in d.tyres}
    signs = [1.0 if track == "left" else -1.0 for track in g["tracks"]]
    jacobian = g["deflection_jacobian"].reshape(len(model.inputs) * len(model.coordinates), 1)
    rows = [float(r) for r in model.wheel_rows]
    body_jac = g["body_point_jacobians"].reshape(3 * len(model.coordinates), 1)
    has_body = 1.0 if g["body_point"] is not None else 0.0
    geometry = sp.Matrix([*g["offsets"], *signs, g["track_width"], *jacobian, *body_jac,
                          has_body, *rows])
    body = g["body_point"] or (sp.Integer(0),) * 3
    return CasadiModel(
        q, qd, u, ud, p,
        mass_matrix=conv(e.mass_matrix),
        forcing=conv(e.forcing),
        M=conv(e.M), B=conv(e.B), K=conv(e.K), C=conv(e.C), D=conv(e.D),
        deflections=conv(sp.Matrix(list(d.deflections))),
        static_loads=conv(sp.Matrix([tyres[n].static_load for n in model.inputs])),
        geometry=conv(geometry),
        body_point=conv(sp.Matrix(list(body))),
    )
