"""The road engineer's figures of an estimate: IRI per segment and ISO 8608 class per wheel path.

Each wheel runs along its own path: a wheel ``offset`` m behind the front axle is at road position
``distance - offset`` (``distance`` the front axle's travel), so its estimated profile is
(``distance - offset``, ``u[:, j]``). On that profile:

- the IRI per segment is :func:`modelgen.metrics.iri.iri_segments` with its defaults (ASTM E1926
  golden car at 80 km/h, the 250 mm moving average when the spacing is below 0.25 m, the ASTM
  sample sum on regular spacing, segments from the first sample): exactly ``modelgen iri`` on the
  same profile;
- the ISO 8608 class is the fit of its Welch displacement PSD over 0.011-2.83 cycles/m
  (:func:`modelgen.metrics.spectrum.fit_iso8608`).

A reference profile (the simulator's truth, a profilometer's) is scored the same way on segments
aligned with the estimate's (the same starts wherever the reference covers them), so the rows of
the two compare the same stretches of road.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from modelgen.errors import DataError
from modelgen.metrics.iri import IriResult, iri_segments
from modelgen.metrics.spectrum import displacement_psd, fit_iso8608, resample_regular

__all__ = ["CLASS_WORDS", "WheelRoughness", "profile_class", "wheel_roughness"]

#: The usual words for the ISO 8608 classes (the standard itself names them by letter only).
CLASS_WORDS = {"A": "very good", "B": "good", "C": "average", "D": "poor", "E": "very poor",
               "F": "bad", "G": "very bad", "H": "extremely bad"}


@dataclass(frozen=True)
class WheelRoughness:
    """IRI and ISO 8608 class of one wheel's estimated profile (and of its reference).

    Attributes
    ----------
    wheel, track : str
        Road input name and its wheel track (``left``, ``right``, ...).
    position : ndarray, (N,)
        Road position of the wheel at each sample (m).
    iri : IriResult
        The estimate's IRI per segment (m/km).
    iso_class : str
        ISO 8608 class letter of the estimate.
    reference : IriResult or None
        The reference's IRI on the aligned segments.
    reference_class : str or None
    """

    wheel: str
    track: str
    position: np.ndarray
    iri: IriResult
    iso_class: str
    reference: IriResult | None = None
    reference_class: str | None = None

    @property
    def worst(self) -> tuple[float, float, float]:
        """The roughest segment of the estimate: (start m, end m, IRI m/km)."""
        k = int(np.argmax(self.iri.iri_m_per_km))
        return (float(self.iri.start_m[k]), float(self.iri.end_m[k]),
                float(self.iri.iri_m_per_km[k]))

    def reference_at(self) -> np.ndarray:
        """The reference's IRI (m/km) on each of the estimate's segments (NaN where the
        reference does not cover the segment), shape (n_segments,)."""
        out = np.full(self.iri.start_m.size, np.nan)
        if self.reference is None:
            return out
        for a, b, v in zip(self.reference.start_m, self.reference.end_m,
                           self.reference.iri_m_per_km, strict=True):
            hit = np.flatnonzero((np.abs(self.iri.start_m - a) < 1e-6)
                                 & (np.abs(self.iri.end_m - b) < 1e-6))
            out[hit] = v
        return out


def profile_class(position: np.ndarray, elevation: np.ndarray) -> str:
    """ISO 8608 class letter of a profile (m, m), resampled to regular spacing if needed."""
    try:
        psd = displacement_psd(position, elevation)
    except DataError:  # irregular spacing (varying speed, a measured profile)
        psd = displacement_psd(*resample_regular(position, elevation))
    return fit_iso8608(psd).iso_class


def _aligned_start(first: float, reference_start: float, segment_m: float) -> float:
    """The first of the estimate's segment starts (first + k segment_m) the reference covers."""
    if reference_start <= first + 1e-9:
        return first
    return first + np.ceil((reference_start - first) / segment_m - 1e-9) * segment_m


def wheel_roughness(distance: np.ndarray, u: np.ndarray,
                    wheels: Sequence[tuple[str, str, float]], *, segment_m: float = 100.0,
                    reference: tuple[np.ndarray, np.ndarray] | np.ndarray | None = None
                    ) -> list[WheelRoughness]:
    """IRI per segment and ISO 8608 class of every wheel's estimated profile.

    Parameters
    ----------
    distance : ndarray, (N,)
        The front axle's travelled distance at each sample (m), increasing.
    u : ndarray, (N, n_u)
        Estimated road height under each tyre (m).
    wheels : sequence of (name, track, offset m behind the front axle), length n_u
    segment_m : float
        IRI segment length (m).
    reference : ndarray (N, n_u) or (position (M,), elevation (M, n_u)), optional
        The true road under each tyre at the same samples, or a reference profile per wheel in
        road position (m).

    Returns
    -------
    list of WheelRoughness, in wheel order.

    Raises
    ------
    DataError
        When a wheel's path is shorter than one segment (or than the IRI's 11 m), or a reference
        does not overlap a whole segment of it.
    """
    d = np.asarray(distance, dtype=float)
    u = np.asarray(u, dtype=float)
    out = []
    for j, (name, track, offset) in enumerate(wheels):
        x = d - float(offset)
        try:
            est = iri_segments(x, u[:, j], segment_m)
        except DataError as exc:
            raise DataError(f"IRI of wheel {name}: {exc}") from None
        ref = ref_class = None
        if reference is not None:
            if isinstance(reference, tuple):
                xr, zr = np.asarray(reference[0], float), np.asarray(reference[1], float)[:, j]
            else:
                xr, zr = x, np.asarray(reference, float)[:, j]
            start = _aligned_start(float(x[0]), float(xr[0]), segment_m)
            try:
                ref = iri_segments(xr, zr, segment_m, start=start)
            except DataError as exc:
                raise DataError(f"IRI of the reference under wheel {name}: {exc}") from None
            ref_class = profile_class(xr, zr)
        out.append(WheelRoughness(name, track, x, est, profile_class(x, u[:, j]), ref, ref_class))
    return out
