"""The ECU's pipeline in Python: causal preprocessing, the gain schedule, the observer.

``modelgen estimate --causal`` runs this: what the exported package computes on the vehicle,
with the compiled core of the package's precision in place of the package's own C (the
package's core is the same step function with the vehicle's parameters baked in, so the two
agree to float rounding, not bit for bit; the export measures the difference).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from modelgen.ecu.bridging import GapCounts, causal_gap_plan, prediction_matrix
from modelgen.ecu.causal import CausalChain, CausalPlan, causal_plan, channel_matrix
from modelgen.ecu.schedule import (
    DEFAULT_RANGE_KMH,
    DEFAULT_STEP_KMH,
    GainSchedule,
    design_schedule,
    held_speeds,
    node_speeds,
    schedule_vector,
)
from modelgen.estimation.preprocess import DEFAULT_LONGEST_WAVE


@dataclass(frozen=True)
class EcuConfig:
    """What an export fixes beyond the observer: the speed range and its nodes (km/h) and the
    longest wave the causal high-pass keeps (m)."""

    speed_range_kmh: tuple[float, float] = DEFAULT_RANGE_KMH
    speed_step_kmh: float = DEFAULT_STEP_KMH
    longest_wave_m: float = DEFAULT_LONGEST_WAVE

    @property
    def reference_speed(self) -> float:
        """The speed (m/s) the least-squares weights are computed at: the range's middle."""
        return 0.5 * sum(self.speed_range_kmh) / 3.6

    @property
    def min_speed(self) -> float:
        return self.speed_range_kmh[0] / 3.6


def pipeline(observer: Any, meas: Any, config: EcuConfig) -> tuple[CausalPlan, GainSchedule]:
    """The causal plan and the gain schedule an export of ``observer`` uses at ``meas``'s
    sample time (the channels of ``meas`` name the suite)."""
    plan = causal_plan(meas, observer.model, observer.params, config.reference_speed,
                       config.min_speed, config.longest_wave_m)
    schedule = design_schedule(observer, meas.dt,
                               node_speeds(config.speed_range_kmh, config.speed_step_kmh))
    return plan, schedule


def causal_estimate(observer: Any, meas: Any, config: EcuConfig | None = None,
                    check: bool = True) -> Any:
    """The estimate the exported package makes of ``meas`` (an Estimate; its provenance's
    design records the schedule and the plan)."""
    config = config or EcuConfig()
    if meas.vehicle != observer.model.name:
        from modelgen.errors import DataError

        raise DataError(f"measurement is of vehicle {meas.vehicle!r}, the observer of "
                        f"{observer.model.name!r}")
    meas.validate(gaps=True)
    plan, schedule = pipeline(observer, meas, config)
    B = channel_matrix(meas, plan)
    if np.isfinite(B).all():
        gaps, first, segments = None, 0, [(0, len(B))]
    else:
        gaps, first = causal_gap_plan(plan, B, observer.layout.ny, GapCounts.at(meas.dt))
        ends = [*gaps.restarts[1 if first > 0 else 0:], len(B)]
        segments = list(zip([first, *ends[:-1]], ends, strict=True))
        A = prediction_matrix(observer, meas.dt, config.reference_speed)
    n_out = sum(len(names) for _, names in observer.layout.outputs)
    # the samples before the first complete one are skipped: state and outputs 0
    states = [np.zeros((first, observer.layout.nx))]
    outs = [np.zeros((first, n_out))]
    clamped_any = False
    for lo, hi in segments:
        # a restart starts the preprocessing from rest and the schedule at its speed
        chain = CausalChain(plan, meas.dt)
        missing = None if gaps is None else gaps.missing[lo:hi]
        held = held_speeds(meas.speed[lo:hi])
        cuts = {0, len(held), *(np.flatnonzero(np.diff(held) != 0) + 1)}
        if missing is not None:
            rows = np.flatnonzero(~np.isfinite(B[lo:hi]).all(axis=1))
            cuts |= {*rows, *(rows + 1)}
        cuts = sorted(c for c in cuts if c <= len(held))
        x0 = None
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            s, clamped = schedule_vector(schedule, float(held[a]))
            clamped_any |= clamped
            gains = dict(zip(schedule.names, (float(g) for g in s[1:]), strict=True))
            p = observer.parameter_vector(gains, float(s[0]))
            raw = B[lo + a:lo + b]
            bridged = missing is not None and not np.isfinite(raw).all()
            if bridged:
                raw = np.where(np.isfinite(raw), raw, 0.0)  # the package's substitute
            y = chain.feed(raw)
            if bridged:
                y[0, missing[a]] = (A @ x0)[missing[a]]
            X, OUT = observer.run_arrays(y, p, meas.dt, x0)
            x0 = X[-1]
            states.append(X)
            outs.append(OUT)
    design = {"gains": gains, "dt": float(meas.dt), "speed_mps": float(held[-1]),
              "road_class": observer.road_class, "margin": observer.margin,
              "source": "schedule", "causal": True,
              "schedule_kmh": [float(v * 3.6) for v in schedule.speeds],
              "speed_clamped": clamped_any,
              "highpass_hz": plan.cutoff_hz}
    sensors = {"verdict": "causal", "channels": list(plan.channels)}
    # causal: the package cannot look ahead, its estimate keeps the observer's latency
    est = observer._estimate(meas, np.vstack(states), np.vstack(outs), check, design,
                             sensors, gaps, align=False)
    if gaps is not None:
        est.metadata["gaps"]["bridge"] = "predict"
    return est
