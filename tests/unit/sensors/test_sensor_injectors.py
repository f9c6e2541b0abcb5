"""The fault injectors of camera.py and ultrasonics.py on the data scenarios' real frames (the
rendered hallway, the scikit-image photographs) and real Killian sonar rings, through the
sensor-module boundary as a campaign calls them; what each fault does is what the camera and
sonar diagnostics (and the light-intensity challenge) then find."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sfxeh.sensing import Finding, Injection, call

#: The knowledge base's diagnostic parameters (knowledge/hallway_door/diagnostics.yaml).
SONAR = {"min_range": 0.15, "max_range": 10.0, "stuck_scans": 5, "max_dropout": 0.25}
CAMERA = {"min_std": 2.0, "max_saturated": 0.5}


def injected(function, query) -> Injection:
    result = call(function, query, Injection)
    assert isinstance(result, Injection), getattr(result, "reason", result)
    return result


@pytest.fixture(scope="module")
def hallway(scenario_image):
    return {"bw_camera": scenario_image("hallway_bw.png"),
            "color_camera": scenario_image("hallway_color.png")}


def test_dim_lights_is_the_paper_darkening_with_the_camcorder_auto_gain(camera, query, hallway,
                                                                          scenario_image):
    """Two compressions by 0.75 give exactly the shipped dim-lights frames of scenario 21."""
    result = injected(camera.dim_lights, query(
        ("bw_camera", "color_camera"), params={"compressions": 2, "factor": 0.75,
                                               "auto_gain": ["color_camera"]},
        frames={c: (f,) for c, f in hallway.items()}))
    assert np.array_equal(result.frames["bw_camera"][0], scenario_image("hallway_dark_bw.png"))
    assert np.array_equal(result.frames["color_camera"][0],
                          scenario_image("hallway_dark_color.png"))
    assert not result.frames["bw_camera"][0].flags.writeable  # checked copies, read-only


def test_dim_lights_violates_the_light_intensity_of_the_bw_camera_only(camera, query, hallway,
                                                                        expected):
    for compressions in (2, 4, 6):
        result = injected(camera.dim_lights, query(
            ("bw_camera", "color_camera"), params={"compressions": compressions, "factor": 0.7,
                                                   "auto_gain": ["color_camera"]},
            frames={c: (f,) for c, f in hallway.items()}))
        finding = camera.intensity_challenge(query(("bw_camera", "color_camera"),
                                                   params={"expected": expected},
                                                   frames=result.frames))
        assert finding.outcome == "confirmed" and finding.sensors == ("bw_camera",), finding
        assert finding.evidence["mean"]["color_camera"] == pytest.approx(113.09, abs=1.0)


def test_lights_off_leaves_the_camcorder_dark_at_its_maximum_gain(camera, query, photos):
    result = injected(camera.dim_lights, query(
        "color_camera", params={"compressions": 12, "factor": 0.75, "auto_gain": ["color_camera"]},
        frames={"color_camera": (photos["color"],)}))
    frame = result.frames["color_camera"][0]
    assert frame.shape == photos["color"].shape
    assert frame.mean() < 0.75 ** 12 * 8 * photos["color"].mean() + 1  # capped at gain 8


def test_blank_frame_is_a_constant_frame_the_diagnostic_confirms(camera, query, photos):
    for sensor, photo in (("bw_camera", photos["bw"]), ("color_camera", photos["color"])):
        result = injected(camera.blank_frame, query(sensor, params={"level": 7},
                                                    frames={sensor: (photo, photo[::-1])}))
        frames = result.frames[sensor]
        assert len(frames) == 2 and all(f.shape == photo.shape and (f == 7).all()
                                        for f in frames)
        finding = camera.diagnostic(query(sensor, params=CAMERA, frames=result.frames))
        assert finding.outcome == "confirmed" and finding.evidence["fault"] == "constant"


def test_freeze_repeats_the_newest_frame_and_the_diagnostic_sees_it(camera, query, photos):
    live = (photos["bw"][:, :-1], photos["bw"][:, 1:])  # two different frames of a pan
    assert camera.diagnostic(query("bw_camera", params=CAMERA,
                                   frames={"bw_camera": live})).outcome == "denied"
    result = injected(camera.freeze, query("bw_camera", params={"frames": 2},
                                           frames={"bw_camera": live}))
    frames = result.frames["bw_camera"]
    assert len(frames) == 4 and np.array_equal(frames[2], live[1])
    assert np.array_equal(frames[3], live[1])
    finding = camera.diagnostic(query("bw_camera", params=CAMERA, frames=result.frames))
    assert finding.outcome == "confirmed" and finding.evidence["fault"] == "frozen"


def test_stuck_transducer_plants_the_shipped_stuck_scan(ultrasonics, query, scenario_scans):
    ring = scenario_scans("ring_corner.csv")
    result = injected(ultrasonics.stuck_transducer,
                      query("ultrasonics", params={"transducer": 11},
                            scans={"ultrasonics": ring}))
    stuck = result.scans["ultrasonics"]
    assert np.allclose(stuck, scenario_scans("ring_corner_stuck.csv"))
    finding = ultrasonics.diagnostic(query("ultrasonics", params=SONAR, scans=result.scans))
    assert finding.outcome == "confirmed" and finding.evidence["stuck"] == [11]
    # the transducer index wraps round the ring; a fixed value is used when given
    again = injected(ultrasonics.stuck_transducer,
                     query("ultrasonics", params={"transducer": 35, "value": 2.5},
                           scans={"ultrasonics": ring}))
    assert (again.scans["ultrasonics"][:, 11] == 2.5).all()


def test_dead_transducers_read_max_range_round_the_ring(ultrasonics, query, rings):
    window = rings[106:112]  # the corner window of the Killian log (ring_corner.csv)
    result = injected(ultrasonics.dead_transducers,
                      query("ultrasonics", params={"first": 20, "count": 6},
                            scans={"ultrasonics": window}))
    dead = result.scans["ultrasonics"]
    columns = [20, 21, 22, 23, 0, 1]
    assert (dead[:, columns] == 10.0).all()
    others = [c for c in range(24) if c not in columns]
    assert np.array_equal(dead[:, others], window[:, others])
    whole = injected(ultrasonics.dead_transducers,
                     query("ultrasonics", params={"count": 24}, scans={"ultrasonics": window}))
    finding = ultrasonics.diagnostic(query("ultrasonics", params=SONAR, scans=whole.scans))
    assert finding.outcome == "confirmed"  # a ring that hears nothing at all


def test_noisy_ranges_are_reproducible_and_leave_no_echo_alone(ultrasonics, query, rings):
    window = np.array(rings[106:112], copy=True)
    window[:, 5] = 10.0  # no echo there
    ask = query("ultrasonics", params={"sigma": 0.3, "seed": 42}, scans={"ultrasonics": window})
    first = injected(ultrasonics.noisy_ranges, ask).scans["ultrasonics"]
    second = injected(ultrasonics.noisy_ranges, ask).scans["ultrasonics"]
    assert np.array_equal(first, second)
    assert (first[:, 5] == 10.0).all() and (first >= 0).all() and (first <= 10.0).all()
    moved = np.abs(first - window)[:, [c for c in range(24) if c != 5]]
    assert 0.1 < moved.mean() < 0.5


def test_fail_selftest_fails_the_on_board_self_test(ultrasonics, query, scenario_scans):
    ring = scenario_scans("ring_corner.csv")
    result = injected(ultrasonics.fail_selftest, query("ultrasonics",
                                                       scans={"ultrasonics": ring}))
    assert dict(result.selftest) == {"ultrasonics": "fail"} and not result.scans
    finding = ultrasonics.diagnostic(query("ultrasonics", params=SONAR,
                                           scans={"ultrasonics": ring},
                                           selftest=result.selftest))
    assert finding.outcome == "confirmed" and finding.evidence["selftest"] == "fail"


def test_an_injector_without_the_data_it_transforms_is_an_error(camera, ultrasonics, query):
    for function, sensor in ((camera.dim_lights, "bw_camera"), (camera.blank_frame, "bw_camera"),
                             (camera.freeze, "bw_camera"),
                             (ultrasonics.stuck_transducer, "ultrasonics")):
        result = call(function, query(sensor), Injection)
        assert isinstance(result, Finding) and result.outcome == "error"
        assert sensor in result.reason


def test_bad_parameters_are_errors_naming_them(camera, ultrasonics, query, photos, rings):
    result = call(camera.dim_lights, query("bw_camera", params={"factor": 1.5},
                                           frames={"bw_camera": (photos["bw"],)}), Injection)
    assert result.outcome == "error" and "factor" in result.reason
    result = call(ultrasonics.dead_transducers,
                  query("ultrasonics", params={"count": 99}, scans={"ultrasonics": rings[:6]}),
                  Injection)
    assert result.outcome == "error" and "count" in result.reason


# --------------------------------------------------------------------------------------------
# Every shipped injector's defaults, as the knowledge-base reference's table states them


def _injector_rows() -> dict[str, str]:
    """``module:function`` -> its "parameters (default)" cell of the shipped injectors' table
    (docs/reference/knowledge-base.md)."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[3] / "docs" / "reference" /
            "knowledge-base.md").read_text(encoding="utf-8")
    table = text.split("| injector | what it does | parameters (default) |", 1)[1].split(
        "\n\n")[0]
    rows = {}
    for line in table.splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[re.fullmatch(r"`([\w]+:[\w]+)`", cells[0]).group(1)] = cells[-1]
    return rows


