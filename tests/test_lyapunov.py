"""The largest Lyapunov exponent (modelgen.analysis.lyapunov): Benettin's method against the
analytic exponent of a linear map, then the implicit observers on lcpc-plates (issue 13)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from modelgen.analysis.lyapunov import largest_exponent
from modelgen.estimation.observer import Observer
from modelgen.world.scenarios import scenario


class LinearMap:
    """x_k = A x_(k-1) + y_k: its largest exponent is log of A's spectral radius."""

    def __init__(self, A: np.ndarray) -> None:
        self.A = A

    def measured(self, measurement):
        return measurement.y

    def _design_for(self, measurement, Y):
        return {"gains": {}, "speed_mps": 0.0}

    def parameter_vector(self, gains, speed):
        return np.zeros(0)

    def run_arrays(self, Y, p, dt, x0=None):
        x = np.zeros(self.A.shape[0]) if x0 is None else np.array(x0, dtype=float)
        X = np.empty((len(Y), x.size))
        for k, y in enumerate(Y):
            x = self.A @ x + y
            X[k] = x
        return X, np.zeros((len(Y), 0))


@pytest.mark.parametrize("radius", [0.9, 0.999, 1.01])
def test_the_exponent_of_a_linear_map_is_the_log_of_its_spectral_radius(radius):
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    A = Q @ np.diag([radius, 0.5 * radius, 0.2]) @ Q.T
    meas = SimpleNamespace(y=rng.standard_normal((3000, 3)), dt=1e-3)
    lam = largest_exponent(LinearMap(A), meas, renormalize=5, skip_s=0.1)
    assert lam == pytest.approx(np.log(radius), abs=2e-3)


def test_every_implicit_observer_contracts():
    """Measured on lcpc-plates seed 1 (paper suite, 300 m): smo1-implicit -1e-4, sta-implicit
    -0.39, hosm-implicit -0.18, hosm-model-implicit -0.18 per sample, whatever the first
    separation's direction. Without their linear terms (omega -> 0) the differentiators were
    chaotic here: hosm-model-implicit +0.051, hosm-implicit +0.02 (docs/accuracy.md)."""
    meas = scenario("lcpc-plates", seed=1, length_m=300.0).simulate()
    assert largest_exponent(Observer("full_car", "sta", "implicit"), meas) < -0.1
    assert largest_exponent(Observer("full_car", "smo1", "implicit"), meas) < 0.0
    for method in ("hosm", "hosm-model"):
        assert largest_exponent(Observer("full_car", method, "implicit"), meas) < -0.05
