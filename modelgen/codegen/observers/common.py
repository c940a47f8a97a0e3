"""Pieces shared by the CasADi observers: model terms, projections, filters, tyre inversion."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca


@dataclass(frozen=True)
class ModelTerms:
    """The linear model's matrices as SX functions of the vehicle parameters.

    Attributes
    ----------
    M, B, K, Minv : casadi.SX, (n_q, n_q)
    kt, ct : casadi.SX, (n_u,)
        Tyre stiffness and damping on the wheel rows (the diagonals of C and D there).
    rows : tuple of int
        The coordinate each road input acts on.
    """

    M: Any
    B: Any
    K: Any
    Minv: Any
    kt: Any
    ct: Any
    rows: tuple[int, ...]

    def known_acceleration(self, x1: Any, x2: Any) -> Any:
        """f(x1, x2) = -M^-1 (B x2 + K x1), the model's known part."""
        return -(self.Minv @ (self.B @ x2 + self.K @ x1))

    def zeta_from_w(self, w_hat: Any) -> Any:
        """zeta = (M w_hat)[wheel rows]: the unknown input read from an estimate of G zeta."""
        return self.wheel_rows(self.M @ w_hat)

    def wheel_rows(self, v: Any) -> Any:
        """The wheel-row entries of a column, in input order."""
        return ca.vertcat(*[v[i] for i in self.rows])


def model_terms(cm: Any, rows: tuple[int, ...], p_vehicle: Any) -> ModelTerms:
    """Model matrices with the vehicle parameters substituted by ``p_vehicle`` (SX)."""
    mats = [ca.substitute(m, cm.p, p_vehicle) for m in (cm.M, cm.B, cm.K, cm.C, cm.D)]
    M, B, K, C, D = mats
    kt = ca.vertcat(*[C[r, j] for j, r in enumerate(rows)])
    ct = ca.vertcat(*[D[r, j] for j, r in enumerate(rows)])
    return ModelTerms(M, B, K, ca.inv(M), kt, ct, rows)


def saturate(v: Any) -> Any:
    """Projection onto [-1, 1]: the implicit (backward-Euler) value of sign."""
    return ca.fmin(ca.fmax(v, -1.0), 1.0)


def lowpass(previous: Any, target: Any, tau: Any, dt: Any) -> Any:
    """First-order low-pass with time constant tau, exact for a target held over dt."""
    a = ca.exp(-dt / tau)
    return a * previous + (1.0 - a) * target


def tyre_inversion(u_prev: Any, zeta: Any, kt: Any, ct: Any, dt: Any) -> Any:
    """u_k from D u' + C u = zeta, exact zero-order hold: u_k = a u_{k-1} + (1 - a) zeta/kt.

    a = exp(-dt kt / ct), and a = 0 when ct = 0 (the tyre is a pure spring); the division is
    guarded so the unused branch stays finite.
    """
    safe_ct = ca.if_else(ct > 0, ct, 1.0)
    a = ca.if_else(ct > 0, ca.exp(-dt * kt / safe_ct), 0.0)
    return a * u_prev + ((1.0 - a) * zeta) / kt


def cbrt(v: Any) -> Any:
    """Cube root of a non-negative SX value (CasADi has no cbrt: pow(v, 1/3), within an ulp)."""
    return v ** (1.0 / 3.0)


def hosm_projection(w: Any, dt: Any, L: Any, k0: Any, k1: Any, k2: Any, a: Any,
                    iterations: int) -> tuple[Any, Any]:
    """sigma and s in Sign(sigma) with
    a sigma + (dt k0 L^(1/3)|sigma|^(2/3) + dt^2 k1 L^(2/3)|sigma|^(1/3) + dt^3 k2 L) s = w.

    h = dt^3 L, W = |w|/h, s = sat(w / (h k2)); rho, the positive root of
    a rho^3 + k0 rho^2 + k1 rho + min(k2 - W, 0), by unrolled Newton from cbrt(W / a) (an
    upper bound: Newton from above on an increasing convex cubic decreases monotonically);
    sigma = s h rho^3 when W > k2, else 0. The same arithmetic as the NumPy oracle.
    """
    h = dt * dt * dt * L
    s = saturate(w / (h * k2))
    W = ca.fabs(w) / h
    c = ca.fmin(k2 - W, 0.0)
    rho = cbrt(W / a)
    for _ in range(iterations):
        P = ((a * rho + k0) * rho + k1) * rho + c
        dP = (3.0 * a * rho + 2.0 * k0) * rho + k1
        rho = rho - P / dP
    sigma = ca.if_else(W > k2, s * (h * (rho * rho * rho)), 0.0)
    return sigma, s


def differentiator_linear_terms(omega: Any, dt: Any) -> tuple[Any, Any, Any]:
    """(a, l1, l2) = ((1 + omega dt)^3, 3 omega^2, omega^3): the implicit differentiators'
    linear terms, a triple pole at -omega (the oracle's arithmetic)."""
    b = 1.0 + omega * dt
    return b * b * b, 3.0 * (omega * omega), omega * omega * omega


def hosm_coefficients(g: dict[str, Any]) -> tuple[Any, Any, Any]:
    """Non-recursive coefficients k0 = lam0, k1 = lam1 sqrt(lam0), k2 = lam2."""
    return g["lam0"], g["lam1"] * ca.sqrt(g["lam0"]), g["lam2"]
