"""Checks of a vehicle definition and its derived equations, with messages naming the file.

A vehicle file is a user's code: everything modelgen relies on downstream is checked here once,
when the definition is first built, so that a mistake is reported as what it is (a tyre on an
unknown coordinate, a typo'd parameter, an equilibrium that is not at q = 0, a singular mass
matrix) instead of as a failure deep in code generation. Imports SymPy (called from the
definition's construction only).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from modelgen.errors import SpecError

if TYPE_CHECKING:
    from modelgen.model.mechanics import Equations, VehicleDefinition

TRACKS = ("left", "right")
#: Relative size of a static residual counted as zero (against the static tyre loads).
STATIC_TOLERANCE = 1e-9


def check_definition(d: VehicleDefinition, model: Any, where: str) -> None:
    """The definition agrees with the file's metadata and uses only declared symbols."""
    import sympy as sp

    for key, declared in (("coordinates", model.coordinates), ("inputs", model.inputs)):
        if tuple(getattr(d, key)) != tuple(declared):
            raise SpecError(f"{where}: define() returns {key} {list(getattr(d, key))}, but the "
                            f"file declares {list(declared)}")
    if tuple(p.name for p in d.parameters) != model.parameter_names:
        raise SpecError(f"{where}: define() returns parameters "
                        f"{[p.name for p in d.parameters]}, but PARAMETERS declares "
                        f"{list(model.parameter_names)}")
    tyres = list(d.tyres)
    inputs = [t.input for t in tyres]
    if sorted(inputs) != sorted(model.inputs):
        raise SpecError(f"{where}: the tyres must name every input once; tyres name {inputs}, "
                        f"INPUTS is {list(model.inputs)}")
    params = set(model.parameter_names)
    for t in tyres:
        if t.coordinate not in model.coordinates:
            raise SpecError(f"{where}: tyre {t.input!r} pushes on {t.coordinate!r}, not a "
                            f"coordinate; valid: {', '.join(model.coordinates)}")
        for role, name in (("stiffness", t.stiffness), ("damping", t.damping)):
            if name not in params:
                raise SpecError(f"{where}: tyre {t.input!r}: {role} {name!r} is not a "
                                "declared parameter")
        if t.track not in TRACKS:
            raise SpecError(f"{where}: tyre {t.input!r}: track must be 'left' or 'right', got "
                            f"{t.track!r}")
    if len(d.deflections) != len(model.inputs):
        raise SpecError(f"{where}: deflections must give one suspension deflection per input "
                        f"({len(model.inputs)}), got {len(d.deflections)}")
    s = d.symbols
    allowed = {*s.q, *s.qd, *s.u, *s.ud, *s.p.values()}
    p_only = set(s.p.values())
    checks = [("kinetic", d.kinetic, allowed), ("potential", d.potential, allowed),
              ("dissipation", d.dissipation, allowed),
              ("track_width", d.track_width, p_only)]
    checks += [(f"deflection of {n}", e, set(s.q) | p_only)
               for n, e in zip(model.inputs, d.deflections, strict=True)]
    checks += [(f"tyre {t.input!r} {k}", getattr(t, k), p_only)
               for t in tyres for k in ("static_load", "offset")]
    for what, expr, ok in checks:
        unknown = sorted(str(x) for x in sp.sympify(expr).free_symbols - ok)
        if unknown:
            raise SpecError(f"{where}: {what} uses undeclared symbol(s) {unknown}; use the "
                            "symbols of make_symbols (coordinates, rates, inputs, parameters)")


def _sample_values(model: Any, d: VehicleDefinition, seed: int = 0) -> dict[Any, float]:
    """Generic positive values of the parameters (a structural check, not a physical one)."""
    rng = np.random.default_rng(seed)
    return {d.symbols.p[n]: float(v) for n, v in
            zip(model.parameter_names, rng.uniform(1.0, 2.0, len(model.parameter_names)),
                strict=True)}


def check_equations(e: Equations, model: Any, where: str) -> None:
    """q = 0 is the static equilibrium, the mass matrix is regular and every tyre acts on its
    wheel row."""
    import sympy as sp

    d = model.definition
    residual = e.static_residual.applyfunc(sp.simplify)
    if any(r != 0 for r in residual):
        values = _sample_values(model, d)
        static = max(abs(float(sp.sympify(t.static_load).subs(values))) for t in d.tyres)
        numeric = [float(r.subs(values)) for r in residual]
        if max(abs(v) for v in numeric) > STATIC_TOLERANCE * max(static, 1.0):
            shown = ", ".join(f"{c}: {r}" for c, r in zip(model.coordinates, residual,
                                                          strict=True) if r != 0)
            raise SpecError(f"{where}: the static equilibrium is not at q = 0: the generalized "
                            f"forces at rest are {{{shown}}}; add the static preloads (springs "
                            "and tyres carrying the weight) to the potential energy "
                            "(docs/vehicles.md)")
    values = _sample_values(model, d)
    M = np.array(e.M.subs(values).evalf(), dtype=float)
    if not np.all(np.isfinite(M)) or np.linalg.cond(M) > 1e12:
        raise SpecError(f"{where}: the mass matrix at rest is singular (a coordinate carries no "
                        f"inertia): M = {e.M.tolist()}")
    C = np.array(e.C.subs(values).evalf(), dtype=float)
    tyres = {t.input: t for t in d.tyres}
    for j, name in enumerate(model.inputs):
        row = model.coordinates.index(tyres[name].coordinate)
        if C[row, j] == 0.0:
            raise SpecError(f"{where}: input {name!r} does not push on its tyre's coordinate "
                            f"{tyres[name].coordinate!r} (its stiffness is not in the potential "
                            "energy as k_t (z_w - u)^2 / 2)")
