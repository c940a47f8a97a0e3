"""Shared test helpers: the shared real data (``../shared/data`` beside the checkout), and the
exact linear truth of the observer tests."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import pytest

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def data_file(relative: str) -> Path:
    """A file of the shared data; skip when absent, except under CI=true (then fail)."""
    path = SHARED_DATA / relative
    if not path.is_file():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{path} is missing (CI=true: the shared data must be present)")
        pytest.skip(f"{path} not available (shared data folder absent)")
    return path


#: Angular frequencies (rad/s) of the two-sine test road under a quarter car's wheel.
ROAD_W1, ROAD_W2 = 2 * np.pi * 1.5, 2 * np.pi * 4.1


def two_sine_road(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Road height (m) and its rate (m/s) under one wheel at times t (s), (n, 1) each."""
    u = 0.005 * np.sin(ROAD_W1 * t) + 0.002 * np.sin(ROAD_W2 * t + 0.3)
    ud = 0.005 * ROAD_W1 * np.cos(ROAD_W1 * t) + 0.002 * ROAD_W2 * np.cos(ROAD_W2 * t + 0.3)
    return u[:, None], ud[:, None]


def exact_linear_response(lin, u: np.ndarray, dt: float) -> np.ndarray:
    """Exact samples of x = [q; q'] from rest for a road u (n, n_u) linear between samples.

    The independent truth of the observer tests: the linear model's first-order-hold
    discretization by ``scipy.linalg.expm`` of [x; u; u'] with u' constant on each interval.
    """
    from scipy.linalg import expm

    A, E = lin.state_space()
    n, m = A.shape[0], u.shape[1]
    aug = np.zeros((n + 2 * m, n + 2 * m))
    aug[:n, :n], aug[:n, n:] = A, E
    aug[n:n + m, n + m:] = np.eye(m)  # d/dt u = slope, d/dt slope = 0 on each interval
    phi = expm(aug * dt)
    slope = np.vstack([np.diff(u, axis=0) / dt, np.zeros((1, m))])
    X = np.zeros((u.shape[0], n))
    for k in range(u.shape[0] - 1):
        X[k + 1] = phi[:n, :n] @ X[k] + phi[:n, n:n + m] @ u[k] + phi[:n, n + m:] @ slope[k]
    return X


#: A quarter car's logger in its own layout (time in ms, speed in km/h, heights in mm): the
#: sensor file that maps it (tests of the loader and of batch on logger files).
QC_LOGGER = """
name = "qc-logger"
[time]
column = "Time [ms]"
unit = "ms"
[speed]
column = "VehSpd"
unit = "km/h"
[[channel]]
kind = "displacement"
of = "z_u"
column = "Wheel height"
unit = "mm"
[[channel]]
kind = "displacement"
of = "z_s"
column = "Body height"
unit = "mm"
"""


def subcommands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """Every sub-command's (name path, parser) below ``parser``, nested ones included."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name), sub
                yield from subcommands(sub, (*prefix, name))
