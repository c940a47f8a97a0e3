"""The whole pipeline over a measured surface: the full car driven over the Belgian block.

OpenCRG surface -> two wheel tracks (``modelgen.io.crg.track``) -> ``Road(SampledProfile)`` ->
truth simulation and sensors (``simulate_drive``) -> compiled observer (``Observer.run``) ->
the estimated road under each tyre, compared with the track that tyre drove on.

Choices, and why:

* Tracks are cut at v = +p_f (left) and -p_f (right), p_f = 0.76 m the passenger full car's
  half track (its geometry, ``compiled_geometry``), from the intact
  ``belgian_block_intact.crg`` of the shared data (fixture ``belgian_block_crg``, see
  ``tests/conftest.py``); each track is taken relative to its own first sample, so the drive
  starts on a level road (the constant offset is outside every waveband compared). Both tracks
  hold data everywhere (``nan_policy='raise'`` would say otherwise).
* The block is only 10 m long: at 30 km/h that is 1.2 s, too short for wavebands up to 5 m once
  the start-up and the filters' ends are cut off. The block is therefore tiled ten times along
  the road, every second copy mirrored (block, reversed block, ...): the elevation stays
  continuous at every seam (a plain repetition would add steps of 1 and 4.5 cm), and every metre
  driven is measured cobblestone. The front axle drives the whole 100 m; the rear wheels, one
  wheelbase behind, start on the held first elevation (``outside='hold'``), i.e. level.
* The reference is each wheel's track interpolated with ``np.interp`` at the wheel's position
  (front axle distance minus the wheel's offset behind it, r1 + r2 for the rear), not the
  simulator's own road inputs.
* The observers' gains are designed for the ISO 8608 class the block itself has: its
  short-wave displacement PSD fitted with w = 2 (0.2-2.83 cycles/m, the part of the ISO range a
  10 m block resolves) puts the tracks in class E (right) and F (left), far rougher than the
  default design class C; gains must bound the road's actual unknown-input derivatives.
* Comparison in the 0.2-5 m waveband (zero-phase band-pass in distance), from the point where
  both axles are on the block plus 1 m of start-up (0.12 s at 30 km/h, several times the
  observers' convergence time). The band holds 22-23 mm rms of cobblestone roughness per
  wheel. The estimate's error there has two sources, separated by re-running with the noise set
  to 0: the sensors' seeded noise (50 um on displacements, 0.5 mm/s on rates), differentiated
  inside the observer up to v / 0.2 m = 42 Hz, adds about 2.4 mm rms to hosm and hosm-model;
  smo1 and sta filter it out but keep about 2 mm rms of tracking error from their finite gains
  (hosm and hosm-model: 1.0-1.4 mm with the noise off). Measured with the noise on: error
  1.7-3.0 mm rms (0.075-0.135 of the roughness), correlation 0.991-0.997 per wheel. Bound:
  error rms below 0.25 of the roughness (about twice the worst measured) and correlation above
  0.95 (an uncorrelated error of 0.25 implies 1/sqrt(1 + 0.25^2) = 0.97; margin for the gains'
  retuning).
"""

from __future__ import annotations

import numpy as np
import pytest

from modelgen.errors import DataError
from modelgen.estimation.observer import Observer
from modelgen.io.crg import read_crg, track
from modelgen.metrics.spectrum import bandpass, displacement_psd, fit_iso8608
from modelgen.model.vehicle import VehicleModel
from modelgen.runtime.core import compiled_geometry
from modelgen.world.obstacles import SampledProfile
from modelgen.world.roads import Road
from modelgen.world.scenarios import scenario, simulate_drive

SPEED_KMH = 30.0
TILES = 10
BAND_M = (0.2, 5.0)  # shortest, longest wavelength compared [m]
MAX_ERROR = 0.25  # estimate error rms / band roughness rms
MIN_CORRELATION = 0.95
OTHERS = ("smo1", "sta", "hosm")


