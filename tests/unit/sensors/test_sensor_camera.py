"""camera.py: the light-intensity challenge, the camera diagnostic and the darkening helpers,
on real photographs (scikit-image) and on the shipped scenario images."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sfxeh.sensing import FINDINGS, Finding, call, resolve

CAMERAS = ("bw_camera", "color_camera")


def challenge(camera, query, expected, bw, color, **params):
    frames = {"bw_camera": [bw], "color_camera": [color]}
    return camera.intensity_challenge(
        query(CAMERAS, frames=frames, params={"expected": expected, **params})
    )


def diagnose(camera, query, frames, sensor="bw_camera", **params):
    return camera.diagnostic(query(sensor, frames={sensor: frames}, params=params))


# ------------------------------------------------------------------------------------------
# Helpers
# ------------------------------------------------------------------------------------------


def test_histogram_compression_maps_the_range_linearly(camera):
    ramp = np.arange(256, dtype=np.uint8).reshape(16, 16)
    out = camera.histogram_compression(ramp, 0.75)
    assert out.dtype == np.uint8 and out.shape == ramp.shape
    assert out.min() == 0 and out.max() == round(255 * 0.75)
    assert np.all(np.diff(out.ravel().astype(int)) >= 0)  # monotone
    assert np.abs(out.astype(float) - ramp * 0.75).max() <= 0.5  # rounded to nearest


def test_histogram_compression_keeps_colour_layout(camera, photos):
    out = camera.histogram_compression(photos["color"], 0.5)
    assert out.shape == photos["color"].shape
    assert np.abs(out.astype(float) - photos["color"] * 0.5).max() <= 0.5


@pytest.mark.parametrize("factor", [-0.1, 1.5, float("nan"), "0.5", None])
def test_histogram_compression_refuses_bad_factors(camera, factor):
    with pytest.raises(ValueError):
        camera.histogram_compression(np.zeros((4, 4), np.uint8), factor)


def test_histogram_compression_refuses_non_uint8(camera):
    with pytest.raises(ValueError):
        camera.histogram_compression(np.zeros((4, 4), np.float32), 0.5)


def test_darken_is_two_compressions(camera, photos):
    twice = camera.histogram_compression(camera.histogram_compression(photos["bw"], 0.75), 0.75)
    assert np.array_equal(camera.darken(photos["bw"]), twice)
    assert np.array_equal(camera.darken(photos["bw"], 0), photos["bw"])
    assert camera.darken(photos["bw"], 0) is not photos["bw"]
    # Two compressions by 0.75 scale the mean by about 0.5625, to near the paper's 72.09.
    assert camera.darken(photos["bw"]).mean() == pytest.approx(photos["bw"].mean() * 0.5625, abs=0.5)
    assert 70 < camera.darken(photos["bw"]).mean() < 75


@pytest.mark.parametrize("compressions", [-1, 1.5, True])
def test_darken_refuses_bad_counts(camera, photos, compressions):
    with pytest.raises(ValueError):
        camera.darken(photos["bw"], compressions)


# ------------------------------------------------------------------------------------------
# Intensity challenge
# ------------------------------------------------------------------------------------------


def test_lit_photographs_pass(camera, query, expected, photos):
    finding = challenge(camera, query, expected, photos["bw"], photos["color"])
    assert finding.outcome == "denied"
    assert finding.sensors == () and finding.inconclusive == ()
    assert finding.evidence["bitmask"] == 0
    assert finding.evidence["thresholds"] == {"bw_camera": 110, "color_camera": 100}
    # cv2 gray conversion and mean, to 3 decimals
    gray = cv2.cvtColor(photos["color"], cv2.COLOR_BGR2GRAY)
    assert finding.evidence["mean"] == {
        "bw_camera": round(cv2.mean(photos["bw"])[0], 3),
        "color_camera": round(cv2.mean(gray)[0], 3),
    }
    assert "bw_camera mean 129.06 >= 110" in finding.reason


def test_darkened_bw_violates_with_the_papers_bitmask(camera, query, expected, photos):
    finding = challenge(camera, query, expected, camera.darken(photos["bw"]), photos["color"])
    assert finding.outcome == "confirmed"
    assert finding.sensors == ("bw_camera",)
    assert finding.evidence["bitmask"] == 0x2
    assert finding.evidence["mean"]["bw_camera"] < 110
    assert "bw_camera mean 72." in finding.reason and "< 110 (0x2)" in finding.reason


def test_both_darkened_violate(camera, query, expected, photos):
    finding = challenge(
        camera, query, expected, camera.darken(photos["bw"]), camera.darken(photos["color"])
    )
    assert finding.outcome == "confirmed"
    assert finding.sensors == CAMERAS
    assert finding.evidence["bitmask"] == 0x6


def test_the_papers_scenario_from_the_shipped_images(camera, query, expected, scenario_image):
    """Figure 5b: b&w 72.09 < 110 violates, colour 113.09 (auto-gain) passes: returnval 0x2."""
    finding = challenge(
        camera,
        query,
        expected,
        scenario_image("door_dark_bw.png"),
        scenario_image("door_dark_color.png"),
    )
    assert finding.outcome == "confirmed"
    assert finding.sensors == ("bw_camera",)
    assert finding.evidence["bitmask"] == 0x2
    assert finding.evidence["mean"]["bw_camera"] == pytest.approx(72.09, abs=1.0)
    assert finding.evidence["mean"]["color_camera"] == pytest.approx(113.09, abs=0.5)


def test_shipped_lit_images_pass(camera, query, expected, scenario_image):
    finding = challenge(
        camera, query, expected, scenario_image("door_bw.png"), scenario_image("door_color.png")
    )
    assert finding.outcome == "denied"


def test_constant_frame_is_inconclusive_not_dark(camera, query, expected, photos, scenario_image):
    blank = scenario_image("door_blank_bw.png")
    finding = challenge(camera, query, expected, blank, photos["color"])
    assert finding.outcome == "inconclusive"
    assert finding.inconclusive == ("bw_camera",) and finding.sensors == ()
    assert finding.evidence["bitmask"] == 0
    assert "constant" in finding.evidence["problems"]["bw_camera"]
    assert finding.evidence["mean"]["bw_camera"] == 0.0


def test_mid_grey_constant_frame_is_inconclusive_too(camera, query, expected, photos):
    grey = np.full_like(photos["bw"], 200)
    finding = challenge(camera, query, expected, grey, photos["color"])
    assert finding.outcome == "inconclusive" and finding.inconclusive == ("bw_camera",)


def test_a_violation_wins_over_an_inconclusive_camera(camera, query, expected, photos):
    blank = np.zeros_like(photos["color"])
    finding = challenge(camera, query, expected, camera.darken(photos["bw"]), blank)
    assert finding.outcome == "confirmed"
    assert finding.sensors == ("bw_camera",) and finding.inconclusive == ("color_camera",)
    assert finding.evidence["bitmask"] == 0x2


@pytest.mark.parametrize(
    "frames",
    [
        None,
        [],
        [None],
        [np.zeros((0, 0), np.uint8)],
        [np.zeros((8, 8), np.float32)],
        [np.zeros((8, 8, 2), np.uint8)],
        [np.zeros((2, 8, 8, 3), np.uint8)],
        ["door.png"],
        np.zeros((8, 8, 3), np.uint8),
    ],
    ids=["none", "empty-list", "none-frame", "empty", "float", "2-channel", "4-d", "string", "bare-array"],
)
def test_missing_or_unreadable_frame_is_inconclusive(camera, query, expected, photos, frames):
    q = query(CAMERAS, frames={"bw_camera": frames, "color_camera": [photos["color"]]},
              params={"expected": expected})
    finding = camera.intensity_challenge(q)
    assert finding.outcome == "inconclusive"
    assert finding.inconclusive == ("bw_camera",)
    assert "bw_camera" in finding.evidence["problems"]


def test_missing_frames_key(camera, query, expected, photos):
    q = query(CAMERAS, frames={"color_camera": [photos["color"]]}, params={"expected": expected})
    assert camera.intensity_challenge(q).inconclusive == ("bw_camera",)


def test_only_the_current_frame_counts(camera, query, expected, photos):
    q = query(("bw_camera",), frames={"bw_camera": [np.zeros_like(photos["bw"]), photos["bw"]]},
              params={"expected": expected})
    assert camera.intensity_challenge(q).outcome == "denied"


def test_bgra_and_single_channel_frames(camera, query, expected, photos):
    bgra = cv2.cvtColor(photos["color"], cv2.COLOR_BGR2BGRA)
    one = camera.darken(photos["bw"])[:, :, np.newaxis]
    finding = challenge(camera, query, expected, one, bgra)
    assert finding.outcome == "confirmed" and finding.sensors == ("bw_camera",)


def test_non_contiguous_views(camera, query, expected, photos):
    finding = challenge(camera, query, expected, photos["bw"][:, ::2], photos["color"][::2, ::3])
    assert finding.outcome == "denied"


def test_violator_without_a_bit(camera, query, expected, photos):
    q = query(CAMERAS, frames={"bw_camera": [camera.darken(photos["bw"])],
                               "color_camera": [photos["color"]]},
              params={"expected": expected}, bits={"color_camera": 4})
    finding = camera.intensity_challenge(q)
    assert finding.outcome == "confirmed" and finding.evidence["bitmask"] == 0
    assert finding.evidence["missing_bits"] == ["bw_camera"]


@pytest.mark.parametrize(
    "params",
    [
        {},
        {"expected": None},
        {"expected": {"bw_camera": {"min": 110}}},
        {"expected": {"bw_camera": {"min": "110"}, "color_camera": {"min": 100}}},
        {"expected": {"bw_camera": 110, "color_camera": 100}},
        {"expected": {"bw_camera": {"min": 110}, "color_camera": {"min": 100}}, "min_std": -1},
    ],
)
def test_bad_params_are_an_error(camera, query, photos, params):
    q = query(CAMERAS, frames={"bw_camera": [photos["bw"]], "color_camera": [photos["color"]]},
              params=params)
    assert camera.intensity_challenge(q).outcome == "error"


def test_no_cameras_is_an_error(camera, query, expected):
    assert camera.intensity_challenge(query((), params={"expected": expected})).outcome == "error"


def test_min_std_param(camera, query, expected, photos):
    # A real photograph counts as constant only with an absurd min_std and min_noise.
    finding = challenge(camera, query, expected, photos["bw"], photos["color"], min_std=100)
    assert finding.outcome == "denied"  # their grain is a live sensor's
    finding = challenge(camera, query, expected, photos["bw"], photos["color"], min_std=100,
                        min_noise=255)
    assert finding.outcome == "inconclusive" and finding.inconclusive == CAMERAS


# ------------------------------------------------------------------------------------------
# Diagnostic
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["bw", "color"])
def test_working_camera_is_denied(camera, query, photos, which):
    image = photos[which]
    # two consecutive frames of a camera panning by one pixel
    frames = [image[:-1, :-1], image[1:, 1:]]
    finding = diagnose(camera, query, frames)
    assert finding.outcome == "denied", finding.reason
    assert finding.evidence["mad"] > 0


@pytest.mark.parametrize("which", ["bw", "color"])
def test_dim_photograph_is_not_a_malfunction(camera, query, photos, which):
    dark = camera.darken(photos[which])
    finding = diagnose(camera, query, [dark])
    assert finding.outcome == "denied", finding.reason
    assert finding.evidence["mean"] < 75


def test_shipped_dark_and_lit_images_are_not_malfunctions(camera, query, scenario_image):
    for name in ("door_bw.png", "door_color.png", "door_dark_bw.png", "door_dark_color.png"):
        assert diagnose(camera, query, [scenario_image(name)]).outcome == "denied", name


def test_blank_camera_is_a_malfunction(camera, query, scenario_image):
    finding = diagnose(camera, query, [scenario_image("door_blank_bw.png")])
    assert finding.outcome == "confirmed" and finding.sensors == ("bw_camera",)
    assert finding.evidence["fault"] == "constant"


def test_constant_grey_is_a_malfunction(camera, query, photos):
    finding = diagnose(camera, query, [np.full_like(photos["color"], 128)], sensor="color_camera")
    assert finding.outcome == "confirmed" and finding.sensors == ("color_camera",)
    assert finding.evidence["fault"] == "constant"


@pytest.mark.parametrize("which", ["bw", "color"])
def test_saturated_camera_is_a_malfunction(camera, query, photos, which):
    # the real photograph, overexposed: gain 4 blows out most of it
    blown = cv2.convertScaleAbs(photos[which], alpha=4.0)
    finding = diagnose(camera, query, [blown])
    assert finding.outcome == "confirmed"
    assert finding.evidence["fault"] == "saturated"
    assert finding.evidence["saturated"] > 0.5


def test_max_saturated_param(camera, query, photos):
    blown = cv2.convertScaleAbs(photos["bw"], alpha=4.0)
    assert diagnose(camera, query, [blown], max_saturated=0.99).outcome == "denied"


def test_all_white_is_constant_and_saturated(camera, query, photos):
    finding = diagnose(camera, query, [np.full_like(photos["bw"], 255)])
    assert finding.evidence["faults"] == ["constant", "saturated"]


@pytest.mark.parametrize("which", ["bw", "color"])
def test_frozen_camera_is_a_malfunction(camera, query, photos, which):
    frames = [photos[which][1:, 1:], photos[which].copy(), photos[which].copy()]
    finding = diagnose(camera, query, frames)
    assert finding.outcome == "confirmed"
    assert finding.evidence["fault"] == "frozen" and finding.evidence["mad"] == 0.0


def test_frozen_mad_param(camera, query, photos):
    noisy = photos["bw"].copy()
    noisy[::7, ::7] ^= 1  # a little sensor noise
    frames = [photos["bw"], noisy]
    assert diagnose(camera, query, frames).outcome == "denied"
    assert diagnose(camera, query, frames, frozen_mad=0.1).evidence["fault"] == "frozen"


def test_frozen_test_needs_comparable_frames(camera, query, photos):
    finding = diagnose(camera, query, [photos["bw"][:100], photos["bw"]])
    assert finding.outcome == "denied"
    assert "skipped" in finding.evidence["frozen_test"]
    finding = diagnose(camera, query, [None, photos["bw"]])
    assert finding.outcome == "denied"


@pytest.mark.parametrize(
    "frames, fault",
    [
        (None, "no_frame"),
        ([], "no_frame"),
        ([None], "unreadable"),
        (["image.png"], "unreadable"),
        ([np.zeros((0, 640), np.uint8)], "unreadable"),
        ([np.zeros((48, 64), np.float64)], "unreadable"),
        ([np.zeros((48, 64), np.int16)], "unreadable"),
        ([np.zeros((48, 64, 2), np.uint8)], "unreadable"),
        ([np.zeros((48, 64, 3, 1), np.uint8)], "unreadable"),
        ([np.zeros(64, np.uint8)], "unreadable"),
        (np.zeros((48, 64, 3), np.uint8), "unreadable"),
    ],
)
def test_no_or_unreadable_frame_is_a_malfunction(camera, query, frames, fault):
    finding = diagnose(camera, query, frames)
    assert finding.outcome == "confirmed" and finding.sensors == ("bw_camera",)
    assert finding.evidence["fault"] == fault


def test_unreadable_after_good_frames(camera, query, photos):
    finding = diagnose(camera, query, [photos["bw"], photos["bw"].astype(np.float32)])
    assert finding.evidence["fault"] == "unreadable"


def test_diagnostic_needs_one_sensor(camera, query, photos):
    frames = {"bw_camera": [photos["bw"]], "color_camera": [photos["color"]]}
    assert camera.diagnostic(query(CAMERAS, frames=frames)).outcome == "error"
    assert camera.diagnostic(query((), frames=frames)).outcome == "error"


@pytest.mark.parametrize(
    "params", [{"min_std": "2"}, {"max_saturated": 2}, {"saturated_level": 0}, {"frozen_mad": -1}]
)
def test_diagnostic_bad_params_are_an_error(camera, query, photos, params):
    assert diagnose(camera, query, [photos["bw"]], **params).outcome == "error"


# ------------------------------------------------------------------------------------------
# Robustness and the interface
# ------------------------------------------------------------------------------------------

images = st.one_of(
    hnp.arrays(np.uint8, hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=24)),
    hnp.arrays(np.uint8, st.tuples(st.integers(1, 24), st.integers(1, 24), st.sampled_from([1, 3, 4]))),
    hnp.arrays(np.uint8, hnp.array_shapes(min_dims=1, max_dims=4, min_side=0, max_side=6)),
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=2, max_dims=3, min_side=1, max_side=6)),
    st.none(),
    st.text(max_size=3),
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frames=st.lists(images, max_size=3))
def test_never_raises(camera, query, expected, frames):
    all_frames = {"bw_camera": frames, "color_camera": frames}
    for finding in (
        camera.intensity_challenge(query(CAMERAS, frames=all_frames, params={"expected": expected})),
        camera.diagnostic(query("bw_camera", frames=all_frames)),
    ):
        assert isinstance(finding, Finding) and finding.outcome in FINDINGS
        assert finding.outcome != "error"  # bad data is never an error, only bad params are


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(image=hnp.arrays(np.uint8, st.tuples(st.integers(1, 32), st.integers(1, 32))),
       factor=st.floats(0, 1))
def test_compression_never_brightens(camera, image, factor):
    assert np.all(camera.histogram_compression(image, factor) <= image)


@pytest.mark.parametrize("reference", ["camera:intensity_challenge", "camera:diagnostic"])
def test_the_knowledge_base_can_resolve_them(reference, photos, query, expected, sensors_root):
    function = resolve(reference, [sensors_root])
    frames = {"bw_camera": [photos["bw"]], "color_camera": [photos["color"]]}
    sensors = CAMERAS if reference.endswith("challenge") else ("bw_camera",)
    finding = call(function, query(sensors, frames=frames, params={"expected": expected}))
    assert finding.outcome == "denied"


def test_a_sixteen_bit_camera_is_measured_on_the_eight_bit_scale(camera, query, expected,
                                                                 scenario_image):
    """A camera that sends 16 bits (the same scene x 257) gets the same means, the same
    violation of the paper's thresholds and the same beliefs as its 8-bit frames."""
    bw, color = scenario_image("door_dark_bw.png"), scenario_image("door_dark_color.png")
    wide = [f.astype(np.uint16) * 257 for f in (bw, color)]
    narrow, deep = challenge(camera, query, expected, bw, color), \
        challenge(camera, query, expected, *wide)
    assert deep.outcome == narrow.outcome == "confirmed" and deep.sensors == ("bw_camera",)
    assert deep.evidence["mean"] == narrow.evidence["mean"]
    assert diagnose(camera, query, [wide[0]]).outcome == "denied"
    edges = camera.vertical_edges(query("bw_camera", frames={"bw_camera": [wide[0]]}))
    assert edges.belief == camera.vertical_edges(query("bw_camera",
                                                       frames={"bw_camera": [bw]})).belief


