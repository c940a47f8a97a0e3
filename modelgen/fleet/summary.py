"""The batch's summary table as Parquet (pyarrow) and CSV, written atomically."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

from modelgen.fleet.segments import COLUMNS
from modelgen.io.atomic import atomic_open, atomic_path

_FLOATS = {"start_m", "end_m", "iri_m_per_km", "gd_n0_m3", "energy_po_m2", "energy_mo_m2",
           "energy_go_m2", "peak_abs_ltr", "residual_rms", "start_lat_deg", "start_lon_deg",
           "end_lat_deg", "end_lon_deg", "drive_start_s", "valid_share", "mean_speed_mps"}
_INTS = {"segment", "samples"}
#: The segment's own summary columns a GeoJSON feature carries beside the IRI per track.
GEOJSON_COLUMNS = ("status", "message", "vehicle", "drive_start", "drive_start_s", "samples",
                   "valid_share", "mean_speed_mps")


def write_summary(out_dir: Path, rows: list[dict[str, Any]]) -> tuple[Path, Path]:
    """``summary.parquet`` and ``summary.csv`` in ``out_dir``: one row per drive x input x
    segment (:data:`~modelgen.fleet.segments.COLUMNS`), failed drives with one row each."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = {c: [_value(c, r.get(c)) for r in rows] for c in COLUMNS}
    types = {c: pa.float64() if c in _FLOATS else pa.int64() if c in _INTS else pa.string()
             for c in COLUMNS}
    table = pa.table({c: pa.array(v, type=types[c]) for c, v in columns.items()})
    parquet, text = Path(out_dir) / "summary.parquet", Path(out_dir) / "summary.csv"
    with atomic_path(parquet, force=True) as tmp:
        pq.write_table(table, tmp)
    with atomic_open(text, "w", force=True) as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(COLUMNS)
        for r in rows:
            writer.writerow(["" if _value(c, r.get(c)) is None else repr(_value(c, r.get(c)))
                             if c in _FLOATS else _value(c, r.get(c)) for c in COLUMNS])
    return parquet, text


def write_geojson(path: Path, drives: list[dict[str, Any]]) -> Path:
    """A GeoJSON FeatureCollection: one LineString per drive segment (lon, lat), with the
    segment's IRI per wheel track (its track row: the mean over the tyres in that track,
    m/km), its ISO 8608 classes, its distance range and the summary's segment columns
    (:data:`GEOJSON_COLUMNS`) as properties; drives without GPS channels are left out."""
    import json

    features = []
    for d in drives:
        rows = [r for r in d["rows"] if r.get("status") in ("ok", "partial")
                and r.get("kind", "track") == "track"]
        for seg in d.get("paths") or []:
            mine = [r for r in rows if r["segment"] == seg["segment"]]
            props: dict[str, Any] = {"drive": Path(d["file"]).name, "segment": seg["segment"],
                                     "start_m": seg["start_m"], "end_m": seg["end_m"]}
            if mine:
                props.update({c: _value(c, mine[0].get(c)) for c in GEOJSON_COLUMNS})
            for r in sorted(mine, key=lambda r: r["track"]):
                props[f"iri_{r['track']}_m_per_km"] = float(r["iri_m_per_km"])
                props[f"iso8608_{r['track']}"] = r["iso8608_class"]
            features.append({"type": "Feature", "properties": props,
                             "geometry": {"type": "LineString",
                                          "coordinates": seg["coordinates"]}})
    with atomic_open(path, "w", force=True) as fh:
        json.dump({"type": "FeatureCollection", "features": features}, fh)
    return Path(path)


def _value(column: str, value: Any) -> Any:
    if value is None:
        return None
    if column in _FLOATS:
        v = float(value)
        return None if math.isnan(v) else v
    if column in _INTS:
        return int(value)
    return str(value)
