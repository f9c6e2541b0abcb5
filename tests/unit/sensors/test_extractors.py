"""The feature extractors: camera:vertical_edges, camera:red_region, ultrasonics:cornerness.

On real photographs (scikit-image) and their darkened copies, on sonar rings from the real MIT
Killian Court laser log (rtb-data) with sonar faults injected, and on the shipped scenario files.
Each extractor must give high support where its feature is, low support (high against) where it
is not, and high dontknow, never invented support or against, on poor or missing data.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sfxeh.sensing import Extraction, resolve

#: The knowledge base's sonar diagnostic parameters (knowledge/hallway_door/diagnostics.yaml).
SONAR = {"min_range": 0.15, "max_range": 10.0, "stuck_scans": 5, "max_dropout": 0.25}
HIGH = 0.85      # "high support": the ramp's full support is 0.9
AGAINST = 0.7    # "high against": the ramp's full against is 0.8


def edges(camera, query, image, **params) -> Extraction:
    return camera.vertical_edges(query("bw_camera", frames={"bw_camera": [image]}, params=params))


def red(camera, query, image, **params) -> Extraction:
    return camera.red_region(query("color_camera", frames={"color_camera": [image]}, params=params))


def corner(ultrasonics, query, scans, sensor="ultrasonics", **params) -> Extraction:
    return ultrasonics.cornerness(query(sensor, scans={sensor: np.asarray(scans)}, params=params))


def valid(extraction: Extraction) -> None:
    """A well-formed extraction: a belief of three numbers in [0, 1] summing to 1, a mapping."""
    assert isinstance(extraction, Extraction)
    assert len(extraction.belief) == 3
    assert all(isinstance(v, float) and 0.0 <= v <= 1.0 for v in extraction.belief)
    assert sum(extraction.belief) == pytest.approx(1.0, abs=1e-9)
    assert isinstance(extraction.mapping, str) and extraction.mapping


def ignorant(extraction: Extraction) -> None:
    valid(extraction)
    assert extraction.belief == (0.0, 0.0, 1.0)
    assert extraction.feature["problem"] in extraction.mapping


# ------------------------------------------------------------------------------------------
# The mapping
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("module", ["camera", "ultrasonics"])
def test_ramp_belief_at_its_knots(request, module):
    ramp = request.getfixturevalue(module).ramp_belief
    assert ramp(40, 25, 35, 0.9, 0.8, 1.0)[0] == (0.9, 0.0, 0.1)
    assert ramp(35, 25, 35, 0.9, 0.8, 1.0)[0] == (0.9, 0.0, 0.1)
    assert ramp(30, 25, 35, 0.9, 0.8, 1.0)[0] == (0.0, 0.0, 1.0)  # the middle: all dontknow
    assert ramp(32.5, 25, 35, 0.9, 0.8, 1.0)[0] == (0.45, 0.0, 0.55)
    assert ramp(27.5, 25, 35, 0.9, 0.8, 1.0)[0] == (0.0, 0.4, 0.6)
    assert ramp(0, 25, 35, 0.9, 0.8, 1.0)[0] == (0.0, 0.8, 0.2)
    # confidence moves mass to dontknow, never to the other side
    assert ramp(40, 25, 35, 0.9, 0.8, 0.5)[0] == (0.45, 0.0, 0.55)
    assert ramp(0, 25, 35, 0.9, 0.8, 0.0)[0] == (0.0, 0.0, 1.0)
    words = ramp(40, 25, 35, 0.9, 0.8, 0.5)[1]
    assert "25" in words and "35" in words and "0.50" in words and "(0.45, 0.00, 0.55)" in words


@settings(max_examples=300, deadline=None)
@given(
    a=st.floats(-100, 100), b=st.floats(-100, 100),
    low=st.floats(-50, 50), width=st.floats(0.01, 50),
    support=st.floats(0, 1), against=st.floats(0, 1), confidence=st.floats(0, 1),
)
def test_ramp_belief_is_monotone_and_a_belief(camera, a, b, low, width, support, against, confidence):
    lo, hi = sorted((a, b))
    (s_lo, a_lo, d_lo), _ = camera.ramp_belief(lo, low, low + width, support, against, confidence)
    (s_hi, a_hi, d_hi), _ = camera.ramp_belief(hi, low, low + width, support, against, confidence)
    for s, g, d in ((s_lo, a_lo, d_lo), (s_hi, a_hi, d_hi)):
        assert min(s, g, d) >= 0 and s + g + d == pytest.approx(1.0, abs=1e-9)
        assert s == 0 or g == 0  # one body of evidence does not contradict itself
        assert s <= support * confidence + 1e-4 and g <= against * confidence + 1e-4
    assert s_hi >= s_lo and a_hi <= a_lo


def test_the_extractors_resolve_as_knowledge_base_references(sensors_root):
    for reference in ("camera:vertical_edges", "camera:red_region", "ultrasonics:cornerness"):
        assert callable(resolve(reference, (sensors_root,)))


# ------------------------------------------------------------------------------------------
# camera:vertical_edges
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["brick", "camera"])
def test_vertical_edges_high_on_photographs_with_long_vertical_lines(camera, query, gallery, name):
    # brick: a wall of long, near-vertical mortar lines; camera: the tripod legs, the coat's edge
    # and the buildings behind.
    found = edges(camera, query, gallery[name])
    valid(found)
    assert found.belief[0] >= HIGH, found.mapping
    assert found.feature["strength"] >= 35


@pytest.mark.parametrize("name", ["grass", "gravel", "moon", "chelsea", "coffee"])
def test_vertical_edges_low_on_photographs_without(camera, query, gallery, name):
    # Texture (grass, gravel) has many short edges in every direction, the moon's surface hardly
    # any, the cat and the coffee cup curved ones: no long vertical line.
    found = edges(camera, query, gallery[name])
    valid(found)
    assert found.belief[0] == 0.0 and found.belief[1] >= AGAINST, found.mapping
    assert found.feature["strength"] <= 20


@pytest.mark.parametrize("name", ["brick", "camera"])
def test_vertical_edges_fall_in_dim_light_the_b_and_w_camera_has_no_auto_gain(camera, query, gallery, name):
    lit = edges(camera, query, gallery[name])
    dim = edges(camera, query, camera.darken(gallery[name], 2))
    # the strength is absolute edge contrast: two compressions by 0.75 scale it by 0.5625
    assert dim.feature["strength"] / lit.feature["strength"] == pytest.approx(0.5625, abs=0.03)
    assert lit.belief[0] >= HIGH and dim.belief[0] == 0.0  # support drops from 0.9 to nothing
    assert dim.belief[1] >= 0.3  # brick's strong mortar keeps it out of the full against
    assert dim.feature["confidence"] == 1.0  # dim is not poor data: the frame still has contrast


def test_vertical_edges_the_paper_b_and_w_image_dimmed_is_against(camera, query, gallery):
    dim = edges(camera, query, camera.darken(gallery["camera"], 2))
    assert dim.belief[1] >= AGAINST, dim.mapping


def test_vertical_edges_feature_and_mapping_in_the_trace(camera, query, gallery):
    found = edges(camera, query, gallery["brick"])
    assert set(found.feature) >= {"strength", "strips", "std", "mean", "confidence", "size"}
    assert len(found.feature["strips"]) == 8 and found.feature["size"] == [512, 512]
    assert f"{found.feature['strength']:.1f}" in found.mapping
    assert "against 0.8 at <= 25" in found.mapping and "support 0.9 at >= 35" in found.mapping


def test_vertical_edges_params_come_from_the_knowledge_base(camera, query, gallery):
    image = gallery["camera"]
    assert edges(camera, query, image, low=45, high=60).belief[1] >= AGAINST
    assert edges(camera, query, image, max_support=0.6).belief[0] == pytest.approx(0.6)
    strict = edges(camera, query, image, max_tilt=2)  # only truly upright edges count
    assert strict.feature["strength"] < edges(camera, query, image).feature["strength"]
    assert edges(camera, query, cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)).feature["strength"] == pytest.approx(
        edges(camera, query, image).feature["strength"], abs=0.5)  # a colour frame is taken as gray


def test_vertical_edges_low_contrast_is_dontknow_not_against(camera, query, gallery):
    image = gallery["camera"].astype(np.float64)
    faint = np.round(128 + (image - image.mean()) * 0.06).astype(np.uint8)  # std about 4
    found = edges(camera, query, faint)
    valid(found)
    assert 0 < found.feature["confidence"] < 1
    assert found.belief[2] >= 0.6 and found.belief[1] <= 0.8 * found.feature["confidence"] + 1e-3


@pytest.mark.parametrize(
    "frames",
    [
        [np.zeros((480, 640), np.uint8)],                    # a dead camera's black frame
        [np.full((480, 640), 200, np.uint8)],                # blank
        [],                                                  # no frame
        [np.zeros((480, 640), np.float32)],                  # not uint8
        [np.zeros((10, 10), np.uint8) + np.eye(10, dtype=np.uint8) * 255],  # too small
        ["not an image"],
    ],
)
def test_vertical_edges_poor_or_missing_frames_say_nothing(camera, query, frames):
    found = camera.vertical_edges(query("bw_camera", frames={"bw_camera": frames}))
    valid(found)
    assert found.belief[0] == 0.0 and found.belief[1] == 0.0 and found.belief[2] == 1.0


@pytest.mark.parametrize("params", [{"low": 40, "high": 30}, {"strips": "8"}, {"lines": 0},
                                    {"max_support": 1.5}, {"threshold": 3}, {"max_tilt": 95}])
def test_vertical_edges_bad_params_say_nothing_and_why(camera, query, gallery, params):
    ignorant(edges(camera, query, gallery["brick"], **params))


def test_vertical_edges_no_frames_for_the_sensor(camera, query):
    ignorant(camera.vertical_edges(query("bw_camera", frames={})))
    ignorant(camera.vertical_edges(query(("bw_camera", "color_camera"), frames={})))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(hnp.arrays(np.uint8, st.tuples(st.integers(1, 60), st.integers(1, 140), st.sampled_from([1, 3, 4]))))
def test_vertical_edges_never_raise(camera, query, image):
    image = image[:, :, 0] if image.shape[2] == 1 else image
    valid(edges(camera, query, image))


# ------------------------------------------------------------------------------------------
# camera:red_region
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["coffee", "motorcycle_left"])
def test_red_region_high_on_photographs_with_red(camera, query, gallery, name):
    # coffee: the red cup and saucer; motorcycle_left: its red tank and mudguards.
    found = red(camera, query, gallery[name])
    valid(found)
    assert found.belief[0] >= HIGH, found.mapping
    assert found.feature["best"]["plausible"] and found.feature["area"] >= 0.02


@pytest.mark.parametrize("name", ["chelsea", "rocket", "grass", "gravel", "moon", "brick"])
def test_red_region_low_on_photographs_without(camera, query, gallery, name):
    # chelsea: an orange tabby (hue 20-30 degrees, outside red's 14); rocket: blue sky, gray
    # gantries; the gray photographs given as BGR have no colour at all.
    image = gallery[name]
    image = image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    found = red(camera, query, image)
    valid(found)
    assert found.belief[0] == 0.0 and found.belief[1] >= AGAINST, found.mapping
    assert found.feature["area"] == 0.0 and found.feature["best"] is None


@pytest.mark.parametrize("name", ["coffee", "motorcycle_left"])
def test_red_region_stays_high_in_dim_light_thanks_to_auto_gain(camera, query, gallery, name):
    lit = red(camera, query, gallery[name])
    dim = red(camera, query, camera.darken(gallery[name], 2))
    assert dim.belief[0] >= HIGH, dim.mapping
    assert dim.feature["gain"] == pytest.approx(1 / 0.5625 * lit.feature["gain"], rel=0.06)
    assert dim.feature["area"] == pytest.approx(lit.feature["area"], rel=0.1)


def test_red_region_without_auto_gain_loses_the_red_in_deeper_dark(camera, query, gallery):
    dark = camera.darken(gallery["coffee"], 5)  # five compressions: intensities x 0.24
    assert red(camera, query, dark).belief[0] >= HIGH
    without = red(camera, query, dark, auto_gain=False)
    assert without.feature["gain"] == 1.0 and without.belief[0] == 0.0


def test_the_dim_light_conflict_on_real_photographs(camera, query, gallery):
    """Section 4.2 with real images: the darkened b&w photograph says no vertical lines, the
    darkened colour photograph still shows its red region."""
    bw = edges(camera, query, camera.darken(gallery["camera"], 2))
    color = red(camera, query, camera.darken(gallery["coffee"], 2))
    assert bw.belief[1] >= AGAINST and color.belief[0] >= HIGH


def test_red_region_shape_bounds_come_from_the_knowledge_base(camera, query, gallery):
    image = gallery["motorcycle_left"]  # the tank region is wide (aspect 0.33) and ragged
    assert red(camera, query, image, min_aspect=0.5, min_solidity=0.5).feature["area"] < red(
        camera, query, image).feature["area"]
    tiny = red(camera, query, image, min_area=0.0005, max_area=0.001)  # only specks are plausible
    assert tiny.feature["area"] <= 0.001 and tiny.belief[1] >= AGAINST
    assert red(camera, query, image, hue_width=0).feature["red_fraction"] < red(
        camera, query, image).feature["red_fraction"]


def test_red_region_feature_and_mapping_in_the_trace(camera, query, gallery):
    found = red(camera, query, gallery["coffee"])
    assert set(found.feature) >= {"area", "regions", "red_fraction", "gain", "best", "candidates",
                                  "std", "confidence", "size"}
    assert set(found.feature["best"]) == {"area", "aspect", "solidity", "bbox", "plausible"}
    assert "auto-gain" in found.mapping and f"{found.feature['area']:.2%}" in found.mapping


@pytest.mark.parametrize(
    "frames",
    [
        [np.zeros((480, 640, 3), np.uint8)],    # dead
        [np.full((480, 640, 3), (30, 30, 200), np.uint8)],  # all red but flat: no contrast
        [np.zeros((480, 640), np.uint8) + 90],  # gray frame: no colour
        [],
        [np.zeros((4, 4, 3), np.int64)],
    ],
)
def test_red_region_poor_or_missing_frames_say_nothing(camera, query, frames):
    found = camera.red_region(query("color_camera", frames={"color_camera": frames}))
    valid(found)
    assert found.belief == (0.0, 0.0, 1.0)


@pytest.mark.parametrize("params", [{"auto_gain": 1}, {"hue_width": 120}, {"min_area": 0.6},
                                    {"low": 0.01, "high": 0.01}, {"colour": "red"}])
def test_red_region_bad_params_say_nothing_and_why(camera, query, gallery, params):
    ignorant(red(camera, query, gallery["coffee"], **params))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(hnp.arrays(np.uint8, st.tuples(st.integers(1, 60), st.integers(1, 80), st.sampled_from([1, 3, 4]))))
def test_red_region_never_raises(camera, query, image):
    valid(red(camera, query, image))


# ------------------------------------------------------------------------------------------
# ultrasonics:cornerness on the Killian log
# ------------------------------------------------------------------------------------------

#: Killian scans (0-based) chosen by looking at the laser scans (the full 180 beams drawn with
#: the ring's 24 readings on top) near places where the robot turns or passes an opening:
#: 11 and 19, the end of the first corridor (the end wall 8.8 m and 4.5 m ahead); 101 a side
#: corridor opening on the right 1.3 m away; 107 and 109, the end of a corridor (end wall 5.4 m
#: and 4.4 m ahead); 572, an L-turn; 782 and 2891, junctions with side corridors on the right.
CORNERS = (11, 19, 101, 107, 109, 572, 782, 2891)
#: Straight corridor: two parallel walls, nothing within 10 m ahead and no opening on either
#: side (361, 364, 366 are from the window of ring_straight.csv; 500, 700, 2000, 2300 and 2960
#: are in the middle of the long straight corridors of the loop).
STRAIGHT = (361, 364, 366, 500, 700, 2000, 2300, 2960)


@pytest.mark.parametrize("scan", CORNERS)
def test_cornerness_high_near_corners_and_junctions(ultrasonics, query, rings, scan):
    found = corner(ultrasonics, query, rings[scan])
    valid(found)
    assert found.belief[0] >= HIGH, found.mapping
    assert abs(found.feature["corner"]["bearing"]) <= 45
    assert found.feature["corner"]["angle"] >= 80


@pytest.mark.parametrize("scan", STRAIGHT)
def test_cornerness_low_in_straight_corridor(ultrasonics, query, rings, scan):
    found = corner(ultrasonics, query, rings[scan])
    valid(found)
    assert found.belief[0] == 0.0 and found.belief[1] >= AGAINST, found.mapping
    assert len(found.feature["walls"]) >= 2  # it did see the two walls


def test_cornerness_over_the_whole_log(ultrasonics, query, rings, killian):
    """Cornerness is high at the scans where the robot reaches a turn, and rarely elsewhere.

    A turn is where the logged heading changes by 75 degrees or more over 10 scans (65 in the
    log); "at the turn" is the 4 scans before its start to 4 after; "straight" is 20 or more scans
    (10 m) from any turn with the heading steady (within 15 degrees over 20 scans).
    """
    support = np.array([corner(ultrasonics, query, r).belief[0] for r in rings])
    heading = np.unwrap(killian.poses[:, 2])
    n, k = heading.size, 10
    change = np.zeros(n)
    change[:-k] = np.degrees(heading[k:] - heading[:-k])
    turning = np.abs(change) >= 75
    starts = [i for i in range(n) if turning[i] and (i == 0 or not turning[i - 1])]
    near = np.zeros(n, bool)
    straight = np.ones(n, bool)
    for s in starts:
        near[max(0, s - 4) : s + 4] = True
        straight[max(0, s - 20) : s + k + 20] = False
    steady = np.array([np.ptp(heading[max(0, i - 10) : i + 10]) < math.radians(15) for i in range(n)])
    straight &= steady
    assert len(starts) >= 50 and straight.sum() >= 1000
    seen = sum(support[max(0, s - 6) : s + 4].max() >= HIGH for s in starts)
    assert seen / len(starts) >= 0.8            # measured: 56 of 65 turns
    assert np.mean(support[near] >= HIGH) >= 0.3  # measured: 0.35
    assert np.mean(support[straight] >= HIGH) <= 0.12  # measured: 0.08 (doorways, recesses)


def test_cornerness_the_bearing_matters(ultrasonics, query, rings):
    ahead = corner(ultrasonics, query, rings[109])
    assert ahead.belief[0] >= HIGH
    left = corner(ultrasonics, query, rings[109], bearing=90, tolerance=20)
    assert left.belief[1] >= AGAINST and left.feature["corner"] is None


def test_cornerness_on_an_arc_of_the_ring(ultrasonics, query, rings):
    # The right arc (transducers 0-11, -90.5 to -0.5 degrees) of scan 111 holds the corner at
    # -15 degrees; its left arc has only the side wall's end.
    right = corner(ultrasonics, query, rings[111][:12], span=[-90.5, -0.5])
    whole = corner(ultrasonics, query, rings[111])
    assert right.belief[0] >= HIGH
    assert right.feature["corner"]["bearing"] == pytest.approx(whole.feature["corner"]["bearing"], abs=5)
    assert corner(ultrasonics, query, rings[366][12:], span=[-0.5, 89.5]).belief[1] >= AGAINST


def test_cornerness_explicit_bearings_in_any_order(ultrasonics, query, rings):
    bearings = -90.5 + (np.arange(24) + 0.5) * 7.5
    for scan in (107, 361):
        normal = corner(ultrasonics, query, rings[scan])
        reversed_ = corner(ultrasonics, query, rings[scan][::-1], bearings=list(bearings[::-1]))
        assert reversed_.belief == normal.belief


def test_cornerness_reads_the_newest_scan(ultrasonics, query, rings):
    window = rings[[361, 107]]  # straight, then the corner
    assert corner(ultrasonics, query, window).belief[0] >= HIGH
    assert corner(ultrasonics, query, window[::-1]).belief[1] >= AGAINST


# ------------------------------------------------------------------------------------------
# Sonar faults injected into real scans
# ------------------------------------------------------------------------------------------


def test_a_dead_ring_says_nothing(ultrasonics, query):
    found = corner(ultrasonics, query, np.full(24, 10.0))
    valid(found)
    assert found.belief == (0.0, 0.0, 1.0) and found.feature["valid"] == 0


@pytest.mark.parametrize("scan", [107, 361])
def test_dropouts_raise_dontknow(ultrasonics, query, rings, scan):
    rng = np.random.default_rng(scan)
    healthy = corner(ultrasonics, query, rings[scan])
    for kept, fault in ((7, np.nan), (6, 0.0), (5, 0.05)):  # NaN, zero, below min_range
        ring = rings[scan].copy()
        ring[rng.choice(24, 24 - kept, replace=False)] = fault
        found = corner(ultrasonics, query, ring)
        valid(found)
        assert found.feature["valid"] == kept
        assert found.feature["confidence"] <= (kept - 4) / 6 + 1e-9
        assert found.belief[2] >= 0.5 and found.belief[2] > healthy.belief[2]
    few = rings[scan].copy()
    few[3:] = np.nan
    assert corner(ultrasonics, query, few).belief == (0.0, 0.0, 1.0)  # 3 valid: no confidence


def test_one_dropout_does_not_change_the_answer(ultrasonics, query, rings):
    for scan in CORNERS[:4] + STRAIGHT[:4]:
        healthy = corner(ultrasonics, query, rings[scan])
        ring = rings[scan].copy()
        ring[0] = np.nan  # the rightmost transducer, far from the corner
        found = corner(ultrasonics, query, ring)
        assert (found.belief[0] >= HIGH) == (healthy.belief[0] >= HIGH)


def test_a_stuck_transducer_hides_the_corner_and_the_diagnostic_finds_it(ultrasonics, query, rings, make_data):
    window = rings[106:112]
    stuck = make_data.plant_stuck(window, 11)  # the forward transducer, stuck at 6.06 m
    assert corner(ultrasonics, query, window).belief[0] >= HIGH
    found = corner(ultrasonics, query, stuck)
    assert found.belief[1] >= AGAINST, found.mapping
    diagnosis = ultrasonics.diagnostic(query("ultrasonics", scans={"ultrasonics": stuck}, params=SONAR))
    assert diagnosis.outcome == "confirmed" and diagnosis.evidence["stuck"] == [11]


@pytest.mark.parametrize(
    "scans",
    [None, np.array([]), np.array([["a", "b"]]), np.zeros((2, 3, 4)), [[1.0, 2.0], [3.0]]],
)
def test_cornerness_without_usable_scans_says_nothing(ultrasonics, query, scans):
    given = {} if scans is None else {"ultrasonics": scans}
    ignorant(ultrasonics.cornerness(query("ultrasonics", scans=given)))


@pytest.mark.parametrize("params", [{"span": [10, -10]}, {"span": "wide"}, {"bearings": [0.0] * 5},
                                    {"min_points": 1}, {"low": 0.6, "high": 0.3}, {"max_support": 2},
                                    {"radius": 3}, {"tolerance": "ahead"}])
def test_cornerness_bad_params_say_nothing_and_why(ultrasonics, query, rings, params):
    ignorant(corner(ultrasonics, query, rings[107], **params))


def test_cornerness_feature_and_mapping_in_the_trace(ultrasonics, query, rings):
    found = corner(ultrasonics, query, rings[107])
    assert set(found.feature) >= {"cornerness", "corner", "walls", "valid", "transducers", "coverage", "confidence"}
    assert set(found.feature["corner"]) >= {"bearing", "range", "angle", "gap", "quality", "walls"}
    for wall in found.feature["walls"]:
        assert set(wall) == {"transducers", "points", "length", "rms", "direction"}
    assert f"{found.feature['cornerness']:.2f}" in found.mapping and "valid" in found.mapping


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 3), st.integers(1, 30)),
                  elements=st.one_of(st.floats(0, 12), st.just(np.nan), st.just(10.0), st.just(-1.0))))
def test_cornerness_never_raises(ultrasonics, query, scans):
    valid(corner(ultrasonics, query, scans))


# ------------------------------------------------------------------------------------------
# The shipped scenario data
# ------------------------------------------------------------------------------------------

EXTRACTOR_IMAGES = ("hallway_bw.png", "hallway_color.png", "hallway_dark_bw.png", "hallway_dark_color.png",
                    "lockers_bw.png", "lockers_color.png")
EXTRACTOR_RANGES = ("ring_corner.csv", "ring_corner_stuck.csv", "ring_straight.csv")


def test_extractor_files_are_there_small_and_documented(data_dir):
    readme = (data_dir / "README.md").read_text()
    total = 0
    for name in EXTRACTOR_IMAGES + EXTRACTOR_RANGES:
        assert (data_dir / name).is_file(), name
        assert f"`{name}`" in readme, f"README.md does not describe {name}"
        total += (data_dir / name).stat().st_size
    assert total < 400_000


def test_hallway_lit_gives_consistent_support(camera, query, scenario_image):
    assert edges(camera, query, scenario_image("hallway_bw.png")).belief[0] >= HIGH
    assert red(camera, query, scenario_image("hallway_color.png")).belief[0] >= HIGH


def test_hallway_dimmed_gives_the_paper_conflict(camera, query, scenario_image, expected):
    bw, color = scenario_image("hallway_dark_bw.png"), scenario_image("hallway_dark_color.png")
    assert edges(camera, query, bw).belief[1] >= AGAINST
    assert red(camera, query, color).belief[0] >= HIGH
    # and the light-intensity challenge finds what changed (Figure 5b)
    challenge = camera.intensity_challenge(query(("bw_camera", "color_camera"),
                                                 frames={"bw_camera": [bw], "color_camera": [color]},
                                                 params={"expected": expected}))
    assert challenge.outcome == "confirmed" and challenge.sensors == ("bw_camera",)
    assert challenge.evidence["mean"]["bw_camera"] == pytest.approx(72.09, abs=0.5)
    assert challenge.evidence["mean"]["color_camera"] == pytest.approx(113.09, abs=0.5)
    for image in (bw, color):  # dim is not broken
        assert camera.diagnostic(query("c", frames={"c": [image]})).outcome == "denied"


def test_hallway_lit_passes_the_challenge(camera, query, scenario_image, expected):
    frames = {"bw_camera": [scenario_image("hallway_bw.png")], "color_camera": [scenario_image("hallway_color.png")]}
    found = camera.intensity_challenge(query(("bw_camera", "color_camera"), frames=frames, params={"expected": expected}))
    assert found.outcome == "denied"


def test_lockers_have_lines_but_no_extinguisher(camera, query, scenario_image):
    assert edges(camera, query, scenario_image("lockers_bw.png")).belief[0] >= HIGH
    assert red(camera, query, scenario_image("lockers_color.png")).belief[1] >= AGAINST


def test_ring_files_for_the_extractors(ultrasonics, query, scenario_scans):
    windows = {name: scenario_scans(name) for name in EXTRACTOR_RANGES}
    for scans in windows.values():
        assert scans.shape == (6, 24)
    for row in range(6):  # the corner is there in every scan of the window, never in the other
        assert corner(ultrasonics, query, windows["ring_corner.csv"][: row + 1]).belief[0] >= HIGH
        assert corner(ultrasonics, query, windows["ring_straight.csv"][: row + 1]).belief[1] >= AGAINST
    assert corner(ultrasonics, query, windows["ring_corner_stuck.csv"]).belief[1] >= AGAINST
    stuck = windows["ring_corner_stuck.csv"]
    assert np.array_equal(np.delete(stuck, 11, axis=1), np.delete(windows["ring_corner.csv"], 11, axis=1))
    assert np.all(stuck[:, 11] == windows["ring_corner.csv"][0, 11])
    def diagnose(name, **params):
        return ultrasonics.diagnostic(query("u", scans={"u": windows[name]}, params=dict(SONAR, **params)))

    assert diagnose("ring_corner.csv").outcome == "denied"
    assert diagnose("ring_straight.csv").outcome == "denied"
    assert diagnose("ring_straight.csv", stuck_scans=3).outcome == "denied"
    assert diagnose("ring_corner_stuck.csv").evidence["stuck"] == [11]
    # With stuck_scans 3 the healthy corner window trips the stuck test: transducers 5 and 23 face
    # the side walls and hold 1.09 m and 1.22 m for three scans (see the README's caution).
    assert diagnose("ring_corner.csv", stuck_scans=3).evidence["stuck"] == [5, 23]


def test_make_data_regenerates_the_extractor_files(make_data, rings, scenario_image, data_dir):
    for name, image in make_data.hallway_images().items():
        assert np.array_equal(image, scenario_image(name)), name
    for name, scans in make_data.extractor_ranges(rings).items():
        assert make_data.csv_text(scans) == (data_dir / name).read_text(), name
