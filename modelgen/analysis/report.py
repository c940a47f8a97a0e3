"""One self-contained HTML report (and PNG figures) of road-profile estimates from a drive.

:func:`write_report` computes what the report's readers ask first -- the IRI per segment and
ISO 8608 class of every wheel path (:mod:`modelgen.analysis.roughness`), the accuracy against a
reference (:mod:`modelgen.analysis.evaluation`), the truth-free sensor gap
(:mod:`modelgen.analysis.sensor_gap`), the peak dynamic wheel loads and load transfer -- draws
the figures, writes each as PNG and writes ``report.html`` (:mod:`modelgen.analysis.report_page`):
one file with the figures embedded as base64 ``data:`` URIs. Nothing in the page refers to
another file or to the network.

The reference the estimates are compared with is, in order: the ``reference`` profile if given,
else the true road (``truth_u`` or the simulator's truth), else nothing (the estimates are shown
with their sensor gap only and no error histogram is drawn).

Road positions: a wheel ``offset`` m behind the front axle is at road position
``distance - offset`` (``distance`` being the front axle's travel), so all wheels' profiles,
the zoom windows and a ``reference`` profile share one road coordinate.
"""

from __future__ import annotations

import io
import logging
import math
import platform
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.analysis.figures import (
    Window,
    plot_error_histograms,
    plot_loads,
    plot_profiles,
    plot_psd,
    plot_states,
)
from modelgen.analysis.iri_figure import plot_iri_segments
from modelgen.analysis.report_page import Page, display_unit, general, render
from modelgen.analysis.roughness import wheel_roughness
from modelgen.analysis.sensor_gap import DEFAULT_RUN_IN_M, SensorGap, after_run_in, sensor_gap
from modelgen.codegen.sources import installed_versions
from modelgen.errors import CoreError, DataError, SpecError
from modelgen.estimation.estimate import Estimate
from modelgen.estimation.inputs import parameters_of, vehicle_of
from modelgen.io.atomic import atomic_open, check_writable
from modelgen.metrics.loads import axle_load_transfer, axle_pairs, peak_load_transfer, tyre_forces
from modelgen.metrics.spectrum import displacement_psd, resample_regular
from modelgen.runtime.core import compiled_model
from modelgen.world.measurement import Measurement

__all__ = ["FIGURES", "default_windows", "package_versions", "write_report"]

logger = logging.getLogger(__name__)

#: The figure files, in page order, with their captions.
FIGURES: dict[str, str] = {
    "iri.png": "IRI per segment along each wheel's path (bars: the summary's estimate; black "
               "line: the reference), ASTM E1926.",
    "profile.png": "Road elevation under each wheel over the road position, with zooms on the "
                   "obstacles (every sample drawn there).",
    "psd.png": "Displacement PSD per wheel (Welch, cycles/m) with the PO/MO/GO wavebands shaded "
               "and the ISO 8608 class limits (dashed); legends give the fitted class.",
    "errors.png": "Distribution of the elevation error (estimate - reference), all wheels "
                  "pooled, per estimator.",
    "states.png": "Wheel heights and body coordinates with their estimates in a time window.",
    "loads.png": "Vertical tyre force per wheel (static + dynamic) and the load transfer ratio "
                 "(F_right - F_left) / (F_right + F_left) per axle.",
}
_PACKAGES = ("modelgen", "numpy", "scipy", "matplotlib", "casadi", "sympy")
_PAD_M = 1.5  # m of road shown either side of an obstacle in its zoom window
DPI = 100  #: PNG resolution (dots per inch of the figures' sizes)


@dataclass(frozen=True)
class _Vehicle:
    """What the figures need from the vehicle: geometry, tyres and coordinates."""

    params: str | None
    offsets: np.ndarray  # (n_u,) m behind the front axle
    tracks: tuple[str, ...]  # 'left' / 'right' per input
    rows: tuple[int, ...] | None  # coordinate index of each tyre
    kt: np.ndarray | None
    ct: np.ndarray | None
    static: np.ndarray | None
    units: tuple[str, ...]


def package_versions() -> dict[str, str]:
    """Installed versions of modelgen and its numerical dependencies (and Python)."""
    return {"python": platform.python_version(), **installed_versions(_PACKAGES)}


