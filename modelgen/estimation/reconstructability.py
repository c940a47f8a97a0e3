"""Which road inputs a sensor set can recover: invariant zeros of the system with the tyre
forces as unknown inputs.

The vehicle's linearization without its tyres, M q'' + B0 q' + K0 q = S F (F the vertical
tyre forces, S their wheel rows; B0, K0 the damping and stiffness matrices without the tyre
terms), in first-order form x = [q; q'],

    x' = A x + E F,     y = Cy x + Dy F,

with one output row per channel: a displacement, rate or deflection reads x; an acceleration
(of a coordinate, of the body point above a tyre or at a body point) reads J q'' and so feeds
F through. Lasers measure the road itself (the inertial profiler) and are left out. The
Rosenbrock system matrix

    P(s) = [[A - s I, E], [Cy, Dy]]

has, at almost every s, its normal rank; the invariant zeros are the s where its rank drops.
A force F (hence the road under the tyre: the tyre equation c_t u' + k_t u = F + ... is solved
exactly) is

* ``exact`` when no invariant zero touches it: reconstructable in finite time (strong
  observability), as the sliding-mode observers require;
* ``asymptotic`` when the zeros touching it are in the open left half plane: the part they
  leave is forgotten at their rate (a quarter car with the body height only: one zero at
  -k_s/c_s);
* ``band-limited`` when a zero touching it is at s = 0: recoverable only above a cut-off, as
  from accelerometers or deflection sensors, whose double integration loses the longest waves
  (the preprocessing removes them with a high-pass at speed / ``longest_wave_m``);
* ``no`` when a zero touching it is in the right half plane or the normal rank is short of the
  number of forces (the sensors cannot tell some forces apart): the suggestions name channels
  that would fix it.

A zero touches a force when the force's entry of the zero's input direction (the null vector
of P at the zero) is not negligible. Zeros are the finite generalized eigenvalues of the
pencil after the outputs are squared down by a random combination, kept where two independent
combinations agree and P's smallest singular value confirms them: at a true zero it falls
below 1e-6 of its value at a generic s, P's rows and columns first equilibrated (the model
mixes masses, stiffnesses and forces over ten orders of magnitude).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modelgen.model.vehicle import VehicleModel
from modelgen.world.sensors import Channel, body_point, make_channel

Array = NDArray[np.float64]
VERDICTS = ("exact", "asymptotic", "band-limited", "no")
#: A zero |s| below this (1/s, relative to the fastest mode) sits at the origin.
ORIGIN = 1e-6
#: Relative singular value below which P's rank counts as short.
RANK_TOLERANCE = 1e-9
#: P's smallest singular value at a zero, relative to its value at a generic s.
ZERO_TOLERANCE = 1e-6
GENERIC_S = 0.37 + 1.1j


@dataclass(frozen=True)
class Verdict:
    """The check of one vehicle with one set of channels (module doc).

    Attributes
    ----------
    verdict : str
        The worst verdict over the inputs.
    inputs : dict of str to str
        Each road input's verdict.
    zeros : list of complex
        The invariant zeros (1/s).
    suggest : list of str
        What would improve a ``band-limited`` or ``no`` verdict.
    channels : list of str
        The channels the check used.
    """

    verdict: str
    inputs: dict[str, str]
    zeros: list[complex]
    suggest: list[str] = field(default_factory=list)
    channels: list[str] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        """The JSON form of ``modelgen check --json``."""
        return {"verdict": self.verdict,
                "invariant_zeros": [[float(z.real), float(z.imag)] for z in self.zeros],
                "inputs": dict(self.inputs), "suggest": list(self.suggest),
                "channels": list(self.channels)}


def tyre_free_model(linear: Any) -> tuple[Array, Array]:
    """(A, E): the first-order model without the tyres, with the tyre forces as inputs."""
    M, B, K = linear.M, linear.B.copy(), linear.K.copy()
    n, m = linear.C.shape
    kt, ct = linear.tyres()
    S = np.zeros((n, m))
    for j, row in enumerate(linear.wheel_rows):
        K[row, row] -= kt[j]
        B[row, row] -= ct[j]
        S[row, j] = 1.0
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ B]])
    E = np.vstack([np.zeros((n, m)), Minv @ S])
    return A, E


def output_rows(model: VehicleModel, channels: Sequence[Channel], geometry: Any,
                values: dict[str, float], A: Array, E: Array) -> tuple[Array, Array, list[str]]:
    """(Cy, Dy, names) of the channels the check uses (lasers and unknown kinds left out)."""
    n = len(model.coordinates)
    rows_c, rows_d, names = [], [], []
    for ch in channels:
        if ch.kind == "laser":
            continue
        if ch.kind in ("displacement", "rate"):
            c = np.zeros(2 * n)
            c[model.coordinates.index(ch.of) + (n if ch.kind == "rate" else 0)] = 1.0
            rows_c.append(c)
            rows_d.append(np.zeros(E.shape[1]))
        elif ch.kind == "deflection":
            rows_c.append(np.concatenate([geometry.deflection_jacobian[
                model.inputs.index(ch.of)], np.zeros(n)]))
            rows_d.append(np.zeros(E.shape[1]))
        else:
            if ch.of is not None:
                J = np.eye(n)[model.coordinates.index(ch.of)]
            elif ch.at_point:
                J = geometry.body_point_jacobian(*body_point(ch, values), where=ch.name)
            else:
                J = geometry.corner_jacobian[model.inputs.index(ch.at)]
            rows_c.append(J @ A[n:])
            rows_d.append(J @ E[n:])
        names.append(ch.name)
    return (np.array(rows_c).reshape(len(names), 2 * n),
            np.array(rows_d).reshape(len(names), E.shape[1]), names)


def rosenbrock(A: Array, E: Array, Cy: Array, Dy: Array, s: complex) -> Array:
    """P(s) = [[A - s I, E], [Cy, Dy]]."""
    n = A.shape[0]
    return np.block([[A - s * np.eye(n), E], [Cy, Dy]])


class Pencil:
    """The Rosenbrock matrix of one system, equilibrated once at a generic s (module doc)."""

    def __init__(self, A: Array, E: Array, Cy: Array, Dy: Array) -> None:
        self.A, self.E, self.Cy, self.Dy = A, E, Cy, Dy
        P = np.abs(rosenbrock(A, E, Cy, Dy, GENERIC_S))
        self.r, self.c = np.ones(P.shape[0]), np.ones(P.shape[1])
        for _ in range(10):
            self.r /= np.sqrt(np.maximum((P * self.r[:, None] * self.c).max(axis=1), 1e-300))
            self.c /= np.sqrt(np.maximum((P * self.r[:, None] * self.c).max(axis=0), 1e-300))
        self.generic = self.svd(GENERIC_S)

    def svd(self, s: complex) -> tuple[Array, Array]:
        """Singular values and right singular vectors (as rows) of the equilibrated P(s)."""
        P = rosenbrock(self.A, self.E, self.Cy, self.Dy, s) * self.r[:, None] * self.c
        _, sv, vh = np.linalg.svd(P)
        return sv, vh

    def normal_rank(self) -> int:
        sv = self.generic[0]
        return int(np.sum(sv > RANK_TOLERANCE * sv[0]))

    def is_zero(self, s: complex) -> bool:
        """Whether P loses rank at s (its smallest singular value collapses)."""
        return bool(self.svd(s)[0][-1] <= ZERO_TOLERANCE * self.generic[0][-1])

    def direction(self, s: complex) -> Array:
        """The input part of P's null vector at s, in force units (|F_j|)."""
        vh = self.svd(s)[1]
        n = self.A.shape[0]
        return np.abs((vh[-1].conj() * self.c)[n:])


