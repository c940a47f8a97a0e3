"""Observer layouts: the names and order of each observer's state, parameters and outputs.

One layout per (vehicle, method) fixes the flat vectors every implementation of an observer
exchanges: the state ``x`` (n_x), the measurement ``y`` (n_y = n_q, the coordinates themselves),
the parameter vector ``p`` (n_p: the vehicle's parameters first, then the observer's) and the
output groups. The NumPy oracle (:mod:`modelgen.observers.oracle`) and the generated C read the
same layout, so a mismatch is caught by comparing :meth:`ObserverLayout.layout_hash`.

Naming: a per-coordinate quantity is ``<group>_<coordinate>`` (``alpha_z1``, ``x2_theta``); a
per-input one is ``<group>_<input>`` (``u_front_left``). Scalars carry their own name
(``tau_eq``). The order within a vector is group by group, in the order listed below, and inside a
group the coordinate (or input) order of the vehicle.

This module imports neither SymPy nor CasADi: a layout needs only the vehicle's metadata.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

from modelgen.errors import SpecError
from modelgen.observers.methods import method_spec

if TYPE_CHECKING:
    from modelgen.model.vehicle import VehicleModel

#: Output groups: (name, "u" for per-input or "q" for per-coordinate). The last three are
#: diagnostics.
OUTPUT_GROUPS: tuple[tuple[str, str], ...] = (
    ("zeta", "u"),
    ("u", "u"),
    ("q_hat", "q"),
    ("qd_hat", "q"),
    ("residual", "q"),
    ("w_hat", "q"),
    ("injection", "q"),
)
DIAGNOSTICS = ("residual", "w_hat", "injection")


@dataclass(frozen=True)
class ObserverLayout:
    """Names and order of one observer's flat vectors.

    Attributes
    ----------
    method : str
        One of :data:`METHODS`.
    vehicle : str
        The vehicle's name.
    coordinates, inputs : tuple of str
        The vehicle's coordinates (n_q) and road inputs (n_u).
    state : tuple of str, length n_x
        The method's states, then the tyre-inversion states ``u_<input>``.
    measurement : tuple of str, length n_y = n_q
        The measured coordinates, y = q (m or rad).
    parameters : tuple of str, length n_p
        The vehicle's ``parameter_names`` first, then the observer's parameters.
    n_vehicle_parameters : int
        How many leading entries of ``parameters`` are the vehicle's.
    state_groups, parameter_groups : tuple of (str, int)
        Each group's name and size, in vector order (the vehicle's parameters form the group
        ``"vehicle"``).
    outputs : tuple of (str, tuple of str)
        Output groups in order: zeta (n_u, N), u (n_u, m), q_hat (n_q), qd_hat (n_q), then the
        diagnostics residual (n_q), w_hat (n_q) and injection (n_q).
    """

    method: str
    vehicle: str
    coordinates: tuple[str, ...]
    inputs: tuple[str, ...]
    state: tuple[str, ...]
    measurement: tuple[str, ...]
    parameters: tuple[str, ...]
    n_vehicle_parameters: int
    state_groups: tuple[tuple[str, int], ...]
    parameter_groups: tuple[tuple[str, int], ...]
    outputs: tuple[tuple[str, tuple[str, ...]], ...]

    @property
    def nx(self) -> int:
        """Length of the state vector."""
        return len(self.state)

    @property
    def ny(self) -> int:
        """Length of the measurement vector (n_q)."""
        return len(self.measurement)

    @property
    def np(self) -> int:
        """Length of the parameter vector."""
        return len(self.parameters)

    @property
    def diagnostics(self) -> tuple[str, ...]:
        """Names of the diagnostic outputs (residual, w_hat, injection), in order."""
        return tuple(n for g, names in self.outputs if g in DIAGNOSTICS for n in names)

    def output_names(self, group: str) -> tuple[str, ...]:
        """The names of one output group (``"zeta"``, ``"u"``, ..., ``"injection"``)."""
        for name, names in self.outputs:
            if name == group:
                return names
        raise SpecError(f"no output group {group!r}; valid: {[g for g, _ in self.outputs]}")

    def index(self, name: str, vector: str = "p") -> int:
        """Position of ``name`` in the vector ``vector``.

        Parameters
        ----------
        name : str
        vector : {"p", "x", "y"} or an output group name
            The parameter vector (default), the state, the measurement, or one output group.

        Raises
        ------
        SpecError
            If the vector or the name is unknown; the message lists the valid names.
        """
        names = {"p": self.parameters, "x": self.state, "y": self.measurement}.get(vector)
        if names is None:
            names = self.output_names(vector)
        if name not in names:
            raise SpecError(f"{name!r} is not in {vector!r} of the {self.method} layout for "
                            f"{self.vehicle}; valid: {list(names)}")
        return names.index(name)

    def slices(self, vector: str) -> dict[str, slice]:
        """Slice of each group in the state (``"x"``) or parameter (``"p"``) vector."""
        groups = {"x": self.state_groups, "p": self.parameter_groups}.get(vector)
        if groups is None:
            raise SpecError(f"slices() takes 'x' or 'p', got {vector!r}")
        out: dict[str, slice] = {}
        start = 0
        for group, size in groups:
            out[group] = slice(start, start + size)
            start += size
        return out

    def layout_hash(self) -> str:
        """SHA-256 (hex) of the method, vehicle and every name in order; stable across runs."""
        text = json.dumps(
            {
                "method": self.method,
                "vehicle": self.vehicle,
                "state": self.state,
                "measurement": self.measurement,
                "parameters": self.parameters,
                "outputs": self.outputs,
            },
            separators=(",", ":"),
        )
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


@cache
def observer_layout(model: VehicleModel, method: str) -> ObserverLayout:
    """The layout of observer ``method`` on ``model`` (cached per model and method).

    Parameters
    ----------
    model : VehicleModel
    method : {"smo1", "sta", "hosm", "hosm-model"}

    Raises
    ------
    SpecError
        If the method is unknown or an observer name collides with a vehicle parameter.
    """
    spec = method_spec(method)
    coords, inputs = tuple(model.coordinates), tuple(model.inputs)
    n_q, n_u = len(coords), len(inputs)

    state_groups = tuple((g, n_q) for g in spec.state_blocks) + (("u", n_u),)
    state = tuple(f"{g}_{c}" for g in spec.state_blocks for c in coords)
    state += tuple(f"u_{i}" for i in inputs)

    vehicle_params = tuple(model.parameter_names)
    observer_params: list[str] = []
    parameter_groups: list[tuple[str, int]] = [("vehicle", len(vehicle_params))]
    for gain in spec.gain_blocks + spec.scalars:
        names = [f"{gain}_{c}" for c in coords] if gain in spec.gain_blocks else [gain]
        observer_params += names
        parameter_groups.append((gain, len(names)))
    clash = sorted(set(observer_params) & set(vehicle_params))
    if clash:
        raise SpecError(f"observer parameter(s) {clash} of {method} collide with parameters "
                        f"of the vehicle {model.name}; rename the vehicle's parameters")

    outputs = tuple(
        (g, tuple(f"{g}_{n}" for n in (inputs if kind == "u" else coords)))
        for g, kind in OUTPUT_GROUPS
    )
    return ObserverLayout(
        method=method,
        vehicle=model.name,
        coordinates=coords,
        inputs=inputs,
        state=state,
        measurement=coords,
        parameters=vehicle_params + tuple(observer_params),
        n_vehicle_parameters=len(vehicle_params),
        state_groups=state_groups,
        parameter_groups=tuple(parameter_groups),
        outputs=outputs,
    )