def _same(a: Injection, b: Injection) -> bool:
    def equal(x, y) -> bool:
        return np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True)

    return (a.frames.keys() == b.frames.keys() and all(
                len(a.frames[s]) == len(b.frames[s]) and all(map(equal, a.frames[s], b.frames[s]))
                for s in a.frames)
            and a.scans.keys() == b.scans.keys() and all(equal(a.scans[s], b.scans[s])
                                                         for s in a.scans)
            and a.values.keys() == b.values.keys() and all(equal(a.values[s], b.values[s])
                                                           for s in a.values)
            and dict(a.selftest) == dict(b.selftest))


def test_regression_every_shipped_injector_s_defaults_are_documented_and_are_its_own(
        camera, ultrasonics, scalar, query, hallway, scenario_scans):
    """dead_transducers' 10 m was stated only in its docstring: the reference's table names every
    parameter each shipped injector reads, and each numeric default it states gives what
    leaving the parameter out gives."""
    from sfxeh.fusion.history import History
    from sfxeh.sensing import accepted

    modules = {"camera": camera, "ultrasonics": ultrasonics, "scalar": scalar}
    shipped = {f"{name}:{attr}" for name, module in modules.items() for attr in dir(module)
               if accepted(getattr(module, attr)) is not None
               and getattr(getattr(module, attr), "__annotations__", {}).get("return")
               in (Injection, "Injection")}
    rows = _injector_rows()
    assert set(rows) == shipped
    readings = np.array([412.1, 411.8])
    readings.flags.writeable = False
    worlds = {
        "camera": query("color_camera", frames={"color_camera": (hallway["color_camera"],)}),
        "ultrasonics": query("ultrasonics", scans={"ultrasonics": scenario_scans("ring.csv")}),
        "scalar": query("plate", values={"plate": readings},
                        history={"plate": History.of_values([412.5], [0.1])}),
    }
    import re

    checked = 0
    for reference, cell in rows.items():
        module, name = reference.split(":")
        function = getattr(modules[module], name)
        for key in accepted(function).params:
            assert f"`{key}`" in cell, (reference, key)
        base = injected(function, worlds[module])
        for key, number in re.findall(r"`(\w+)` \((-?\d+(?:\.\d+)?)\b", cell):
            value = float(number) if "." in number else int(number)
            given = injected(function, replace(worlds[module], params={key: value}))
            assert _same(base, given), (reference, key, value)
            checked += 1
    assert checked >= 14  # every numeric default the table states