def _vehicle(measurement: Measurement, inputs: Sequence[str], params: Any) -> _Vehicle:
    model = vehicle_of(measurement)
    n = len(inputs)
    try:
        pset = parameters_of(measurement, model, params)
        linear, static, geometry = compiled_model(model, pset)
    except (SpecError, DataError, CoreError, OSError) as exc:
        logger.warning("no vehicle parameters for %s (%s): wheels drawn at the front axle's "
                       "position and no estimated tyre loads", model.name, exc)
        return _Vehicle(None, np.zeros(n), ("left",) * n, None, None, None, None,
                        model.coordinate_units)
    kt, ct = linear.tyres()
    return _Vehicle(pset.name, np.asarray(geometry.offsets, dtype=float), geometry.tracks,
                    linear.wheel_rows, kt, ct, static, model.coordinate_units)


def default_windows(measurement: Measurement, inputs: Sequence[str],
                    tracks: Sequence[str] | None = None) -> list[Window]:
    """Zoom windows on the obstacles the measurement records (empty if none).

    Each obstacle on the driven road gives (start - 1.5 m, length + 3 m, the wheels on its
    track). The obstacles are those of ``measurement.metadata["obstacles"]`` (a simulated
    drive records its own); pass windows to :func:`write_report` explicitly for other roads.
    """
    tracks = tracks or ("left",) * len(inputs)
    end = float(measurement.distance[-1])
    out: list[Window] = []
    for ob in measurement.metadata.get("obstacles") or []:
        start, length = float(ob["start"]), float(ob.get("length", 0.0))
        if start > end:
            continue
        wheels = [w for w, t in zip(inputs, tracks, strict=True)
                  if ob.get("track", "both") in (t, "both")]
        out.append((start - _PAD_M, length + 2 * _PAD_M, wheels))
    return out


def _scenario_description(measurement: Measurement) -> str:
    from modelgen.world.scenarios import SCENARIOS

    sc = SCENARIOS.get(str(measurement.metadata.get("scenario")))
    return sc.description if sc is not None else ""


def _regular_psd(x: np.ndarray, z: np.ndarray):
    try:
        return displacement_psd(x, z)
    except DataError:  # irregular spacing (varying speed, a measured profile): resample
        return displacement_psd(*resample_regular(x, z))


def _time_window(measurement: Measurement, windows: Sequence[Window], inputs: Sequence[str],
                 offsets: np.ndarray) -> tuple[float, float]:
    t, d = measurement.time, measurement.distance
    if windows:
        start, length, wheels = windows[0]
        offs = [offsets[list(inputs).index(w)] for w in wheels] or [0.0]
        t0 = float(np.interp(start + min(offs), d, t)) - 0.3
        t1 = float(np.interp(start + length + max(offs), d, t)) + 0.7
        return max(t0, float(t[0])), min(t1, float(t[-1]))
    mid = 0.5 * (t[0] + t[-1])
    return max(float(t[0]), mid - 1.0), min(float(t[-1]), mid + 1.0)


def _check_inputs(measurement: Measurement, estimates: Mapping[str, Estimate],
                  reference) -> tuple[tuple[str, ...], Any]:
    if not estimates:
        raise SpecError("write_report needs at least one estimate")
    inputs = next(iter(estimates.values())).inputs
    for name, est in estimates.items():
        if est.u.shape != (len(measurement), len(inputs)) or est.inputs != inputs:
            raise DataError(f"estimate {name!r} has road inputs {est.inputs} of shape "
                            f"{est.u.shape}; expected {inputs} over {len(measurement)} samples")
    if reference is not None:
        x = np.asarray(reference[0], dtype=float)
        z = np.asarray(reference[1], dtype=float)
        z = z[:, None] if z.ndim == 1 else z
        if x.ndim != 1 or z.shape != (x.size, len(inputs)) or np.any(np.diff(x) <= 0):
            raise DataError(f"reference must be (distance (M,) increasing, elevation (M, "
                            f"{len(inputs)})) with columns {inputs}; got {x.shape}, {z.shape}")
        reference = (x, z)
    return inputs, reference