def invariant_zeros(A: Array, E: Array, Cy: Array, Dy: Array) -> list[complex]:
    """The finite invariant zeros (module doc), sorted by real part."""
    from scipy.linalg import eigvals

    n, m, p = A.shape[0], E.shape[1], Cy.shape[0]
    if p < m:
        return []  # not left-invertible: the rank test of :func:`check` says so
    pencil = Pencil(A, E, Cy, Dy)
    rng = np.random.default_rng(1)
    found = []
    for _ in range(2):
        W = rng.normal(size=(m, p)) if p > m else np.eye(m)
        P0 = np.block([[A, E], [W @ Cy, W @ Dy]])
        P1 = np.block([[np.eye(n), np.zeros((n, m))], [np.zeros((m, n + m))]])
        ev = eigvals(P0, P1)
        found.append([complex(z) for z in ev if np.isfinite(z) and abs(z) < 1e12])
    scale = _scale(A)
    zeros: list[complex] = []
    for z in found[0]:
        if not any(abs(z - w) <= 1e-6 * max(1.0, abs(z)) for w in found[1]):
            continue
        z = 0j if abs(z) < ORIGIN * scale else z
        if pencil.is_zero(z):
            zeros.append(z)
    return sorted(zeros, key=lambda z: (z.real, z.imag))