# -- the injectors of the campaign fault models (faults.yaml, worlds/faults_heldout.yaml) -----------------


def test_a_fault_reaches_the_newest_frames_only_and_keeps_the_history(camera, query, video):
    for function, params in ((camera.blur, {"sigma": 4.0}), (camera.video_noise, {"sigma": 30.0}),
                             (camera.partial_blackout, {"fraction": 0.5}),
                             (camera.dim_lights, {"compressions": 3, "noise": 2.0})):
        result = injected(function, query("bw_camera", params={**params, "frames": 1},
                                          frames={"bw_camera": video["bw_camera"]}))
        frames = result.frames["bw_camera"]
        assert len(frames) == 3
        assert all(np.array_equal(frames[i], video["bw_camera"][i]) for i in (0, 1)), function
        assert not np.array_equal(frames[2], video["bw_camera"][2]), function


def test_blur_takes_the_edges_and_keeps_the_sensor_noise(camera, query, video):
    still = video["bw_camera"][-1]
    result = injected(camera.blur, query("bw_camera", params={"sigma": 5.0, "seed": 3},
                                         frames={"bw_camera": (still,)}))
    blurred = result.frames["bw_camera"][0]
    strength = [camera.vertical_edges(query("bw_camera", frames={"bw_camera": (f,)}))
                .feature["strength"] for f in (still, blurred)]
    assert strength[1] < 0.6 * strength[0]
    again = injected(camera.blur, query("bw_camera", params={"sigma": 5.0, "seed": 3},
                                        frames={"bw_camera": (still,)}))
    assert np.array_equal(again.frames["bw_camera"][0], blurred)  # seeded: reproducible
    assert len(np.unique(blurred)) > 50  # noisy, not flat