def write_report(out_dir, measurement: Measurement, estimates: Mapping[str, Estimate],
                 metrics: Mapping[str, Any] | None = None,
                 reference: tuple[np.ndarray, np.ndarray] | None = None,
                 description: str = "", force: bool = False, *,
                 windows: Sequence[Window] | None = None, params: Any = None,
                 truth_u: np.ndarray | None = None, segment_m: float = 100.0,
                 gaps: Mapping[str, SensorGap] | None = None) -> Path:
    """Write the figures (PNG) and a self-contained ``report.html`` into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Output directory (created if missing).
    measurement : Measurement
        The drive; its truth (if any) is the default reference, its sensor channels (if any)
        give the truth-free sensor gap (:mod:`modelgen.analysis.sensor_gap`).
    estimates : mapping of str to Estimate
        Estimates of the same measurement, by display name; the first is the summary's.
    metrics : mapping, optional
        Accuracy metrics in the ``modelgen bench accuracy --json`` shape: ``{"scenario", "seed",
        "sensors", "estimators": {name: {"rms_mm", "corr", "band_db": {...},
        "plates_err_mm": [...], "per_wheel": {...}, "sensor_gap": {...}}}}``. Default: computed
        here for the given estimates against the reference (none without one).
    reference : (distance (M,), elevation (M, n_u)), optional
        A reference profile per wheel (m) in road position, e.g. a profilometer's.
    description : str
        Free text shown at the top (escaped).
    force : bool
        Replace existing files; otherwise an existing output raises
        :class:`~modelgen.io.atomic.OutputExistsError` before anything is written.
    windows : sequence of (start_m, length_m, wheel names), optional
        Zoom windows in road position; default :func:`default_windows`.
    params : str, path or ParameterSet, optional
        The vehicle's parameters (wheel positions, tyre stiffness and damping, static loads);
        default ``measurement.metadata["params"]`` or the vehicle's default set.
    truth_u : ndarray (N, n_u), optional
        The true road under each tyre at the measurement's samples (m), for a measurement
        whose truth is only that (a simulated measurement file); default ``measurement.truth``.
    segment_m : float
        IRI segment length (m).
    gaps : mapping of str to SensorGap, optional
        Precomputed sensor gaps; default computed for each estimate when the measurement has
        sensor channels.

    Returns
    -------
    pathlib.Path
        The written ``report.html``. The PNGs are ``iri.png``, ``profile.png``, ``psd.png``,
        ``states.png``, ``loads.png`` and, when there is a reference, ``errors.png``.
    """
    started = _time.perf_counter()
    inputs, reference = _check_inputs(measurement, estimates, reference)
    if not (segment_m > 0 and math.isfinite(segment_m)):
        raise SpecError(f"segment length must be a positive number of m, got {segment_m!r}")
    truth = measurement.truth
    if truth_u is None and truth is not None:
        truth_u = truth.u
    if truth_u is not None:
        truth_u = np.asarray(truth_u, dtype=float)
        if truth_u.shape != (len(measurement), len(inputs)):
            raise DataError(f"the true road has shape {truth_u.shape}; expected "
                            f"({len(measurement)}, {len(inputs)}) for inputs {inputs}")
    ref_label = "reference" if reference is not None else "truth" if truth_u is not None \
        else None
    names = list(FIGURES) if ref_label else [f for f in FIGURES if f != "errors.png"]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in [*names, "report.html"]:
        check_writable(out / name, force)

    veh = _vehicle(measurement, inputs, params)
    if windows is None:
        windows = default_windows(measurement, inputs, veh.tracks)
    d = measurement.distance
    pos = d[:, None] - veh.offsets[None, :]
    if reference is not None:
        x_ref, z_ref = reference
        ref_samples = np.column_stack([np.interp(pos[:, j], x_ref, z_ref[:, j], left=np.nan,
                                                 right=np.nan) for j in range(len(inputs))])
        ref_plot = (x_ref, z_ref)
    elif truth_u is not None:
        ref_samples, ref_plot = truth_u, (pos, truth_u)
    else:
        ref_samples = ref_plot = None
    wheels = list(zip(inputs, veh.tracks, veh.offsets.tolist(), strict=True))
    primary = next(iter(estimates))
    roughness = wheel_roughness(d, estimates[primary].u, wheels, segment_m=segment_m,
                                reference=reference if reference is not None else truth_u)
    scores = _accuracy_of(measurement, estimates, metrics, ref_samples, wheels)
    gaps, gap_note = _gaps_of(measurement, estimates, metrics, gaps, params)

    figures = {"iri.png": plot_iri_segments(roughness, reference_label=ref_label or "",
                                            estimate_label=primary)}
    figures["profile.png"] = plot_profiles(
        d, {k: e.u for k, e in estimates.items()}, inputs, offsets=veh.offsets,
        reference=ref_plot, reference_label=ref_label or "", windows=windows)
    ref_psd = None
    if ref_plot is not None:
        ref_psd = [_regular_psd(ref_plot[0][:, j] if ref_plot[0].ndim == 2 else ref_plot[0],
                                ref_plot[1][:, j]) for j in range(len(inputs))]
    figures["psd.png"] = plot_psd(
        {k: [_regular_psd(d, e.u[:, j]) for j in range(len(inputs))] for k, e in
         estimates.items()}, inputs, reference=ref_psd, reference_label=ref_label or "")
    if ref_samples is not None:
        figures["errors.png"] = plot_error_histograms(
            {k: e.u - ref_samples for k, e in estimates.items()}, reference_label=ref_label)
    window = _time_window(measurement, windows, inputs, veh.offsets)
    figures["states.png"] = _states_figure(measurement, estimates, veh, windows, inputs, window)
    forces = _estimated_forces(estimates, veh, measurement.time)
    figures["loads.png"] = _loads_figure(measurement, forces, veh, inputs, window)

    images = {}
    for name in names:
        buffer = io.BytesIO()
        figures[name].savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
        images[name] = (buffer.getvalue(), FIGURES[name])
        with atomic_open(out / name, "wb", force=force) as handle:
            handle.write(images[name][0])
        logger.info("wrote %s", out / name)
    if not description:
        description = _scenario_description(measurement)
    keep = after_run_in(d)
    loads, transfer = _peak_loads(measurement, forces.get(primary), veh, inputs, keep)
    inputs_rows, folded = _input_rows(measurement, ref_label, veh)
    folded.insert(0, ("Figure windows", ["item", "value"], [
        ["zoom windows (road position, m)",
         "; ".join(f"{s:g} to {s + n:g} ({', '.join(w)})" for s, n, w in windows) or "none"],
        ["states and loads window (s)", f"{window[0]:.3f} to {window[1]:.3f}"]]))
    page = Page(
        title=f"modelgen report: {measurement.metadata.get('scenario', measurement.vehicle)}",
        description=description, reference_label=ref_label, primary=primary,
        shown=list(estimates),
        accuracy=scores, gaps=gaps, gap_note=gap_note, roughness=roughness, loads=loads,
        transfer=transfer, figures=images, inputs=inputs_rows,
        estimators=[[k, x.method, getattr(x, "scheme", "") or "-", x.metadata.get("core")]
                    for k, x in estimates.items()],
        versions=package_versions(), segment_m=float(segment_m), run_in_m=DEFAULT_RUN_IN_M,
        folded=folded, gap_units=channel_units(measurement))
    target = out / "report.html"
    with atomic_open(target, "w", force=force) as handle:
        handle.write(render(page))
    logger.info("wrote %s in %.2f s", target, _time.perf_counter() - started)
    return target