def _scale(A: Array) -> float:
    return max(1.0, float(np.abs(np.linalg.eigvals(A)).max()))


def _verdict_of(z: complex, scale: float) -> str:
    if abs(z) < ORIGIN * scale:
        return "band-limited"
    return "asymptotic" if z.real < 0 else "no"


def check(model: VehicleModel, linear: Any, geometry: Any, channels: Sequence[Channel],
          values: dict[str, float], suggest: bool = True) -> Verdict:
    """The verdict per road input for a set of channels (module doc)."""
    A, E = tyre_free_model(linear)
    Cy, Dy, names = output_rows(model, channels, geometry, values, A, E)
    n, m = A.shape[0], E.shape[1]
    scale = _scale(A)
    per_input = dict.fromkeys(model.inputs, "exact")
    pencil = Pencil(A, E, Cy, Dy)
    rank = pencil.normal_rank()
    if rank < n + m:
        null = (pencil.generic[1][rank:].conj() * pencil.c).T  # generic null space, columns
        w = np.abs(null[n:])
        lost = w.max(axis=1) > 1e-6 * max(w.max(), 1e-300)
        for j in np.flatnonzero(lost):
            per_input[model.inputs[j]] = "no"
    zeros = invariant_zeros(A, E, Cy, Dy) if rank == n + m else []
    order = {v: i for i, v in enumerate(VERDICTS)}
    for z in zeros:
        w = pencil.direction(z)
        touched = w > 0.1 * w.max() if w.max() > 0 else np.zeros(m, bool)
        for j in np.flatnonzero(touched):
            name = model.inputs[j]
            if order[_verdict_of(z, scale)] > order[per_input[name]]:
                per_input[name] = _verdict_of(z, scale)
    worst = max(per_input.values(), key=order.__getitem__)
    hints = _suggestions(model, linear, geometry, channels, values, per_input) if suggest \
        else []
    return Verdict(worst, per_input, zeros, hints, names)


def _suggestions(model: VehicleModel, linear: Any, geometry: Any, channels: Sequence[Channel],
                 values: dict[str, float], per_input: dict[str, str]) -> list[str]:
    out = []
    if any(v == "band-limited" for v in per_input.values()):
        out.append("band-limited: waves longer than the high-pass the preprocessing applies "
                   "to integrated accelerations (speed / 250 m by default) are lost; a "
                   "displacement sensor (wheel or body height) or a laser keeps them")
    bad = [w for w, v in per_input.items() if v == "no"]
    if not bad:
        return out
    have = {c.name for c in channels}
    candidates = [{"kind": "displacement", "of": c} for c in model.coordinates]
    candidates += [{"kind": "deflection", "of": w} for w in model.inputs]
    candidates += [{"kind": "acceleration", "at": w} for w in model.inputs]
    fixes = []
    for d in candidates:
        ch = make_channel(model, d)
        if ch.name in have:
            continue
        trial = check(model, linear, geometry, [*channels, ch], values, suggest=False)
        if all(trial.inputs[w] != "no" for w in bad):
            fixes.append(ch.name)
    out.append(f"no for {', '.join(bad)}: " + (f"add one of {', '.join(fixes)}" if fixes else
                                              "no single added channel fixes it"))
    return out
