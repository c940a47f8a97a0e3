"""One drive of a batch: the estimate file and the summary rows, isolated (a failure is a
row with ``estimate``'s one-line message, never an exception).

A CSV drive run by an observer on channels that give y directly is streamed: a first pass
reads the speed (the gains are designed at the drive's mean speed, as ``estimate`` does), a
second runs the observer piece by piece (:meth:`Observer.stream`) and writes the estimate file
piece by piece (:func:`stream_estimate_csv`); in memory stay one piece and the per-sample
arrays the summary needs (distance, time, road per tyre in float64, validity: 49 bytes per
sample for the full car; a 10-minute full-car drive at 1 kHz peaks at 347 MB RSS). The estimate
file is byte for byte ``modelgen estimate``'s. Other drives are read through
:func:`~modelgen.world.recording.load_recording` as ``estimate`` reads them and loaded whole,
up to :data:`MAX_WHOLE_SAMPLES`: MDF4, logger files a sensor file maps, stamps to resample,
baselines, channels that need zero-phase preprocessing, and drives with a gap in a channel the
observer reads (``estimate`` interpolates across a gap and fills a wheel's road there from its
track partner, which a piece cannot; the same 10-minute drive with one gap peaks at 1.6 GB).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import DataError, ModelgenError
from modelgen.estimation.gaps import drive_warning, valid_from_record
from modelgen.fleet.config import BatchConfig
from modelgen.fleet.segments import drive_rows, failed_row, segment_paths
from modelgen.io.profile_text import profile_rows

#: Samples above which a drive that cannot be streamed is refused (about 2.3 GB of estimate
#: for the full car at float64).
MAX_WHOLE_SAMPLES = 4_000_000


@dataclass
class DriveResult:
    """What a drive gave: its rows, whether it was streamed, and the estimate file."""

    rows: list[dict[str, Any]]
    status: str
    message: str
    streamed: bool
    estimate: str | None
    paths: list[dict[str, Any]] | None = None


def process_drive(path: Path, digest: str, config: BatchConfig, estimate_path: Path
                  ) -> DriveResult:
    """Estimate one drive into ``estimate_path`` and compute its summary rows."""
    try:
        return _process(Path(path), digest, config, Path(estimate_path))
    except ModelgenError as exc:
        message = str(exc).splitlines()[0]
        return DriveResult([failed_row(Path(path).name, digest, message)], "failed", message,
                           False, None)


def _process(path: Path, digest: str, config: BatchConfig, out: Path) -> DriveResult:
    from modelgen.estimation.baselines import BASELINES

    streamable = path.suffix.lower() == ".csv" and config.estimator not in BASELINES \
        and not config.self_identify  # the fit needs the whole drive
    if streamable:
        first = _first_piece(path, config)
        if first is not None:
            return _streamed(path, digest, config, out, *first)
    return _whole(path, digest, config, out)


def _setup(meas: Any, where: str, config: BatchConfig) -> tuple[Any, Any, Any]:
    """The measurement described, its vehicle and parameters (as ``estimate`` resolves them)."""
    from modelgen.estimation.inputs import recorded_parameters, recorded_vehicle
    from modelgen.world.sensors import describe_channels

    model = recorded_vehicle(meas.metadata, where, config.vehicle)
    meas.vehicle = model.name
    if config.sensors:
        meas = describe_channels(meas, model, config.sensors, where)
    params = recorded_parameters(meas.metadata, model, where, config.params)
    return meas, model, params


def _observer(model: Any, params: Any, config: BatchConfig, dt: float | None = None,
              speed: float | None = None) -> Any:
    from modelgen.estimation.observer import Observer

    return Observer(model, config.estimator, config.scheme, config.gains, params,
                    precision=config.precision, road_class=config.road_class, dt=dt,
                    speed=speed)


def _chunk_rows(meas: Any, config: BatchConfig) -> int:
    return max(2, int(round(config.chunk_s / meas.dt)))


def _first_piece(path: Path, config: BatchConfig) -> tuple[Any, tuple[str, ...]] | None:
    """The first piece and the channels the observer reads, when the drive can be streamed
    (direct channels), else None."""
    from modelgen.estimation.preprocess import reconstruction
    from modelgen.world.measurement_files import iter_measurement

    where = str(path)
    try:
        piece = next(iter_measurement(path, config.vehicle, config.speed_kmh, 1000))
    except DataError:
        # not a modelgen-format CSV read in pieces (MDF4, a logger's own layout, stamps to
        # resample, a distance without speed) or a bad file: load_recording says which
        return None
    if config.sensors and _maps_a_logger(piece, where, config):
        return None  # units, scales, a time base or speed of the sensor file: read whole
    piece, model, params = _setup(piece, where, config)
    plan = reconstruction(piece, model, params)
    return (piece, plan.channels) if plan.direct else None


def _maps_a_logger(piece: Any, where: str, config: BatchConfig) -> bool:
    """Whether the sensor file maps a logger's file (``load_recording`` reads it whole)."""
    from modelgen.estimation.inputs import recorded_vehicle
    from modelgen.world.sensors import sensor_suite

    model = recorded_vehicle(piece.metadata, where, config.vehicle)
    suite = sensor_suite(model, config.sensors)
    return suite.logger is not None and bool(suite.logger.explicit)