# ------------------------------------------------------------------------------------------
# A live camera's faults, over its frames (the campaign's fault model)
# ------------------------------------------------------------------------------------------


def faulted(camera, query, video, sensor, injector, **params):
    """The camera's three frames after one of camera.py's injectors."""
    return list(getattr(camera, injector)(query(sensor, params=params,
                                                frames={sensor: video[sensor]})).frames[sensor])


def test_a_live_camera_in_the_dark_is_not_a_dead_one(camera, query, video):
    dark = faulted(camera, query, video, "bw_camera", "dim_lights", compressions=12, noise=2.0)
    finding = diagnose(camera, query, dark)
    assert dark[-1].std() < 3 and finding.outcome == "denied", finding.reason
    assert finding.evidence["noise"] > 1.0
    cut = faulted(camera, query, video, "bw_camera", "blank_frame", level=3)
    finding = diagnose(camera, query, cut)
    assert finding.outcome == "confirmed" and finding.evidence["fault"] == "constant"


@pytest.mark.parametrize("sensor, injector, params, fault", [
    ("bw_camera", "blur", {"sigma": 3.0, "frames": 1}, "blurred"),
    ("color_camera", "blur", {"sigma": 3.0, "frames": 2}, "blurred"),
    ("bw_camera", "video_noise", {"sigma": 20.0}, "noisy"),
    ("color_camera", "video_noise", {"sigma": 20.0, "frames": 1}, "noisy"),
    ("color_camera", "colour_cast", {"channel": 1, "gain": 0.4, "frames": 2}, "colour_cast"),
    ("bw_camera", "partial_blackout", {"fraction": 0.3, "side": "left", "level": 4}, "dead_region"),
    ("bw_camera", "flicker", {"amplitude": 0.3, "frames": 2}, "flicker"),
    ("color_camera", "freeze", {"frames": 1}, "frozen"),
])
def test_each_camera_fault_is_found_by_its_own_test(camera, query, video, sensor, injector,
                                                    params, fault):
    finding = diagnose(camera, query, faulted(camera, query, video, sensor, injector, **params),
                       sensor=sensor)
    assert finding.outcome == "confirmed" and fault in finding.evidence["faults"], finding.reason


