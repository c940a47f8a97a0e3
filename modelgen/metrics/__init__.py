"""Metrics of road profiles and vehicle responses: IRI, spectra and wavebands, tyre loads.

NumPy/SciPy only; never imports the observers, SymPy or CasADi. See ``docs/metrics.md``.
"""

from __future__ import annotations

from importlib import import_module

#: Public name -> the module defining it (imported on first use: the spectra need SciPy's
#: signal package, slow to import).
_LAZY = {
    "IriResult": "modelgen.metrics.iri",
    "Iso8608Fit": "modelgen.metrics.spectrum",
    "Psd": "modelgen.metrics.spectrum",
    "TyreLoads": "modelgen.metrics.loads",
    "WAVEBANDS": "modelgen.metrics.spectrum",
    "axle_load_transfer": "modelgen.metrics.loads",
    "axle_pairs": "modelgen.metrics.loads",
    "band_difference_db": "modelgen.metrics.spectrum",
    "bandpass": "modelgen.metrics.spectrum",
    "displacement_psd": "modelgen.metrics.spectrum",
    "distance_to_time": "modelgen.metrics.spectrum",
    "fit_iso8608": "modelgen.metrics.spectrum",
    "golden_car_matrices": "modelgen.metrics.iri",
    "half_car_roughness_index": "modelgen.metrics.iri",
    "international_roughness_index": "modelgen.metrics.iri",
    "iri_segments": "modelgen.metrics.iri",
    "iso8608_class": "modelgen.metrics.iso8608",
    "iso8608_gd0": "modelgen.metrics.iso8608",
    "load_transfer_ratio": "modelgen.metrics.loads",
    "mean_roughness_index": "modelgen.metrics.iri",
    "octave_bands": "modelgen.metrics.spectrum",
    "peak_load_transfer": "modelgen.metrics.loads",
    "static_wheel_loads": "modelgen.metrics.loads",
    "time_to_distance": "modelgen.metrics.spectrum",
    "tyre_forces": "modelgen.metrics.loads",
    "waveband_energies": "modelgen.metrics.spectrum",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'modelgen.metrics' has no attribute {name!r}")


__all__ = sorted(_LAZY)
