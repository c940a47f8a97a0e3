"""Causal preprocessing: the measured coordinates y from raw channels, sample by sample.

The offline path (:func:`modelgen.estimation.preprocess.measured_coordinates`) removes the
drift of integrated accelerations with zero-phase filters over the whole record, which a
controller cannot run. The causal plan keeps the offline plan's channels and least-squares
matrix G (y = G b, :class:`~modelgen.estimation.preprocess.Reconstruction`) and replaces the
zero-phase filtering by its causal counterpart, per integrated channel:

    trapezoidal integration -> 2nd-order high-pass -> trapezoidal integration -> the same
    high-pass

from rest (integrators and filters start at 0), with the cut-off fixed at export time:
f_c = v_min / longest_wave (Hz), so waves up to ``longest_wave`` m are kept at every speed of
the range (at higher speeds longer waves pass too). The causal high-pass leads in phase at
long waves, which the zero-phase filter does not: the price of running on the vehicle.

The high-pass is a state-variable filter (Chamberlin's: low += f band; high = x - low -
q band; band += f high; f = 2 sin(pi f_c / f_s), q = sqrt 2 for the Butterworth damping), not
a direct-form biquad: at f_c / f_s = 2e-5 a biquad's coefficients sit within 1e-4 of 1 and in
float its poles and its round-off noise (gain ~ (f_s / f_c)^2) make it useless, while the
state-variable form's coefficients are f and q themselves. The mirror filters with the same
filter's transfer function in double precision.

Supported: direct suites (every coordinate a channel of its own, the ``paper`` suites: y is the
channels as they are) and suites whose coordinates are linear combinations of displacements,
deflections and (integrated) accelerations. Not supported causally (a SpecError says so):
coordinates reconstructed through the zero dynamics, and channels a logger pre-filtered (the
offline path undoes their phase backward in time).

This module is the Python mirror of the package's C (``mg_<vehicle>_<observer>.c``): the same
plan, filters and order of operations, in double precision.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError
from modelgen.estimation.preprocess import DEFAULT_LONGEST_WAVE, Reconstruction, reconstruction
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CausalPlan:
    """How the package forms y from its input channels.

    Attributes
    ----------
    channels : tuple of str
        The input channels, in the order of the step's ``y`` argument.
    integrated : tuple of bool
        Whether each channel is an acceleration integrated twice.
    G : ndarray (n_q, n_channels)
        y = G b; None when every coordinate is a channel of its own (y = b).
    svf : (float, float) or None
        The high-pass's (f, q) (module doc); None without integrated channels.
    cutoff_hz : float or None
    """

    channels: tuple[str, ...]
    integrated: tuple[bool, ...]
    G: Array | None
    svf: tuple[float, float] | None
    cutoff_hz: float | None

    @property
    def direct(self) -> bool:
        return self.G is None


def causal_plan(meas: Any, model: VehicleModel, params: ParameterSet, reference_speed: float,
                min_speed: float, longest_wave_m: float = DEFAULT_LONGEST_WAVE) -> CausalPlan:
    """The causal plan for the channels of ``meas`` (a Measurement or one of the same suite).

    Parameters
    ----------
    reference_speed : float
        Speed (m/s) the least-squares weights are computed at (an integrated channel's noise
        depends on the speed; the package holds one matrix).
    min_speed : float
        The lowest speed of the range (m/s): sets the high-pass cut-off.
    """
    n = len(meas.speed)
    plan: Reconstruction = reconstruction(
        replace(meas, speed=np.full(n, float(reference_speed))), model, params)
    if plan.dynamic is not None:
        names = [model.coordinates[i] for i in plan.dynamic.unknown]
        raise SpecError(f"the channels {', '.join(plan.channels)} leave {', '.join(names)} to "
                        "the zero dynamics, which the ECU export does not reconstruct; add a "
                        "channel that measures them (modelgen check lists which)")
    if plan.prefiltered:
        raise SpecError(f"channels {', '.join(sorted(plan.prefiltered))} were pre-filtered by "
                        "the logger (their sensor file's prefilter); the causal chain reads "
                        "unfiltered channels only (undoing a filter's phase looks ahead): "
                        "estimate offline, or log the channels unfiltered")
    if plan.direct:
        return CausalPlan(plan.channels, plan.integrated, None, None, None)
    svf = cutoff = None
    if any(plan.integrated):
        cutoff = float(min_speed) / float(longest_wave_m)
        svf = (2.0 * float(np.sin(np.pi * cutoff * meas.dt)), float(np.sqrt(2.0)))
    return CausalPlan(plan.channels, plan.integrated, np.array(plan.G), svf, cutoff)


def svf_transfer(f: float, q: float) -> tuple[Array, Array]:
    """(b, a) of the state-variable high-pass (module doc), from its state space
    s_k = A s_(k-1) + B x_k, y_k = C s_(k-1) + x_k with s = (low, band)."""
    from scipy.signal import ss2tf

    A = np.array([[1.0, f], [-f, 1.0 - f * (f + q)]])
    # y_k = x_k - low_k - q band_(k-1), low_k = low_(k-1) + f band_(k-1)
    C = np.array([[-1.0, -(f + q)]])
    # the state update sees x_k through band_k = band + f y_k
    B = np.array([[0.0], [f]])
    b, a = ss2tf(A, B, C, np.array([[1.0]]))
    return np.asarray(b[0], float), np.asarray(a, float)


def causal_coordinates(plan: CausalPlan, channels: Array, dt: float) -> Array:
    """y (N, n_q) from the input channels (N, n_channels), causally (module doc)."""
    return CausalChain(plan, dt).feed(channels)


class CausalChain:
    """The causal preprocessing with its state, fed in consecutive pieces: a piece at a time
    gives the bits of one call over the whole (the filters carry their states over)."""

    def __init__(self, plan: CausalPlan, dt: float) -> None:
        self.plan, self.dt = plan, float(dt)
        if plan.svf is not None:
            self.num, self.den = svf_transfer(*plan.svf)
        n = len(self.num) - 1 if plan.svf is not None else 0
        # per integrated channel: [previous input, running sum, filter state] twice
        self.state = {k: [[None, 0.0, np.zeros(n)], [None, 0.0, np.zeros(n)]]
                      for k, flag in enumerate(plan.integrated) if flag and not plan.direct}

    def feed(self, channels: Array) -> Array:
        """y (n, n_q) of the next n samples of the input channels (n, n_channels)."""
        from scipy.signal import lfilter

        b = np.array(channels, dtype=np.float64)
        if self.plan.direct:
            return b
        for k, stages in self.state.items():
            v = b[:, k]
            for stage in stages:
                v, stage[2] = lfilter(self.num, self.den, self._trapezoid(stage, v),
                                      zi=stage[2])
            b[:, k] = v
        return b @ self.plan.G.T  # type: ignore[union-attr]

    def _trapezoid(self, stage: list[Any], a: Array) -> Array:
        """Running trapezoidal integral from 0 (sequential sums, as the package accumulates)."""
        prev = a[0] if stage[0] is None else stage[0]
        steps = 0.5 * self.dt * (a + np.concatenate([[prev], a[:-1]]))
        if stage[0] is None:
            steps[0] = 0.0
        out = np.cumsum(np.concatenate([[stage[1]], steps]))[1:]
        stage[0], stage[1] = a[-1], out[-1]
        return out


def channel_matrix(meas: Any, plan: CausalPlan) -> Array:
    """The plan's input channels of a measurement as (N, n_channels)."""
    missing = [c for c in plan.channels if c not in meas.channels]
    if missing:
        raise SpecError(f"the measurement lacks channels {', '.join(missing)} the exported "
                        f"plan reads (it has {', '.join(meas.channels)})")
    return np.column_stack([np.asarray(meas.channels[c], dtype=np.float64)
                            for c in plan.channels])