@pytest.mark.parametrize("injector, params", [
    ("dim_lights", {"compressions": 2, "noise": 2.0, "frames": 1}),
    ("dim_lights", {"compressions": 4, "noise": 2.0, "frames": 2}),
    ("dim_lights", {"compressions": 12, "noise": 1.0, "frames": 1}),
])
def test_the_light_dimming_is_no_malfunction_of_either_camera(camera, query, video, injector,
                                                              params):
    for sensor in ("bw_camera", "color_camera"):
        frames = faulted(camera, query, video, sensor, injector, auto_gain=["color_camera"],
                         **params)
        finding = diagnose(camera, query, frames, sensor=sensor)
        assert finding.outcome == "denied", (sensor, finding.reason)


def test_the_history_tests_need_earlier_frames(camera, query, video):
    blurred = faulted(camera, query, video, "bw_camera", "blur", sigma=5.0, frames=1)
    finding = diagnose(camera, query, blurred[-1:])
    assert finding.outcome == "denied" and "sharpness_ratio" not in finding.evidence


def lights(camera, query, frames, **params):
    return camera.intensity_challenge(query(CAMERAS, frames=frames, params={
        "expected": {"bw_camera": {"min": 110}, "color_camera": {"min": 100}},
        "auto_gain": ["color_camera"], **params}))


