"""Named, seeded, reproducible scenarios and the drive simulation they run.

``lcpc-plates``  the 2006 experiment: ``full_car`` (passenger), 72 km/h, 1 kHz, 1000 m of
                 ISO 8608 class A road (a test track), a plate 10 mm high and 1.0 m long under
                 the left track at 400 m and one 8 mm high, 1.0 m long under the right at 600 m.
``tractor-roll`` the 2008 case: ``half_tractor`` (tractor), 60 km/h, 1 kHz, 1000 m of class C.
``quarter-car``  ``quarter_car`` (passenger), 72 km/h, 1 kHz, 1000 m of class C.
``semitrailer-roll``  the 2008 paper's future work: the example vehicle file
                 ``tractor_semitrailer`` (a loaded 40 t tractor-semitrailer, built on first use
                 through ``modelgen build``), 60 km/h, 1 kHz, 1000 m of class C.

The same name, seed and sensor suite give bit-identical measurements.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, is_dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import SpecError
from modelgen.model.examples import example_vehicle
from modelgen.model.parameters import ParameterSet
from modelgen.model.perturbation import describe, perturbed
from modelgen.model.vehicle import VehicleModel, as_vehicle
from modelgen.runtime.core import compiled_geometry
from modelgen.world.faults import SensorFaults, apply_faults
from modelgen.world.measurement import Measurement
from modelgen.world.obstacles import Plate, SampledProfile
from modelgen.world.roads import iso8608_road
from modelgen.world.sensors import measure, sensor_suite
from modelgen.world.simulation import integrate
from modelgen.world.speed_profiles import SpeedProfile, drive_samples
from modelgen.world.wheels import vehicle_wheels, wheel_inputs


@dataclass(frozen=True)
class Scenario:
    """A reproducible drive: vehicle, parameters, road, speed, sampling and sensors.

    Attributes
    ----------
    name : str
    vehicle : str
        A built-in vehicle's name or a vehicle file's path.
    params : str
        Parameter set (name or TOML path).
    speed_kmh : float
    rate_hz : float
    length_m : float
        Distance driven by the front axle.
    road_class : str
        ISO 8608 class of the random road.
    obstacles : tuple
        Obstacles on the road (see :mod:`modelgen.world.obstacles`).
    seed : int
        Seeds the road's phases and the sensor noise (noise uses ``seed + 1``).
    sensors : str or path
        A sensor suite's name (``paper``, ``instrumented``, one the vehicle declares) or a
        sensor file (:mod:`modelgen.world.sensors`).
    noise : float or mapping
        A scale factor on the default sigmas, or per-channel sigmas.
    truth_params : str, path or ParameterSet, optional
        The vehicle that drives (default: ``params``). ``params`` stays what the estimators are
        told: the data sheet, while the truth is the vehicle as it is.
    perturb : mapping of group or name pattern to factor
        Applied to the truth's set (:mod:`modelgen.model.perturbation`): ``{"body_mass": 1.2}``.
    faults : SensorFaults, optional
        Bias, drift, saturation, quantization and dropouts (:mod:`modelgen.world.faults`).
    speed_profile : SpeedProfile, optional
        Variable speed (:mod:`modelgen.world.speed_profiles`); ``speed_kmh`` is then only the
        nominal.
    """

    name: str
    vehicle: str
    params: str | None
    speed_kmh: float
    rate_hz: float
    length_m: float
    road_class: str
    obstacles: tuple[Any, ...] = ()
    seed: int = 1
    sensors: str | Path = "paper"
    noise: float | Mapping[str, float] = 1.0
    description: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    truth_params: str | Path | ParameterSet | None = None
    perturb: Mapping[str, float] = field(default_factory=dict)
    faults: SensorFaults | None = None
    speed_profile: SpeedProfile | None = None

    def simulate(self) -> Measurement:
        """Run the truth simulator and the sensors; returns the Measurement (truth attached)."""
        return simulate_drive(self)


SCENARIOS: dict[str, Scenario] = {
    "lcpc-plates": Scenario(
        "lcpc-plates", "full_car", "passenger", 72.0, 1000.0, 1000.0, "A",
        obstacles=(Plate(0.010, 1.0, 400.0, "left"), Plate(0.008, 1.0, 600.0, "right")),
        description="VSD 2006 test track: class A road, 10 mm and 8 mm plates, 72 km/h",
    ),
    "tractor-roll": Scenario(
        "tractor-roll", "half_tractor", "tractor", 60.0, 1000.0, 1000.0, "C",
        description="IJVD 2008 tractor front axle, class C road, 60 km/h",
    ),
    "quarter-car": Scenario(
        "quarter-car", "quarter_car", "passenger", 72.0, 1000.0, 1000.0, "C",
        description="passenger quarter car, class C road, 72 km/h",
    ),
    "semitrailer-roll": Scenario(
        "semitrailer-roll", str(example_vehicle("tractor_semitrailer")), None, 60.0, 1000.0,
        1000.0, "C",
        description="loaded tractor-semitrailer in roll and pitch, class C road, 60 km/h",
    ),
}


def scenario(name: str, seed: int = 1, sensors: str | Path = "paper", **changes: Any
             ) -> Scenario:
    """The named scenario with a seed and a sensor suite (and any other field changed)."""
    if name not in SCENARIOS:
        raise SpecError(f"unknown scenario {name!r}; valid: {', '.join(SCENARIOS)}")
    return replace(SCENARIOS[name], seed=seed, sensors=sensors, **changes)


def obstacle_records(obstacles: Sequence[Any]) -> list[dict[str, Any]]:
    """The discrete obstacles of a road as plain data (``type`` and the fields), for a
    measurement's metadata; sampled profiles are not recorded."""
    return [{"type": type(ob).__name__, **asdict(ob)} for ob in obstacles
            if is_dataclass(ob) and not isinstance(ob, SampledProfile)]


