"""The lanes' streamed writes against their in-place writes, by the size of a group.

``run_lanes`` writes a group's X and OUT with non-temporal stores when they exceed the
last-level cache (cext/mg_lanes_loop.h, docs/codegen.md). This times both ways,
``stream=True`` and ``stream=False`` alternating, over one block per size (each call repeated
until about 2e6 sample-lanes are done, best of 5), in ns per sample-lane, so that the
threshold can be checked on a machine; the values are checked equal. ``--float32``: a float
variant over float32 arrays end to end (half the bytes).

    python benchmarks/lanes_stream_crossover.py [--vehicle full_car] [--precision f64]
    python benchmarks/lanes_stream_crossover.py --precision f32 --float32
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from modelgen.estimation.observer import Observer
from modelgen.runtime.aligned import aligned_empty

SIZES = (100, 400, 1600, 3200, 12800, 125_000)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="full_car")
    ap.add_argument("--observer", default="sta/implicit", help="METHOD/SCHEME")
    ap.add_argument("--precision", choices=("f64", "f32"), default="f64")
    ap.add_argument("--float32", action="store_true",
                    help="float32 arrays end to end (with --precision f32)")
    args = ap.parse_args()
    if args.float32 and args.precision != "f32":
        ap.error("--float32 needs --precision f32 (a float variant)")
    real = np.float32 if args.float32 else np.float64
    method, scheme = args.observer.split("/")
    dt, speed = 1e-3, 20.0
    obs = Observer(args.vehicle, method, scheme, dt=dt, speed=speed, precision=args.precision)
    core, name = obs.core, obs.core_name
    info = core.info(name)
    nx, ny, nout, lanes = info["nx"], info["ny"], info["nout"], info["lanes"]
    p = np.tile(obs.parameter_vector(obs.design(dt, speed)["gains"], speed), (lanes, 1))
    dts = np.full((lanes, 1), dt)
    print(f"{name}: L = {lanes}, {info['lanes_isa']}; ns per sample-lane")
    for n in SIZES:
        n = n * 8 // lanes
        Y = aligned_empty((1, n, ny, lanes), real)
        Y[...] = 1e-3 * np.sin(1e-3 * np.arange(Y.size)).reshape(Y.shape)
        x0 = np.zeros((1, nx, lanes), real)
        rows = {}
        best = {False: np.inf, True: np.inf}
        calls = max(3, 2_000_000 // (n * lanes))
        for _ in range(5):
            for stream in (False, True):
                X, OUT = rows.setdefault(stream, (aligned_empty((1, n, nx, lanes), real),
                                                  aligned_empty((1, n, nout, lanes), real)))
                start = time.perf_counter()
                for _ in range(calls):
                    core.run_lanes(name, x0, Y, p, dts, X, OUT, stream=stream)
                elapsed = (time.perf_counter() - start) / (calls * n * lanes) * 1e9
                best[stream] = min(best[stream], elapsed)
        if not all(np.array_equal(a, b) for a, b in zip(rows[False], rows[True], strict=True)):
            raise RuntimeError(f"{name}: the streamed and in-place rows differ")
        mb = n * (nx + nout) * lanes * np.dtype(real).itemsize / 2**20
        print(f"  {n:7d} samples per lane, {mb:8.1f} MiB: in place {best[False]:6.1f}, "
              f"streamed {best[True]:6.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