def test_a_dimming_seen_by_the_camera_without_auto_gain_is_the_lights(camera, query, video):
    frames = {s: faulted(camera, query, video, s, "dim_lights", compressions=2, noise=2.0,
                         frames=1, auto_gain=["color_camera"]) for s in CAMERAS}
    finding = lights(camera, query, frames)
    assert finding.outcome == "confirmed" and finding.sensors == ("bw_camera",), finding.reason


def test_one_cameras_own_darkening_is_not_the_lights(camera, query, video):
    """The colour camera's red channel fails and its mean falls below 100, but the b&w camera,
    which has no auto-gain, saw the light hold: not corroborated."""
    frames = {"bw_camera": list(video["bw_camera"]),
              "color_camera": faulted(camera, query, video, "color_camera", "colour_cast",
                                      channel=2, gain=0.05, frames=1)}
    finding = lights(camera, query, frames)
    assert finding.outcome == "inconclusive" and finding.sensors == (), finding.reason
    assert "color_camera" in finding.inconclusive


@pytest.mark.parametrize("injector, params, words", [
    ("partial_blackout", {"fraction": 0.6, "level": 0, "frames": 1}, "exactly flat"),
    ("flicker", {"amplitude": 0.5, "frames": 2}, "flicker"),
])
def test_a_dark_frame_the_camera_darkened_itself_says_nothing_about_the_light(
        camera, query, video, injector, params, words):
    frames = {"bw_camera": faulted(camera, query, video, "bw_camera", injector, **params),
              "color_camera": list(video["color_camera"])}
    finding = lights(camera, query, frames)
    assert finding.outcome == "inconclusive" and finding.inconclusive == ("bw_camera",)
    assert words in finding.evidence["problems"]["bw_camera"]


