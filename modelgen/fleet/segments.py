"""The summary rows of one drive: per road input (tyre) and segment, the road engineer's and
the vehicle engineer's numbers."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from modelgen.errors import DataError
from modelgen.metrics.iri import iri_segments, segment_bounds
from modelgen.metrics.spectrum import displacement_psd, fit_iso8608, waveband_energies

#: The summary's columns, in order (units in the names).
COLUMNS = ("drive", "input_hash", "status", "message", "vehicle", "drive_start",
           "drive_start_s", "kind", "input", "track", "segment",
           "start_m", "end_m", "iri_m_per_km", "iso8608_class", "gd_n0_m3",
           "energy_po_m2", "energy_mo_m2", "energy_go_m2", "peak_abs_ltr", "residual_rms",
           "samples", "valid_share", "mean_speed_mps",
           "start_lat_deg", "start_lon_deg", "end_lat_deg", "end_lon_deg")
#: A segment whose share of samples the estimate marks valid is below this is ``partial``,
#: not ``ok``: more than a tenth of it is gaps or settling, which its IRI bridges linearly.
MIN_VALID_SHARE = 0.9
#: The columns a track row averages over its tyres (the others are the segment's own).
_TRACK_MEAN = ("iri_m_per_km", "gd_n0_m3", "energy_po_m2", "energy_mo_m2", "energy_go_m2")
#: m: spacing of the points of a segment's map line.
PATH_STEP_M = 5.0
#: Samples up to which a profile's IRI is computed in one call (exactly ``modelgen iri``'s);
#: longer profiles go window by window (the exact IRI's working memory is about 1 kB per
#: sample): :data:`WINDOW_SEGMENTS` segments at a time, each after a run-in of
#: :data:`RUN_IN_M`, over which the golden car forgets its state (its slowest mode decays as
#: exp(-2.59 t): e^-35 over 300 m at 80 km/h), so the windows agree with one call to ~1e-12.
WHOLE_IRI_SAMPLES = 400_000
WINDOW_SEGMENTS = 10
RUN_IN_M = 300.0


def drive_rows(drive: str, digest: str, distance: np.ndarray, road: np.ndarray,
               inputs: tuple[str, ...], tracks: dict[str, str], stats: Any,
               pairs: list[tuple[str, int, int]], segment_m: float,
               position: tuple[np.ndarray, np.ndarray] | None = None, *,
               time: np.ndarray | None = None, valid: np.ndarray | None = None,
               info: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """One row per input and segment (``kind`` ``tyre``), then one per wheel track and
    segment (``kind`` ``track``: the mean of the IRI, G_d(n0) and waveband energies over the
    tyres that roll that track, the largest |LTR|, their ISO 8608 classes).

    Parameters
    ----------
    distance : ndarray (N,)
        The front axle's travelled distance (m), the estimate file's ``distance_m``.
    road : ndarray (N, n_u)
        The estimated road under each tyre (m).
    tracks : dict
        Input -> "left", "right" or "centre".
    stats : segment statistics
        ``peak`` (n_segments, n_axles): peak |load transfer ratio| of each left/right axle
        (``pairs``) per segment; ``residual_rms(n)``: the RMS of max |y - q_hat| (m or rad)
        per segment (:class:`modelgen.fleet.drive._SegmentStats`).
    segment_m : float
        Segment length (m).
    position : (lat, lon) of ndarray (N,), optional
        The drive's GPS track (degrees): each row then carries its segment's end points.
    time : ndarray (N,), optional
        The time of each sample (s): the segment's ``mean_speed_mps`` (distance over time
        from its first to its last sample).
    valid : ndarray (N,) bool, optional
        The estimate's validity (None: every sample): ``valid_share`` per segment; below
        :data:`MIN_VALID_SHARE` the segment's status is ``partial``, with a message.
    info : dict, optional
        ``vehicle``, ``drive_start`` (text), ``drive_start_s`` for every row.

    The IRI is :func:`~modelgen.metrics.iri.iri_segments` of (distance, road) over the rows
    :func:`~modelgen.io.profile_text.profile_rows` keeps (valid, distance advancing), as
    ``modelgen iri`` computes it from the estimate file; the spectrum figures are of that
    profile resampled on a uniform grid (the estimate's ``.erd`` profile).
    """
    from modelgen.io.profile_text import profile_rows

    rows: list[dict[str, Any]] = []
    everyone = {"vehicle": "", "drive_start": "", "drive_start_s": float("nan"),
                **(info or {})}
    all_distance = distance
    keep = profile_rows(distance, valid)
    if not keep.all():
        distance, road = distance[keep], road[keep]
    step = (distance[-1] - distance[0]) / max(distance.size - 1, 1)  # the .erd grid's
    axle_of = {i: a for a, (_, left, right) in enumerate(pairs) for i in (left, right)}
    for j, name in enumerate(inputs):
        starts, ends, values = profile_iri(distance, road[:, j], segment_m)
        residual_rms = stats.residual_rms(len(starts))
        for k, (a, b, value) in enumerate(zip(starts, ends, values, strict=True)):
            lo, hi = np.searchsorted(all_distance, [a, b])
            k0 = int(np.ceil((a - distance[0]) / step)) if step > 0 else 0
            k1 = int(np.ceil((b - distance[0]) / step)) if step > 0 else 0
            grid = distance[0] + step * np.arange(k0, k1)
            row = {"drive": drive, "input_hash": digest, "status": "ok", "message": "",
                   **everyone, "kind": "tyre",
                   "input": name, "track": tracks.get(name, ""), "segment": k,
                   "start_m": float(a), "end_m": float(b), "iri_m_per_km": float(value),
                   "samples": int(hi - lo)}
            row.update(_share_and_speed(lo, hi, all_distance, time, valid))
            row.update(_spectrum(grid, np.interp(grid, distance, road[:, j])))
            a_ = axle_of.get(j)
            peak = stats.peak[k, a_] if a_ is not None and k < stats.peak.shape[0] and \
                a_ < stats.peak.shape[1] else float("nan")
            row["peak_abs_ltr"] = float(peak)
            row["residual_rms"] = float(residual_rms[k])
            if position is not None:
                for end, at in (("start", a), ("end", b)):
                    row[f"{end}_lat_deg"] = float(np.interp(at, all_distance,
                                                            position[0]))
                    row[f"{end}_lon_deg"] = float(np.interp(at, all_distance,
                                                            position[1]))
            rows.append(row)
    return rows + track_rows(rows)


def _share_and_speed(lo: int, hi: int, distance: np.ndarray, time: np.ndarray | None,
                     valid: np.ndarray | None) -> dict[str, Any]:
    """valid_share, mean_speed_mps and the status of the samples lo:hi of a segment."""
    n = hi - lo
    share = 1.0 if valid is None or n == 0 else float(np.count_nonzero(valid[lo:hi]) / n)
    speed = float("nan")
    if time is not None and n >= 2 and time[hi - 1] > time[lo]:
        speed = float((distance[hi - 1] - distance[lo]) / (time[hi - 1] - time[lo]))
    out: dict[str, Any] = {"valid_share": share, "mean_speed_mps": speed}
    if share < MIN_VALID_SHARE:
        out.update(status="partial", message=f"valid share {share:.3f} < {MIN_VALID_SHARE}: "
                   f"{n - int(round(share * n))} of {n} samples are gaps or settling after a "
                   "restart; the IRI bridges them linearly")
    return out


def track_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per wheel track and segment from a drive's tyre rows (:func:`drive_rows`)."""
    out = []
    tracks = list(dict.fromkeys(r["track"] for r in rows if r.get("kind") == "tyre"))
    segments = sorted({r["segment"] for r in rows if r.get("kind") == "tyre"})
    for track in tracks:
        for k in segments:
            mine = [r for r in rows if r.get("kind") == "tyre" and r["track"] == track
                    and r["segment"] == k]
            row = {**mine[0], "kind": "track", "input": ""}
            for c in _TRACK_MEAN:
                row[c] = float(np.mean([r[c] for r in mine]))
            row["iso8608_class"] = ",".join(sorted({r["iso8608_class"] for r in mine
                                                    if r["iso8608_class"]}))
            row["peak_abs_ltr"] = float(np.fmax.reduce([r["peak_abs_ltr"] for r in mine]))
            out.append(row)
    return out


def profile_iri(distance: np.ndarray, z: np.ndarray, segment_m: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment starts, ends (m) and IRI (m/km) of a profile: one call of
    :func:`~modelgen.metrics.iri.iri_segments` up to :data:`WHOLE_IRI_SAMPLES` samples, else
    window by window (module constants) with the same segment bounds."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if distance.size <= WHOLE_IRI_SAMPLES:
            r = iri_segments(distance, z, segment_m)
            return r.start_m, r.end_m, r.iri_m_per_km
        starts, ends = segment_bounds(distance, segment_m)
        values = np.empty(starts.size)
        for w in range(0, starts.size, WINDOW_SEGMENTS):
            a, b = starts[w], ends[min(w + WINDOW_SEGMENTS, starts.size) - 1]
            lo = int(np.searchsorted(distance, a - RUN_IN_M))
            hi = min(distance.size, int(np.searchsorted(distance, b, side="right")) + 16)
            r = iri_segments(distance[lo:hi], z[lo:hi], segment_m, start=float(a))
            count = min(WINDOW_SEGMENTS, starts.size - w)
            values[w:w + count] = r.iri_m_per_km[:count]
    return starts, ends, values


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
