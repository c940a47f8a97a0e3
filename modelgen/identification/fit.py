"""The equation-error fit: IPOPT over the vehicle's linear equations, on moment matrices.

For each sample k the residual of the equations' rows R is r_k = A(theta) z_k with
z_k = [q''; q'; q; u; u'] and A = [M, B, K, -C, -D][R] (only [M, B, K][R] when the road is
unknown: R are then the rows no road input drives). The objective is the weighted sum of
squares J = sum_i w_i sum_k r_ik^2 = sum_i w_i A_i Z A_i^T with the moment matrix
Z = sum_k z_k z_k^T, so a drive of any length is one small matrix and refits on resampled
blocks (the bootstrap) cost a solve each. Row i is weighted by 1 / sum_k (M q'')_i^2 at the
start values: every row's residual counts relative to its own inertial force.

The unknowns are relative: theta_j = start_j rho_j, rho in [1e-3, 1e3] (IPOPT sees numbers
near 1 whatever the units). M, B, K, C, D are the CasADi form of the SymPy linearization
(:mod:`modelgen.codegen.casadi_model`), exact in every parameter, linear or not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from modelgen.codegen.casadi_model import casadi_model
from modelgen.errors import DataError
from modelgen.model.parameters import ParameterSet
from modelgen.model.vehicle import VehicleModel

Array = NDArray[np.float64]
RHO_BOUNDS = (1e-3, 1e3)


@dataclass
class FitProblem:
    """A compiled fit: the solver, and the pieces to evaluate it."""

    free: tuple[str, ...]
    rows: tuple[int, ...]
    known_road: bool
    solver: Any
    objective: Any  # ca.Function (rho, Z) -> J
    hessian: Any  # ca.Function (rho, Z) -> d2J/drho2
    matrix: Any  # ca.Function rho -> A
    n_columns: int


def road_free_rows(model: VehicleModel) -> tuple[int, ...]:
    """The rows of the equations no road input drives."""
    return tuple(i for i in range(len(model.coordinates)) if i not in model.wheel_rows)


def build_problem(model: VehicleModel, start: ParameterSet, free: Sequence[str],
                  known_road: bool, weights: Array | None = None, verbose: bool = False,
                  rows: Sequence[int] | None = None) -> FitProblem:
    """The IPOPT problem of the fit of ``free`` (other parameters held at ``start``).

    ``weights`` (n_rows,) default to 1 (set them with :func:`row_weights`); ``rows`` default
    to every row with a known road, the road-free rows without.
    """
    cm = casadi_model(model)
    names = list(model.parameter_names)
    rho = ca.SX.sym("rho", len(free))
    p = [ca.SX(start.values[n]) for n in names]
    for j, name in enumerate(free):
        p[names.index(name)] = start.values[name] * rho[j]
    p_expr = ca.vertcat(*p)
    mats = ca.substitute([cm.M, cm.B, cm.K, cm.C, cm.D], [cm.p], [p_expr])
    if rows is None:
        rows = tuple(range(len(model.coordinates))) if known_road else road_free_rows(model)
    rows = tuple(rows)
    blocks = mats[:3] + ([-mats[3], -mats[4]] if known_road else [])
    A = ca.horzcat(*blocks)[list(rows), :]
    n_cols = A.shape[1]
    Z = ca.SX.sym("Z", n_cols, n_cols)
    w = np.ones(len(rows)) if weights is None else np.asarray(weights, float)
    J = 0
    for i in range(len(rows)):
        J += w[i] * ca.mtimes(ca.mtimes(A[i, :], Z), A[i, :].T)
    nlp = {"x": rho, "p": ca.vec(Z), "f": J}
    options = {"print_time": False,
               "ipopt": {"print_level": 5 if verbose else 0, "tol": 1e-12,
                         "max_iter": 500, "sb": "yes"}}
    solver = ca.nlpsol("identify", "ipopt", nlp, options)
    objective = ca.Function("J", [rho, Z], [J])
    hessian = ca.Function("H", [rho, Z], [ca.hessian(J, rho)[0]])
    return FitProblem(tuple(free), rows, known_road, solver, objective, hessian,
                      ca.Function("A", [rho], [A]), n_cols)


def row_weights(problem: FitProblem, Z: Array, n_q: int) -> Array:
    """1 / (the inertial force's sum of squares) per row, at the start values (rho = 1); 0 for
    a row whose coordinates the sensors do not see (the full car's yaw: no motion at all)."""
    A = np.array(problem.matrix(np.ones(len(problem.free))))
    inertial = A[:, :n_q]
    force = np.einsum("ij,jk,ik->i", inertial, Z[:n_q, :n_q], inertial)
    seen = force > 1e-12 * max(force.max(), 1e-300)
    if not seen.any():
        raise DataError("no row of the equations sees motion: the drive does not excite them")
    return np.where(seen, 1.0 / np.where(seen, force, 1.0), 0.0)


def solve(problem: FitProblem, Z: Array, rho0: Array | None = None) -> tuple[Array, dict]:
    """rho at the optimum and IPOPT's statistics (``success``, ``return_status``,
    ``iter_count``)."""
    x0 = np.ones(len(problem.free)) if rho0 is None else rho0
    res = problem.solver(x0=x0, p=np.asarray(Z, float).reshape(-1, order="F"),
                         lbx=RHO_BOUNDS[0], ubx=RHO_BOUNDS[1])
    stats = problem.solver.stats()
    return np.array(res["x"]).ravel(), {"success": bool(stats.get("success")),
                                        "return_status": str(stats.get("return_status")),
                                        "iter_count": int(stats.get("iter_count", 0)),
                                        "objective": float(res["f"])}