def test_near_black_flat_frames_on_every_camera_are_the_lights_out(camera, query, video):
    """Both cameras nearly black and flat at once (not one exact value, which a cut line
    gives): the lights went out."""
    ramp = np.zeros_like(video["bw_camera"][0])
    ramp[::7, ::7] = 1
    colour = np.repeat(ramp[:, :, None], 3, axis=2)
    finding = lights(camera, query, {"bw_camera": [ramp], "color_camera": [colour]})
    assert finding.outcome == "confirmed" and finding.sensors == CAMERAS
    assert finding.evidence["lights_out"] is True
    cut = {"bw_camera": [np.zeros_like(ramp)], "color_camera": [np.zeros_like(colour)]}
    assert lights(camera, query, cut).outcome == "inconclusive"  # two cut lines


# ------------------------------------------------------------------------------------------
# Regression: what a live camera shows that is no fault of its own
# ------------------------------------------------------------------------------------------


def test_regression_a_cut_to_another_view_is_not_a_blurred_lens(camera, query, gallery):
    """On the Killian log the b&w camera's pan cut from the gravel to the cameraman (a view with
    less fine texture: a sharpness ratio of 0.15) and the diagnostic called a healthy camera
    blurred.  A view is compared only with earlier frames of the same view; the same view
    blurred is still a blurred lens."""
    rng = np.random.default_rng(3)

    def live(image):
        return np.clip(np.rint(image + rng.normal(0, 1.0, image.shape)), 0, 255).astype(np.uint8)

    gravel = [live(gallery["gravel"]) for _ in range(3)]
    cut = gravel + [live(gallery["camera"])]
    finding = diagnose(camera, query, cut)
    assert finding.outcome == "denied", finding.reason
    assert finding.evidence["same_view"] == 0
    blurred = gravel + [live(cv2.GaussianBlur(gallery["gravel"], (0, 0), 3.0))]
    finding = diagnose(camera, query, blurred)
    assert finding.outcome == "confirmed" and finding.evidence["fault"] == "blurred"


