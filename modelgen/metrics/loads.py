"""Vertical tyre forces, static wheel loads and the load transfer ratio (rollover risk).

Axes follow ISO 8855: x forward, y to the left, z up. A wheel's tyre is a spring kt and damper ct
between the road u and the wheel centre z_w, both measured from static equilibrium, so the vertical
force on the road is

    F = F_static + kt (u - z_w) + ct (u' - z_w')   [N],

and the tyre has left the road where this would be negative (the force is then zero). The load
transfer ratio of an axle is LTR = (F_right - F_left) / (F_right + F_left): 0 for equal loads,
+1 / -1 when the left / right wheel lifts off.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from modelgen.errors import DataError, SpecError

G = 9.80665  #: m/s^2, standard gravity
WHEELS = ("FL", "FR", "RL", "RR")  #: wheel order of two-axle vehicles


def static_wheel_loads(sprung_mass: float, cg_to_front_axle: float, wheelbase: float,
                       unsprung_masses, *, track: float | None = None, cg_lateral: float = 0.0,
                       g: float = G) -> np.ndarray:
    """Static vertical loads of a two-axle vehicle on level ground.

    Parameters
    ----------
    sprung_mass : float
        Sprung mass [kg].
    cg_to_front_axle : float
        Longitudinal distance from the front axle back to the sprung mass's centre of gravity [m],
        between 0 and ``wheelbase``.
    wheelbase : float
        Front-to-rear axle distance [m].
    unsprung_masses : array_like, shape (4,) or scalar
        Unsprung mass per wheel [kg], order FL, FR, RL, RR (each carried by its own tyre).
    track : float, optional
        Track width [m]; needed when ``cg_lateral`` is not zero.
    cg_lateral : float
        Lateral offset of the sprung centre of gravity, positive to the left [m].
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    ndarray, shape (4,)
        Wheel loads FL, FR, RL, RR [N]; they sum to the total weight.
    """
    mu = np.broadcast_to(np.asarray(unsprung_masses, dtype=float), (4,))
    values = (sprung_mass, cg_to_front_axle, wheelbase, cg_lateral, g, *mu)
    if not all(np.isfinite(values)) or sprung_mass < 0 or np.any(mu < 0):
        raise SpecError(f"masses must be finite and >= 0, got {sprung_mass} kg and {mu} kg")
    if not 0 <= cg_to_front_axle <= wheelbase or not wheelbase > 0:
        raise SpecError(f"need 0 <= cg_to_front_axle <= wheelbase, wheelbase > 0; got "
                        f"{cg_to_front_axle} m and {wheelbase} m")
    if cg_lateral and (track is None or not abs(cg_lateral) <= track / 2):
        raise SpecError(f"a lateral CG offset ({cg_lateral} m) needs a track width of at least "
                        f"twice it, got {track}")
    rear = cg_to_front_axle / wheelbase
    left = 0.5 + (cg_lateral / track if cg_lateral else 0.0)
    share = np.array([(1 - rear) * left, (1 - rear) * (1 - left), rear * left, rear * (1 - left)])
    return sprung_mass * g * share + mu * g


@dataclass(frozen=True)
class TyreLoads:
    """Vertical tyre forces.

    Attributes
    ----------
    force : ndarray, shape (N, n_wheels)
        Force on the road [N], zero where contact is lost.
    contact_loss : ndarray of bool, shape (N, n_wheels)
        Where the linear tyre force would be negative.
    """

    force: np.ndarray
    contact_loss: np.ndarray


def tyre_forces(wheel_displacement, wheel_velocity, road, road_rate, kt, ct,
                static_loads) -> TyreLoads:
    """Vertical tyre force per wheel from states and road inputs.

    Parameters
    ----------
    wheel_displacement, wheel_velocity : array_like, shape (N, n_wheels)
        Wheel-centre displacement [m] and velocity [m/s] from static equilibrium.
    road, road_rate : array_like, shape (N, n_wheels)
        Road elevation u [m] and its time derivative u' [m/s] under each tyre (estimated or true),
        from the same reference as the wheel displacement.
    kt, ct : float or array_like, shape (n_wheels,)
        Tyre stiffness [N/m] and damping [N s/m].
    static_loads : array_like, shape (n_wheels,)
        Static tyre loads [N] (:func:`static_wheel_loads`).

    Returns
    -------
    TyreLoads
    """
    arrays = [np.asarray(a, dtype=float) for a in (wheel_displacement, wheel_velocity, road,
                                                    road_rate)]
    if arrays[0].ndim != 2 or any(a.shape != arrays[0].shape for a in arrays):
        raise DataError(f"wheel displacement, velocity, road and road rate must share one (N, "
                        f"n_wheels) shape, got {[a.shape for a in arrays]}")
    n = arrays[0].shape[1]
    try:
        kt, ct, static = (np.broadcast_to(np.asarray(v, dtype=float), (n,))
                          for v in (kt, ct, static_loads))
    except ValueError:
        raise DataError(f"kt, ct and static loads must be scalars or ({n},) arrays") from None
    zw, vw, u, du = arrays
    linear = static + kt * (u - zw) + ct * (du - vw)
    return TyreLoads(np.maximum(linear, 0.0), linear < 0)


def load_transfer_ratio(force_left, force_right) -> np.ndarray:
    """LTR = (F_right - F_left) / (F_right + F_left), shape (N,); NaN where both forces are zero."""
    fl = np.asarray(force_left, dtype=float)
    fr = np.asarray(force_right, dtype=float)
    if fl.shape != fr.shape:
        raise DataError(f"left and right forces differ in shape: {fl.shape} and {fr.shape}")
    total = fr + fl
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, (fr - fl) / np.where(total > 0, total, 1.0), np.nan)


def axle_load_transfer(forces, axles=((0, 1), (2, 3))) -> np.ndarray:
    """LTR per axle from forces (N, n_wheels) [N]; ``axles`` lists (left, right) wheel columns.

    Returns shape (N, n_axles).
    """
    f = np.asarray(forces, dtype=float)
    if f.ndim != 2 or any(not 0 <= i < f.shape[1] for pair in axles for i in pair):
        raise DataError(f"forces of shape {f.shape} do not have the wheel columns {axles}")
    return np.column_stack([load_transfer_ratio(f[:, a], f[:, b]) for a, b in axles])


def axle_pairs(inputs: Sequence[str]) -> list[tuple[str, int, int]]:
    """(label, left column, right column) of each axle, from road inputs named
    ``<axle>_left`` / ``<axle>_right`` (or ``left`` / ``right``) in pairs."""
    out = []
    for i, name in enumerate(inputs):
        if name.endswith("left"):
            partner = name[: -len("left")] + "right"
            if partner in inputs:
                prefix = name[: -len("left")].rstrip("_")
                label = f"{prefix} axle" if prefix else "axle"
                out.append((label, i, list(inputs).index(partner)))
    return out


def peak_load_transfer(ltr) -> tuple[float, int]:
    """The LTR of largest magnitude (signed) and its index, ignoring NaN; ltr shape (N,)."""
    v = np.asarray(ltr, dtype=float).ravel()
    if not np.isfinite(v).any():
        raise DataError("no finite load transfer ratio (every sample has both wheels airborne)")
    i = int(np.nanargmax(np.abs(v)))
    return float(v[i]), i
