"""The gain rules of the sliding-mode theory: each method's gains from the bounds it requires.

:func:`auto_gains` turns bounds measured over a representative drive (per coordinate, SI units:
the rates, the unknown-input acceleration G zeta and its rate, the third derivative, the
measurement noise) into the layout's gains. How the bounds are obtained and why each term is
there is :mod:`modelgen.estimation.gain_design`; the rules, with k = ``NOISE_K``:

  smo1        L1 = margin (max |q'| + k sigma sqrt(2) / dt)
              L2 = margin (max |G zeta| + k sigma sqrt(2) / (dt tau_eq))
  sta         f+ = margin (max |G zeta| + k sigma sqrt(6) / dt^2),
              alpha = 1.1 f+, lambda = 1.5 sqrt(f+)                        (Levant's rule)
  hosm        L = margin max |d^3 q / dt^3|                   (f+ of the 2008 paper)
  hosm-model  L = margin max |d/dt G zeta|
  hosm, hosm-model (implicit scheme)   omega = OMEGA_DT / dt   (the linear terms' pole)

every bound floored at ``MISMATCH_FRACTION`` of the largest one and at ``BOUND_FLOOR``.
:func:`paper_gains` gives the seed papers' literal values. NumPy only.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError
from modelgen.observers.methods import check_method

Array = NDArray[np.float64]
DEFAULT_MARGIN = 1.5
PAPER_F_PLUS = 2.0
LEVANT = (2.0, 1.5, 1.1)
NOISE_K = 3.0
#: omega dt of the implicit differentiators' linear terms (a triple pole at -omega; see
#: :mod:`modelgen.observers.oracle.hosm`). From 0.5 up their maps contract on every built-in
#: scenario; 1 lowers the band-passed road error everywhere (larger values lower it further on
#: nominal noise but let more of the noise through unfiltered, and at 5x noise they are worse;
#: docs/accuracy.md has the scan).
OMEGA_DT = 1.0
MISMATCH_FRACTION = 0.05
BOUND_FLOOR = 1e-3


def _floored(bound: Array) -> Array:
    return np.maximum(bound, np.maximum(MISMATCH_FRACTION * bound.max(), BOUND_FLOOR))


def auto_gains(method: str, coordinates: tuple[str, ...], bounds: Mapping[str, Array],
               dt: float, margin: float = DEFAULT_MARGIN) -> dict[str, float]:
    """Gains named as in the observer layout, from observed bounds (see the module doc).

    Parameters
    ----------
    method : {"smo1", "sta", "hosm", "hosm-model"}
    coordinates : tuple of str
        The vehicle's coordinates (n_q).
    bounds : mapping
        As returned by :func:`observed_bounds`; ``noise`` and ``tau_eq`` are optional (without
        them: no noise term, tau_eq = 2 dt).
    dt : float
        Sample time (s).
    margin : float
        Safety factor >= 1 on every bound.

    Raises
    ------
    SpecError
        For an unknown method, a margin below 1, or bounds of the wrong shape.
    """
    check_method(method)
    if not (margin >= 1.0 and np.isfinite(margin)):
        raise SpecError(f"gain margin must be >= 1, got {margin!r}")
    n = len(coordinates)
    for key in ("qd", "g_zeta", "qddd", "g_zeta_rate", "noise"):
        if key in bounds and np.shape(bounds[key]) != (n,):
            raise SpecError(f"bound {key!r} must have one value per coordinate ({n}), got "
                            f"shape {np.shape(bounds[key])}")
    noise = np.asarray(bounds.get("noise", np.zeros(n)), float)
    tau = float(bounds["tau_eq"][0]) if "tau_eq" in bounds else 2.0 * dt
    if not (tau > 0 and np.isfinite(tau)):
        raise SpecError(f"tau_eq must be > 0 s, got {tau!r}")
    out: dict[str, float] = {}

    def per_coordinate(name: str, values: Array) -> None:
        out.update({f"{name}_{c}": float(v) for c, v in zip(coordinates, values, strict=True)})

    if method in ("smo1", "sta"):
        rate_noise = NOISE_K * np.sqrt(2.0) * noise / dt
        g_zeta = _floored(np.asarray(bounds["g_zeta"], float))
        if method == "smo1":
            # The second stage sees the first stage's output through the equivalent-value
            # filter: the noise's rate jumps, divided by tau_eq.
            per_coordinate("L1", margin * (_floored(np.asarray(bounds["qd"], float)) +
                                           rate_noise))
            per_coordinate("L2", margin * (g_zeta + rate_noise / tau))
        else:
            f_plus = margin * (g_zeta + NOISE_K * np.sqrt(6.0) * noise / dt**2)
            per_coordinate("lambda", 1.5 * np.sqrt(f_plus))
            per_coordinate("alpha", 1.1 * f_plus)
        out["tau_eq"] = tau
    else:
        key = "qddd" if method == "hosm" else "g_zeta_rate"
        per_coordinate("L", margin * _floored(np.asarray(bounds[key], float)))
        out.update(zip(("lam0", "lam1", "lam2"), LEVANT, strict=True))
        out["omega"] = OMEGA_DT / dt
    return out


def paper_gains(method: str, coordinates: tuple[str, ...], dt: float) -> dict[str, float]:
    """The seed papers' literal values (f+ = 2 and the printed coefficients); see module doc."""
    f = PAPER_F_PLUS
    n = len(coordinates)
    if method in ("hosm", "hosm-model"):
        # The paper prints lambda0 L^(1/3) = 1.33, lambda1 L^(1/2) = 1.5, lambda2 L = 2.2 at
        # L = f+ = 2; our coefficients multiply those powers of L.
        out = {f"L_{c}": f for c in coordinates}
        out.update(lam0=1.33 / f ** (1 / 3), lam1=1.5 / f**0.5, lam2=2.2 / f,
                   omega=OMEGA_DT / dt)
        return out
    fs = np.full(n, f)
    return auto_gains(method, coordinates, {"qd": fs, "g_zeta": fs}, dt, margin=1.0)


def check_gains(gains: Mapping[str, float], valid: tuple[str, ...] | None = None) -> None:
    """Raise SpecError naming the first gain that is unknown (not in ``valid``) or not a
    positive finite number."""
    if valid is not None:
        unknown = sorted(set(gains) - set(valid))
        if unknown:
            raise SpecError(f"unknown gain(s) {unknown}; valid: {', '.join(valid)}")
    for name, value in gains.items():
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise SpecError(f"gain {name} must be a positive finite number, got "
                            f"{value!r}") from None
        if not (np.isfinite(v) and v > 0):
            raise SpecError(f"gain {name} must be a positive finite number, got {value!r}")
