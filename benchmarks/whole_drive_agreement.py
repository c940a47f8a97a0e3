"""The compiled core against the NumPy oracle over whole scenario drives, every observer.

Per vehicle (its first named scenario, seed 1), method and scheme: the largest relative
difference max_k |core - oracle| / max_k |oracle| over every output and state channel, and the
largest road difference of the float variant against double (mm). A run of the oracle over a
whole drive takes seconds per observer, so this is a benchmark, not a test (the tests compare
3000 + 1000 + 1000 samples per case, tests/test_core_vs_oracle.py).

    python benchmarks/whole_drive_agreement.py [full_car,half_tractor,...]
"""

from __future__ import annotations

import sys

import numpy as np

from modelgen.codegen.verify import channel_errors
from modelgen.estimation.observer import Observer
from modelgen.model.library import VEHICLES
from modelgen.observers.methods import METHODS, SCHEMES
from modelgen.observers.oracle import run_oracle
from modelgen.world.scenarios import SCENARIOS

OUTPUTS = ("zeta", "u", "q_hat", "qd_hat", "residual", "w_hat", "injection")


def main() -> None:
    vehicles = sys.argv[1].split(",") if len(sys.argv) > 1 else list(VEHICLES)
    for vehicle in vehicles:
        sc = next((s for s in SCENARIOS.values() if s.vehicle == vehicle), None)
        if sc is None:
            print(f"{vehicle}: no named scenario, skipped")
            continue
        meas = sc.simulate()
        for method in METHODS:
            for scheme in SCHEMES:
                obs = Observer(vehicle, method, scheme)
                Y = obs.measured(meas)
                design = obs._design_for(meas, Y)
                p = obs.parameter_vector(design["gains"], design["speed_mps"])
                X, OUT = obs.run_arrays(Y, p, meas.dt)
                ref = run_oracle(obs.model, method, scheme, Y, p, meas.dt,
                                 residual_bound=np.inf)
                outputs = np.hstack([ref[k] for k in OUTPUTS])
                n_u = ref["u"].shape[1]
                _, OUT32 = Observer(vehicle, method, scheme, precision="f32").run_arrays(
                    Y, p, meas.dt)
                road = slice(n_u, 2 * n_u)  # outputs: zeta, then u
                f32_mm = float(np.abs(OUT32[:, road] - OUT[:, road]).max() * 1e3)
                print(f"{vehicle} {method}-{scheme}: {len(Y)} samples, outputs "
                      f"{channel_errors(OUT, outputs).max():.2e}, states "
                      f"{channel_errors(X, ref['states']).max():.2e}; f32 vs f64 road "
                      f"{f32_mm:.4f} mm", flush=True)


if __name__ == "__main__":
    main()
