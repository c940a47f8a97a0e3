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

from modelgen.ecu.causal import CausalPlan, causal_coordinates, causal_plan, channel_matrix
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
    meas.validate()
    plan, schedule = pipeline(observer, meas, config)
    Y = causal_coordinates(plan, channel_matrix(meas, plan), meas.dt)
    held = held_speeds(meas.speed)
    x0 = None
    states, outs = [], []
    starts = [0, *np.flatnonzero(np.diff(held) != 0) + 1, len(held)]
    clamped_any = False
    for a, b in zip(starts[:-1], starts[1:], strict=True):
        s, clamped = schedule_vector(schedule, float(held[a]))
        clamped_any |= clamped
        gains = dict(zip(schedule.names, (float(g) for g in s[1:]), strict=True))
        p = observer.parameter_vector(gains, float(s[0]))
        X, OUT = observer.run_arrays(Y[a:b], p, meas.dt, x0)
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
    return observer._estimate(meas, np.vstack(states), np.vstack(outs), check, design,
                              sensors)