def _covered(measurement: Measurement, ref_samples: np.ndarray) -> slice:
    """The longest run of samples where the reference covers every wheel (for accuracy)."""
    ok = np.all(np.isfinite(ref_samples), axis=1)
    if not ok.any():
        raise DataError("the reference profile does not overlap the drive under every wheel")
    first = int(np.argmax(ok))
    last = len(ok) - int(np.argmax(ok[::-1]))
    if not ok[first:last].all():
        raise DataError("the reference profile has gaps under the drive (NaN inside)")
    return slice(first, last)


def _accuracy_of(measurement, estimates, metrics, ref_samples, wheels) -> dict[str, Any]:
    """Accuracy per estimator: the given metrics, else computed against the reference."""
    if metrics and metrics.get("estimators"):
        return dict(metrics["estimators"])
    if ref_samples is None:
        return {}
    from dataclasses import replace

    from modelgen.analysis.evaluation import accuracy

    part = _covered(measurement, ref_samples)
    sub = replace(measurement, time=measurement.time[part], distance=measurement.distance[part],
                  speed=measurement.speed[part], channels={}, truth=None)
    out = {}
    for name, est in estimates.items():
        try:
            out[name] = accuracy(est.u[part], sub, truth_u=ref_samples[part],
                                 wheels=wheels).as_dict()
        except DataError as exc:
            logger.warning("no accuracy for %s against the reference: %s", name, exc)
    return out


