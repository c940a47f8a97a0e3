"""``modelgen iri``: International Roughness Index of a profile file, per segment."""

from __future__ import annotations

import json
import logging
import warnings

log = logging.getLogger("modelgen")

_MA = {"auto": None, "on": True, "off": False}


def register(subparsers) -> None:
    """Add the ``iri`` sub-command."""
    p = subparsers.add_parser(
        "iri", help="IRI of a road profile per segment (m/km)",
        description="International Roughness Index (ASTM E1926 golden quarter car at 80 km/h) of "
        "a longitudinal profile: a text or CSV file of distance [m] and elevation [m], '#' "
        "comments and one header line allowed; a file with a distance_m column (an estimate "
        "of `modelgen estimate`) is read against it, skipping the rows the estimate marks not "
        "valid and those where the distance does not advance (a warning counts them). "
        "Irregular sampling is computed exactly, without resampling.")
    p.add_argument("profile", metavar="PROFILE", help="profile file (distance m, elevation)")
    p.add_argument("--segment", type=float, default=100.0, metavar="M",
                   help="segment length in m (default 100)")
    p.add_argument("--start", type=float, metavar="X",
                   help="start of the first segment in m (default: first sample)")
    p.add_argument("--step", type=float, metavar="S",
                   help="shift between segment starts in m (default: the segment length)")
    p.add_argument("--column", metavar="NAME",
                   help="elevation column (header name or 1-based number) for files with more "
                   "than two columns")
    p.add_argument("--units", choices=("m", "mm"), default="m",
                   help="unit of the elevation column (default m)")
    p.add_argument("--moving-average", choices=tuple(_MA), default="auto",
                   help="250 mm moving average: auto (when the mean spacing is below 0.25 m), "
                   "on or off")
    p.add_argument("--integration", choices=("auto", "exact", "samples"), default="auto",
                   help="the ASTM E1926 sum over samples or the exact integral of |z_s' - z_u'|; "
                   "auto (default): ASTM on regular spacing, exact on irregular")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def as_json(result) -> dict:
    """The JSON layout of an :class:`~modelgen.metrics.iri.IriResult`."""
    segments = [{"start_m": float(a), "end_m": float(b), "iri_m_per_km": float(v)}
                for a, b, v in zip(result.start_m, result.end_m, result.iri_m_per_km, strict=True)]
    return {"segments": segments, "iri_m_per_km": float(result.overall_m_per_km),
            "moving_average": result.moving_average, "integration": result.integration}


def run(args) -> int:
    """Read the profile, compute the IRI per segment and print it; returns the exit code."""
    from modelgen.io.profile_text import read_profile
    from modelgen.metrics.iri import iri_segments

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        profile = read_profile(args.profile, column=args.column, units=args.units)
        result = iri_segments(profile.distance, profile.elevation, args.segment, start=args.start,
                              step=args.step, moving_average=_MA[args.moving_average],
                              integration=args.integration)
    for w in caught:
        log.warning("modelgen iri: warning: %s", w.message)
    if args.json:
        print(json.dumps(as_json(result), indent=2))
        return 0
    print(f"# {profile.source}: {profile.name}, {profile.distance.size} samples, "
          f"{profile.distance[0]:g} to {profile.distance[-1]:g} m; moving average "
          f"{'on' if result.moving_average else 'off'}, {result.integration} integration")
    print(f"{'start_m':>12} {'end_m':>12} {'iri_m_per_km':>13}")
    for a, b, v in zip(result.start_m, result.end_m, result.iri_m_per_km, strict=True):
        print(f"{a:12.3f} {b:12.3f} {v:13.5f}")
    print(f"{'all':>12} {'':>12} {result.overall_m_per_km:13.5f}")
    return 0
