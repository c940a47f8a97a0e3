"""Estimate: what an observer reconstructs from a measurement, one row per sample."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError
from modelgen.observers.layout import ObserverLayout

Array = NDArray[np.float64]


@dataclass
class Estimate:
    """What an observer reconstructs from a measurement, one row per sample.

    Attributes
    ----------
    vehicle, method, scheme : str
    time : ndarray, (N,)  s
    distance : ndarray, (N,)  m (front axle)
    states : ndarray, (N, n_x)
        The observer state after each sample (layout: ``layout.state``).
    zeta : ndarray, (N, n_u)
        Unknown input zeta = C u + D u' per tyre (N).
    u : ndarray, (N, n_u)
        Road height under each tyre (m), in the vehicle's input order.
    q_hat, qd_hat : ndarray, (N, n_q)
        Estimated coordinates and rates.
    diagnostics : dict of str to ndarray (N, n_q)
        ``residual`` (y - q_hat), ``w_hat`` (estimate of G zeta), ``injection``.
    layout : ObserverLayout
    inputs : tuple of str
    metadata : dict
    valid : ndarray (N,) bool or None
        False where the measurement had a gap (or the observer settled after a restart,
        :mod:`modelgen.estimation.gaps`); ``u`` there is interpolated. None: every sample is.
    """

    vehicle: str
    method: str
    scheme: str
    time: Array
    distance: Array
    states: Array
    zeta: Array
    u: Array
    q_hat: Array
    qd_hat: Array
    diagnostics: dict[str, Array]
    layout: ObserverLayout
    inputs: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)
    valid: NDArray[np.bool_] | None = None

    @property
    def final_state(self) -> Array:
        """The state after the last sample: pass as ``x0`` to continue a stream."""
        return self.states[-1].copy()

    def road(self, name: str) -> Array:
        """The road height (m) under the tyre ``name``."""
        if name not in self.inputs:
            raise SpecError(f"no road input {name!r}; valid: {', '.join(self.inputs)}")
        return self.u[:, self.inputs.index(name)]
