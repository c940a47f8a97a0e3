"""The compiled core from Python: :class:`Observer` runs a generated observer over a measurement.

``Observer(vehicle, method, scheme, gains, params)`` picks the generated step function
``<vehicle>/<method>/<scheme>/<variant>`` in the vehicle's compiled core, checks its layout hash
and dimensions against :func:`modelgen.observers.layout.observer_layout`, builds the flat
parameter vector (vehicle parameters, then gains) and runs whole measurement arrays in one C
call, under the run-loop policy of :mod:`modelgen.observers.policy`.
:meth:`Observer.run_oracle` runs the NumPy oracle on the same inputs.

Runtime path: imports neither SymPy nor CasADi (the oracle does, through the model).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen import __version__
from modelgen.errors import CoreError, DataError, SpecError
from modelgen.estimation.estimate import Estimate
from modelgen.estimation.gain_design import design_bounds
from modelgen.estimation.gaps import (
    BRIDGES,
    DEFAULT_MAX_GAP_S,
    RECOVER_S,
    GapPlan,
    gap_plan,
    prediction,
    run_bridged,
    standstill_marked,
)
from modelgen.estimation.latency import advance_stream, advanced, aligned, latency_s
from modelgen.estimation.noise import estimated_sigmas
from modelgen.estimation.preprocess import checked_plan, measured_coordinates
from modelgen.estimation.track_fill import track_filled
from modelgen.metrics.iso8608 import ROAD_CLASSES
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel, as_vehicle
from modelgen.observers.gains import DEFAULT_MARGIN, auto_gains, check_gains, paper_gains
from modelgen.observers.layout import observer_layout
from modelgen.observers.methods import (
    Method,
    Precision,
    Scheme,
    check_method,
    check_precision,
    check_scheme,
)
from modelgen.observers.policy import (
    DIVERGENCE_BOUND,
    check_divergence,
    check_measurements,
    initial_state,
)
from modelgen.runtime.aligned import aligned_empty
from modelgen.runtime.core import compiled_geometry, compiled_linear_model, core_for
from modelgen.world.measurement import Measurement

Array = NDArray[np.float64]
Progress = Callable[[int], object]
#: Samples per call of the compiled core when a run reports progress (chunked runs are
#: bit-identical to one call).
PROGRESS_CHUNK = 200_000
#: A lanes group runs in lanes when its drives fill at least this share of it (their samples
#: over L times the longest), else drive by drive: a lane costs about half a scalar sample
#: when every state and output is written (``modelgen bench speed``), so below half full the
#: padding costs more than the lanes save.
LANES_MIN_FILL = 0.5


def variant_name(precision: str, baked: bool) -> str:
    """The generated variant's name in the core: ``f64``, ``f32`` or ``f64-baked``."""
    return f"{precision}-baked" if baked else precision


def _rounded(est: Estimate) -> Estimate:
    """``est`` with every array of values rounded to float32 (:meth:`Observer.run_many` with
    ``dtype=numpy.float32``, for the drives the scalar core runs)."""
    def f32(a: Array) -> NDArray[np.float32]:
        return a.astype(np.float32)

    return replace(est, states=f32(est.states), zeta=f32(est.zeta), u=f32(est.u),
                   q_hat=f32(est.q_hat), qd_hat=f32(est.qd_hat),
                   diagnostics={k: f32(v) for k, v in est.diagnostics.items()})