def _has_gaps(piece: Any, used: tuple[str, ...]) -> bool:
    """Whether a channel the observer reads (all channels, when one of those is not a column
    of the piece under that name) holds a NaN."""
    names = used if all(n in piece.channels for n in used) else tuple(piece.channels)
    return any(np.isnan(np.asarray(piece.channels[n], dtype=float)).any() for n in names)


def _streamed(path: Path, digest: str, config: BatchConfig, out: Path, first: Any,
              used: tuple[str, ...]) -> DriveResult:
    from modelgen.estimation.estimate_files import stream_estimate_csv
    from modelgen.world.measurement_files import iter_measurement

    where = str(path)
    rows = _chunk_rows(first, config)
    speeds, gaps = [], False
    try:
        for piece in iter_measurement(path, config.vehicle, config.speed_kmh, rows):
            speeds.append(piece.speed)
            gaps = gaps or _has_gaps(piece, used)
    except DataError as exc:
        if "not uniformly sampled" not in str(exc):
            raise
        gaps = True  # jittered stamps further on: load_recording takes them or resamples
    if gaps:
        # ``estimate`` bridges a gap by interpolating across it and restarts after a long one,
        # both looking at the samples after it (and fills a wheel's road from its track
        # partner a wheelbase ahead): a piece cannot, so a drive with gaps is run whole
        return _whole(path, digest, config, out)
    speed = np.concatenate(speeds)
    del speeds
    _, model, params = _setup(first, where, config)
    obs = _observer(model, params, config, first.dt, float(np.mean(speed)))

    keep = _Accumulator(model, params, len(speed), config.segment_m)
    del speed

    keep.start = _drive_start(first)

    def pieces() -> Any:
        for piece in iter_measurement(path, config.vehicle, config.speed_kmh, rows):
            keep.add_position(piece)
            yield _setup(piece, where, config)[0]

    try:
        for est in stream_estimate_csv(out, obs.stream(pieces()), model.coordinate_units,
                                       force=True):
            keep.add(est)
    except DataError as exc:
        raise DataError(f"{where}: {exc}") from None
    note = drive_warning(path.name, {}, keep.distance[:keep.filled], first.dt)
    return _result(path, digest, config, model, params, keep, True, out, note or "")


