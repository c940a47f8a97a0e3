"""Estimates as files: ``.csv`` (road, zeta and states per sample) or ``.erd`` (road profile).

An estimate CSV holds ``time_s``, ``distance_m``, ``road_<input>_m`` for each road input, then
``zeta_<input>_N`` and the estimated states ``<coordinate>_<unit>`` and
``<coordinate>_d_<rate unit>``; its metadata are the estimate's provenance
(:meth:`modelgen.estimation.observer.Observer.provenance`: vehicle and its file's hash,
parameter values, gains and their design, variant, generator version, layout hash), so the
estimate can be reproduced from its file. As ``.erd`` it holds the road profile per tyre
against distance (mm, uniform spacing; a variable-speed drive is resampled), the provenance as
``MODELGEN key: value`` header lines.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import DataError, SpecError
from modelgen.estimation.baselines import BASELINES, BaselineEstimate
from modelgen.estimation.estimate import Estimate
from modelgen.estimation.gaps import valid_from_record, with_invalid_runs
from modelgen.estimation.inputs import recorded_vehicle
from modelgen.io.csv import read_measurement_csv, write_measurement_csv
from modelgen.io.erd import profile_from_arrays, write_erd
from modelgen.io.metadata import decode_metadata, encode_metadata
from modelgen.observers.layout import observer_layout
from modelgen.world.measurement import Measurement, coordinate_channel, rate_channel


def estimate_columns(est: Estimate, units: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The estimate CSV's columns (after ``time_s``), in schema order."""
    cols: dict[str, np.ndarray] = {"distance_m": est.distance}
    for j, name in enumerate(est.inputs):
        cols[f"road_{name}_m"] = est.u[:, j]
    for j, name in enumerate(est.inputs):
        cols[f"zeta_{name}_N"] = est.zeta[:, j]
    coords = est.layout.coordinates
    for i, (c, unit) in enumerate(zip(coords, units, strict=True)):
        cols[coordinate_channel(c, unit)] = est.q_hat[:, i]
    for i, (c, unit) in enumerate(zip(coords, units, strict=True)):
        cols[rate_channel(c, unit)] = est.qd_hat[:, i]
    return cols


def baseline_columns(est: BaselineEstimate, units: tuple[str, ...],
                     coordinates: tuple[str, ...]) -> dict[str, np.ndarray]:
    """A baseline estimate's CSV columns (after ``time_s``): distance, road, and the states
    when the method has them."""
    cols: dict[str, np.ndarray] = {"distance_m": est.distance}
    for j, name in enumerate(est.inputs):
        cols[f"road_{name}_m"] = est.u[:, j]
    pairs = list(zip(coordinates, units, strict=True))
    if est.q_hat is not None and est.qd_hat is not None:
        for i, (c, unit) in enumerate(pairs):
            cols[coordinate_channel(c, unit)] = est.q_hat[:, i]
        for i, (c, unit) in enumerate(pairs):
            cols[rate_channel(c, unit)] = est.qd_hat[:, i]
    return cols


