"""What a batch computes for every drive, and its hash (a changed option redoes the drives)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

from modelgen import __version__

#: m: the default segment length of the summary.
DEFAULT_SEGMENT_M = 100.0
#: The layout of a drive's summary rows; in the digest, so that a batch run before a change
#: (2: valid_share, kind and the track rows, vehicle, drive start, mean speed; drives with
#: gaps run whole) redoes its drives instead of mixing old rows with new.
SUMMARY_SCHEMA = 2


@dataclass(frozen=True)
class BatchConfig:
    """The options of ``modelgen estimate`` plus the summary's segment length.

    Attributes
    ----------
    vehicle, params, sensors : str or None
        As ``estimate``: None takes each file's own.
    estimator, scheme, gains, road_class, precision : str
    speed_kmh : float or None
        A constant speed for recordings without speed_mps/distance_m.
    segment_m : float
        Segment length of the summary rows (m).
    chunk_s : float
        Seconds per piece when a drive is streamed (not in the digest: the results do not
        depend on it).
    self_identify : bool
        As ``estimate --self-identify``: each drive's estimators get the parameters identified
        on that drive (the drive is then loaded whole). In the digest only when set, so the
        digests of batches run before the option existed stay valid.
    """

    vehicle: str | None = None
    params: str | None = None
    sensors: str | None = None
    estimator: str = "sta"
    scheme: str = "implicit"
    gains: str = "auto"
    road_class: str = "C"
    precision: str = "f64"
    speed_kmh: float | None = None
    segment_m: float = DEFAULT_SEGMENT_M
    chunk_s: float = 10.0
    self_identify: bool = False

    def digest(self) -> str:
        """sha256 of the options, the modelgen version and :data:`SUMMARY_SCHEMA` (16 hex
        digits)."""
        options = {k: v for k, v in asdict(self).items()
                   if k != "chunk_s"  # same bits
                   and not (k == "self_identify" and not v)}
        text = json.dumps({**options, "modelgen": __version__, "summary": SUMMARY_SCHEMA},
                          sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]
