"""Figures of road-profile estimates: profiles, spectra, error histograms, states, wheel loads.

Every function returns a :class:`matplotlib.figure.Figure` drawn on its own Agg canvas
(:class:`~matplotlib.backends.backend_agg.FigureCanvasAgg`); pyplot is never imported, so the
user's backend, open figures and interactive state are left alone. Save with
``fig.savefig(path)`` (or :func:`modelgen.analysis.report.write_report`).

Inputs are SI (m, s, rad, N) as everywhere in modelgen; the figures show elevations and small
displacements in mm and angles in mrad. Long traces are reduced for drawing to at most
``max_points`` points per line by keeping the minimum and maximum of each bucket of samples, so
peaks (a plate's step, a load peak) survive; the zoom panels of :func:`plot_profiles` draw every
sample. PSD lines are drawn as fractional-octave means.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from modelgen.errors import DataError, SpecError
from modelgen.metrics.iso8608 import N0, ROAD_CLASSES, iso8608_gd0
from modelgen.metrics.loads import axle_load_transfer
from modelgen.metrics.spectrum import WAVEBANDS, Psd, fit_iso8608

__all__ = [
    "MAX_POINTS",
    "Window",
    "decimate",
    "new_figure",
    "plot_error_histograms",
    "plot_loads",
    "plot_profiles",
    "plot_psd",
    "plot_states",
    "smooth_psd",
]

#: Default maximum number of points drawn per line of a long trace: the min/max envelope of
#: 2500 buckets, about two buckets per pixel column of a 12-inch panel at 100 dpi.
MAX_POINTS = 5_000
#: Lowest spatial frequency drawn (cycles/m): below, a profile of a few hundred metres holds
#: too few waves for a meaningful density.
LOWEST_N = 0.008
#: Fractional-octave smoothing of drawn PSD lines (bands 2^(1/24) wide).
SMOOTHING = 24
#: A zoom window: (start m, length m, names of the wheels to show).
Window = tuple[float, float, Sequence[str]]

_REFERENCE_STYLE = {"color": "black", "linewidth": 1.2, "zorder": 5}  # drawn over estimates
_BAND_COLOURS = ("tab:red", "tab:green", "tab:blue", "tab:purple", "tab:orange")
_SCALE = {"m": (1e3, "mm"), "rad": (1e3, "mrad"), "m/s": (1e3, "mm/s"), "rad/s": (1e3, "mrad/s")}


def new_figure(width: float, height: float, rows: int = 1, columns: int = 1, *,
               row_gap: float = 0.8, column_gap: float = 0.9) -> Figure:
    """A ``width`` x ``height`` inch figure on an Agg canvas, laid out for a rows x columns grid.

    Fixed margins in inches (left 0.85, right 0.25, top 0.6 for the title, bottom 0.55) and
    gaps between panels (``row_gap``, ``column_gap`` in inches, room for tick labels, axis
    labels and panel titles) replace a layout engine: placing the panels costs nothing at draw
    time, where constrained layout would measure every text twice.
    """
    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    left, right, top, bottom = 0.85, 0.25, 0.6, 0.55
    panel_h = max((height - top - bottom - (rows - 1) * row_gap) / rows, 0.1)
    panel_w = max((width - left - right - (columns - 1) * column_gap) / columns, 0.1)
    fig.subplots_adjust(left=left / width, right=1 - right / width, top=1 - top / height,
                        bottom=bottom / height, hspace=row_gap / panel_h,
                        wspace=column_gap / panel_w)
    return fig


def _suptitle(fig: Figure, text: str) -> None:
    fig.suptitle(text, y=1.0 - 0.12 / fig.get_figheight(), va="top")


def decimate(y: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ``max_points`` samples of ``y`` (N,) that keep its envelope.

    The trace is cut into ``max_points // 2`` buckets; the first sample and the indices of each
    bucket's minimum and maximum are kept, in order. NaN samples are never chosen as extremes.

    Returns
    -------
    ndarray of int, shape (M,), M <= max_points
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    if n <= max_points:
        return np.arange(n)
    buckets = max(1, max_points // 2 - 1)
    size = -(-n // buckets)
    pad = buckets * size - n
    filled = np.concatenate([np.where(np.isfinite(y), y, np.nan), np.full(pad, np.nan)])
    blocks = filled.reshape(buckets, size)
    base = np.arange(buckets) * size
    valid = np.isfinite(blocks).any(axis=1)
    safe = np.where(np.isfinite(blocks), blocks, 0.0)
    lo = np.where(np.isfinite(blocks), safe, np.inf).argmin(axis=1)
    hi = np.where(np.isfinite(blocks), safe, -np.inf).argmax(axis=1)
    keep = np.concatenate([[0], (base + lo)[valid], (base + hi)[valid], [n - 1]])
    return np.unique(keep[keep < n])


def _scale(unit: str) -> tuple[float, str]:
    return _SCALE.get(unit, (1.0, unit))


def _check_columns(name: str, values: np.ndarray, n: int, rows: int | None = None) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    if values.ndim != 2 or values.shape[1] != n or (rows is not None and values.shape[0] != rows):
        want = f"({rows if rows is not None else 'N'}, {n})"
        raise DataError(f"{name} has shape {values.shape}, expected {want}")
    return values


def _wheel_index(wheels: Sequence[str], name: str) -> int:
    if name not in wheels:
        raise SpecError(f"no wheel {name!r}; valid: {', '.join(wheels)}")
    return list(wheels).index(name)


def _grid_shape(count: int, columns: int = 2) -> tuple[int, int]:
    cols = min(columns, max(count, 1))
    return -(-max(count, 1) // cols), cols


def plot_profiles(distance, estimates: Mapping[str, np.ndarray], wheels: Sequence[str], *,
                  offsets=None, reference: tuple[np.ndarray, np.ndarray] | None = None,
                  reference_label: str = "truth", windows: Sequence[Window] = (),
                  max_points: int = MAX_POINTS, title: str = "Road profile under each wheel"
                  ) -> Figure:
    """Estimated (and reference) road profile per wheel over the road position, with zooms.

    Parameters
    ----------
    distance : array_like, shape (N,)
        Distance travelled by the front axle (m) at each sample.
    estimates : mapping of str to array_like, shape (N, n)
        Road elevation under each wheel (m) per estimator.
    wheels : sequence of str, length n
        Wheel (road input) names, in column order.
    offsets : array_like, shape (n,), optional
        Distance of each wheel behind the front axle (m); the wheel is at road position
        ``distance - offset`` so every wheel's profile is drawn where it lies on the road.
        Default 0.
    reference : (x, z), optional
        True or measured profile: positions ``x`` (M,) or (M, n) in road position (m) and
        elevations ``z`` (M, n) (m).
    reference_label : str
        Legend label of the reference.
    windows : sequence of (start_m, length_m, wheel names)
        Zoom panels over [start, start + length] of road position, one per listed wheel, drawn
        with every sample.
    max_points : int
        Maximum points per line in the full-length panels.
    title : str

    Returns
    -------
    Figure
    """
    x = np.asarray(distance, dtype=float)
    n = len(wheels)
    est = {k: _check_columns(f"estimate {k!r}", v, n, x.size) for k, v in estimates.items()}
    off = np.zeros(n) if offsets is None else np.broadcast_to(np.asarray(offsets, float), (n,))
    ref = None
    if reference is not None:
        rz = _check_columns("reference elevation", reference[1], n)
        rx = np.asarray(reference[0], dtype=float)
        rx = np.broadcast_to(rx[:, None] if rx.ndim == 1 else rx, rz.shape)
        ref = (rx, rz)
    zooms = [(_wheel_index(wheels, w), float(s), float(length)) for s, length, ws in windows
             for w in ws]
    zoom_rows, zoom_cols = _grid_shape(len(zooms)) if zooms else (0, 1)
    fig = new_figure(12.0, 2.3 * n + 2.8 * zoom_rows + 0.6, n + zoom_rows, zoom_cols)
    grid = fig.add_gridspec(n + zoom_rows, zoom_cols)
    _suptitle(fig, title)

    def draw(ax, j, lo=None, hi=None):
        pos = x - off[j]
        if ref is not None:
            rx, rz = ref[0][:, j], ref[1][:, j]
            sel = _inside(rx, lo, hi)
            rx, rz = rx[sel], rz[sel]
            k = decimate(rz, max_points) if lo is None else slice(None)
            ax.plot(rx[k], 1e3 * rz[k], label=reference_label, **_REFERENCE_STYLE)
        sel = _inside(pos, lo, hi)
        for i, (name, u) in enumerate(est.items()):
            p, z = pos[sel], u[sel, j]
            k = decimate(z, max_points) if lo is None else slice(None)
            ax.plot(p[k], 1e3 * z[k], color=f"C{i}", linewidth=0.8, alpha=0.85, label=name)
        ax.set_xlabel("road position under the wheel (m)")
        ax.set_ylabel("elevation (mm)")
        ax.grid(True, alpha=0.3)

    for j, wheel in enumerate(wheels):
        ax = fig.add_subplot(grid[j, :])
        draw(ax, j)
        for w, s, length in zooms:
            if w == j:
                ax.axvspan(s, s + length, color="0.5", alpha=0.2, linewidth=0)
        ax.set_title(wheel, loc="left", fontsize="medium")
        if j == 0:
            ax.legend(loc="upper right", fontsize="small", ncols=len(est) + 1)
    for k, (j, s, length) in enumerate(zooms):
        ax = fig.add_subplot(grid[n + k // zoom_cols, k % zoom_cols])
        draw(ax, j, s, s + length)
        ax.set_xlim(s, s + length)
        ax.set_title(f"zoom: {wheels[j]}, {s:g} to {s + length:g} m", loc="left",
                     fontsize="medium")
        ax.legend(loc="upper right", fontsize="small")
    return fig


def _inside(x: np.ndarray, lo: float | None, hi: float | None):
    if lo is None:
        return slice(None)
    inside = (x >= lo) & (x <= hi)
    # one sample either side so the line reaches the panel's edges
    return np.convolve(inside, np.ones(3, dtype=bool), mode="same") > 0


def plot_psd(spectra: Mapping[str, Sequence[Psd]], wheels: Sequence[str], *,
             reference: Sequence[Psd] | None = None, reference_label: str = "truth",
             bands: str | Sequence[tuple[str, float, float]] = "po-mo-go",
             title: str = "Displacement PSD of the road profile") -> Figure:
    """Displacement PSD (log-log) per wheel with wavebands and ISO 8608 class boundaries.

    Lines are the 1/24-octave means of the given spectra (:func:`smooth_psd`) from
    :data:`LOWEST_N` up; the ISO 8608 class in each legend label is fitted to the unsmoothed
    spectrum (:func:`~modelgen.metrics.spectrum.fit_iso8608`). Dashed lines are the class limits
    G_d(n0) (n / n0)^-2, n0 = 0.1 cycles/m, between A and B, ..., G and H.

    Parameters
    ----------
    spectra : mapping of str to sequence of Psd
        Per estimator, one :class:`~modelgen.metrics.spectrum.Psd` per wheel (n in cycles/m,
        G in m^3).
    wheels : sequence of str
        Wheel names, one panel each.
    reference : sequence of Psd, optional
        The reference (true or measured) profile's PSD per wheel.
    reference_label : str
    bands : str or sequence of (name, shortest m, longest m)
        Wavebands to shade (a :data:`~modelgen.metrics.spectrum.WAVEBANDS` preset or explicit).
    title : str

    Returns
    -------
    Figure
        Legend labels carry the ISO 8608 class fitted to each spectrum.
    """
    band_list = WAVEBANDS[bands] if isinstance(bands, str) else tuple(bands)
    rows, cols = _grid_shape(len(wheels))
    fig = new_figure(12.0, 3.8 * rows + 0.6, rows, cols)
    _suptitle(fig, title)
    for j, wheel in enumerate(wheels):
        ax = fig.add_subplot(rows, cols, j + 1)
        lines = [] if reference is None else [(reference_label, reference[j], _REFERENCE_STYLE)]
        lines += [(name, psds[j], {"color": f"C{i}", "linewidth": 0.9})
                  for i, (name, psds) in enumerate(spectra.items())]
        lows, highs, n_lo, n_hi = [], [], np.inf, 0.0
        for name, psd, style in lines:
            n, g = smooth_psd(psd)
            keep = (n >= LOWEST_N) & (g > 0)
            n, g = n[keep], g[keep]
            if not n.size:
                continue
            ax.loglog(n, g, label=f"{name} ({_iso_label(psd)})", **style)
            lows.append(g.min())
            highs.append(g.max())
            n_lo, n_hi = min(n_lo, n[0]), max(n_hi, n[-1])
        if lows:
            ax.set_xlim(n_lo, n_hi)
            top = max(highs) * 3
            ax.set_ylim(max(min(lows) / 3, top * 1e-10), top)
        for k, (name, shortest, longest) in enumerate(band_list):
            ax.axvspan(1.0 / longest, 1.0 / shortest, color=_BAND_COLOURS[k % 5], alpha=0.1,
                       linewidth=0, label=f"{name} {shortest:g}-{longest:g} m")
        _iso_lines(ax)
        ax.set_xlabel("spatial frequency (cycles/m)")
        ax.set_ylabel("displacement PSD (m³)")
        ax.text(0.99, 0.99, f"Welch, 1/{SMOOTHING}-octave means; dashed: ISO 8608 class limits",
                transform=ax.transAxes, ha="right", va="top", fontsize="x-small", color="0.3")
        ax.set_title(wheel, loc="left", fontsize="medium")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="lower left", fontsize="x-small")
    return fig


def smooth_psd(psd: Psd, fraction: int = SMOOTHING) -> tuple[np.ndarray, np.ndarray]:
    """Fractional-octave averages of a PSD for drawing on log axes.

    The positive frequencies are grouped in bands 2^(1/fraction) wide starting at the first
    bin; each non-empty band gives the mean n [cycles/m] and mean G [m^3] of its bins, so the
    variance (integral of G dn) per band is kept while the periodogram's scatter is averaged
    out. Where bins are wider than a band (the low end) every bin stays.

    Returns
    -------
    n, g : ndarray, shape (K,)
    """
    keep = (psd.n > 0) & np.isfinite(psd.g)
    n, g = psd.n[keep], psd.g[keep]
    if n.size < 2:
        return n, g
    band = np.floor(fraction * np.log2(n / n[0])).astype(int)
    count = np.bincount(band)
    used = count > 0
    mean_n = np.bincount(band, n)[used] / count[used]
    mean_g = np.bincount(band, g)[used] / count[used]
    return mean_n, mean_g


def _iso_label(psd: Psd) -> str:
    try:
        fit = fit_iso8608(psd)
    except DataError:
        return "ISO 8608 n/a"
    return f"ISO {fit.iso_class}"


def _iso_lines(ax) -> None:
    """ISO 8608 class limits G_d(n0) (n / n0)^-2 (grey) and class letters between them."""
    n_lo, n_hi = ax.get_xlim()
    g_lo, g_hi = ax.get_ylim()
    n = np.geomspace(n_lo, n_hi, 50)
    at = n_hi / 1.4  # class letters near the high-frequency end, inside the axes
    for letter in ROAD_CLASSES:
        upper = 2.0 * iso8608_gd0(letter)
        if letter != ROAD_CLASSES[-1]:
            ax.plot(n, upper * (n / N0) ** -2.0, color="0.55", linewidth=0.6, linestyle="--")
        mid = iso8608_gd0(letter) * (at / N0) ** -2.0
        if g_lo < mid < g_hi:
            ax.text(at, mid, letter, color="0.35", fontsize="small", ha="center", va="center",
                    bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.7, "pad": 1})
    ax.set_xlim(n_lo, n_hi)
    ax.set_ylim(g_lo, g_hi)


def plot_error_histograms(errors: Mapping[str, np.ndarray], *, reference_label: str = "truth",
                          bins: int = 80, title: str | None = None) -> Figure:
    """Histogram of the road-elevation error (estimate - reference) per estimator, in mm.

    Parameters
    ----------
    errors : mapping of str to array_like
        Errors (m), any shape (all wheels pooled); NaN samples are ignored.
    reference_label : str
        What the estimates are compared with (for the title).
    bins : int
        Number of bins over the common range (0.1 to 99.9 percentile of all errors).
    title : str, optional

    Returns
    -------
    Figure
        Each panel states the mean, standard deviation and RMS (mm) of all samples, the sample
        count and how many lie beyond the drawn range.
    """
    data = {k: 1e3 * np.asarray(v, float).ravel() for k, v in errors.items()}
    data = {k: v[np.isfinite(v)] for k, v in data.items()}
    pooled = np.concatenate([v for v in data.values() if v.size] or [np.zeros(1)])
    lo, hi = np.percentile(pooled, [0.1, 99.9])
    half = max(abs(lo), abs(hi), 1e-6)
    edges = np.linspace(-half, half, bins + 1)
    fig = new_figure(4.0 * max(len(data), 1) + 0.5, 3.8, 1, max(len(data), 1))
    _suptitle(fig, title or f"Road elevation error per estimator (estimate - {reference_label})")
    axes = fig.subplots(1, max(len(data), 1), sharex=True, squeeze=False)[0]
    for i, (ax, (name, e)) in enumerate(zip(axes, data.items(), strict=False)):
        ax.set_xlabel("elevation error (mm)")
        ax.set_ylabel("probability density (1/mm)")
        ax.set_title(name, loc="left", fontsize="medium")
        ax.grid(True, alpha=0.3)
        if not e.size:
            ax.text(0.5, 0.5, "no samples to compare", transform=ax.transAxes, ha="center")
            continue
        density, _, _ = ax.hist(e, bins=edges, density=True, color=f"C{i}", alpha=0.75,
                                label=name)
        ax.set_ylim(0.0, 1.7 * float(np.max(density)))  # headroom: the legend sits above
        outside = int(np.count_nonzero((e < edges[0]) | (e > edges[-1])))
        mean, std, rms = e.mean(), e.std(), np.sqrt(np.mean(e**2))
        ax.axvline(mean, color="black", linewidth=0.8, label=f"mean {mean:.3g} mm")
        ax.plot([], [], " ", label=f"std {std:.3g} mm, RMS {rms:.3g} mm")
        ax.plot([], [], " ", label=f"{e.size} samples, {outside} outside the axis")
        ax.legend(loc="upper left", fontsize="x-small")
    return fig


def plot_states(time, estimates: Mapping[str, np.ndarray], names: Sequence[str],
                units: Sequence[str], *, truth=None, window: tuple[float, float] | None = None,
                max_points: int = MAX_POINTS, title: str = "States and their estimates"
                ) -> Figure:
    """A few coordinates (wheel heights, heave, roll, ...) and their estimates over time.

    Parameters
    ----------
    time : array_like, shape (N,)
        Sample times (s).
    estimates : mapping of str to array_like, shape (N, k)
        Estimated coordinates per estimator, in SI units (m, rad).
    names, units : sequence of str, length k
        Axis labels and SI units of the columns (m and rad are drawn as mm and mrad).
    truth : array_like, shape (N, k), optional
        The true coordinates.
    window : (t0, t1), optional
        Time window (s); default the whole trace.
    max_points : int
    title : str

    Returns
    -------
    Figure
    """
    t = np.asarray(time, dtype=float)
    k = len(names)
    est = {n: _check_columns(f"estimate {n!r}", v, k, t.size) for n, v in estimates.items()}
    tru = None if truth is None else _check_columns("truth", truth, k, t.size)
    sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
    tw = t[sel]
    fig = new_figure(12.0, 1.8 * k + 1.0, k, 1, row_gap=0.3)
    _suptitle(fig, title)
    axes = fig.subplots(k, 1, sharex=True, squeeze=False)[:, 0]
    for c, ax in enumerate(axes):
        factor, unit = _scale(units[c])
        if tru is not None:
            idx = decimate(tru[sel, c], max_points)
            # wide and underneath: estimates that match it stay visible on top
            ax.plot(tw[idx], factor * tru[sel, c][idx], label="truth", color="black",
                    linewidth=2.4, alpha=0.45, zorder=1)
        for i, (name, v) in enumerate(est.items()):
            idx = decimate(v[sel, c], max_points)
            ax.plot(tw[idx], factor * v[sel, c][idx], color=f"C{i}", linewidth=0.8,
                    linestyle=("-", "--", "-.", ":")[i % 4], label=name)
        ax.set_ylabel(f"{names[c]} ({unit})")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")  # shared by the stacked panels
    if est or tru is not None:
        axes[0].legend(loc="upper right", fontsize="small", ncols=len(est) + 1)
    else:  # an estimator without states (the inertial profiler) and no truth
        axes[0].text(0.5, 0.5, "no estimated states", transform=axes[0].transAxes,
                     ha="center", va="center")
    return fig


def plot_loads(time, forces: Mapping[str, np.ndarray], wheels: Sequence[str], *, truth=None,
               static=None, axles: Sequence[tuple[str, int, int]] = (),
               window: tuple[float, float] | None = None, max_points: int = MAX_POINTS,
               title: str = "Tyre loads and load transfer") -> Figure:
    """Vertical tyre force per wheel (static + dynamic, N) and the load transfer ratio per axle.

    Parameters
    ----------
    time : array_like, shape (N,)
        Sample times (s).
    forces : mapping of str to array_like, shape (N, n)
        Estimated tyre force per wheel (N) per estimator.
    wheels : sequence of str, length n
    truth : array_like, shape (N, n), optional
        True tyre forces (N).
    static : array_like, shape (n,), optional
        Static wheel loads (N), drawn as dotted lines.
    axles : sequence of (label, left column, right column)
        Axles (e.g. ``("front axle", 2, 3)``) whose LTR = (F_right - F_left) /
        (F_right + F_left) is drawn, one panel each.
    window : (t0, t1), optional
        Time window (s); default the whole trace.
    max_points : int
    title : str

    Returns
    -------
    Figure
    """
    t = np.asarray(time, dtype=float)
    n = len(wheels)
    est = {k: _check_columns(f"forces {k!r}", v, n, t.size) for k, v in forces.items()}
    tru = None if truth is None else _check_columns("true forces", truth, n, t.size)
    sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
    tw = t[sel]
    rows, cols = _grid_shape(n)
    ltr_rows = 1 if axles else 0
    width = cols * max(1, len(axles))  # grid columns: wheel panels and axle panels tile it
    fig = new_figure(12.0, 2.8 * (rows + ltr_rows) + 0.6, rows + ltr_rows, width)
    _suptitle(fig, title)
    grid = fig.add_gridspec(rows + ltr_rows, width)
    span = width // cols

    def lines(ax, series, column, scale=1.0):
        for i, (name, style, values) in enumerate(series):
            v = values[sel, column] * scale
            idx = decimate(v, max_points)
            ax.plot(tw[idx], v[idx], label=name, **(style or {
                "color": f"C{i - (tru is not None)}", "linewidth": 0.8, "alpha": 0.85}))

    series = ([] if tru is None else [("truth", _REFERENCE_STYLE, tru)]) + [
        (k, None, v) for k, v in est.items()]
    for j, wheel in enumerate(wheels):
        r, c = divmod(j, cols)
        ax = fig.add_subplot(grid[r, c * span:(c + 1) * span])
        lines(ax, series, j)
        if static is not None:
            ax.axhline(float(np.asarray(static)[j]), color="0.4", linestyle=":",
                       linewidth=0.8, label="static load")
        ax.set_title(wheel, loc="left", fontsize="medium")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("tyre force (N)")
        ax.grid(True, alpha=0.3)
        if j == 0:
            ax.legend(loc="upper right", fontsize="x-small")
    if axles:
        pairs = [(a, b) for _, a, b in axles]
        ltr = [(name, style, axle_load_transfer(values, pairs)) for name, style, values in series]
        for m, (label, a, b) in enumerate(axles):
            step = width // len(axles)
            ax = fig.add_subplot(grid[rows, m * step:(m + 1) * step])
            lines(ax, ltr, m)
            ax.set_title(f"{label}: {wheels[a]} / {wheels[b]}", loc="left",
                         fontsize="medium")
            ax.set_xlabel("time (s)")
            ax.set_ylabel("load transfer ratio (-)")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize="x-small")
    return fig