def _parameter_set(model: VehicleModel, params: str | Path | ParameterSet | None
                   ) -> ParameterSet:
    return params if isinstance(params, ParameterSet) else model.load_parameters(params)


def truth_parameters(sc: Scenario, model: VehicleModel) -> ParameterSet:
    """The parameters of the vehicle that drives: ``truth_params`` (else ``params``) with the
    scenario's perturbation applied."""
    base = _parameter_set(model, sc.params if sc.truth_params is None else sc.truth_params)
    return perturbed(base, model.parameters, sc.perturb) if sc.perturb else base


def _parameter_record(told: ParameterSet, truth: ParameterSet, sc: Scenario,
                      speed_parameter: str | None, truth_path: str) -> dict[str, Any]:
    """Metadata naming the set the estimators are to use and the truth's full values (the
    speed parameter set to the drive's)."""
    record: dict[str, Any] = {"params": told.name, "params_file": told.path,
                              "param_values": dict(truth.values)}
    if not Path(told.path).is_file():
        # not reloadable from a file: the estimators read these values
        record["estimator_param_values"] = dict(told.values)
    same = all(truth.values[k] == v for k, v in told.values.items() if k != speed_parameter)
    if not same or sc.truth_params is not None or sc.perturb:
        record["truth_params"] = {"name": truth.name, "path": truth_path,
                                  "perturbation": dict(sc.perturb),
                                  "summary": describe(sc.perturb)}
    return record


def simulate_drive(sc: Scenario, road: Any = None) -> Measurement:
    """Simulate ``sc`` (or drive ``sc``'s vehicle over ``road`` if given)."""
    for field_name in ("speed_kmh", "rate_hz", "length_m"):
        value = getattr(sc, field_name)
        if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
            raise SpecError(f"scenario {sc.name}: {field_name} must be > 0, got {value!r}")
    model = as_vehicle(sc.vehicle)
    suite = sensor_suite(model, sc.sensors)  # an unknown suite fails before simulating
    told = _parameter_set(model, sc.params)
    truth_set = params = truth_parameters(sc, model)
    dt = 1.0 / sc.rate_hz
    if sc.speed_profile is None:
        speed = sc.speed_kmh / 3.6
        n = int(round(sc.length_m / speed * sc.rate_hz)) + 1
        time = np.arange(n) * dt
        speeds = np.full(n, speed)
    else:
        time, speeds = drive_samples(sc.speed_profile, sc.length_m, sc.rate_hz)
        n, speed = time.size, float(np.mean(speeds))
    if model.speed_parameter:
        params = params.replace(**{model.speed_parameter: speed})
    geometry = compiled_geometry(model, params)
    if road is None:
        # The synthesized road repeats every `period` m; make it longer than the drive plus the
        # wheelbase so no wheel sees the repetition.
        period = sc.length_m + 50.0
        road = iso8608_road(sc.road_class, period, seed=sc.seed,
                            track_width=geometry.track_width, obstacles=sc.obstacles)
    u, du = wheel_inputs(road, vehicle_wheels(geometry), time,
                         speed if sc.speed_profile is None else speeds)
    truth = integrate(model, params, u, du, dt)
    channels, sigmas = measure(model, suite, truth, sc.seed + 1, sc.noise, params=params.values)
    meta = {"scenario": sc.name, "seed": sc.seed, "vehicle": model.name, **model.identity(),
            **_parameter_record(told, params, sc, model.speed_parameter, truth_set.path),
            "speed_kmh": sc.speed_kmh if sc.speed_profile is None else 3.6 * speed,
            "rate_hz": sc.rate_hz, "road_class": sc.road_class, "noise_sigma": sigmas,
            "sensors": suite.source or suite.name, "channels": suite.descriptions(),
            "obstacles": obstacle_records(sc.obstacles)}
    if sc.speed_profile is not None:
        meta["speed_profile"] = sc.speed_profile.name
    if sc.faults is not None:
        channels, record = apply_faults(channels, sigmas, time, sc.faults, sc.seed + 2)
        meta.update(record)
    distance = speed * time if sc.speed_profile is None else \
        np.concatenate([[0.0], np.cumsum(0.5 * dt * (speeds[1:] + speeds[:-1]))])
    return Measurement(model.name, suite.name, time, distance, speeds, channels, truth, meta)
