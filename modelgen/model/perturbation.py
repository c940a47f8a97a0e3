"""Perturbed parameter sets: a vehicle that differs from its data sheet.

A perturbation is a mapping of a *group* or a *name pattern* to a relative factor: ``{"body_mass":
1.2, "suspension_damping": 0.7}`` (body mass +20 %, suspension damping -30 %), or ``{"k_*":
0.8}`` (every parameter whose name matches the shell pattern). Groups are found from each
parameter's unit and description, so they work on every vehicle whose descriptions say what the
parameter is:

=======================  ==========  ==================================================
group                    unit        description contains
=======================  ==========  ==================================================
``body_mass``            kg          "sprung" or "body" (not "unsprung")
``body_inertia``         kg*m^2      not "axle"
``unsprung_mass``        kg          "unsprung", or "wheel"/"axle" without "sprung"
``suspension_stiffness`` N/m         "suspension" (not "tyre")
``suspension_damping``   N*s/m       "suspension" (not "tyre")
``tyre_stiffness``       N/m         "tyre"
``tyre_damping``         N*s/m       "tyre"
=======================  ==========  ==================================================

A group or pattern that matches no parameter of the vehicle raises, naming the vehicle's
parameters: a perturbation never silently does nothing.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Mapping, Sequence

from modelgen.errors import SpecError
from modelgen.model.mechanics import Parameter
from modelgen.model.parameters import ParameterSet, check_value

GROUPS = ("body_mass", "body_inertia", "unsprung_mass", "suspension_stiffness",
          "suspension_damping", "tyre_stiffness", "tyre_damping")


def parameter_group(par: Parameter) -> str | None:
    """The group (:data:`GROUPS`) a parameter belongs to, from its unit and description."""
    text = par.description.lower()
    if par.unit == "kg":
        sprung = "sprung" in text.replace("unsprung", "")
        if "unsprung" in text or (not sprung and ("wheel" in text or "axle" in text)):
            return "unsprung_mass"
        if "sprung" in text or "body" in text:
            return "body_mass"
        return None
    if par.unit == "kg*m^2":
        return None if "axle" in text else "body_inertia"
    kind = {"N/m": "stiffness", "N*s/m": "damping"}.get(par.unit)
    if kind is None:
        return None
    if "tyre" in text or "tire" in text:
        return f"tyre_{kind}"
    if "suspension" in text:
        return f"suspension_{kind}"
    return None


def matching(parameters: Sequence[Parameter], key: str) -> list[str]:
    """The names a group or a shell pattern selects (in layout order)."""
    if key in GROUPS:
        return [p.name for p in parameters if parameter_group(p) == key]
    return [p.name for p in parameters if fnmatch.fnmatchcase(p.name, key)]


def perturbed(params: ParameterSet, parameters: Sequence[Parameter],
              factors: Mapping[str, float]) -> ParameterSet:
    """``params`` with each selected value multiplied by its factor.

    Parameters
    ----------
    params : ParameterSet
        The nominal set.
    parameters : sequence of Parameter
        The vehicle's declared parameters (``VehicleModel.parameters``).
    factors : mapping of group or name pattern to factor (> 0; 1.2 means +20 %)
        Keys are applied in order; a parameter two keys select gets both factors.

    Raises
    ------
    SpecError
        For a key that selects nothing, a factor that is not a finite number > 0, or a result
        outside a parameter's bound.
    """
    declared = {p.name: p for p in parameters}
    values = dict(params.values)
    sources = dict(params.sources)
    for key, factor in factors.items():
        if isinstance(factor, bool) or not isinstance(factor, int | float) \
                or not math.isfinite(factor) or factor <= 0:
            raise SpecError(f"perturbation {key!r}: the factor must be a number > 0 "
                            f"(1.2 for +20 %), got {factor!r}")
        names = matching(parameters, key)
        if not names:
            raise SpecError(
                f"perturbation {key!r} selects no parameter of {params.vehicle}; give a group "
                f"({', '.join(GROUPS)}) or a name pattern over: {', '.join(declared)}")
        for name in names:
            values[name] = check_value(f"perturbation {key!r}: {name}", declared[name],
                                       values[name] * float(factor))
            sources[name] = f"{sources.get(name, '')} x {float(factor):g} ({key})".strip()
    return ParameterSet(params.vehicle, f"{params.name}-perturbed", values, sources,
                        "<perturbed>")


def describe(factors: Mapping[str, float]) -> str:
    """A perturbation in words: ``body_mass +20 %, suspension_damping -30 %``."""
    return ", ".join(f"{key} {100.0 * (f - 1.0):+.0f} %" for key, f in factors.items()) \
        or "none"