def save_estimate(path: str | os.PathLike[str], est: Estimate | BaselineEstimate,
                  units: tuple[str, ...], metadata: dict[str, Any] | None = None, *,
                  force: bool = False, coordinates: tuple[str, ...] | None = None) -> Path:
    """Write an estimate (an observer's or a baseline's) as CSV or ERD with its provenance
    (``est.metadata``) and ``metadata``, atomically.

    ``coordinates`` (the vehicle's, in order) are needed for a baseline estimate with states.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if isinstance(est, BaselineEstimate):
        meta = {"vehicle": est.vehicle, "estimator": est.method,
                **with_invalid_runs(est.metadata, getattr(est, "valid", None)),
                **(metadata or {})}
        label = est.method
    else:
        meta = {"vehicle": est.vehicle, "observer": est.method, "scheme": est.scheme,
                "estimator": f"{est.method}-{est.scheme}", **est.metadata, **(metadata or {})}
        label = f"{est.method}-{est.scheme}"
    if suffix == ".csv":
        if isinstance(est, BaselineEstimate):
            if est.q_hat is not None and coordinates is None:
                raise SpecError("save_estimate of a baseline estimate with states needs the "
                                "vehicle's coordinates (coordinates=model.coordinates)")
            cols = baseline_columns(est, units, coordinates or ())
        else:
            cols = estimate_columns(est, units)
        return write_measurement_csv(path, est.time, cols, encode_metadata(meta), force=force)
    if suffix == ".erd":
        distance, profiles = distance_profiles(est)
        channels = {f"road_{n}": profiles[:, j] for j, n in enumerate(est.inputs)}
        profile = profile_from_arrays(float(distance[1] - distance[0]), channels,
                                      x0=float(distance[0]), units="mm",
                                      title=f"modelgen {label} {est.vehicle}",
                                      header_lines=[f"MODELGEN {k}: {v}" for k, v in
                                                    encode_metadata(meta).items()])
        return write_erd(path, profile, force=force)
    raise SpecError(f"{path}: unknown estimate format {suffix!r}; valid: .csv, .erd")


def stream_estimate_csv(path: str | os.PathLike[str], pieces: Iterable[Estimate],
                        units: tuple[str, ...], *, force: bool = False) -> Iterator[Estimate]:
    """Write an observer's estimate given as consecutive pieces (:meth:`Observer.stream`) to
    a CSV, piece by piece, yielding each piece once written: the file's text is
    :func:`save_estimate`'s for the whole, and it appears (atomically) only when the last
    piece is written; an error or an abandoned iteration leaves no file."""
    from modelgen.io.atomic import atomic_open
    from modelgen.io.csv import TIME_COLUMN, csv_header, write_csv_rows

    where = f"{path}: "
    with atomic_open(path, "w", force=force) as handle:
        names, first = None, 0
        for est in pieces:
            cols = estimate_columns(est, units)
            if names is None:
                meta = {"vehicle": est.vehicle, "observer": est.method, "scheme": est.scheme,
                        "estimator": f"{est.method}-{est.scheme}", **est.metadata}
                names = [TIME_COLUMN, *cols]
                handle.write(csv_header(names, encode_metadata(meta), where))
            write_csv_rows(handle, est.time, cols, names, first, where)
            first += len(est.time)
            yield est
        if names is None:
            raise DataError(f"{where}no samples to write")


def distance_profiles(est: Any) -> tuple[np.ndarray, np.ndarray]:
    """The road under each tyre on a uniform distance grid (the front axle's distance).

    The grid spacing is the mean distance per sample; linear interpolation.
    """
    d = np.asarray(est.distance, dtype=np.float64)
    if not np.all(np.diff(d) > 0):
        raise DataError("the estimate's distance does not increase (vehicle stopped?): "
                        "cannot write a distance-domain profile")
    grid = np.linspace(d[0], d[-1], d.size)
    return grid, np.column_stack([np.interp(grid, d, est.u[:, j])
                                  for j in range(est.u.shape[1])])


def load_estimate(path: str | os.PathLike[str]) -> tuple[Estimate, Measurement]:
    """Read an estimate CSV back: the Estimate and a truth-less Measurement on its time base.

    The observer's internal state is not stored in the file: ``states`` has no columns.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such estimate file")
    table = read_measurement_csv(path)
    meta = decode_metadata(table.metadata)
    vehicle, method = meta.get("vehicle"), meta.get("observer")
    if vehicle and meta.get("estimator") in BASELINES:
        raise DataError(f"{path} is a {meta['estimator']} estimate: reading it back as an "
                        "Estimate (for `modelgen report`) takes an observer's estimate file")
    if not vehicle or not method:
        raise DataError(f"{path}: not an estimate file (no 'vehicle'/'observer' metadata); "
                        "write it with `modelgen estimate --out FILE.csv`")
    model = recorded_vehicle(meta, str(path))
    layout = observer_layout(model, str(method))
    cols = table.columns

    def block(names: list[str]) -> np.ndarray:
        missing = [n for n in names if n not in cols]
        if missing:
            raise DataError(f"{path}: estimate columns missing: {missing}")
        return np.column_stack([cols[n] for n in names])

    units = model.coordinate_units
    u = block([f"road_{n}_m" for n in model.inputs])
    zeta = block([f"zeta_{n}_N" for n in model.inputs])
    pairs = list(zip(model.coordinates, units, strict=True))
    q_hat = block([coordinate_channel(c, s) for c, s in pairs])
    qd_hat = block([rate_channel(c, s) for c, s in pairs])
    distance = block(["distance_m"])[:, 0]
    speed = np.gradient(distance, table.time)
    try:  # the samples the estimate marks not valid (gaps), from its header
        valid = valid_from_record(meta.get("gaps"), table.time.size)
    except DataError as exc:
        raise DataError(f"{path}: {exc}") from None
    est = Estimate(model.name, str(method), str(meta.get("scheme", "?")), table.time, distance,
                   np.empty((table.time.size, 0)), zeta, u, q_hat, qd_hat, {}, layout,
                   model.inputs, meta, valid)
    meas = Measurement(model.name, "file", table.time, distance, speed, {}, None, meta)
    return est, meas