def _whole(path: Path, digest: str, config: BatchConfig, out: Path) -> DriveResult:
    from modelgen.estimation.baselines import BASELINES, run_baseline
    from modelgen.estimation.estimate_files import save_estimate
    from modelgen.estimation.inputs import recorded_parameters, recorded_vehicle
    from modelgen.world.recording import load_recording

    where = str(path)
    meas = load_recording(path, vehicle=config.vehicle, sensors=config.sensors,
                          speed_kmh=config.speed_kmh)
    if len(meas) > MAX_WHOLE_SAMPLES:
        raise DataError(f"{where}: {len(meas)} samples; a drive that cannot be streamed (MDF4, "
                        f"a baseline, zero-phase preprocessing) is loaded whole, which needs "
                        f"about {len(meas) * 600 / 1e9:.1f} GB; the limit is "
                        f"{MAX_WHOLE_SAMPLES} samples: split the file or use a CSV with direct "
                        "channels")
    model = recorded_vehicle(meas.metadata, where, config.vehicle)  # as ``estimate`` does
    meas.vehicle = model.name
    params = recorded_parameters(meas.metadata, model, where, config.params)
    identified = None
    if config.self_identify:
        from modelgen.identification.self_identify import self_identified

        try:
            params, identified = self_identified(meas, model, params)
        except ModelgenError as exc:
            raise type(exc)(f"{where}: --self-identify: {exc}") from None
    try:
        if config.estimator in BASELINES:
            options = {} if config.estimator == "inertial" else {
                "params": params, "road_class": config.road_class}
            est = run_baseline(config.estimator, meas, **options)
        else:
            est = _observer(model, params, config).run(meas)
    except DataError as exc:
        raise DataError(f"{where}: {exc}") from None
    if identified is not None:
        est.metadata["self_identified"] = identified
    if "recording" in meas.metadata:  # how a logger's file was read, as ``estimate`` records
        est.metadata["recording"] = meas.metadata["recording"]
    save_estimate(out, est, model.coordinate_units, force=True, coordinates=model.coordinates)
    keep = _Accumulator(model, params, len(meas), config.segment_m)
    valid = getattr(est, "valid", None)
    if valid is None:
        valid = valid_from_record((est.metadata or {}).get("gaps"), len(est.time))
    kept = np.flatnonzero(profile_rows(est.distance, valid))
    if kept.size:  # the segments start at the first valid sample, as the IRI's
        keep.segments.d0 = float(est.distance[kept[0]])
    keep.add_position(meas)
    keep.add(est)
    keep.start = _drive_start(meas)
    note = drive_warning(path.name, est.metadata, est.distance, meas.dt,
                         getattr(est, "valid", None))
    return _result(path, digest, config, model, params, keep, False, out, note or "")


def _drive_start(meas: Any) -> str:
    """The drive's start date-time as its file states it (metadata or, for a logger's file,
    its ``recording``: ``start_time`` (the first ISO 8601 stamp), ``start_utc`` or
    ``recorded_at``), else empty."""
    meta = getattr(meas, "metadata", None) or {}
    recording = meta.get("recording") if isinstance(meta.get("recording"), dict) else {}
    return next((str(m[k]) for m in (meta, recording)
                 for k in ("start_time", "start_utc", "recorded_at") if m.get(k)), "")


