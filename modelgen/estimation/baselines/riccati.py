"""The stationary Kalman filter's discrete algebraic Riccati equation, solved robustly.

The filter DARE for the predicted covariance P (n, n) of x_k+1 = A x_k + w, y_k = H x_k + v,

    P = A P A^T + Q - A P H^T (H P H^T + R)^-1 H P A^T,

is solved first by SciPy's generalized-Schur method (:func:`scipy.linalg.solve_discrete_are`).
That method reorders a generalized Schur form and gives up ("Reordering of (A, B) failed ...")
when eigenvalues of the symplectic pencil crowd the unit circle: at high sample rates the road
states' pole exp(-a dt) and the body's slow modes are within 1e-5 of 1, and whether the
reordering succeeds then depends on the last bits of dt (measured: a half_tractor with two body
accelerometers of sigma 0.2 m/s^2 at 5 m/s, 1652 Hz). Whatever SciPy returns is checked.

When SciPy fails, or its result misses the checks, the structure-preserving doubling algorithm
(SDA; Chu, Fan, Lin and Wang, Int. J. Control 77(8), 2004; its convergence: Lin and Xu, SIAM J.
Matrix Anal. Appl. 28(1), 2006) solves the same equation in its control form
X = A_c^T X (I + G X)^-1 A_c + Q with A_c = A^T, G = H^T R^-1 H:

    A_k+1 = A_k (I + G_k H_k)^-1 A_k,
    G_k+1 = G_k + A_k (I + G_k H_k)^-1 G_k A_k^T,
    H_k+1 = H_k + A_k^T H_k (I + G_k H_k)^-1 A_k,       H_k -> X = P,

each step squaring the closed loop (quadratic convergence: a closed-loop pole at 1 - 1e-6
needs about 25 steps). It needs no eigenvalue reordering. The states are scaled first by
the square roots of Q's diagonal (floored), so that a metre, a radian and a metre per second
weigh alike.

A solution is accepted when (1) its relative residual ||P - Ric(P)||_F / ||P||_F is at most
:data:`RESIDUAL_TOL`, (2) it is symmetric positive semi-definite to rounding, and (3) the
filter's closed loop A (I - K H) is stable (spectral radius < 1): the stabilizing solution, the
one the Kalman filter's covariance converges to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import DataError

Array = NDArray[np.float64]
#: Largest relative DARE residual ||P - Ric(P)||_F / ||P||_F accepted (float64 rounding of the
#: products is about 1e-13 relative on a well-scaled problem; 1e-8 leaves room for the
#: ill-conditioned ones without admitting a wrong solution: a gain of a wrong P differs in the
#: leading digits).
RESIDUAL_TOL = 1e-8
MAX_DOUBLINGS = 80


@dataclass(frozen=True)
class RiccatiSolution:
    """The stabilizing solution of the filter DARE and how it was found.

    Attributes
    ----------
    P : ndarray, (n, n)
        The stationary predicted covariance (symmetric).
    method : str
        ``"schur"`` (SciPy) or ``"doubling"`` (SDA).
    residual : float
        ||P - Ric(P)||_F / ||P||_F.
    spectral_radius : float
        Of the filter's closed loop A (I - K H).
    """

    P: Array
    method: str
    residual: float
    spectral_radius: float


def riccati_map(P: Array, A: Array, H: Array, Q: Array, R: Array) -> Array:
    """One step of the Riccati recursion, Ric(P) = A P A^T + Q - A P H^T S^-1 H P A^T, with
    S = H P H^T + R. Shapes: A, Q, P (n, n); H (m, n); R (m, m)."""
    S = H @ P @ H.T + R
    APH = A @ P @ H.T
    return A @ P @ A.T + Q - APH @ np.linalg.solve(S, APH.T)


def check(P: Array, A: Array, H: Array, Q: Array, R: Array) -> tuple[float, float, bool]:
    """(relative residual, closed-loop spectral radius, positive semi-definite) of P."""
    if not np.all(np.isfinite(P)):
        return np.inf, np.inf, False
    norm = max(np.linalg.norm(P), 1e-300)
    residual = float(np.linalg.norm(P - riccati_map(P, A, H, Q, R)) / norm)
    S = H @ P @ H.T + R
    K = np.linalg.solve(S, H @ P).T
    radius = float(np.max(np.abs(np.linalg.eigvals(A @ (np.eye(A.shape[0]) - K @ H)))))
    eig = np.linalg.eigvalsh(0.5 * (P + P.T))
    psd = bool(eig.min() >= -1e-9 * max(eig.max(), 1e-300))
    return residual, radius, psd


def doubling(A: Array, H: Array, Q: Array, R: Array) -> Array:
    """The filter DARE's solution by the structure-preserving doubling algorithm (module doc).

    Raises
    ------
    DataError
        When it does not converge within :data:`MAX_DOUBLINGS` steps or meets a singular step.
    """
    n = A.shape[0]
    # scale the states so that Q's diagonal is about 1 (units differ by orders of magnitude)
    d = np.sqrt(np.maximum(np.diag(Q), 1e-12 * max(np.diag(Q).max(), 1e-300)))
    Ak = (A / d[:, None] * d[None, :]).T  # the control form's A_c = (T^-1 A T)^T
    Hs = H * d[None, :]
    Gk = Hs.T @ np.linalg.solve(R, Hs)
    Xk = Q / np.outer(d, d)
    eye = np.eye(n)
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is caught below
        return _double(Ak, Gk, Xk, eye) * np.outer(d, d)


def _double(Ak: Array, Gk: Array, Xk: Array, eye: Array) -> Array:
    for _ in range(MAX_DOUBLINGS):
        W = eye + Gk @ Xk
        try:
            WA = np.linalg.solve(W, Ak)
            WG = np.linalg.solve(W, Gk)
        except np.linalg.LinAlgError:
            raise DataError("the Riccati doubling met a singular step") from None
        X_next = Xk + Ak.T @ Xk @ WA
        Gk = Gk + Ak @ WG @ Ak.T
        Ak = Ak @ WA
        Gk, X_next = 0.5 * (Gk + Gk.T), 0.5 * (X_next + X_next.T)
        change = np.linalg.norm(X_next - Xk) / max(np.linalg.norm(X_next), 1e-300)
        Xk = X_next
        if not np.all(np.isfinite(Xk)):
            break
        if change < 1e-15 and np.linalg.norm(Ak) < 1e-10 * max(np.linalg.norm(Xk), 1.0):
            return Xk
    if np.all(np.isfinite(Xk)):
        return Xk  # the caller's check decides
    raise DataError(f"the Riccati doubling did not converge in {MAX_DOUBLINGS} steps")


def stationary_covariance(A: Array, H: Array, Q: Array, R: Array, *,
                          what: str = "the Kalman filter") -> RiccatiSolution:
    """The stabilizing solution of the filter DARE (module doc), checked.

    Parameters
    ----------
    A, Q : ndarray, (n, n)
        Transition and process-noise covariance over one sample.
    H : ndarray, (m, n)
    R : ndarray, (m, m)
        Measurement-noise covariance (positive definite).
    what : str
        Names the filter in the error message.

    Raises
    ------
    DataError
        One line naming what is ill-conditioned and what to do, when neither method yields a
        solution that passes the checks.
    """
    from scipy.linalg import solve_discrete_are

    tried: list[tuple[str, float, float]] = []
    best: RiccatiSolution | None = None
    for method in ("schur", "doubling"):
        try:
            if method == "schur":
                P = solve_discrete_are(A.T, H.T, Q, R)
            else:
                P = doubling(A, H, Q, R)
        except (ValueError, np.linalg.LinAlgError):  # DataError is a ValueError too
            tried.append((method, np.inf, np.inf))
            continue
        P = 0.5 * (P + P.T)
        residual, radius, psd = check(P, A, H, Q, R)
        tried.append((method, residual, radius))
        if residual <= RESIDUAL_TOL and radius < 1.0 and psd:
            sol = RiccatiSolution(P, method, residual, radius)
            if best is None or sol.residual < best.residual:
                best = sol
            if method == "schur":
                return sol
    if best is not None:
        return best
    detail = "; ".join(f"{m}: residual {r:.1e}, closed-loop radius {s:.9f}" for m, r, s in tried)
    raise DataError(
        f"{what}: the stationary Riccati equation is ill-conditioned (the pencil's eigenvalues "
        f"crowd the unit circle: {detail}); resample the drive to a lower rate, state larger "
        "channel sigmas, or use an observer (--estimator sta)")
