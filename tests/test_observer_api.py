"""The Observer's public API: design at construction or per drive, recorded provenance,
streaming, and the package's public names.

References: the one-shot run of the compiled core (a stream must equal it bit for bit), the
automatic design itself (a design made at construction is the design of that dt and speed),
and the installed package's own names.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import modelgen
from modelgen.errors import SpecError
from modelgen.estimation.observer import Observer
from modelgen.world.measurement import Measurement


@pytest.fixture(scope="module")
def drive() -> Measurement:
    return modelgen.scenario("quarter-car", length_m=200.0).simulate()


def pieces(m: Measurement, cuts: list[int]) -> list[Measurement]:
    """The measurement cut at the given samples (uneven pieces)."""
    edges = [0, *cuts, len(m)]
    return [replace(m, time=m.time[a:b], distance=m.distance[a:b], speed=m.speed[a:b],
                    channels={k: v[a:b] for k, v in m.channels.items()}, truth=None)
            for a, b in zip(edges[:-1], edges[1:], strict=True)]


def test_a_stream_of_uneven_pieces_equals_one_run(drive):
    obs = Observer("quarter_car", "sta", "implicit")
    whole = obs.run(drive)
    parts = list(obs.stream(pieces(drive, [2, 777, 4000])))
    np.testing.assert_array_equal(np.vstack([p.u for p in parts]), whole.u)
    np.testing.assert_array_equal(np.vstack([p.states for p in parts]), whole.states)
    assert all(p.metadata["design"] == whole.metadata["design"] for p in parts)


def test_run_continues_from_a_final_state(drive):
    # causal pieces continue bit for bit (aligned ones look ahead across the cut: stream)
    obs = Observer("quarter_car", "smo1", "implicit", dt=drive.dt, speed=20.0, align=False)
    first, second = pieces(drive, [3000])
    a = obs.run(first)
    b = obs.run(second, x0=a.final_state)
    np.testing.assert_array_equal(np.vstack([a.zeta, b.zeta]), obs.run(drive).zeta)


def test_progress_reports_and_changes_nothing(drive, monkeypatch):
    monkeypatch.setattr("modelgen.estimation.observer.PROGRESS_CHUNK", 1000)
    seen = []
    obs = Observer("quarter_car", "hosm", "implicit")
    est = obs.run(drive, progress=seen.append)
    np.testing.assert_array_equal(est.u, obs.run(drive).u)
    assert seen == sorted(seen) and seen[-1] == len(drive) and len(seen) == -(-len(drive) //
                                                                              1000)


def test_design_at_construction_is_kept_and_recorded(drive):
    fixed = Observer("quarter_car", "sta", dt=drive.dt, speed=10.0)
    per_drive = Observer("quarter_car", "sta")
    est_fixed, est_drive = fixed.run(drive), per_drive.run(drive)
    assert est_fixed.metadata["design"] == fixed.design(drive.dt, 10.0)
    assert est_drive.metadata["design"] == per_drive.design(drive.dt, 20.0)
    assert est_fixed.metadata["design"]["speed_mps"] == 10.0
    assert est_fixed.metadata["design"]["gains"] != est_drive.metadata["design"]["gains"]


def test_the_estimate_records_what_reproduces_it(drive):
    obs = Observer("quarter_car", "sta", "implicit", params="golden")
    meta = obs.run(drive).metadata
    assert meta["params"] == "golden"
    assert meta["param_values"] == dict(obs.params.values)
    assert meta["layout_hash"] == obs.layout.layout_hash()
    assert meta["core"] == "quarter_car/sta/implicit/f64"
    assert meta["generator"] == f"modelgen {modelgen.__version__}"
    assert meta["vehicle_file"] == "builtin" and len(meta["vehicle_sha256"]) == 64
    # the recorded gains and design reproduce the estimate through the core alone
    p = obs.parameter_vector(meta["design"]["gains"], meta["design"]["speed_mps"])
    X, OUT = obs.run_arrays(obs.measured(drive), p, meta["design"]["dt"])
    np.testing.assert_array_equal(X, obs.run(drive).states)


def test_baked_variant_needs_its_parameter_set():
    assert Observer("quarter_car", "sta", baked=True).core_name.endswith("/f64-baked")
    with pytest.raises(SpecError, match="baked=True runs the variant with the parameter set"):
        Observer("quarter_car", "sta", params="golden", baked=True)


def test_the_public_names_are_importable():
    for name in modelgen.__all__:
        assert getattr(modelgen, name) is not None, name
    assert modelgen.load_vehicle("full_car").inputs[0] == "rear_left"
    with pytest.raises(AttributeError, match="no attribute 'bogus'"):
        modelgen.bogus  # noqa: B018
