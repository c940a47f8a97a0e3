"""The observer catalog: every method, scheme and precision, and each method's vector blocks.

This is the one place that says which observers exist. Each method's state is a sequence of
per-coordinate blocks (n_q values each) followed by the tyre-inversion state ``u`` (n_u); its
parameters are per-coordinate gain blocks followed by scalars. The layouts
(:mod:`modelgen.observers.layout`), the CasADi builders (:mod:`modelgen.codegen.observers`) and the
NumPy oracle (:mod:`modelgen.observers.oracle`) all read these definitions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

from modelgen.errors import SpecError

Method = Literal["smo1", "sta", "hosm", "hosm-model"]
Scheme = Literal["explicit", "implicit"]
Precision = Literal["f64", "f32"]

METHODS: tuple[str, ...] = ("smo1", "sta", "hosm", "hosm-model")
SCHEMES: tuple[str, ...] = ("explicit", "implicit")
#: The arithmetic of a generated variant: double or float (an ECU's single-precision FPU).
PRECISIONS: tuple[str, ...] = ("f64", "f32")
#: Newton iterations of the implicit HOSM projection, unrolled in the generated code and run
#: by the oracle (the iterates decrease monotonically to the root; 12 reach it to rounding).
HOSM_NEWTON_ITERATIONS = 12


@dataclass(frozen=True)
class MethodSpec:
    """The vector blocks of one observer method.

    Attributes
    ----------
    name : str
    state_blocks : tuple of str
        Per-coordinate state blocks, in vector order (the first is the position estimate).
    gain_blocks : tuple of str
        Per-coordinate gains, in vector order.
    scalars : tuple of str
        Scalar parameters after the gain blocks.
    """

    name: str
    state_blocks: tuple[str, ...]
    gain_blocks: tuple[str, ...]
    scalars: tuple[str, ...]


SPECS: dict[str, MethodSpec] = {
    "smo1": MethodSpec("smo1", ("x1", "x2", "s1_f", "s2_f", "E1"), ("L1", "L2"), ("tau_eq",)),
    "sta": MethodSpec("sta", ("x1", "x2", "w_f"), ("lambda", "alpha"), ("tau_eq",)),
    "hosm": MethodSpec("hosm", ("z0", "z1", "z2"), ("L",), ("lam0", "lam1", "lam2", "omega")),
    "hosm-model": MethodSpec("hosm-model", ("z0", "z1", "z2"), ("L",),
                             ("lam0", "lam1", "lam2", "omega")),
}


class Step(NamedTuple):
    """What a method's equations return for one step, in either implementation (NumPy arrays in
    the oracle, CasADi expressions in the generator); the shared scaffolding adds the tyre
    inversion.

    Attributes
    ----------
    next_blocks : dict of str to (n_q,) values
        The method's state blocks after the step.
    outputs : dict of str to values
        zeta (n_u), q_hat, qd_hat, residual, w_hat, injection (n_q) of this sample.
    zeta_next : (n_u,) values
        zeta read from the next state: the input of the tyre inversion's update.
    """

    next_blocks: dict[str, Any]
    outputs: dict[str, Any]
    zeta_next: Any


def check_method(method: object) -> str:
    """``method`` if it is a known method, else SpecError listing the valid ones."""
    if method not in METHODS:
        raise SpecError(f"unknown observer method {method!r}; valid: {', '.join(METHODS)}")
    return str(method)


def check_scheme(scheme: object) -> str:
    """``scheme`` if it is a known scheme, else SpecError listing the valid ones."""
    if scheme not in SCHEMES:
        raise SpecError(f"unknown scheme {scheme!r}; valid: {', '.join(SCHEMES)}")
    return str(scheme)


def check_precision(precision: object) -> str:
    """``precision`` if known; the old spelling ``fixed`` is refused with what replaced it."""
    if precision == "fixed":
        raise SpecError("precision='fixed' is no longer a precision: it meant double with the "
                        "parameter set baked in; use precision='f64', baked=True")
    if precision not in PRECISIONS:
        raise SpecError(f"unknown precision {precision!r}; valid: {', '.join(PRECISIONS)}")
    return str(precision)


def method_spec(method: object) -> MethodSpec:
    """The :class:`MethodSpec` of a method (SpecError for an unknown one)."""
    return SPECS[check_method(method)]