class _Accumulator:
    """What the summary needs, piece by piece, in about 40 bytes per sample: the distance and
    the road under each tyre (float64, what the exact IRI needs) in arrays sized once, and per
    segment the residual's sum of squares and the peak |LTR| (:class:`_LoadTransfer`), so
    nothing else grows with the drive. Segment k holds the samples with start_k <= d <
    start_k + segment_m, start_k = d_0 + k segment_m (:func:`~modelgen.metrics.iri.iri_segments`'s
    bounds)."""

    def __init__(self, model: Any, params: Any, samples: int, segment_m: float) -> None:
        from modelgen.metrics.loads import axle_pairs
        from modelgen.runtime.core import compiled_model

        linear, static, self.geometry = compiled_model(model, params)
        self.distance = np.empty(samples)
        self.time = np.empty(samples)
        self.valid = np.ones(samples, dtype=bool)
        self.u = np.empty((samples, len(model.inputs)))
        self.filled = 0
        self.segment_m = float(segment_m)
        self.segments = _SegmentStats(self.segment_m)
        self.ltr = _LoadTransfer(linear, static, axle_pairs(model.inputs), self.segments)
        self.start = ""  # the drive's start date-time, when its file states one
        self.lat: list[np.ndarray] = []  # float32 offsets from the first position
        self.lon: list[np.ndarray] = []
        self.origin: tuple[float, float] | None = None

    def add_position(self, meas: Any) -> None:
        """The GPS channels of a measurement (piece), when it has both."""
        from modelgen.world.gps import LATITUDE, LONGITUDE

        if LATITUDE in meas.channels and LONGITUDE in meas.channels:
            lat = np.asarray(meas.channels[LATITUDE], dtype=float)
            lon = np.asarray(meas.channels[LONGITUDE], dtype=float)
            if self.origin is None:
                self.origin = (float(lat[0]), float(lon[0]))
            self.lat.append((lat - self.origin[0]).astype(np.float32))
            self.lon.append((lon - self.origin[1]).astype(np.float32))

    def position(self) -> tuple[np.ndarray, np.ndarray] | None:
        if self.origin is None:
            return None
        lat, lon = np.concatenate(self.lat), np.concatenate(self.lon)
        if len(lat) != self.filled:
            return None
        return (lat.astype(np.float64) + self.origin[0],  # in float64: float32 + float is
                lon.astype(np.float64) + self.origin[1])  # float32 (a 4 cm step at 5 deg)

    def add(self, est: Any) -> None:
        n = len(est.time)
        k = slice(self.filled, self.filled + n)
        self.distance[k] = est.distance
        self.time[k] = est.time
        valid = getattr(est, "valid", None)
        if valid is None:  # a baseline's estimate says so in its record only
            valid = valid_from_record((getattr(est, "metadata", None) or {}).get("gaps"), n)
        if valid is not None:
            self.valid[k] = valid
        self.u[k] = est.u  # a copy: est.u is a view of the piece's whole output array
        self.filled += n
        diag = getattr(est, "diagnostics", None) or {}
        if "residual" in diag:
            self.segments.residual(self.distance[k], np.max(np.abs(diag["residual"]), axis=1))
        self.ltr.add(est, self.distance[k])


class _SegmentStats:
    """Per segment: sum and count of the squared residual, and the peak |LTR| per axle."""

    def __init__(self, segment_m: float) -> None:
        self.segment_m = segment_m
        self.d0: float | None = None
        self.sq = np.zeros(0)
        self.count = np.zeros(0)
        self.peak = np.zeros((0, 0))

    def index(self, distance: np.ndarray) -> np.ndarray:
        if self.d0 is None:
            self.d0 = float(distance[0])
        k = np.floor((distance - self.d0) / self.segment_m).astype(np.int64)
        # the bounds as iri_segments forms them: d0 + segment_m k, compared as it compares
        starts = self.d0 + self.segment_m * np.arange(k.max() + 2)
        k = np.searchsorted(starts, distance, side="right") - 1
        return np.maximum(k, 0)

    def _grow(self, size: int, axles: int = 0) -> None:
        if size > len(self.sq):
            self.sq = np.concatenate([self.sq, np.zeros(size - len(self.sq))])
            self.count = np.concatenate([self.count, np.zeros(size - len(self.count))])
        axles = max(axles, self.peak.shape[1])
        if size > self.peak.shape[0] or axles > self.peak.shape[1]:
            peak = np.full((max(size, self.peak.shape[0]), axles), np.nan)
            peak[:self.peak.shape[0], :self.peak.shape[1]] = self.peak
            self.peak = peak

    def residual(self, distance: np.ndarray, residual: np.ndarray) -> None:
        k = self.index(distance)
        self._grow(int(k.max()) + 1)
        np.add.at(self.sq, k, residual.astype(float) ** 2)
        np.add.at(self.count, k, 1.0)

    def load_transfer(self, distance: np.ndarray, ltr: np.ndarray) -> None:
        k = self.index(distance)
        self._grow(int(k.max()) + 1, ltr.shape[1])
        for a in range(ltr.shape[1]):
            current = self.peak[:, a]
            np.fmax.at(current, k, ltr[:, a])
            self.peak[:, a] = current

    def residual_rms(self, count: int) -> np.ndarray:
        self._grow(count)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.sqrt(self.sq[:count] / self.count[:count])