def _gaps_of(measurement, estimates, metrics, gaps, params) -> tuple[dict[str, SensorGap], str]:
    """The sensor gap per estimator: given, in the metrics, or computed from the channels."""
    out: dict[str, SensorGap] = dict(gaps or {})
    for name, m in ((metrics or {}).get("estimators") or {}).items():
        if name not in out and isinstance(m, Mapping) and "sensor_gap" in m:
            out[name] = SensorGap.from_dict(m["sensor_gap"])
    if not measurement.channels:
        return out, ("No sensor channels were given (modelgen report --measurement FILE): no "
                     "truth-free sensor gap.")
    for name, est in estimates.items():
        if name not in out:
            try:
                out[name] = sensor_gap(est, measurement, params)
            except (DataError, SpecError, CoreError) as exc:
                logger.warning("no sensor gap for %s: %s", name, exc)
    return out, "" if out else "No channel of the measurement could be predicted."


def channel_units(measurement: Measurement) -> dict[str, str]:
    """The SI unit of each sensor channel of the measurement the vehicle knows (from its kind
    and the coordinate it measures: ``m``, ``rad``, ``m/s``, ``rad/s``, ``m/s^2``,
    ``rad/s^2``)."""
    from modelgen.world.sensors import channel_catalog

    if not measurement.channels:
        return {}
    try:
        model = vehicle_of(measurement)
        catalog = channel_catalog(model, measurement.metadata.get("channels") or ())
    except (SpecError, DataError, CoreError):
        return {}
    out = {}
    for name in measurement.channels:
        ch = catalog.get(name)
        if ch is None:
            continue
        base = (model.coordinate_units[model.coordinates.index(ch.of)]
                if ch.of in model.coordinates else "m")
        out[name] = {"displacement": base, "deflection": "m", "laser": "m",
                     "rate": f"{base}/s", "acceleration": f"{base}/s^2"}.get(ch.kind, "")
    return out


def _estimated_forces(estimates, veh, time) -> dict[str, np.ndarray]:
    """Tyre force (N, n_u) per estimate from its wheel states and road (none without tyres,
    none for an estimate without states: the inertial profiler's)."""
    forces = {}
    if veh.rows is not None:
        rows = list(veh.rows)
        for k, e in estimates.items():
            if e.q_hat is None or e.qd_hat is None:
                continue
            zeta = getattr(e, "zeta", None)
            if zeta is not None:
                road_rate = (zeta - veh.kt * e.u) / veh.ct  # zeta = kt u + ct u' per tyre
            else:  # a baseline's road: its rate by central differences
                road_rate = np.gradient(e.u, np.asarray(time, dtype=float), axis=0)
            forces[k] = tyre_forces(e.q_hat[:, rows], e.qd_hat[:, rows], e.u, road_rate,
                                    veh.kt, veh.ct, veh.static).force
    return forces


def _peak_loads(measurement, force, veh, inputs, keep):
    """Per wheel (name, static N, peak |dynamic| N, true peak N or None) and per axle
    (label, peak |LTR|, true peak |LTR| or None), past the run-in."""
    if force is None or veh.static is None:
        return [], []
    truth = None if measurement.truth is None else measurement.truth.tyre_forces
    static = np.asarray(veh.static, dtype=float)
    dyn = np.max(np.abs(force[keep] - static), axis=0)
    true_dyn = None if truth is None else np.max(np.abs(truth[keep] - static), axis=0)
    loads = [(w, float(static[j]), float(dyn[j]),
              None if true_dyn is None else float(true_dyn[j])) for j, w in enumerate(inputs)]
    transfer = []
    for label, a, b in axle_pairs(inputs):
        ltr = axle_load_transfer(force[keep], [(a, b)])[:, 0]
        true = None if truth is None else abs(peak_load_transfer(
            axle_load_transfer(truth[keep], [(a, b)])[:, 0])[0])
        transfer.append((label, abs(peak_load_transfer(ltr)[0]), true))
    return loads, transfer