class Observer:
    """A sliding-mode observer of one vehicle, run by the compiled core.

    Parameters
    ----------
    vehicle : str, path or VehicleModel
        A built-in vehicle's name, a vehicle file (``.py``), or a loaded model.
    method : {"smo1", "sta", "hosm", "hosm-model"}
    scheme : {"explicit", "implicit"}
    gains : "auto", "paper" or mapping
        ``auto`` designs them from physics (:mod:`modelgen.estimation.gain_design`) at the
        drive's speed and sample time; ``paper`` takes the seed papers' literal values; a
        mapping gives them by layout name (e.g. ``{"alpha_z1": 300.0, ...}``): a complete one
        is used as it is, the missing ones of a partial one come from ``auto``.
    params : str, path or ParameterSet, optional
        The vehicle's parameter set (default: its default set). A speed parameter of the vehicle
        (``Parameter(role="speed")``) is set to each drive's mean speed.
    precision : {"f64", "f32"}
        The arithmetic of the generated variant: double, or float as on an ECU.
    baked : bool
        Run the variant with the vehicle's default parameter set compiled in as constants (then
        ``params`` must be that set, and ``p`` holds only the gains).
    dt, speed : float, optional
        Sample time (s) and forward speed (m/s) to design the gains for now; without them each
        run designs the gains for its own drive. Either way the design is in the estimate's
        metadata.
    road_class : str
        ISO 8608 class (A-H) the automatic gains are designed for.
    margin : float
        Safety factor (>= 1) of the automatic gains.
    max_gap_s : float
        Gaps (NaN runs in y) up to this long are bridged; after a longer one the observer
        restarts (:mod:`modelgen.estimation.gaps`).
    bridge : {"interpolate", "predict"}
        How :meth:`run` bridges a gap: interpolated between the samples either side (offline;
        the bridged samples' road then comes from the same-track wheel of the other axle
        where there is one, :mod:`modelgen.estimation.track_fill`), or the observer's own
        prediction (causal; :meth:`stream` always predicts).
    noise : {"design", "measured"}
        The noise the automatic switching gains cover when they are designed per drive: the
        design noise (the paper suite's sigmas; the default), or the noise of the drive's y,
        estimated from the data (:mod:`modelgen.estimation.noise`; on noisy drives the better
        gains). ``measured`` makes a run's design depend on the whole drive, so :meth:`stream`
        (which designs from its first piece) and piecewise batch runs then differ from
        :meth:`run`; ``design`` keeps them bit-identical.
    align : bool
        Remove the observer's known latency from the road estimate (u and zeta advanced by
        tau_eq for smo1 and sta, :mod:`modelgen.estimation.latency`): the default for these
        offline estimates, where the whole recording is known (lcpc-plates: smo1-implicit
        0.286 -> 0.094 mm). False keeps the causal estimate (what the compiled step outputs
        sample by sample, and the ECU).

    Raises
    ------
    SpecError
        For any option that is not valid, naming it and what would be.
    """

    def __init__(self, vehicle: str | Path | VehicleModel, method: Method = "sta",
                 scheme: Scheme = "implicit", gains: str | Mapping[str, float] = "auto",
                 params: str | Path | ParameterSet | None = None, *,
                 precision: Precision = "f64", baked: bool = False, dt: float | None = None,
                 speed: float | None = None, road_class: str = "C",
                 margin: float = DEFAULT_MARGIN, max_gap_s: float = DEFAULT_MAX_GAP_S,
                 bridge: str = "interpolate", noise: str = "design", align: bool = True
                 ) -> None:
        self.method, self.scheme = check_method(method), check_scheme(scheme)
        self.precision = check_precision(precision)
        if not isinstance(baked, bool):
            raise SpecError(f"baked must be True or False, got {baked!r}")
        if not (isinstance(gains, Mapping) or gains in ("auto", "paper")):
            raise SpecError(f"gains must be 'auto', 'paper' or a mapping of gain names to "
                            f"values, got {gains!r}")
        if not (isinstance(road_class, str) and road_class.upper() in tuple(ROAD_CLASSES)):
            raise SpecError(f"road_class must be an ISO 8608 class A-H, got {road_class!r}")
        if isinstance(margin, bool) or not isinstance(margin, int | float) or \
                not (math.isfinite(margin) and margin >= 1.0):
            raise SpecError(f"margin must be a number >= 1, got {margin!r}")
        if isinstance(max_gap_s, bool) or not isinstance(max_gap_s, int | float) or \
                not (math.isfinite(max_gap_s) and max_gap_s >= 0):
            raise SpecError(f"max_gap_s must be a number >= 0 s, got {max_gap_s!r}")
        self.max_gap_s = float(max_gap_s)
        if bridge not in BRIDGES:
            raise SpecError(f"bridge must be one of {', '.join(BRIDGES)}, got {bridge!r}")
        self.bridge = bridge
        if noise not in ("measured", "design"):
            raise SpecError(f"noise must be 'measured' or 'design', got {noise!r}")
        self.noise = noise
        if not isinstance(align, bool):
            raise SpecError(f"align must be True or False, got {align!r}")
        self.align = align
        if params is not None and not isinstance(params, str | Path | ParameterSet):
            raise SpecError(f"params must be a parameter set name, a TOML path or a "
                            f"ParameterSet, got {params!r}")
        self.model = as_vehicle(vehicle)
        self.baked = baked
        self.params = params if isinstance(params, ParameterSet) else \
            self.model.load_parameters(params)
        self.gains_spec, self.road_class, self.margin = gains, road_class.upper(), float(margin)
        self.layout = observer_layout(self.model, self.method)
        self._gain_names = self.layout.parameters[self.layout.n_vehicle_parameters:]
        if isinstance(gains, Mapping):
            check_gains(gains, self._gain_names)
        self.core_name = (f"{self.model.name}/{self.method}/{self.scheme}/"
                          f"{variant_name(self.precision, baked)}")
        self.core = core_for(self.model, self.params)
        try:
            info = self.core.info(self.core_name)
        except ValueError as exc:
            raise CoreError(f"the compiled core has no {self.core_name}: {exc}") from None
        if info["layout_hash"] != self.layout.layout_hash() or info["nx"] != self.layout.nx:
            raise CoreError(f"compiled core {self.core_name} does not match this package's "
                            "layout (stale build): rebuild with `pip install .`")
        if baked:
            default = self.model.load_parameters()
            if self.params.values != default.values:
                raise SpecError(f"baked=True runs the variant with the parameter set "
                                f"{default.name!r} compiled in; use baked=False for "
                                f"{self.params.name!r}")
        self.linear, self.static_loads = compiled_linear_model(self.model, self.params)
        self._design: dict[str, Any] | None = None
        if (dt is None) != (speed is None):
            raise SpecError("give both dt (s) and speed (m/s) to design the gains now, or "
                            "neither to design them for each drive")
        if dt is not None:
            self._design = self.design(float(dt), float(speed))  # type: ignore[arg-type]

    def __repr__(self) -> str:
        return f"Observer({self.model.name!r}, {self.method!r}, {self.scheme!r})"

    # -------------------------------------------------------------- design
    def drive_parameters(self, speed: float) -> ParameterSet:
        """The parameter set at a drive's mean speed (m/s): the vehicle's speed parameter set."""
        role = self.model.speed_parameter
        if role is None or self.params.sources.get(role) == "override":
            return self.params
        return self.params.replace(**{role: speed})

    def design(self, dt: float, speed: float, noise_sigma: Array | None = None
               ) -> dict[str, Any]:
        """The gains (layout names -> SI values) and how they were obtained, for a sample time
        ``dt`` (s) and a speed (m/s); does not change which design :meth:`run` uses.

        ``noise_sigma`` (n_q,) is the measurement noise per coordinate (m or rad) the automatic
        switching gains must cover (default: the design noise of
        :mod:`modelgen.estimation.gain_design`); :meth:`run` passes the noise it estimates
        from the drive (:mod:`modelgen.estimation.noise`). The equivalent-value filter's tau_eq
        stays designed for the stated sensor noise: it is a trade-off on the nominal sensor,
        while the gains are a bound the actual noise must not exceed.

        Returns
        -------
        dict
            ``gains`` (dict), ``dt``, ``speed_mps``, ``road_class``, ``margin``, ``source``
            (``auto``, ``paper``, ``manual`` or ``auto+manual``) and ``noise_sigma`` (per
            coordinate, with ``noise_source``: ``measured`` or ``design``).
        """
        for name, value in (("dt", dt), ("speed", speed)):
            if not (math.isfinite(value) and value > 0):
                raise SpecError(f"{name} must be a positive number, got {value!r}")
        coords = self.model.coordinates
        spec = self.gains_spec
        manual = dict(spec) if isinstance(spec, Mapping) else {}
        if spec == "paper":
            gains, source = paper_gains(self.method, coords, dt), "paper"
        elif set(manual) == set(self._gain_names):
            gains, source = {}, "manual"
        else:
            values = self.drive_parameters(speed).values
            bounds = design_bounds(self.model, values, dt, speed, self.road_class)
            if noise_sigma is not None:
                bounds = {**bounds, "noise": np.asarray(noise_sigma, dtype=np.float64)}
            gains = auto_gains(self.method, coords, bounds, dt, self.margin)
            source = "auto+manual" if manual else "auto"
        gains.update({k: float(v) for k, v in manual.items()})
        check_gains(gains, self._gain_names)
        out = {"gains": {n: float(gains[n]) for n in self._gain_names}, "dt": float(dt),
               "speed_mps": float(speed), "road_class": self.road_class,
               "margin": self.margin, "source": source}
        if noise_sigma is not None:
            out["noise_sigma"] = {c: float(v) for c, v in zip(coords, noise_sigma, strict=True)}
            out["noise_source"] = "measured"
        return out

    def parameter_vector(self, gains: Mapping[str, float], speed: float) -> Array:
        """The flat p (n_p,) of the generated function: vehicle parameters (at ``speed``, m/s),
        then the gains in layout order; only the gains for a baked variant."""
        observer = [float(gains[n]) for n in self._gain_names]
        if self.baked:
            return np.array(observer, dtype=np.float64)
        vehicle = self.model.parameter_vector(self.drive_parameters(speed))
        return np.concatenate([vehicle, observer])

    def _design_for(self, measurement: Measurement, Y: Array | None = None) -> dict[str, Any]:
        """The design a run of ``measurement`` uses: the one made at construction, else one
        for the drive's dt and mean speed, with the noise estimated from its y when given."""
        if self._design is not None:
            return self._design
        sigma = None if Y is None or self.noise != "measured" else estimated_sigmas(Y)
        return self.design(measurement.dt, float(np.mean(measurement.speed)), sigma)

    def _sample_time(self, measurement: Measurement, design: Mapping[str, Any]) -> float:
        """The dt a run uses: the design's, which the drive's sampling must match (within
        1e-6), so that pieces of one drive (whose time columns give last-bit different steps)
        run with the same bits as the whole."""
        dt = measurement.dt
        if not abs(dt - design["dt"]) <= 1e-6 * design["dt"]:
            raise DataError(f"the drive is sampled every {dt:.9g} s, the observer's gains were "
                            f"designed for {design['dt']:.9g} s; design them for this drive "
                            "(an Observer without dt and speed designs per drive)")
        return float(design["dt"])

    # -------------------------------------------------------------- inputs
    def measured(self, measurement: Measurement) -> Array:
        """The observer's measurement y (N, n_q) from the channels
        (:mod:`modelgen.estimation.preprocess`)."""
        return self._measured(measurement)[0]

    def _measured(self, measurement: Measurement) -> tuple[Array, dict[str, Any]]:
        """y and the sensor check's record (a DataError when the channels cannot recover the
        road: the check's verdict ``no``)."""
        if measurement.vehicle != self.model.name:
            raise DataError(f"measurement is of vehicle {measurement.vehicle!r}, the observer "
                            f"of {self.model.name!r}")
        measurement.validate(gaps=True)
        plan, record = checked_plan(measurement, self.model, self.params)
        Y = measured_coordinates(measurement, self.model, self.params, plan=plan,
                                 record=record)
        return np.ascontiguousarray(Y, dtype=np.float64), record

    def initial_state(self, y0: Array) -> Array:
        """x0 (n_x,) for a run starting at y0 (:func:`modelgen.observers.policy.initial_state`)."""
        return initial_state(self.layout, y0)

    # -------------------------------------------------------------- running
    def run_arrays(self, Y: Array, p: Array, dt: float, x0: Array | None = None
                   ) -> tuple[Array, Array]:
        """Run the compiled core: states (N, n_x) and outputs (N, n_out) for Y (N, n_q).

        ``x0`` continues a run (the last state of a previous call); the default starts one.
        Row k of the states is the state after sample k (:mod:`modelgen.observers.policy`).
        """
        Y = check_measurements(self.layout, Y)
        x0 = self.initial_state(Y[0]) if x0 is None else np.ascontiguousarray(x0, np.float64)
        n_out = sum(len(names) for _, names in self.layout.outputs)
        X = np.empty((Y.shape[0], self.layout.nx))
        OUT = np.empty((Y.shape[0], n_out))
        self.core.run(self.core_name, x0, Y, np.ascontiguousarray(p, np.float64), float(dt), X,
                      OUT)
        return X, OUT

    def run(self, measurement: Measurement, x0: Array | None = None, check: bool = True,
            progress: Progress | None = None) -> Estimate:
        """Estimate the road under each tyre from a measurement with the compiled core.

        Parameters
        ----------
        measurement : Measurement
        x0 : ndarray (n_x,), optional
            Continue from this state (an earlier estimate's ``final_state``): with the gains
            designed at construction (``dt`` and ``speed`` given) and ``align=False``, a drive
            cut in consecutive pieces gives, piece by piece, the bits of one run over the
            whole (an aligned estimate looks ahead across the cut: use :meth:`stream`).
        check : bool
            Raise DivergenceError when the residual leaves
            :data:`~modelgen.observers.policy.DIVERGENCE_BOUND` or a state is not finite.
        progress : callable, optional
            Called with the number of samples done after each chunk of
            :data:`PROGRESS_CHUNK` samples (the result is bit-identical to one call).
        """
        Y, sensors = self._measured(measurement)
        design = self._design_for(measurement, Y)
        p = self.parameter_vector(design["gains"], design["speed_mps"])
        dt = self._sample_time(measurement, design)
        if np.isnan(Y).any():
            gaps = self._gap_plan(Y, dt, self.bridge)
            X, OUT = run_bridged(lambda Yc, x: self.run_arrays(Yc, p, dt, x),
                                 self.initial_state, self._predictor(design, dt), Y, gaps, x0,
                                 self.bridge)
            return self._estimate(measurement, X, OUT, check, design, sensors, gaps,
                                  fill=self.bridge == "interpolate")
        if progress is None:
            X, OUT = self.run_arrays(Y, p, dt, x0)
        else:
            states, outs = [], []
            for start in range(0, len(Y), PROGRESS_CHUNK):
                X, OUT = self.run_arrays(Y[start:start + PROGRESS_CHUNK], p, dt, x0)
                x0 = X[-1]
                states.append(X)
                outs.append(OUT)
                progress(start + len(X))
            X, OUT = np.vstack(states), np.vstack(outs)
        return self._estimate(measurement, X, OUT, check, design, sensors)

    def run_many(self, measurements: Sequence[Measurement], check: bool = True,
                 dtype: Any = np.float64) -> list[Estimate]:
        """Estimate several drives at once with the core's SIMD lanes (one drive per lane).

        Each drive is prepared as :meth:`run` prepares it (its measured coordinates, its own
        gain design unless the observer was built with ``dt`` and ``speed``, its start state).
        The drives, longest first, then run ``info(...)['lanes']`` at a time: a lanes group
        is as long as its longest drive and a shorter drive's lane is padded with its last
        sample after its end (the padding is computed and dropped; lanes do not mix). A group
        whose drives would fill less than :data:`LANES_MIN_FILL` of it (one drive, or a long
        drive among short ones) runs drive by drive on the scalar core, and so does a drive
        with gaps (NaN in y: :meth:`run` bridges them). Every estimate equals :meth:`run` on
        its drive bit for bit.

        Parameters
        ----------
        measurements : sequence of Measurement
            Drives of this observer's vehicle, any lengths.
        check : bool
            As for :meth:`run`, per drive.
        dtype : numpy.float64 or numpy.float32
            The estimates' arrays of values (time and distance stay float64, as the
            measurement's). float32 (an observer built with ``precision="f32"``
            only) runs the lanes' all-float build over float32 arrays end to end: no
            conversion and half the memory traffic, about 1.8x faster in the cache
            (benchmarks/README.md). Its estimates equal :meth:`run`'s rounded to float32
            (``.astype(np.float32)``), bit for bit: the states and raw outputs are the float
            core's own values, and the latency is removed in double and rounded once.

        Returns
        -------
        list of Estimate
            In the order given. The arrays of the drives run in lanes are strided views into
            one block per group, in the lanes layout (no copy per drive).
        """
        single = self._single(dtype)
        lanes = int(self.core.info(self.core_name).get("lanes") or 0)
        keep = _rounded if single else (lambda est: est)
        if not lanes:
            return [keep(self.run(m, check=check)) for m in measurements]
        out: list[Estimate | None] = [None] * len(measurements)
        prepared = self._prepare_drives(measurements, out, check, keep)
        for group, in_lanes in self._lane_groups(prepared, lanes):
            if in_lanes:
                runs = self._run_lanes([prepared[i] for i in group], lanes, single=single)
            else:
                runs = [self.run_arrays(prepared[i][0], prepared[i][3], prepared[i][4])
                        for i in group]
            for i, (X, OUT) in zip(group, runs, strict=True):
                _, sensors, design, _, _ = prepared[i]
                est = self._estimate(measurements[i], X, OUT, check, design, sensors)
                out[i] = est if in_lanes else keep(est)
        return out  # type: ignore[return-value]

    def _single(self, dtype: Any) -> bool:
        """Whether ``dtype`` asks for float32 arrays (:meth:`run_many`); SpecError for a
        dtype other than float64 and float32, or float32 of a double observer."""
        try:
            kind = np.dtype(dtype)
        except TypeError as err:
            raise SpecError(f"dtype must be numpy.float64 or numpy.float32, got {dtype!r}"
                            ) from err
        if kind not in (np.dtype(np.float64), np.dtype(np.float32)):
            raise SpecError(f"dtype must be numpy.float64 or numpy.float32, got {kind}")
        if kind == np.float32 and self.precision != "f32":
            raise SpecError("dtype float32 needs an observer that computes in float: build it "
                            "with precision='f32' (this one computes in double)")
        return kind == np.float32

    def run_roads(self, measurements: Sequence[Measurement], check: bool = True,
                  dtype: Any = np.float64) -> list[Array]:
        """The road under each tyre of several drives, by the SIMD lanes, nothing else kept.

        :meth:`run_many` with the lanes writing only the road (and, when ``check``, the
        residual the divergence check reads) per sample and the state once, at the end: per
        sample-lane the memory traffic is y in and n_u (+ n_q) values out instead of every
        state and output, which is what bounds :meth:`run_many` on long drives
        (benchmarks/README.md). Each road equals ``run(m).u`` bit for bit (its latency
        removed likewise); drives that :meth:`run_many` runs on the scalar core (gaps, short
        groups) come from :meth:`run`.

        Parameters
        ----------
        measurements : sequence of Measurement
            Drives of this observer's vehicle, any lengths.
        check : bool
            Check every sample's residual and the final state for divergence (as :meth:`run`
            checks the residual and every state).
        dtype : numpy.float64 or numpy.float32
            As for :meth:`run_many`: float32 roads equal ``run(m).u.astype(np.float32)``.

        Returns
        -------
        list of ndarray, (N_i, n_u) m
            In the order given, one road per drive, in input order per row.
        """
        single = self._single(dtype)
        lanes = int(self.core.info(self.core_name).get("lanes") or 0)
        real = np.float32 if single else np.float64
        if not lanes:
            return [self.run(m, check=check).u.astype(real, copy=False) for m in measurements]
        out: list[Array | None] = [None] * len(measurements)
        prepared = self._prepare_drives(measurements, out, check,
                                        lambda est: est.u.astype(real, copy=False))
        starts = dict(zip([g for g, _ in self.layout.outputs], itertools.accumulate(
            [len(names) for _, names in self.layout.outputs], initial=0), strict=False))
        n_u, n_q = len(self.model.inputs), len(self.layout.coordinates)
        columns = list(range(starts["u"], starts["u"] + n_u))
        if check:
            columns += range(starts["residual"], starts["residual"] + n_q)
        for group, in_lanes in self._lane_groups(prepared, lanes):
            if not in_lanes:
                for i in group:
                    out[i] = self.run(measurements[i], check=check).u.astype(real, copy=False)
                continue
            runs = self._run_lanes([prepared[i] for i in group], lanes, columns, single)
            for i, (x_last, SEL) in zip(group, runs, strict=True):
                _, _, design, _, dt = prepared[i]
                if check:
                    check_divergence(self.layout, SEL[:, n_u:], np.empty((len(SEL), 0)), dt,
                                     self.core_name)
                    check_divergence(self.layout, np.zeros((1, n_q)), x_last[None], dt,
                                     self.core_name, first_sample=len(SEL) - 1)
                lat = latency_s(self.method, design["gains"])
                u = SEL[:, :n_u]
                out[i] = advanced(u, lat / float(design["dt"])) if self.align and lat > 0 \
                    else u
        return out  # type: ignore[return-value]

    def _prepare_drives(self, measurements: Sequence[Measurement], out: list[Any],
                        check: bool, keep: Callable[[Estimate], Any]
                        ) -> dict[int, tuple[Any, ...]]:
        """Per drive index: (Y, sensors, design, p, dt) for the lanes; a drive with gaps or
        no samples is run by :meth:`run` now and ``keep`` of its estimate put in ``out``."""
        prepared = {}
        for i, m in enumerate(measurements):
            Y, sensors = self._measured(m)
            if np.isnan(Y).any() or len(Y) == 0:
                out[i] = keep(self.run(m, check=check))
                continue
            design = self._design_for(m, Y)
            p = self.parameter_vector(design["gains"], design["speed_mps"])
            dt = self._sample_time(m, design)
            prepared[i] = (check_measurements(self.layout, Y), sensors, design, p, dt)
        return prepared

    @staticmethod
    def _lane_groups(prepared: Mapping[int, tuple[Any, ...]], lanes: int
                     ) -> Iterator[tuple[list[int], bool]]:
        """The drives, longest first, ``lanes`` at a time, and whether a group fills enough
        of its lanes (:data:`LANES_MIN_FILL`) to run in them."""
        order = sorted(prepared, key=lambda i: -len(prepared[i][0]))
        for start in range(0, len(order), lanes):
            group = order[start:start + lanes]
            longest = len(prepared[group[0]][0])
            filled = sum(len(prepared[i][0]) for i in group) / (longest * lanes)
            yield group, len(group) > 1 and filled >= LANES_MIN_FILL

    def _run_lanes(self, drives: list[tuple[Any, ...]], lanes: int,
                   columns: list[int] | None = None, single: bool = False
                   ) -> list[tuple[Array, Array]]:
        """States and outputs of up to ``lanes`` drives (Y, sensors, design, p, dt), the
        first the longest, by the lanes variant: views (N_i, n_x) and (N_i, n_out) into one
        block in the lanes layout; with ``columns`` (output indices), the state after the
        drive's last sample (n_x,) and those outputs (N_i, len(columns)). Lanes past the
        drives repeat the last drive; a shorter drive's lane is padded with its last sample,
        and its final state is then the one after the padding, not after its own end.
        ``single``: every array float32 (y and the start state rounded to float here, as the
        float core rounds them)."""
        real = np.float32 if single else np.float64
        n, ny = drives[0][0].shape
        padded = drives + [drives[-1]] * (lanes - len(drives))  # dropped afterwards
        Y = aligned_empty((1, n, ny, lanes), real)
        for lane, d in enumerate(padded):
            rows = len(d[0])
            Y[0, :rows, :, lane] = d[0]
            Y[0, rows:, :, lane] = d[0][-1]  # finite padding after the drive's end
        x0 = np.ascontiguousarray(np.stack([self.initial_state(d[0][0]) for d in padded]).T,
                                  real)
        p = np.ascontiguousarray(np.stack([np.asarray(d[3], np.float64) for d in padded]))
        dt = np.array([[d[4]] for d in padded], dtype=np.float64)
        if columns is not None:
            X = aligned_empty((1, self.layout.nx, lanes), real)
            SEL = aligned_empty((1, n, len(columns), lanes), real)
            self.core.run_lanes(self.core_name, x0[None], Y, p, dt, X, SEL, columns)
            return [(X[0, :, k], SEL[0, :len(d[0]), :, k]) for k, d in enumerate(drives)]
        n_out = sum(len(names) for _, names in self.layout.outputs)
        X = aligned_empty((1, n, self.layout.nx, lanes), real)
        OUT = aligned_empty((1, n, n_out, lanes), real)
        self.core.run_lanes(self.core_name, x0[None], Y, p, dt, X, OUT)
        return [(X[0, :len(d[0]), :, k], OUT[0, :len(d[0]), :, k])
                for k, d in enumerate(drives)]

    def _stream_causal(self, pieces: Iterable[Measurement], check: bool
                       ) -> Iterator[Estimate]:
        """:meth:`stream` without the latency removed."""
        x0 = None
        design = self._design
        for piece in pieces:
            Y, sensors = self._measured(piece)
            if design is None:
                design = self._design_for(piece, Y)
            p = self.parameter_vector(design["gains"], design["speed_mps"])
            dt = self._sample_time(piece, design)
            gaps = self._gap_plan(Y, dt, "predict") if np.isnan(Y).any() else None
            if gaps is None:
                X, OUT = self.run_arrays(Y, p, dt, x0)
            else:  # a piece does not know the next one: causal bridging
                X, OUT = run_bridged(lambda Yc, x, p=p, dt=dt: self.run_arrays(Yc, p, dt, x),
                                     self.initial_state, self._predictor(design, dt), Y, gaps,
                                     x0, "predict")
            x0 = X[-1]
            yield self._estimate(piece, X, OUT, check, design, sensors, gaps, align=False)

    def stream(self, pieces: Iterable[Measurement], check: bool = True) -> Iterator[Estimate]:
        """Estimate a drive given as consecutive pieces, one estimate per piece.

        The state carries over from piece to piece and the gains are designed once, from the
        first piece unless given at construction: the estimates are, piece by piece, the bits
        of :meth:`run` over the whole drive. With ``align`` a piece is yielded once the
        samples its latency looks ahead to have arrived (a few samples, possibly a few short
        pieces, late; :func:`~modelgen.estimation.latency.advance_stream`).
        """
        raw = self._stream_causal(pieces, check)
        if not self.align:
            yield from raw
            return
        first = next(raw, None)
        if first is None:
            return
        lat = latency_s(self.method, first.metadata["design"]["gains"])
        yield from advance_stream(itertools.chain([first], raw), lat / first.metadata[
            "design"]["dt"], lat)

    def run_oracle(self, measurement: Measurement, x0: Array | None = None,
                   check: bool = True) -> Estimate:
        """The same estimate by the NumPy oracle (imports SymPy through the model)."""
        from modelgen.observers.oracle import run_oracle

        Y, sensors = self._measured(measurement)
        design = self._design_for(measurement, Y)
        p = self.parameter_vector(design["gains"], design["speed_mps"])
        if self.baked:
            p = np.concatenate([self.model.parameter_vector(self.params), p])
        dt = self._sample_time(measurement, design)
        bound = DIVERGENCE_BOUND if check else math.inf

        def oracle(Yc: Array, x: Array | None) -> tuple[Array, Array]:
            res = run_oracle(self.model, self.method, self.scheme, Yc, p, dt, x0=x,
                             residual_bound=bound)
            return res["states"], np.hstack([res[g] for g, _ in self.layout.outputs])

        if np.isnan(Y).any():
            gaps = self._gap_plan(Y, dt, self.bridge)
            X, OUT = run_bridged(oracle, self.initial_state, self._predictor(design, dt), Y,
                                 gaps, x0, self.bridge)
            return self._estimate(measurement, X, OUT, check, design, sensors, gaps,
                                  fill=self.bridge == "interpolate")
        X, OUT = oracle(Y, x0)
        return self._estimate(measurement, X, OUT, check, design, sensors)

    def _gap_plan(self, Y: Array, dt: float, bridge: str) -> GapPlan:
        return gap_plan(Y, dt, self.max_gap_s, recover_s=RECOVER_S if bridge == "predict"
                        else 0.0)

    def _predictor(self, design: Mapping[str, Any], dt: float) -> Callable[[Array], Array]:
        """The observer's own one-step prediction of y from its state
        (:func:`modelgen.estimation.gaps.prediction`), at the drive's speed."""
        linear, _ = compiled_linear_model(self.model, self.drive_parameters(design["speed_mps"]))
        n = self.layout.ny
        return lambda x: prediction(self.method, self.scheme, x, n, dt, linear.M, linear.B,
                                    linear.K)

    def _estimate(self, measurement: Measurement, X: Array, OUT: Array, check: bool,
                  design: Mapping[str, Any], sensors: Mapping[str, Any],
                  gaps: GapPlan | None = None, align: bool | None = None,
                  fill: bool = False) -> Estimate:
        """The Estimate of a run's states and outputs, its latency removed when ``align``
        (default: the observer's ``align``), the bridged samples' road taken from the
        same-track wheels when ``fill`` (offline only: it looks a wheelbase ahead)."""
        est = self._raw_estimate(measurement, X, OUT, check, design, sensors, gaps)
        lat = latency_s(self.method, design["gains"])
        if (self.align if align is None else align) and lat > 0.0:
            est = aligned(est, lat / float(design["dt"]), lat)
        else:
            est.metadata["latency"] = {"seconds": lat, "removed": False}
        if gaps is not None and fill:
            est = self._track_filled(est, design, lat)
        return est

    def _track_filled(self, est: Estimate, design: Mapping[str, Any], lat: float
                      ) -> Estimate:
        """The offline estimate's bridged road taken from the same-track partner wheels
        (:mod:`modelgen.estimation.track_fill`)."""
        geometry = compiled_geometry(self.model, self.drive_parameters(design["speed_mps"]))
        removed = est.metadata["latency"]["removed"]
        lead = int(np.ceil(lat / float(design["dt"]))) if removed else 0
        u, counts = track_filled(est.u, est.valid, est.distance, geometry.tracks,
                                 geometry.offsets, lead)
        gaps = {**est.metadata["gaps"], "track_filled": dict(zip(self.model.inputs, counts,
                                                                 strict=True))}
        return replace(est, u=u, metadata={**est.metadata, "gaps": gaps})

    def _raw_estimate(self, measurement: Measurement, X: Array, OUT: Array, check: bool,
                      design: Mapping[str, Any], sensors: Mapping[str, Any],
                      gaps: GapPlan | None = None) -> Estimate:
        groups, start = {}, 0
        for name, names in self.layout.outputs:
            groups[name] = OUT[:, start:start + len(names)]
            start += len(names)
        if check:
            check_divergence(self.layout, groups["residual"], X, measurement.dt, self.core_name)
        meta = {**self.provenance(design, measurement), "sensors": dict(sensors)}
        valid, u = None, groups["u"]
        if gaps is not None:
            valid = gaps.valid
            meta["gaps"] = {**gaps.record(measurement.dt), "max_gap_s": self.max_gap_s,
                            "bridge": self.bridge}
        valid, meta = standstill_marked(valid, meta, measurement)
        return Estimate(self.model.name, self.method, self.scheme, measurement.time,
                        measurement.distance, X, groups["zeta"], u, groups["q_hat"],
                        groups["qd_hat"], {k: groups[k] for k in ("residual", "w_hat",
                                                                  "injection")},
                        self.layout, self.model.inputs, meta, valid)

    def provenance(self, design: Mapping[str, Any], measurement: Measurement | None = None
                   ) -> dict[str, Any]:
        """Everything needed to reproduce an estimate: vehicle, parameters, gains, design,
        variant, generator version and layout hash (plain JSON types)."""
        params = self.drive_parameters(design["speed_mps"])
        out: dict[str, Any] = {
            "vehicle": self.model.name, **self.model.identity(),
            "observer": self.method, "scheme": self.scheme, "precision": self.precision,
            "baked": self.baked, "core": self.core_name,
            "layout_hash": self.layout.layout_hash(), "generator": f"modelgen {__version__}",
            "params": params.name, "params_file": params.path,
            "param_values": dict(params.values), "design": dict(design),
        }
        if measurement is not None and measurement.metadata.get("source"):
            out["measurement"] = measurement.metadata["source"]
        return out