def passenger():
    """The passenger full car's geometry: half track [m], wheelbase [m] and, per road input,
    its track (left/right) and offset behind the front axle [m]."""
    model = VehicleModel("full_car")
    params = model.load_parameters("passenger")
    geometry = compiled_geometry(model, params)
    values = params.values
    assert geometry.track_width / 2 == values["p_f"]
    assert max(geometry.offsets) == values["r1"] + values["r2"]
    wheels = dict(zip(geometry.inputs, zip(geometry.tracks, geometry.offsets, strict=True),
                      strict=True))
    return geometry.track_width / 2, float(max(geometry.offsets)), wheels


def belgian_tracks(path, half_track):
    """Left (v = +half_track) and right tracks of a CRG file, relative to their start (N, 2)."""
    surface = read_crg(path)
    distance, left = track(surface, +half_track)
    _, right = track(surface, -half_track)
    return distance, np.column_stack([left - left[0], right - right[0]])


def mirrored_tiles(distance, z, tiles):
    """``tiles`` copies of the profile, every second one reversed: continuous at the seams."""
    copies = [z if k % 2 == 0 else z[::-1] for k in range(tiles)]
    tiled = np.vstack([copies[0]] + [c[1:] for c in copies[1:]])
    return distance[1] * np.arange(tiled.shape[0]), tiled


def road_class_of(distance, z):
    """ISO 8608 class of a short track from its 0.2-2.83 cycles/m displacement PSD."""
    detrended = z - np.polyval(np.polyfit(distance, z, 1), distance)
    psd = displacement_psd(distance, detrended, segment_m=5.0)
    return fit_iso8608(psd, band=(0.2, 2.83)).iso_class


@pytest.fixture(scope="module")
def drive(belgian_block_crg):
    half_track, wheelbase, wheels = passenger()
    assert half_track == 0.76
    block_x, block_z = belgian_tracks(belgian_block_crg, half_track)
    classes = [road_class_of(block_x, block_z[:, j]) for j in range(2)]
    x, z = mirrored_tiles(block_x, block_z, TILES)
    road = Road(SampledProfile(x, z, outside="hold"))
    sc = scenario("lcpc-plates", length_m=float(x[-1]), speed_kmh=SPEED_KMH)
    meas = simulate_drive(sc, road=road)
    reference = {}
    assert list(wheels) == list(VehicleModel("full_car").inputs)  # rear_left, ..., front_right
    for name, (side, offset) in wheels.items():
        assert offset == (wheelbase if name.startswith("rear") else 0.0), (name, offset)
        position = meas.distance - offset
        column = z[:, {"left": 0, "right": 1}[side]]
        reference[name] = np.interp(position, x, column)  # held at the ends, like the road
    window = meas.distance >= wheelbase + 1.0
    return meas, reference, window, classes


def band_scores(meas, est, reference, window):
    """Per wheel: (correlation, error rms / roughness rms, error rms m) in the waveband."""
    scores = {}
    for j, name in enumerate(est.inputs):
        a = bandpass(meas.distance, est.u[:, j], *BAND_M)[window]
        b = bandpass(meas.distance, reference[name], *BAND_M)[window]
        error = float(np.std(a - b))
        scores[name] = (float(np.corrcoef(a, b)[0, 1]), error / float(np.std(b)), error)
    return scores


def test_the_block_is_a_rough_road(drive):
    *_, classes = drive
    assert set(classes) <= set("EF"), classes  # measured: E (right track), F (left)


def test_each_wheel_drove_on_its_belgian_block_track(drive):
    """The simulated road inputs are the CRG tracks under each wheel: the same linear
    interpolation of the same samples, so equal to rounding (1e-15 m on 0.1 m)."""
    meas, reference, window, _ = drive
    for j, name in enumerate(VehicleModel("full_car").inputs):
        np.testing.assert_allclose(meas.truth.u[:, j], reference[name], rtol=0, atol=1e-12,
                                   err_msg=name)
        assert np.ptp(reference[name][window]) > 0.05  # cobblestones, not the held level start


def observer_scores(drive, method):
    meas, reference, window, classes = drive
    est = Observer("full_car", method, "implicit", road_class=max(classes)).run(meas)
    return band_scores(meas, est, reference, window)


