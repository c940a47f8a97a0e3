"""One self-contained HTML report (and PNG figures) of road-profile estimates from a drive.

:func:`write_report` draws the figures of :mod:`modelgen.analysis.figures` from a measurement
and the estimates of one or more observers, writes each as PNG and writes ``report.html``: a
single file with the figures embedded as base64 ``data:`` URIs, the accuracy metrics (computed
elsewhere, e.g. by ``modelgen.analysis.evaluation``), the input description and the package
versions. Nothing in the page refers to another file or to the network.

The reference the estimates are compared with is, in order: the ``reference`` profile if given,
else the simulator's truth if the measurement has one, else nothing (the estimates are shown
alone and no error histogram is drawn).

Road positions: a wheel ``offset`` m behind the front axle is at road position
``distance - offset`` (``distance`` being the front axle's travel), so all wheels' profiles,
the zoom windows and a ``reference`` profile share one road coordinate.
"""

from __future__ import annotations

import base64
import html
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
from modelgen.codegen.sources import installed_versions
from modelgen.errors import CoreError, DataError, SpecError
from modelgen.estimation.estimate import Estimate
from modelgen.estimation.inputs import parameters_of, vehicle_of
from modelgen.io.atomic import atomic_open, check_writable
from modelgen.metrics.loads import axle_pairs, tyre_forces
from modelgen.metrics.spectrum import displacement_psd, resample_regular
from modelgen.runtime.core import compiled_model
from modelgen.world.measurement import Measurement

__all__ = ["FIGURES", "default_windows", "package_versions", "write_report"]

logger = logging.getLogger(__name__)

#: The figure files, in page order, with their captions.
FIGURES: dict[str, str] = {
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
                 windows: Sequence[Window] | None = None, params: Any = None) -> Path:
    """Write the figures (PNG) and a self-contained ``report.html`` into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Output directory (created if missing).
    measurement : Measurement
        The drive; its truth (if any) is the default reference.
    estimates : mapping of str to Estimate
        Estimates of the same measurement, by display name.
    metrics : mapping, optional
        Accuracy metrics in the ``modelgen.analysis.evaluation`` JSON shape: ``{"scenario", "seed",
        "sensors", "estimators": {name: {"rms_mm", "corr", "band_db": {...},
        "plates_err_mm": [...], "per_wheel": {...}}}}``. Shown as given.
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

    Returns
    -------
    pathlib.Path
        The written ``report.html``. The PNGs are ``profile.png``, ``psd.png``, ``states.png``,
        ``loads.png`` and, when there is a reference, ``errors.png``.
    """
    started = _time.perf_counter()
    inputs, reference = _check_inputs(measurement, estimates, reference)
    truth = measurement.truth
    if reference is not None:
        x_ref, z_ref = reference
        ref_label = "reference"
    elif truth is not None:
        ref_label = "truth"
    else:
        ref_label = None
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
        ref_samples = np.column_stack([np.interp(pos[:, j], x_ref, z_ref[:, j], left=np.nan,
                                                 right=np.nan) for j in range(len(inputs))])
        ref_plot = (x_ref, z_ref)
    elif truth is not None:
        ref_samples, ref_plot = truth.u, (pos, truth.u)
    else:
        ref_samples = ref_plot = None

    figures = {"profile.png": plot_profiles(
        d, {k: e.u for k, e in estimates.items()}, inputs, offsets=veh.offsets,
        reference=ref_plot, reference_label=ref_label or "", windows=windows)}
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
    figures["loads.png"] = _loads_figure(measurement, estimates, veh, inputs, window)

    images = {}
    for name in names:
        buffer = io.BytesIO()
        figures[name].savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
        images[name] = buffer.getvalue()
        with atomic_open(out / name, "wb", force=force) as handle:
            handle.write(images[name])
        logger.info("wrote %s", out / name)
    if not description:
        description = _scenario_description(measurement)
    extra = [["zoom windows (road position, m)",
              "; ".join(f"{s:g} to {s + n:g} ({', '.join(w)})" for s, n, w in windows) or "none"],
             ["states and loads window (s)", f"{window[0]:.3f} to {window[1]:.3f}"]]
    page = _html(measurement, estimates, metrics, description, ref_label, veh, images, extra)
    target = out / "report.html"
    with atomic_open(target, "w", force=force) as handle:
        handle.write(page)
    logger.info("wrote %s in %.2f s", target, _time.perf_counter() - started)
    return target


def _states_figure(measurement, estimates, veh, windows, inputs, window):
    est = next(iter(estimates.values()))
    coords = est.layout.coordinates
    rows = veh.rows or ()
    first = [inputs.index(w) for w in windows[0][2]] if windows and rows else []
    wheel_cols = [rows[j] for j in first][:2] or list(rows[:2])
    body = [i for i in range(len(coords)) if i not in rows][:3]
    cols = wheel_cols + body or list(range(min(4, len(coords))))
    labels = [f"{coords[i]} [{inputs[rows.index(i)]}]" if i in rows else coords[i]
              for i in cols]
    truth = None if measurement.truth is None else measurement.truth.q[:, cols]
    return plot_states(measurement.time, {k: e.q_hat[:, cols] for k, e in estimates.items()},
                       labels, [veh.units[i] for i in cols], truth=truth, window=window)


def _loads_figure(measurement, estimates, veh, inputs, window):
    forces = {}
    if veh.rows is not None:
        rows = list(veh.rows)
        for k, e in estimates.items():
            road_rate = (e.zeta - veh.kt * e.u) / veh.ct  # zeta = kt u + ct u' per tyre
            forces[k] = tyre_forces(e.q_hat[:, rows], e.qd_hat[:, rows], e.u, road_rate,
                                    veh.kt, veh.ct, veh.static).force
    truth = None if measurement.truth is None else measurement.truth.tyre_forces
    return plot_loads(measurement.time, forces, inputs, truth=truth, static=veh.static,
                      axles=axle_pairs(inputs), window=window)