def test_video_noise_adds_noise_of_its_sigma(camera, query, video):
    still = video["bw_camera"][-1]
    result = injected(camera.video_noise, query("bw_camera", params={"sigma": 25.0},
                                                frames={"bw_camera": (still,)}))
    added = result.frames["bw_camera"][0].astype(float) - still.astype(float)
    inside = (still > 40) & (still < 215)  # away from clipping
    assert 23.0 < float(added[inside].std()) < 27.0


def test_colour_cast_scales_one_channel_and_refuses_gray_frames(camera, query, video):
    frame = video["color_camera"][-1]
    result = injected(camera.colour_cast, query("color_camera", params={"channel": 2, "gain": 0.3},
                                                frames={"color_camera": (frame,)}))
    cast = result.frames["color_camera"][0]
    assert np.array_equal(cast[..., :2], frame[..., :2])
    assert float(cast[..., 2].mean()) == pytest.approx(0.3 * float(frame[..., 2].mean()), rel=0.02)
    refused = call(camera.colour_cast, query("bw_camera", frames={"bw_camera": video["bw_camera"]}),
                   Injection)
    assert refused.outcome == "error" and "colour" in refused.reason


def test_partial_blackout_is_an_exact_flat_band_on_its_side(camera, query, video):
    frame = video["bw_camera"][-1]
    for side, band in (("top", np.s_[:240]), ("bottom", np.s_[240:]),
                       ("left", np.s_[:, :320]), ("right", np.s_[:, 320:])):
        result = injected(camera.partial_blackout,
                          query("bw_camera", params={"fraction": 0.5, "side": side, "level": 3},
                                frames={"bw_camera": (frame,)}))
        out = result.frames["bw_camera"][0]
        assert (out[band] == 3).all(), side
        assert np.count_nonzero(out == 3) < 0.55 * out.size
    bad = call(camera.partial_blackout, query("bw_camera", params={"side": "middle"},
                                              frames={"bw_camera": (frame,)}), Injection)
    assert bad.outcome == "error" and "side" in bad.reason


def test_flicker_darkens_the_newest_frame_and_brightens_the_one_before(camera, query, video):
    result = injected(camera.flicker, query("bw_camera", params={"amplitude": 0.4, "frames": 2},
                                            frames={"bw_camera": video["bw_camera"]}))
    means = [float(f.mean()) for f in result.frames["bw_camera"]]
    before = [float(f.mean()) for f in video["bw_camera"]]
    assert means[0] == before[0]
    assert means[2] == pytest.approx(0.6 * before[2], rel=0.02)
    assert means[1] > 1.2 * before[1]


def test_lights_off_with_read_noise_is_dark_but_not_flat(camera, query, video):
    result = injected(camera.dim_lights, query("bw_camera", params={"compressions": 12, "noise": 2.0},
                                               frames={"bw_camera": video["bw_camera"]}))
    dark = result.frames["bw_camera"][-1]
    assert float(dark.mean()) < 8.0 and float(dark.std()) > 1.0


def test_dead_transducers_as_each_driver_reports_them(ultrasonics, query, rings):
    window = rings[106:112]
    for reading, check in (("max", lambda v: v == 10.0), ("zero", lambda v: v == 0.0),
                           ("nan", np.isnan), ("inf", np.isposinf)):
        # called directly: the campaign's boundary takes finite ranges only (knowledge/README.md)
        result = ultrasonics.dead_transducers(query(
            "ultrasonics", params={"first": 3, "count": 4, "reading": reading, "scans": 2},
            scans={"ultrasonics": window}))
        dead = result.scans["ultrasonics"]
        assert check(dead[4:, 3:7]).all(), reading
        assert np.array_equal(dead[:4], window[:4]), reading  # the older scans as they were
    bad = call(ultrasonics.dead_transducers, query("ultrasonics", params={"reading": "silent"},
                                                   scans={"ultrasonics": window}), Injection)
    assert bad.outcome == "error" and "reading" in bad.reason


def test_dropouts_are_zeros_at_random_and_in_the_newest_scan(ultrasonics, query, rings):
    window = rings[106:112]
    ask = query("ultrasonics", params={"first": 23, "count": 2, "rate": 0.5, "seed": 9},
                scans={"ultrasonics": window})
    out = injected(ultrasonics.dropouts, ask).scans["ultrasonics"]
    assert (out[-1, [23, 0]] == 0).all()
    assert np.array_equal(out[:, 1:23], window[:, 1:23])
    assert np.array_equal(out, injected(ultrasonics.dropouts, ask).scans["ultrasonics"])
