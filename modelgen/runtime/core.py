"""The compiled core of a vehicle: the extension module holding its generated C.

The built-in vehicles are compiled into ``modelgen._core`` when the package is installed. Every
core module exposes the same functions (``run``, ``info``, ``names``, ``model``, ``truth``,
``truth_names``; see ``cext/modelgen_core.c``).
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import CoreError
from modelgen.model.flat import model_output_length, split_model_output, truth_output_sizes
from modelgen.model.vehicle import Geometry, LinearModel, VehicleModel

Array = NDArray[np.float64]


def builtin_core() -> ModuleType:
    """The extension compiled at install time (``modelgen._core``)."""
    try:
        from modelgen import _core
    except ImportError as exc:  # pragma: no cover - only without a built extension
        raise CoreError("the compiled core modelgen._core is not built; reinstall with "
                        "`pip install .` (needs a C compiler)") from exc
    return _core


def core_for(model: VehicleModel, params: Any = None) -> ModuleType:
    """The core module holding ``model``'s generated functions.

    A built-in vehicle's is ``modelgen._core``. A user's vehicle file has a core of its own,
    built on first use into the per-user cache (:mod:`modelgen.codegen.build`: derive,
    generate, compile, verify against the oracle with ``params``, else the vehicle's default
    set) and loaded from there.
    """
    if model.builtin:
        return builtin_core()
    from modelgen.codegen.build import ensure_built  # SymPy and CasADi only for a new build

    return ensure_built(model, params)


def compiled_model(model: VehicleModel, params: Any) -> tuple[LinearModel, Array, Geometry]:
    """The linear model, the static tyre loads (N) and the geometry from the compiled model
    function: the runtime's equivalent of :meth:`VehicleModel.linear`,
    :meth:`~VehicleModel.static_loads` and :meth:`~VehicleModel.geometry` (no SymPy).

    Parameters
    ----------
    model : VehicleModel
    params : ParameterSet
    """
    out = np.empty(model_output_length(model))
    core_for(model, params).model(model.name, model.parameter_vector(params), out)
    return split_model_output(model, out)


def _structure(model: VehicleModel) -> Array:
    """The flat model vector at all parameters 1: its structural parts (wheel rows, the
    body-point flag) hold at any values."""
    out = np.empty(model_output_length(model))
    core_for(model).model(model.name, np.ones(len(model.parameter_names)), out)
    return out


def wheel_rows(model: VehicleModel) -> tuple[int, ...]:
    """The coordinate index each tyre pushes on."""
    return tuple(int(r) for r in _structure(model)[-len(model.inputs):])


def has_body_point(model: VehicleModel) -> bool:
    """Whether the vehicle file declares its body points (``VehicleDefinition.body_point``)."""
    return bool(_structure(model)[-len(model.inputs) - 1])


def compiled_linear_model(model: VehicleModel, params: Any) -> tuple[LinearModel, Array]:
    """M, B, K, C, D and the static tyre loads (N) from the compiled model (no SymPy)."""
    linear, static, _ = compiled_model(model, params)
    return linear, static


def compiled_geometry(model: VehicleModel, params: Any) -> Geometry:
    """The vehicle's :class:`~modelgen.model.vehicle.Geometry` from the compiled model."""
    return compiled_model(model, params)[2]


def run_truth(model: VehicleModel, nonlinear: bool, x0: Array, u: Array, ud: Array, p: Array,
              dt: float) -> tuple[Array, Array]:
    """States (N, 2 n_q) and outputs (N, n_out) of the compiled truth simulator (the outputs'
    layout: :func:`modelgen.model.flat.truth_output_sizes`).

    Raises
    ------
    CoreError
        If the core has no truth simulator for the vehicle.
    """
    core = core_for(model)
    name = f"{model.name}/{'nonlinear' if nonlinear else 'linear'}"
    if name not in core.truth_names():
        raise CoreError(f"no compiled truth simulator {name!r}; rebuild the package")
    n_out = sum(truth_output_sizes(len(model.coordinates), len(model.inputs)).values())
    X = np.empty((u.shape[0], x0.size))
    OUT = np.empty((u.shape[0], n_out))
    core.truth(name, x0, u, ud, p, float(dt), X, OUT)
    return X, OUT