# ----------------------------------------------------------------------------- HTML
def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool | str):
        return str(value)
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return "n/a" if not math.isfinite(value) else f"{float(value):.4g}"
    if isinstance(value, Mapping):
        return "; ".join(f"{k}: {_fmt(v)}" for k, v in value.items())
    if isinstance(value, Sequence | np.ndarray):
        return ", ".join(_fmt(v) for v in value)
    return str(value)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]], cls: str = "") -> str:
    e = html.escape
    head = "".join(f"<th>{e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{e(_fmt(c))}</td>" for c in row) + "</tr>"
                   for row in rows)
    attr = f' class="{e(cls)}"' if cls else ""
    return f"<table{attr}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>\n"


def _metrics_html(metrics: Mapping[str, Any] | None) -> str:
    e = html.escape
    if not metrics or not metrics.get("estimators"):
        return "<p>No accuracy metrics were given.</p>\n"
    ests = metrics["estimators"]
    bands = list(dict.fromkeys(b for m in ests.values() for b in (m.get("band_db") or {})))
    header = ["estimator", "RMS (mm)", "correlation", *[f"{b} (dB)" for b in bands],
              "plate errors (mm)"]
    rows = [[name, m.get("rms_mm"), m.get("corr"),
             *[(m.get("band_db") or {}).get(b) for b in bands], m.get("plates_err_mm")]
            for name, m in ests.items()]
    ctx = [f"{k}: {_fmt(metrics[k])}" for k in ("scenario", "seed", "sensors") if k in metrics]
    parts = [f"<p>{e(', '.join(ctx))}</p>\n" if ctx else "", _table(header, rows, "metrics")]
    wheel_rows = []
    for name, m in ests.items():
        for wheel, values in (m.get("per_wheel") or {}).items():
            wheel_rows.append((name, wheel, values))
    if wheel_rows:
        keys = list(dict.fromkeys(k for *_, v in wheel_rows if isinstance(v, Mapping)
                                  for k in v))
        if keys:
            rows = [[n, w, *[(v.get(k) if isinstance(v, Mapping) else None) for k in keys]]
                    for n, w, v in wheel_rows]
        else:
            keys, rows = ["value"], [[n, w, v] for n, w, v in wheel_rows]
        parts += ["<h3>Per wheel</h3>\n", _table(["estimator", "wheel", *keys], rows)]
    return "".join(parts)


def _input_rows(m: Measurement, ref_label: str | None, veh: _Vehicle) -> list[list[Any]]:
    meta = dict(m.metadata)
    rows: list[list[Any]] = [["vehicle", m.vehicle], ["sensor suite", m.sensors],
                             ["parameter set", meta.pop("params", veh.params)]]
    rows += [["samples", len(m)], ["duration (s)", float(m.time[-1] - m.time[0])],
             ["distance (m)", float(m.distance[-1] - m.distance[0])],
             ["mean speed (km/h)", 3.6 * float(np.mean(m.speed))],
             ["sample rate (Hz)", 1.0 / m.dt],
             ["compared with", ref_label or "nothing (no truth, no reference)"]]
    meta.pop("noise_sigma", None)
    rows += [[k, v] for k, v in meta.items() if k not in ("vehicle", "sensors")]
    return rows


_STYLE = """body{font-family:sans-serif;max-width:1250px;margin:1em auto;padding:0 1em;
color:#222}table{border-collapse:collapse;margin:.5em 0}th,td{border:1px solid #bbb;
padding:.2em .6em;text-align:left}th{background:#eee}td{font-variant-numeric:tabular-nums}
figure{margin:1em 0}img{max-width:100%}figcaption{color:#555}"""


def _html(m: Measurement, estimates: Mapping[str, Estimate], metrics, description: str,
          ref_label: str | None, veh: _Vehicle, images: Mapping[str, bytes],
          extra: Sequence[Sequence[Any]] = ()) -> str:
    e = html.escape
    title = f"modelgen report: {m.metadata.get('scenario', m.vehicle)}"
    parts = [f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
             f"<title>{e(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
             f"<h1>{e(title)}</h1>\n"]
    if description:
        parts.append(f'<p class="description">{e(description)}</p>\n')
    parts.append("<h2>Input</h2>\n" + _table(["item", "value"],
                                                    [*_input_rows(m, ref_label, veh), *extra]))
    sigma = m.metadata.get("noise_sigma")
    if isinstance(sigma, Mapping) and sigma:
        parts.append("<h3>Sensor noise (standard deviation, channel units)</h3>\n"
                     + _table(["channel", "sigma"], list(sigma.items())))
    parts.append("<h2>Estimators</h2>\n" + _table(
        ["name", "vehicle", "method", "scheme", "core"],
        [[k, x.vehicle, x.method, x.scheme, x.metadata.get("core")] for k, x in
         estimates.items()]))
    parts.append("<h2>Accuracy</h2>\n" + _metrics_html(metrics))
    parts.append("<h2>Figures</h2>\n")
    for name, data in images.items():
        uri = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
        parts.append(f'<figure><img src="{uri}" alt="{e(name)}">'
                     f"<figcaption>{e(name)}: {e(FIGURES[name])}</figcaption></figure>\n")
    parts.append("<h2>Versions</h2>\n" + _table(["package", "version"],
                                                list(package_versions().items())))
    parts.append("</body>\n</html>\n")
    return "".join(parts)