def _states_figure(measurement, estimates, veh, windows, inputs, window):
    coords = vehicle_of(measurement).coordinates
    rows = veh.rows or ()
    first = [inputs.index(w) for w in windows[0][2]] if windows and rows else []
    wheel_cols = [rows[j] for j in first][:2] or list(rows[:2])
    body = [i for i in range(len(coords)) if i not in rows][:3]
    cols = wheel_cols + body or list(range(min(4, len(coords))))
    labels = [f"{coords[i]} [{inputs[rows.index(i)]}]" if i in rows else coords[i]
              for i in cols]
    truth = None if measurement.truth is None else measurement.truth.q[:, cols]
    return plot_states(measurement.time, {k: e.q_hat[:, cols] for k, e in estimates.items()
                                          if e.q_hat is not None},
                       labels, [veh.units[i] for i in cols], truth=truth, window=window)


def _loads_figure(measurement, forces, veh, inputs, window):
    truth = None if measurement.truth is None else measurement.truth.tyre_forces
    return plot_loads(measurement.time, forces, inputs, truth=truth, static=veh.static,
                      axles=axle_pairs(inputs), window=window)


# ----------------------------------------------------------------------------- input table
#: Metadata shown elsewhere (the sample rate and speed rows, the folded tables) or not useful.
_SHOWN_ELSEWHERE = ("vehicle", "sensors", "params", "speed_kmh", "rate_hz", "noise_sigma",
                    "channels", "param_values", "obstacles")


def _input_rows(m: Measurement, ref_label: str | None, veh: _Vehicle
                ) -> tuple[list[tuple[str, Any]], list[tuple[str, list[str], list[list[Any]]]]]:
    """The input table's rows and the folded detail tables (parameters, channels, obstacles)."""
    meta = dict(m.metadata)
    rows: list[tuple[str, Any]] = [
        ("vehicle", m.vehicle), ("sensor suite", m.sensors),
        ("parameter set", meta.get("params", veh.params)), ("samples", len(m)),
        ("duration (s)", f"{float(m.time[-1] - m.time[0]):.2f}"),
        ("distance (m)", f"{float(m.distance[-1] - m.distance[0]):.1f}"),
        ("mean speed (km/h)", f"{3.6 * float(np.mean(m.speed)):.1f}"),
        ("sample rate (Hz)", f"{1.0 / m.dt:.6g}"),
        ("compared with", ref_label or "nothing (no truth, no reference)")]
    rows += [(k.replace("_", " "), v) for k, v in meta.items() if k not in _SHOWN_ELSEWHERE]
    folded: list[tuple[str, list[str], list[list[Any]]]] = []
    values = meta.get("param_values")
    if isinstance(values, Mapping) and values:
        try:
            units = {q.name: q.unit for q in vehicle_of(m).parameters}
        except (SpecError, DataError, CoreError):
            units = {}
        folded.append(("Parameter values", ["parameter", "unit", "value"],
                       [[k, units.get(k, "SI"), v] for k, v in values.items()]))
    channels = meta.get("channels")
    sigma = meta.get("noise_sigma") if isinstance(meta.get("noise_sigma"), Mapping) else {}
    ch_units = channel_units(m)

    def noise(name: Any, value: Any) -> list[Any]:
        factor, unit = display_unit(ch_units.get(str(name), ""))
        return [unit, None if value is None else general(factor * float(value))]

    if isinstance(channels, Sequence) and channels and all(isinstance(c, Mapping)
                                                           for c in channels):
        folded.append(("Sensor channels", ["channel", "kind", "of / at", "unit", "noise sigma"],
                       [[c.get("name"), c.get("kind"), c.get("of", c.get("at")),
                         *noise(c.get("name"), sigma.get(c.get("name"), c.get("sigma")))]
                        for c in channels]))
    elif sigma:
        folded.append(("Sensor noise", ["channel", "unit", "noise sigma"],
                       [[k, *noise(k, v)] for k, v in sigma.items()]))
    obstacles = meta.get("obstacles")
    if isinstance(obstacles, Sequence) and obstacles:
        folded.append(("Obstacles", ["type", "start (m)", "length (m)", "height (mm)", "track"],
                       [[o.get("type"), o.get("start"), o.get("length"),
                         _mm_or_none(o.get("height")), o.get("track", "both")]
                        for o in obstacles if isinstance(o, Mapping)]))
    return rows, folded


def _mm_or_none(value: Any) -> Any:
    return None if value is None else f"{1e3 * float(value):.2f}"
