"""The summary rows of one drive: per road input (tyre) and segment, the road engineer's and
the vehicle engineer's numbers."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from modelgen.errors import DataError
from modelgen.metrics.iri import iri_segments
from modelgen.metrics.spectrum import displacement_psd, fit_iso8608, waveband_energies

#: The summary's columns, in order (units in the names).
COLUMNS = ("drive", "input_hash", "status", "message", "input", "track", "segment",
           "start_m", "end_m", "iri_m_per_km", "iso8608_class", "gd_n0_m3",
           "energy_po_m2", "energy_mo_m2", "energy_go_m2", "peak_abs_ltr", "residual_rms",
           "samples", "start_lat_deg", "start_lon_deg", "end_lat_deg", "end_lon_deg")
#: m: spacing of the points of a segment's map line.
PATH_STEP_M = 5.0


def drive_rows(drive: str, digest: str, distance: np.ndarray, road: np.ndarray,
               inputs: tuple[str, ...], tracks: dict[str, str], ltr: dict[int, np.ndarray],
               residual: np.ndarray, segment_m: float,
               position: tuple[np.ndarray, np.ndarray] | None = None
               ) -> list[dict[str, Any]]:
    """One row per input and segment.

    Parameters
    ----------
    distance : ndarray (N,)
        The front axle's travelled distance (m), the estimate file's ``distance_m``.
    road : ndarray (N, n_u)
        The estimated road under each tyre (m).
    tracks : dict
        Input -> "left", "right" or "centre".
    ltr : dict of int to ndarray (N,)
        |load transfer ratio| per sample of each input's axle (inputs in left/right pairs).
    residual : ndarray (N,)
        max |y - q_hat| per sample (m or rad).
    segment_m : float
        Segment length (m).
    position : (lat, lon) of ndarray (N,), optional
        The drive's GPS track (degrees): each row then carries its segment's end points.

    The IRI is :func:`~modelgen.metrics.iri.iri_segments` of (distance, road) as ``modelgen
    iri`` computes it from the estimate file; the spectrum figures are of the profile
    resampled on a uniform grid (the estimate's ``.erd`` profile).
    """
    rows: list[dict[str, Any]] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        iri = [iri_segments(distance, road[:, j], segment_m) for j in range(road.shape[1])]
    grid = np.linspace(distance[0], distance[-1], distance.size)
    for j, name in enumerate(inputs):
        profile = np.interp(grid, distance, road[:, j])
        result = iri[j]
        for k, (a, b, value) in enumerate(zip(result.start_m, result.end_m,
                                              result.iri_m_per_km, strict=True)):
            inside = (distance >= a) & (distance < b)
            on_grid = (grid >= a) & (grid < b)
            row = {"drive": drive, "input_hash": digest, "status": "ok", "message": "",
                   "input": name, "track": tracks.get(name, ""), "segment": k,
                   "start_m": float(a), "end_m": float(b), "iri_m_per_km": float(value),
                   "samples": int(inside.sum())}
            row.update(_spectrum(grid[on_grid], profile[on_grid]))
            row["peak_abs_ltr"] = float(np.max(ltr[j][inside])) if j in ltr and inside.any() \
                else float("nan")
            row["residual_rms"] = float(np.sqrt(np.mean(residual[inside] ** 2))) \
                if inside.any() else float("nan")
            if position is not None:
                for end, at in (("start", a), ("end", b)):
                    row[f"{end}_lat_deg"] = float(np.interp(at, distance, position[0]))
                    row[f"{end}_lon_deg"] = float(np.interp(at, distance, position[1]))
            rows.append(row)
    return rows


def segment_paths(distance: np.ndarray, position: tuple[np.ndarray, np.ndarray],
                  rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The map line (lon, lat points every :data:`PATH_STEP_M` m) of each segment of the
    rows, once per segment."""
    out, seen = [], set()
    for r in rows:
        if r["segment"] in seen:
            continue
        seen.add(r["segment"])
        a, b = r["start_m"], r["end_m"]
        at = np.append(np.arange(a, b, PATH_STEP_M), b)
        lat, lon = np.interp(at, distance, position[0]), np.interp(at, distance, position[1])
        out.append({"segment": r["segment"], "start_m": a, "end_m": b,
                    "coordinates": [[float(x), float(y)] for x, y in zip(lon, lat,
                                                                          strict=True)]})
    return out


def _spectrum(x: np.ndarray, z: np.ndarray) -> dict[str, Any]:
    out: dict[str, Any] = {"iso8608_class": "", "gd_n0_m3": float("nan"),
                           "energy_po_m2": float("nan"), "energy_mo_m2": float("nan"),
                           "energy_go_m2": float("nan")}
    if x.size < 16:
        return out
    try:
        fit = fit_iso8608(displacement_psd(x, z))
        out["iso8608_class"], out["gd_n0_m3"] = fit.iso_class, float(fit.gd_n0)
    except DataError:
        pass
    energies = waveband_energies(x, z)
    for band in ("po", "mo", "go"):
        out[f"energy_{band}_m2"] = float(energies[band.upper()])
    return out


def failed_row(drive: str, digest: str, message: str) -> dict[str, Any]:
    """The row of a drive that could not be processed."""
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(drive=drive, input_hash=digest, status="failed", message=message)
    return row
