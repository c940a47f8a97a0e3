"""``modelgen road``: synthesize a two-track ISO 8608 road profile and write it as CSV.

The file holds ``#`` metadata lines (``# key: value``), a header row and one row per sample::

    # format: modelgen.road/1
    # road_class: C
    ...
    distance_m,left_m,right_m
    0.0,0.0123,0.0119

Distances and elevations are in m, written as the shortest decimal that reads back to the same
double. The road comes from :func:`modelgen.world.roads.iso8608_road`: it is periodic with period
``--length``, so the profile wraps without a seam. The file is written atomically (a temporary
file in the target's directory, then a rename) and an existing file is kept unless ``--force``.
"""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import SpecError
from modelgen.io.atomic import atomic_open, check_writable

log = logging.getLogger("modelgen")

FORMAT_TAG = "modelgen.road/1"
COLUMNS = ("distance_m", "left_m", "right_m")
DEFAULT_TRACK_WIDTH = 1.52  # m, the passenger full car's track (2 p_f)
DEFAULT_DX = 0.05  # m


def register(subparsers: Any) -> None:
    """Add the ``road`` sub-command to ``subparsers`` (an argparse sub-parsers action)."""
    parser = subparsers.add_parser(
        "road",
        help="synthesize an ISO 8608 two-track road profile (CSV)",
        description=(
            "Synthesize a two-track random road of an ISO 8608 class (displacement PSD "
            "Gd(n) = Gd(n0) (n/n0)^-2, n0 = 0.1 cycles/m, wavelengths 91 m to 0.35 m) with the "
            "isotropic coherence between the left and right tracks, and write it as CSV with "
            "columns distance_m, left_m, right_m (SI units). The road is periodic with period "
            "LENGTH; the same class, length, seed, level and track width give the same file."
        ),
    )
    parser.add_argument("--class", dest="road_class", required=True, metavar="CLASS",
                        help="ISO 8608 road class, A (best) to H (worst), case-insensitive")
    parser.add_argument("--length", type=float, required=True, metavar="M",
                        help="road length in m (also the period of the synthesized road)")
    parser.add_argument("--dx", type=float, default=DEFAULT_DX, metavar="M",
                        help=f"sample spacing in m (default {DEFAULT_DX})")
    parser.add_argument("--seed", type=int, default=1,
                        help="seed of the random phases, a non-negative integer (default 1)")
    parser.add_argument("--track-width", type=float, default=DEFAULT_TRACK_WIDTH, metavar="M",
                        help="lateral distance between the two wheel tracks in m "
                             f"(default {DEFAULT_TRACK_WIDTH})")
    parser.add_argument("--level", choices=("mean", "lower", "upper"), default="mean",
                        help="Gd(n0) at the class's geometric mean or at its lower/upper bound "
                             "(default mean; class A has no lower bound)")
    parser.add_argument("--out", type=Path, required=True, metavar="FILE",
                        help="output CSV file")
    parser.add_argument("--force", action="store_true",
                        help="overwrite FILE if it exists (default: refuse)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Synthesize the road described by ``args`` and write it; return the exit code (0).

    Raises
    ------
    SpecError
        A bad class, level, length, spacing, seed or track width.
    OutputExistsError
        ``args.out`` exists and ``args.force`` is false (the file is not touched).
    """
    from modelgen.world.roads import DEFAULT_BAND, iso8608_gd0, iso8608_road

    check_writable(args.out, args.force)  # fail before the synthesis, not after it
    gd0 = iso8608_gd0(args.road_class, args.level)
    road = iso8608_road(args.road_class, args.length, seed=args.seed, level=args.level,
                        track_width=args.track_width)
    x, z = road.sample(args.dx, args.length)
    if x.size < 2:
        raise SpecError(f"--dx {args.dx} m leaves {x.size} sample(s) in --length "
                        f"{args.length} m; valid: dx <= length / 2")
    shortest = 1.0 / DEFAULT_BAND[1]
    if args.dx > shortest / 2:
        log.warning("modelgen road: --dx %g m is coarser than half the shortest wavelength "
                    "(%.3g m); those wavelengths alias in the file", args.dx, shortest)
    meta = {
        "format": FORMAT_TAG,
        "road_class": args.road_class.upper(),
        "level": args.level,
        "gd0_m3": repr(gd0),
        "band_cycles_per_m": f"{DEFAULT_BAND[0]!r}, {DEFAULT_BAND[1]!r}",
        "length_m": repr(float(args.length)),
        "dx_m": repr(float(args.dx)),
        "track_width_m": repr(float(args.track_width)),
        "seed": str(args.seed),
    }
    with atomic_open(args.out, force=args.force) as handle:
        handle.writelines(f"# {key}: {value}\n" for key, value in meta.items())
        handle.write(",".join(COLUMNS) + "\n")
        data = np.column_stack([x, z]).tolist()
        handle.writelines(",".join(map(repr, row)) + "\n" for row in data)
    rms = [math.sqrt(float(np.mean(z[:, j] ** 2))) for j in range(2)]
    log.info("modelgen road: wrote %d samples to %s (class %s, RMS left %.3g mm, right %.3g mm)",
             x.size, args.out, args.road_class.upper(), 1e3 * rms[0], 1e3 * rms[1])
    return 0