def test_regression_a_white_scene_a_live_camera_sees_is_not_saturated(camera, query, gallery):
    """The held-out world's horse is a white silhouette background over most of the frame (66 %
    of its pixels at 250 or more once a live sensor's noise is on it): bright, not blown out.
    A frame clipped flat at the top is."""
    data = pytest.importorskip("skimage.data")
    horse = np.where(data.horse(), 255, 0).astype(np.float64)  # the white is the background
    rng = np.random.default_rng(5)
    seen = np.clip(np.rint(horse - np.abs(rng.normal(0, 3.0, horse.shape))), 0, 255).astype(np.uint8)
    assert (seen >= 250).mean() > 0.5
    finding = diagnose(camera, query, [seen])
    assert "saturated" not in finding.evidence.get("faults", []), finding.reason
    blown = cv2.convertScaleAbs(gallery["camera"], alpha=4.0)
    assert diagnose(camera, query, [blown]).evidence["fault"] == "saturated"


def test_regression_the_lights_off_on_a_coffee_view_is_no_colour_cast(camera, query, gallery):
    """At 13 compressions the camcorder's gain tops out and the coffee view's darkest channel
    rounds to 0 first: its channel balance moved by 0.37, and the diagnostic called the lights
    going out a colour cast (15 lights_off cases of the campaign's cameraman world).  Too dark a
    frame's balance is not judged; a cast in the light still is."""
    frames = tuple(np.clip(np.rint(gallery["coffee"] + noise), 0, 255).astype(np.uint8)
                   for noise in np.random.default_rng(2).normal(0, 2.0, (3,) + gallery["coffee"].shape))
    dark = list(camera.dim_lights(query("color_camera", frames={"color_camera": frames}, params={
        "compressions": 13, "auto_gain": ["color_camera"], "noise": 2.5, "seed": 1,
        "frames": 2})).frames["color_camera"])
    finding = diagnose(camera, query, dark, sensor="color_camera")
    assert "colour_cast" not in finding.evidence.get("faults", []), finding.reason
    cast = list(camera.colour_cast(query("color_camera", frames={"color_camera": frames},
                                         params={"channel": 0, "gain": 0.3, "frames": 1}))
                .frames["color_camera"])
    assert "colour_cast" in diagnose(camera, query, cast, sensor="color_camera").evidence["faults"]
