"""ISO 8608 road classes: the one definition of the classes, their levels and the band.

The displacement PSD of a road of class A..H is G_d(n) = G_d(n0) (n / n0)^-w with
n0 = 0.1 cycles/m, waviness w = 2, and G_d(n0) = 16e-6 * 4^i m^3 (i = 0 for A) at the class's
geometric mean, its bounds at half and twice that (class A has no lower bound). The PSD is
defined over 0.011-2.83 cycles/m (wavelengths 91 m to 0.35 m).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from modelgen.errors import DataError, SpecError

ROAD_CLASSES = "ABCDEFGH"
N0 = 0.1  #: cycles/m, the reference spatial frequency
WAVINESS = 2.0  #: ISO 8608 w
ISO_BAND = (0.011, 2.83)  #: cycles/m, wavelengths 91 m down to 0.35 m
Level = Literal["mean", "lower", "upper"]


def iso8608_gd0(road_class: str, level: Level = "mean") -> float:
    """G_d(n0) of an ISO 8608 class, m^3 (m^2 per cycle/m).

    ``'mean'`` is the class's geometric mean, 16e-6 * 4^i for A..H; ``'lower'`` and ``'upper'``
    are its bounds, the mean divided and multiplied by 2, except that A's lower bound is 0, as in
    the ISO 8608 table (class A has no lower limit). Case-insensitive.
    """
    if not isinstance(road_class, str) or road_class.upper() not in tuple(ROAD_CLASSES):
        raise SpecError(f"road class {road_class!r} unknown; valid: A-H (case-insensitive)")
    mean = 16e-6 * 4.0 ** ROAD_CLASSES.index(road_class.upper())
    factor = {"mean": 1.0, "lower": 0.5, "upper": 2.0}.get(level)
    if factor is None:
        raise SpecError(f"level {level!r} unknown; valid: 'mean', 'lower', 'upper'")
    return 0.0 if (level == "lower" and road_class.upper() == "A") else mean * factor


def iso8608_class(gd_n0: float) -> str:
    """ISO 8608 class letter of G_d(n0) [m^3] (the class whose bounds hold it)."""
    if not gd_n0 > 0:
        raise DataError(f"G_d(n0) must be positive, got {gd_n0} m^3")
    k = int(np.floor(np.log(gd_n0 / 32e-6) / np.log(4.0))) + 1
    return ROAD_CLASSES[min(max(k, 0), 7)]
