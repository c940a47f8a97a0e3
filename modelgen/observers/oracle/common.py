"""Shared pieces of the NumPy oracle of the observers.

Everything here is written for the 1e-12 comparison with the generated C: each function states
the arithmetic it performs, in the order it performs it.

Notation (all observers): x1 = q, x2 = q' (n_q each), y = q measured, and

    M q'' + B q' + K q = C u + D u'          (the vehicle's linear model)
    f(x1, x2) = -M^-1 (B x2 + K x1)          (known part of q'')
    G zeta    = M^-1 (C u + D u'),  zeta = C u + D u' on the wheel rows (unknown input, N).

The tyre state u solves D u' + C u = zeta per wheel exactly under a zero-order hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel
from modelgen.observers.layout import ObserverLayout, observer_layout
from modelgen.observers.methods import HOSM_NEWTON_ITERATIONS, method_spec

Array = NDArray[np.float64]



class Outputs(NamedTuple):
    """What one observer step returns for sample k.

    Attributes
    ----------
    zeta : ndarray, (n_u,)
        Estimated unknown input zeta = C u + D u' on the wheel rows, N.
    u : ndarray, (n_u,)
        Estimated road height under each tyre, m.
    q_hat, qd_hat : ndarray, (n_q,)
        Estimated coordinates (m, rad) and their rates (m/s, rad/s).
    residual : ndarray, (n_q,)
        y_k - q_hat_k, m or rad.
    w_hat : ndarray, (n_q,)
        The estimate of G zeta = M^-1 (C u + D u') that zeta is read from, m/s^2 or rad/s^2.
    injection : ndarray, (n_q,)
        The discontinuous (explicit) or projected (implicit) injection applied in this step,
        before any filtering (method-specific; see each module), m/s^2 or rad/s^2 (m/s^3 for
        the HOSM methods).
    """

    zeta: Array
    u: Array
    q_hat: Array
    qd_hat: Array
    residual: Array
    w_hat: Array
    injection: Array


@dataclass(frozen=True)
class ModelMatrices:
    """Numeric model matrices at one parameter vector (read-only arrays).

    Attributes
    ----------
    M, B, K : ndarray, (n_q, n_q)
    Minv : ndarray, (n_q, n_q)
        ``numpy.linalg.inv(M)``.
    kt, ct : ndarray, (n_u,)
        Tyre stiffness C[row_j, j] (N/m) and damping D[row_j, j] (N s/m) of each input j.
    rows : ndarray of int, (n_u,)
        The coordinate index each input acts on (``VehicleModel.wheel_rows``).
    """

    M: Array
    B: Array
    K: Array
    Minv: Array
    kt: Array
    ct: Array
    rows: NDArray[np.intp]


@lru_cache(maxsize=64)
def _matrices(model: VehicleModel, vehicle_bytes: bytes) -> ModelMatrices:
    vec = np.frombuffer(vehicle_bytes, dtype=np.float64)
    values = {name: float(v) for name, v in zip(model.parameter_names, vec, strict=True)}
    params = ParameterSet(model.name, "<vector>", values, {}, "<vector>")
    lin = model.linear(params)
    rows = np.array(lin.wheel_rows, dtype=np.intp)
    kt, ct = lin.tyres()
    arrays = {
        "M": lin.M, "B": lin.B, "K": lin.K, "Minv": np.linalg.inv(lin.M),
        "kt": kt, "ct": ct, "rows": rows,
    }
    for a in arrays.values():
        a.setflags(write=False)
    return ModelMatrices(**arrays)


def model_matrices(model: VehicleModel, p: Array) -> ModelMatrices:
    """M, B, K, M^-1, kt, ct from the vehicle part of the flat parameter vector p (memoized).

    The matrices come from the vehicle's lambdified SymPy linearization
    (:meth:`VehicleModel.linear`); the result is cached by the bytes of p's vehicle part, so a
    run pays for the evaluation once.

    Parameters
    ----------
    model : VehicleModel
    p : ndarray, (n_p,)
        The observer's parameter vector (vehicle parameters first).
    """
    n = len(model.parameter_names)
    vehicle = np.ascontiguousarray(p[:n], dtype=np.float64)
    return _matrices(model, vehicle.tobytes())


@lru_cache(maxsize=256)
def _gains(layout: ObserverLayout, obs_bytes: bytes) -> dict[str, Array | float]:
    vec = np.frombuffer(obs_bytes, dtype=np.float64)
    slices = layout.slices("p")
    offset = layout.n_vehicle_parameters
    out: dict[str, Array | float] = {}
    spec = method_spec(layout.method)
    for group in spec.gain_blocks + spec.scalars:
        part = vec[slices[group].start - offset:slices[group].stop - offset].copy()
        part.setflags(write=False)
        out[group] = part if group in spec.gain_blocks else float(part[0])
    return out


def observer_gains(model: VehicleModel, method: str, p: Array) -> dict[str, Array | float]:
    """The observer part of p by group name (memoized by its bytes).

    Per-coordinate gains (``alpha``, ``L1``, ...) are read-only arrays (n_q,); scalars
    (``tau_eq``, ``lam0``, ...) are floats.
    """
    layout = observer_layout(model, method)
    obs = np.ascontiguousarray(p[layout.n_vehicle_parameters:], dtype=np.float64)
    return _gains(layout, obs.tobytes())


def unpack_state(x: Array, layout: ObserverLayout) -> dict[str, Array]:
    """Views of each state group of x, (n_x,) -> {group: (size,)}."""
    return {g: x[sl] for g, sl in layout.slices("x").items()}


def pack_state(parts: dict[str, Array], layout: ObserverLayout) -> Array:
    """The state vector from its groups, in layout order (a new array, (n_x,))."""
    return np.concatenate([np.asarray(parts[g], dtype=np.float64) for g, _ in layout.state_groups])


# ------------------------------------------------------------------ scalar helpers (element-wise)
def sign(v: Array) -> Array:
    """sign(v) in {-1, 0, 1} (sign(0) = 0), element-wise: the single-valued selection of Sign."""
    return np.sign(v)


def cbrt(v: Array) -> Array:
    """Cube root of non-negative values as the generated C computes it: libm's pow(v, 1/3).

    CasADi has no cube root, so the generated code calls ``pow(v, 1.0/3.0)``. numpy's ``cbrt``
    and ``power`` use their own (SIMD) kernels, which differ from libm's pow in the last bit;
    the differentiators amplify last-bit differences over a trajectory
    (tests/test_core_vs_oracle.py), so the oracle calls libm's pow (``math.pow``)
    element by element and the HOSM differentiator's states agree with the C bit for bit.
    """
    a = np.asarray(v, dtype=np.float64)
    third = 1.0 / 3.0
    return np.array([math.pow(t, third) for t in a.flat], dtype=np.float64).reshape(a.shape)


def sat(v: Array) -> Array:
    """Projection onto [-1, 1]: min(max(v, -1), 1), element-wise.

    This is the closed-form solution s of the inclusion v - s in N_[-1,1](s): the value of the
    set-valued Sign that an implicit (backward-Euler) step selects.
    """
    return np.minimum(np.maximum(v, -1.0), 1.0)


def lowpass_coefficient(dt: float, tau: float) -> float:
    """a = exp(-dt / tau): the exact zero-order-hold pole of tau w' = v - w over one step."""
    return float(np.exp(-dt / tau))


def lowpass(w_prev: Array, v: Array, a: float) -> Array:
    """One exact ZOH step of the first-order low-pass: a * w_prev + (1 - a) * v."""
    return a * w_prev + (1.0 - a) * v


def drift(mats: ModelMatrices, q: Array, qd: Array) -> Array:
    """f(q, qd) = -(M^-1 @ (B @ qd + K @ q)), (n_q,): the known part of q''."""
    return -(mats.Minv @ (mats.B @ qd + mats.K @ q))


def zeta_from_w(mats: ModelMatrices, w_hat: Array) -> Array:
    """zeta = (M @ w_hat)[rows], (n_u,) N: the unknown input read from an estimate of G zeta."""
    return (mats.M @ w_hat)[mats.rows]


# ------------------------------------------------------------------ tyre inversion
def tyre_coefficient(dt: float, kt: Array, ct: Array) -> Array:
    """ZOH pole of the tyre equation ct u' + kt u = zeta per wheel, (n_u,).

    a = exp(-dt * kt / ct) where ct > 0, and a = 0 where ct == 0 (the tyre is a pure spring,
    u = zeta / kt). No division by zero is performed: ct is replaced by 1 where it is 0 before
    dividing, and the result is then discarded by the selection.
    """
    positive = ct > 0.0
    a = np.exp(-dt * kt / np.where(positive, ct, 1.0))
    return np.where(positive, a, 0.0)


def tyre_step(u_prev: Array, zeta: Array, a: Array, kt: Array) -> Array:
    """Exact ZOH solution of D u' + C u = zeta over one step, per wheel, (n_u,) m.

    u_k = a * u_{k-1} + (1 - a) * zeta_k / kt, with zeta_k held over (t_{k-1}, t_k] and a from
    :func:`tyre_coefficient`. Arithmetic: ``a * u_prev + ((1 - a) * zeta) * (1 / kt)``, the
    generated cores' (their per-sample step multiplies by reciprocals made once:
    :mod:`modelgen.codegen.reciprocals`). Explicit
    Euler would be unstable here (ct / kt is about 0.5 ms; DESIGN.md section 6).
    """
    return a * u_prev + ((1.0 - a) * zeta) * (1.0 / kt)


# ------------------------------------------------------------------ implicit HOSM projection
def hosm_projection(w: Array, dt: float, L: Array, k0: float, k1: float, k2: float,
                    a: float = 1.0) -> tuple[Array, Array]:
    """Solve the implicit (backward-Euler) inclusion of the order-2 HOSM, element-wise.

    Finds sigma and s in Sign(sigma) with

        a sigma + (dt k0 L^(1/3) |sigma|^(2/3) + dt^2 k1 L^(2/3) |sigma|^(1/3) + dt^3 k2 L) s = w,

    a >= 1 the coefficient of the differentiator's linear terms
    (:func:`differentiator_linear_terms`; a = 1 without them). With h = dt^3 L
    (``dt * dt * dt * L``) and W = |w| / h:

    * if |w| <= h k2 (``hk2 = h * k2``): sigma = 0 and s = w / hk2 (which lies in [-1, 1]):
      the sliding set does not depend on a, since the linear terms vanish on it;
    * else s = sign(w) and sigma = s h rho^3 where rho = |sigma|^(1/3) / (dt L^(1/3)) is the
      positive root of the monotone cubic P(rho) = a rho^3 + k0 rho^2 + k1 rho + (k2 - W).

    Both cases use s = sat(w / hk2). Arithmetic, the generated cores' (a division by a
    run-time constant is a multiplication by its reciprocal there): ``w * (1 / hk2)``,
    ``|w| * (1 / h)`` and ``W * (1 / a)``. The root is found by exactly
    :data:`~modelgen.observers.methods.HOSM_NEWTON_ITERATIONS` Newton iterations
    rho <- rho - P(rho) / P'(rho) (Horner: P = ((a rho + k0) rho + k1) rho + c,
    P' = (3 a rho + 2 k0) rho + k1) from rho0 = cbrt(W / a). rho0 bounds the root from above
    (P(rho0) = k0 (W/a)^(2/3) + k1 (W/a)^(1/3) + k2 > 0) and P is increasing and convex on
    rho >= 0, so the iterates decrease monotonically to the root. The constant term is
    c = min(k2 - W, 0), so that the iteration is well defined (root 0) in the sliding case too,
    where its result is discarded: code that evaluates both sides of the branch then never
    divides by zero.

    Parameters
    ----------
    w : ndarray, (n,)
        The predicted output error (the left side at s = 0, sigma = 0), m or rad.
    dt : float
        Sample time, s.
    L : ndarray, (n,)
        Bound on the third derivative, > 0.
    k0, k1, k2 : float
        Non-recursive HOSM coefficients, > 0.
    a : float
        Coefficient of sigma, >= 1 (1: Levant's differentiator alone).

    Returns
    -------
    sigma : ndarray, (n,)
    s : ndarray, (n,)
        The selection of Sign(sigma), in [-1, 1].
    """
    h = dt * dt * dt * L
    hk2 = h * k2
    s = sat(w * (1.0 / hk2))
    W = np.abs(w) * (1.0 / h)
    c = np.minimum(k2 - W, 0.0)
    rho = cbrt(W * (1.0 / a))
    for _ in range(HOSM_NEWTON_ITERATIONS):
        P = ((a * rho + k0) * rho + k1) * rho + c
        dP = (3.0 * a * rho + 2.0 * k0) * rho + k1
        rho = rho - P / dP
    sigma = np.where(np.abs(w) > hk2, s * (h * (rho * rho * rho)), 0.0)
    return sigma, s


def differentiator_linear_terms(omega: float, dt: float) -> tuple[float, float, float]:
    """(a, l1, l2): the implicit differentiators' linear terms for a triple pole at -omega.

    The linear corrections -l0 sigma, -l1 sigma, -l2 sigma added to z0', z1', z2' with
    l0 = 3 omega, l1 = 3 omega^2, l2 = omega^3 (s^3 + l0 s^2 + l1 s + l2 = (s + omega)^3).
    Backward Euler puts dt l0 + dt^2 l1 + dt^3 l2 sigma on the left side of the projection's
    equation, so its coefficient of sigma is a = 1 + that = (1 + omega dt)^3; l0 enters only
    through a. Arithmetic: ``b = 1 + omega * dt``, ``a = b * b * b``, ``l1 = 3 * (omega *
    omega)``, ``l2 = omega * omega * omega``.
    """
    b = 1.0 + omega * dt
    return b * b * b, 3.0 * (omega * omega), omega * omega * omega


def hosm_coefficients(gains: dict[str, Array | float]) -> tuple[float, float, float]:
    """Non-recursive HOSM coefficients from the recursive-form ones.

    k0 = lam0, k1 = lam1 * sqrt(lam0), k2 = lam2: substituting the recursive form's sliding
    relation z1 - v0 = lam0 L^(1/3) |sigma|^(2/3) sign(sigma) into its second injection gives
    lam1 L^(1/2) (lam0 L^(1/3) |sigma|^(2/3))^(1/2) = lam1 lam0^(1/2) L^(2/3) |sigma|^(1/3).
    """
    lam0, lam1, lam2 = (float(gains[k]) for k in ("lam0", "lam1", "lam2"))
    return lam0, lam1 * float(np.sqrt(lam0)), lam2