def assert_tracks(scores, method):
    for name, (corr, ratio, error) in scores.items():
        assert corr > MIN_CORRELATION and ratio < MAX_ERROR, \
            (method, name, f"correlation {corr:.4f}", f"error {error * 1e3:.2f} mm rms "
             f"= {ratio:.3f} of the roughness")


def test_hosm_model_estimates_the_road_under_each_wheel(drive):
    scores = observer_scores(drive, "hosm-model")
    assert_tracks(scores, "hosm-model")  # measured: 0.992-0.995, 2.3-2.8 mm (0.10-0.13)


def test_best_other_observer_estimates_the_road_under_each_wheel(drive):
    results = {m: observer_scores(drive, m) for m in OTHERS}
    best = min(results, key=lambda m: max(r for _, r, _ in results[m].values()))
    assert_tracks(results[best], best)  # measured: smo1, 0.996-0.997, 1.7-2.1 mm (0.08-0.10)
    for method in OTHERS:  # every observer follows the block
        assert min(c for c, _, _ in results[method].values()) > 0.9, (method, results[method])


def test_damaged_shared_file_is_refused_by_the_pipeline(shared_file):
    """The damaged upstream copy is refused with a clear error naming the file."""
    path = shared_file("opencrg/belgian_block.crg")
    with pytest.raises(DataError, match=r"belgian_block\.crg: .*damaged") as info:
        belgian_tracks(path, 0.76)
    assert str(path) in str(info.value)


# ---------------------------------------------------------------- the hand-made text files
# Expected shapes transcribed by hand from the files' data blocks, in units of the files'
# elevation step 0.0111111 m (7 printed decimals, so compared to 1e-12 m).

STEP = 0.0111111


def test_handmade_straight_centre_line_has_three_growing_pyramids(shared_file):
    s = read_crg(shared_file("opencrg/handmade_straight.crg"))
    distance, z = track(s, 0.0)
    np.testing.assert_array_equal(distance, np.arange(23.0))
    pyramids = [0, 1, 1, 1, 1, 1, 0, 0, 0, 1, 2, 2, 2, 1, 0, 0, 0, 1, 2, 3, 2, 1, 0]
    np.testing.assert_allclose(z, STEP * np.array(pyramids), rtol=0, atol=1e-12)


def test_handmade_straight_left_edge_bump_then_dip(shared_file):
    """v = +1.5 m: a bump, a gap without data at u = 7 m (filled linearly), then a dip."""
    s = read_crg(shared_file("opencrg/handmade_straight.crg"))
    with pytest.raises(DataError, match=r"v = 1.5 m crosses 1 cells without data"):
        track(s, 1.5)
    _, z = track(s, 1.5, nan_policy="interpolate")
    shape = [0, 0, 0, 0, 0, 1, 2, 2, 2, 1, 0, 0, 0, -1, -2, -3, -2, -1, 0, 0, 0, 0, 0]
    np.testing.assert_allclose(z, STEP * np.array(shape), rtol=0, atol=1e-12)


def test_handmade_sloped_rides_on_an_s_shaped_reference_line(shared_file):
    """The slope channel ramps 0 -> 0.11 -> 0 m/m over 1 m steps: the absolute elevation is the
    grid's own relief on a reference line rising 1.21 m along an S (convex, then concave)."""
    s = read_crg(shared_file("opencrg/handmade_sloped.crg"))
    distance, absolute = track(s, 0.0)
    _, relative = track(s, 0.0, relative=True)
    slope = 0.011 * np.array([min(k - 1, 22 - k) for k in range(1, 23)])  # segments 1..22
    rise = np.concatenate([[0.0], np.cumsum(slope)])
    np.testing.assert_allclose(absolute - relative, rise, rtol=0, atol=1e-12)
    curvature = np.diff(rise, 2)
    assert (curvature[:10] > 0).all() and (curvature[11:] < 0).all()
    assert rise[-1] == pytest.approx(1.21, abs=1e-12)
    np.testing.assert_array_equal(distance, np.arange(23.0))
    # a long section between the explicit positions -1.0 and 0.0 m: the mean of the two
    _, mid = track(s, -0.5, relative=True)
    _, right = track(s, -1.0, relative=True)
    np.testing.assert_allclose(mid, 0.5 * (relative + right), rtol=0, atol=1e-15)
