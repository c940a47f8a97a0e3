"""``modelgen psd``: displacement PSD, ISO 8608 class and waveband energies of a profile file."""

from __future__ import annotations

import json
import logging
import warnings

log = logging.getLogger("modelgen")


def register(subparsers) -> None:
    """Add the ``psd`` sub-command."""
    p = subparsers.add_parser(
        "psd", help="ISO 8608 fit, class and waveband energies of a road profile",
        description="Displacement PSD of a longitudinal profile (Welch, cycles/m, m^3), the "
        "ISO 8608 fit G_d(n0) with w = 2 over 0.011-2.83 cycles/m and its class, octave-band "
        "values and waveband energies. An irregularly sampled profile is first interpolated "
        "linearly at its mean spacing (with a warning).")
    p.add_argument("profile", metavar="PROFILE", help="profile file (distance m, elevation)")
    p.add_argument("--column", metavar="NAME",
                   help="elevation column (header name or 1-based number)")
    p.add_argument("--units", choices=("m", "mm"), default="m",
                   help="unit of the elevation column (default m)")
    p.add_argument("--bands", choices=("po-mo-go", "lcpc"), default="po-mo-go",
                   help="waveband preset: PO/MO/GO 0.7-2.8-11.3-45 m (default) or the LCPC "
                   "1-3.3-13-40 m")
    p.add_argument("--segment-m", type=float, metavar="M",
                   help="Welch segment length in m (default about 400 m, at most the profile)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)


def run(args) -> int:
    """Read the profile, fit ISO 8608, compute band energies and print them."""
    from modelgen.io.profile_text import ProfileWarning, read_profile
    from modelgen.metrics import spectrum

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        profile = read_profile(args.profile, column=args.column, units=args.units)
        x, z = profile.distance, profile.elevation
        try:
            spectrum.regular_spacing(x)
        except ValueError:
            x, z = spectrum.resample_regular(x, z)
            warnings.warn(ProfileWarning(f"{profile.source}: irregular sampling, interpolated "
                                         f"linearly at the mean spacing {x[1] - x[0]:.4g} m"),
                          stacklevel=1)
        fit = spectrum.fit_iso8608(spectrum.displacement_psd(x, z, segment_m=args.segment_m))
        energies = spectrum.waveband_energies(x, z, args.bands)
    for w in caught:
        log.warning("modelgen psd: warning: %s", w.message)
    limits = {name: (a, b) for name, a, b in spectrum.WAVEBANDS[args.bands]}
    out = {
        "gd_n0_m3": fit.gd_n0, "iso8608_class": fit.iso_class, "waviness": fit.waviness,
        "n0_cycles_per_m": spectrum.N0, "fit_band_cycles_per_m": list(fit.band),
        "octave_bands": [{"centre_cycles_per_m": float(c), "psd_m3": _num(g)}
                         for c, g in zip(fit.octave_centres, fit.octave_psd, strict=True)],
        "wavebands": [{"name": k, "min_m": limits[k][0], "max_m": limits[k][1], "energy_m2": e,
                       "rms_m": e ** 0.5} for k, e in energies.items()],
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"# {profile.source}: {profile.name}, {x.size} samples at {x[1] - x[0]:.4g} m")
    print(f"ISO 8608: Gd(n0 = 0.1 cycles/m) = {fit.gd_n0 * 1e6:.4g}e-6 m^3, w = 2, "
          f"class {fit.iso_class}")
    print(f"{'octave_centre_cycles_per_m':>27} {'psd_m3':>12}")
    for c, g in zip(fit.octave_centres, fit.octave_psd, strict=True):
        print(f"{c:27.4f} {g:12.4g}")
    print(f"{'band':>6} {'min_m':>7} {'max_m':>7} {'energy_m2':>12} {'rms_mm':>9}")
    for k, e in energies.items():
        print(f"{k:>6} {limits[k][0]:7.3g} {limits[k][1]:7.3g} {e:12.4g} {1e3 * e ** 0.5:9.4g}")
    return 0


def _num(value: float) -> float | None:
    return None if value != value else float(value)  # NaN (empty band) -> null