class _LoadTransfer:
    """|LTR| of each left/right axle per sample, as pieces arrive, into the segments' peaks.
    The road rate is numpy's gradient of the whole drive (forward at the first sample, central
    inside, backward at the last), so each sample waits for the next: the values equal those
    computed at once."""

    def __init__(self, linear: Any, static: np.ndarray, pairs: list[tuple[str, int, int]],
                 segments: _SegmentStats | None = None):
        self.linear, self.static, self.pairs = linear, static, pairs
        self.rows = list(linear.wheel_rows)
        self.dt: float | None = None
        self.prev: np.ndarray | None = None  # the finished sample before ``held``
        self.held: np.ndarray | None = None  # (u, z, zd, d) of the last sample, rate unknown
        self.usable = bool(pairs)
        self.segments = segments
        self.samples: list[np.ndarray] = []  # per-sample |LTR| when no segments are given

    def add(self, est: Any, distance: np.ndarray | None = None) -> None:
        q_hat, qd_hat = getattr(est, "q_hat", None), getattr(est, "qd_hat", None)
        if not self.usable or q_hat is None or qd_hat is None:
            self.usable = False
            return
        if self.dt is None:
            self.dt = float(est.time[1] - est.time[0])
        d = np.asarray(est.distance if distance is None else distance, dtype=float)
        new = np.hstack([np.asarray(est.u), np.asarray(q_hat)[:, self.rows],
                         np.asarray(qd_hat)[:, self.rows], d[:, None]])
        rows = [r for r in (self.prev, self.held) if r is not None]
        a = np.vstack([*rows, new]) if rows else new
        u = a[:, :self.n_u]
        rate = (u[2:] - u[:-2]) / (2.0 * self.dt)  # central, for a[1:-1]
        if self.prev is None:  # the drive's first sample: forward
            rate = np.vstack([(u[1] - u[0]) / self.dt, rate])
            done = a[:-1]
        else:
            done = a[1:-1]
        self._emit(done, rate)
        self.prev, self.held = a[-2].copy(), a[-1].copy()

    @property
    def n_u(self) -> int:
        return len(self.rows)

    def _emit(self, a: np.ndarray, rate: np.ndarray) -> None:
        from modelgen.metrics.loads import load_transfer_ratio, tyre_forces

        if not len(a):
            return
        n = self.n_u
        kt, ct = self.linear.tyres()
        force = tyre_forces(a[:, n:2 * n], a[:, 2 * n:3 * n], a[:, :n], rate, kt, ct,
                            self.static).force
        ltr = np.column_stack([np.abs(load_transfer_ratio(force[:, left], force[:, right]))
                               for _, left, right in self.pairs])
        if self.segments is not None:
            self.segments.load_transfer(a[:, 3 * n], ltr)
        else:
            self.samples.append(ltr)

    def finish(self) -> None:
        """Close the drive: the last sample's rate is the backward difference."""
        if not self.usable or self.held is None or self.prev is None or self.dt is None:
            return
        n = self.n_u
        last = ((self.held[:n] - self.prev[:n]) / self.dt)[None, :]
        self._emit(self.held[None, :], last)
        self.held = None

    def per_sample(self) -> dict[int, np.ndarray]:
        """|LTR| per sample of each paired input's axle (without segments)."""
        self.finish()
        if not self.samples:
            return {}
        ltr = np.concatenate(self.samples)
        out: dict[int, np.ndarray] = {}
        for a, (_, left, right) in enumerate(self.pairs):
            out[left] = out[right] = ltr[:, a]
        return out


def _result(path: Path, digest: str, config: BatchConfig, model: Any, params: Any,
            keep: _Accumulator, streamed: bool, out: Path, note: str = "") -> DriveResult:
    distance, u = keep.distance[:keep.filled], keep.u[:keep.filled]
    keep.ltr.finish()
    tracks = dict(zip(model.inputs, keep.geometry.tracks, strict=True))
    position = keep.position()
    n = keep.filled
    info = {"vehicle": model.name, "drive_start": keep.start,
            "drive_start_s": float(keep.time[0]) if n else float("nan")}
    rows = drive_rows(path.name, digest, distance, u, tuple(model.inputs), tracks,
                      keep.segments, keep.ltr.pairs, config.segment_m, position,
                      time=keep.time[:n], valid=keep.valid[:n], info=info)
    paths = segment_paths(distance, position, rows) if position is not None else None
    return DriveResult(rows, "ok", note, streamed, str(out), paths)
