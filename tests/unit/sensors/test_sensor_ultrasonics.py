"""ultrasonics.py: the sonar diagnostic and ring_from_laser, on sonar rings derived from the real
MIT Killian Court laser log (rtb-data) and on the shipped range files."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sfxeh.sensing import FINDINGS, Finding, call, resolve

#: The knowledge base's parameters (knowledge/hallway_door/diagnostics.yaml).
PARAMS = {"min_range": 0.15, "max_range": 10.0, "stuck_scans": 3, "max_dropout": 0.25}


def diagnose(ultrasonics, query, scans, sensor="ultrasonics", selftest=None, **params):
    return ultrasonics.diagnostic(
        query(
            sensor,
            scans={} if scans is None else {sensor: scans},
            selftest={} if selftest is None else {sensor: selftest},
            params={**PARAMS, **params},
        )
    )


@pytest.fixture(scope="module")
def healthy(rings, make_data):
    """Six consecutive real rings the diagnostic accepts (the window of ring.csv), and a second,
    later, healthy window from another part of the building."""
    first = make_data.healthy_window(rings)
    later = 1000 + make_data.healthy_window(rings[1000:])
    return rings[first : first + 6], rings[later : later + 6]


# ------------------------------------------------------------------------------------------
# ring_from_laser
# ------------------------------------------------------------------------------------------


def test_killian_log_is_what_we_think(killian):
    assert killian.ranges.shape == (3873, 180)
    assert killian.max_range == 50.0
    assert math.degrees(killian.angles[0]) == pytest.approx(-90, abs=1e-4)
    assert math.degrees(killian.angles[-1]) == pytest.approx(89, abs=0.01)
    assert np.all(np.isfinite(killian.ranges)) and killian.ranges.min() > 0.15


def test_ring_is_the_sector_minimum(ultrasonics, killian):
    # Beam k (at -90 + k degrees) lies in [-90.5 + 7.5 i, -90.5 + 7.5 (i + 1)), in beam units
    # (k + 0.5) / 7.5, so its transducer is (2k + 1) // 15 (boundary beams go to the upper one).
    sector = (2 * np.arange(180) + 1) // 15
    for scan in killian.ranges[::97]:
        ring = ultrasonics.ring_from_laser(scan, killian.angles, 24, 10.0)
        assert ring.shape == (24,)
        for i in range(24):
            inside = sector == i
            assert inside.sum() == (7 if i % 2 == 0 else 8)
            assert ring[i] == min(scan[inside].min(), 10.0)


def test_ring_layout_right_to_left(ultrasonics, killian):
    scan = np.full(180, 30.0)
    scan[0] = 1.0  # rightmost beam, -90 degrees
    scan[-1] = 2.0  # leftmost beam, +89 degrees
    ring = ultrasonics.ring_from_laser(scan, killian.angles, 24, 10.0)
    assert ring[0] == 1.0 and ring[-1] == 2.0 and np.all(ring[1:-1] == 10.0)


def test_ring_invalid_beams_and_empty_sectors(ultrasonics, killian):
    scan = killian.ranges[0].copy()
    scan[:8] = [np.nan, 0.0, -1.0, np.inf, 60.0, np.nan, 0.0, np.nan]  # sector 0, none valid
    ring = ultrasonics.ring_from_laser(scan, killian.angles, 24, 10.0)
    assert ring[0] == 10.0
    full = ultrasonics.ring_from_laser(killian.ranges[0], killian.angles, 24, 10.0, span=(-math.pi, math.pi))
    # the laser sees only the front half: the rear sectors hear nothing, the front ones are the
    # 12-transducer ring over the laser's half circle
    assert np.all(full[:6] == 10.0) and np.all(full[18:] == 10.0)
    front = ultrasonics.ring_from_laser(killian.ranges[0], killian.angles, 12, 10.0, span=(-math.pi / 2, math.pi / 2))
    assert np.array_equal(full[6:18], front)


@pytest.mark.parametrize(
    "args",
    [
        (np.ones(3), np.ones(4), 24, 10.0),
        (np.ones((2, 3)), np.ones((2, 3)), 24, 10.0),
        (np.ones(3), np.arange(3.0), 0, 10.0),
        (np.ones(3), np.arange(3.0), 24, -1.0),
        (np.ones(3), np.full(3, np.nan), 24, 10.0),
    ],
)
def test_ring_refuses_bad_input(ultrasonics, args):
    with pytest.raises(ValueError):
        ultrasonics.ring_from_laser(*args)


# ------------------------------------------------------------------------------------------
# Healthy real data
# ------------------------------------------------------------------------------------------


def test_real_consecutive_scans_are_denied(ultrasonics, query, healthy):
    for window in healthy:
        for scans in (window, window[:, :12], window[:, 12:], window[-3:], window[-1]):
            finding = diagnose(ultrasonics, query, scans)
            assert finding.outcome == "denied", finding.reason
            assert finding.evidence["stuck"] == [] and finding.evidence["out_of_range"] == []


def test_open_directions_at_max_range_are_not_stuck(ultrasonics, query, healthy):
    window = healthy[0]
    open_ = np.flatnonzero((window == 10.0).all(axis=0))
    assert open_.size > 0  # the real corridor ahead is longer than 10 m
    assert diagnose(ultrasonics, query, window).evidence["stuck"] == []


def test_no_false_alarm_from_range_echo_and_dropout_checks_on_the_whole_log(ultrasonics, query, rings):
    """With the stuck test out of the way, every window of the real log passes."""
    for start in range(0, rings.shape[0] - 3, 3):
        finding = diagnose(ultrasonics, query, rings[start : start + 3], stuck_scans=10**6,
                           min_run=10**6, max_temporal=10**6)
        assert finding.outcome == "denied", (start, finding.reason)


def test_dead_arc_and_noise_tests_false_alarm_rates_on_the_whole_log(ultrasonics, query, rings):
    """The measured rates the defaults are documented with (ultrasonics.py): a dead arc in at
    most 0.5 % of healthy 6-scan windows of the Killian log, in-range noise in at most 1.5 %."""
    arcs = noisy = total = 0
    for start in range(0, rings.shape[0] - 6, 2):
        finding = diagnose(ultrasonics, query, rings[start : start + 6], stuck_scans=10**6)
        total += 1
        faults = finding.evidence.get("faults", [])
        arcs += "dead_arc" in faults
        noisy += "noisy" in faults
    assert arcs / total <= 0.005 and noisy / total <= 0.015, (arcs, noisy, total)


def test_a_still_ring_is_not_stuck(ultrasonics, query, healthy):
    # the robot has stopped: every transducer repeats, so no single one can be called stuck
    still = np.repeat(healthy[0][-1:], 5, axis=0)
    assert diagnose(ultrasonics, query, still).outcome == "denied"


def test_selftest_pass_with_healthy_scans(ultrasonics, query, healthy):
    finding = diagnose(ultrasonics, query, healthy[0], selftest="pass")
    assert finding.outcome == "denied" and finding.evidence["selftest"] == "pass"


# ------------------------------------------------------------------------------------------
# Faults injected into real scans
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", [0, 1])
def test_stuck_transducer(ultrasonics, query, make_data, healthy, which):
    window = healthy[which]
    j = int(np.flatnonzero(window[0] < 10.0)[3])
    stuck = make_data.plant_stuck(window, j)
    finding = diagnose(ultrasonics, query, stuck)
    assert finding.outcome == "confirmed" and finding.sensors == ("ultrasonics",)
    assert finding.evidence["fault"] == "stuck"
    assert finding.evidence["stuck"] == [j]
    assert finding.evidence["stuck_values"] == [window[0, j]]
    assert finding.evidence["stuck_run"] == [6]


def test_stuck_for_fewer_scans_than_stuck_scans_is_not_stuck(ultrasonics, query, healthy):
    window = healthy[0].copy()
    j = int(np.flatnonzero(window[0] < 10.0)[3])
    window[-2:, j] = window[-3, j] + 0.05 * np.array([1, 2])
    window[:2, j] = window[2, j]  # 3 equal readings, then it moves
    assert diagnose(ultrasonics, query, window, stuck_scans=4).evidence["stuck"] == []
    assert diagnose(ultrasonics, query, window, stuck_scans=3).evidence["stuck"] == [j]


def test_no_echoes(ultrasonics, query, healthy):
    window = healthy[0].copy()
    window[-1] = 10.0
    finding = diagnose(ultrasonics, query, window)
    assert finding.outcome == "confirmed" and finding.evidence["fault"] == "no_echo"
    assert finding.evidence["no_echo"] is True and finding.evidence["at_max_newest"] == 24
    # only the newest scan matters for it
    window = healthy[0].copy()
    window[0] = 10.0
    assert diagnose(ultrasonics, query, window).evidence["no_echo"] is False


def test_rep_117s_infinities_are_no_echo_and_too_close_not_out_of_range(ultrasonics, query,
                                                                         healthy):
    window = healthy[0].copy()
    window[2, 5], window[3, 6] = np.inf, -np.inf
    finding = diagnose(ultrasonics, query, window)
    assert finding.evidence["out_of_range"] == [] and finding.evidence["out_of_range_count"] == 0
    everything_silent = np.full_like(healthy[0], np.inf)
    assert diagnose(ultrasonics, query, everything_silent).evidence["fault"] == "no_echo"


@pytest.mark.parametrize("value", [0.05, 10.5, 25.0, -1.0])
def test_out_of_range(ultrasonics, query, healthy, value):
    window = healthy[0].copy()
    window[2, 5] = value
    finding = diagnose(ultrasonics, query, window)
    assert finding.outcome == "confirmed" and finding.evidence["fault"] == "out_of_range"
    assert finding.evidence["out_of_range"] == [5] and finding.evidence["out_of_range_count"] == 1


def test_range_limits_are_params(ultrasonics, query, healthy):
    window = healthy[0]
    assert diagnose(ultrasonics, query, window, min_range=window.min() + 0.01).evidence["fault"] == "out_of_range"
    # a lower max range turns the real 10 m readings into out-of-range ones
    assert diagnose(ultrasonics, query, window, max_range=8.0).evidence["fault"] == "out_of_range"


def test_max_range_reading_is_in_range(ultrasonics, query, healthy):
    window = healthy[0].copy()
    window[1, 3] = 10.0 + 1e-9  # text-file round-off
    assert diagnose(ultrasonics, query, window).outcome == "denied"


@pytest.mark.parametrize("dropout", [np.nan, 0.0])
def test_dropouts(ultrasonics, query, healthy, dropout):
    window = healthy[1].copy()
    rng = np.random.default_rng(7)
    cells = rng.choice(window.size, size=int(0.3 * window.size), replace=False)
    window.flat[cells] = dropout
    finding = diagnose(ultrasonics, query, window)
    assert finding.outcome == "confirmed" and "dropout" in finding.evidence["faults"]
    assert finding.evidence["dropout_count"] == cells.size
    assert finding.evidence["dropout_fraction"] == pytest.approx(0.3, abs=0.01)


def test_a_few_dropouts_are_tolerated(ultrasonics, query, healthy):
    window = healthy[1].copy()
    window[1, 4] = np.nan
    window[3, 9] = 0.0
    finding = diagnose(ultrasonics, query, window)
    assert finding.outcome == "denied"
    assert finding.evidence["dropouts"] == [4, 9] and finding.evidence["dropout_count"] == 2


def test_a_dead_transducer_is_stuck(ultrasonics, query, healthy):
    window = healthy[0].copy()
    window[:, 2] = np.nan
    finding = diagnose(ultrasonics, query, window)
    assert finding.evidence["stuck"] == [2] and finding.evidence["stuck_values"] == [None]


def test_selftest_fail(ultrasonics, query, healthy):
    finding = diagnose(ultrasonics, query, healthy[0], selftest="fail")
    assert finding.outcome == "confirmed" and finding.evidence["fault"] == "selftest_fail"
    # a failed self-test needs no scans
    finding = diagnose(ultrasonics, query, None, selftest="fail")
    assert finding.outcome == "confirmed" and finding.sensors == ("ultrasonics",)


def test_several_faults_are_all_reported(ultrasonics, query, make_data, healthy):
    window = make_data.plant_stuck(healthy[0], 15)
    window[0, 0] = 0.01
    finding = diagnose(ultrasonics, query, window, selftest="fail")
    assert finding.evidence["faults"] == ["selftest_fail", "out_of_range", "stuck"]


# ------------------------------------------------------------------------------------------
# Shipped range files
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, sensor, outcome, fault, stuck",
    [
        ("ring.csv", "ultrasonics", "denied", None, []),
        ("ring_stuck.csv", "ultrasonics", "confirmed", "stuck", [15]),
        ("ring_dead.csv", "ultrasonics", "confirmed", "no_echo", []),
        ("ring_left.csv", "sonar_left", "denied", None, []),
        ("ring_right.csv", "sonar_right", "denied", None, []),
        ("ring_left_stuck.csv", "sonar_left", "confirmed", "stuck", [3]),
    ],
)
def test_shipped_range_files(ultrasonics, query, scenario_scans, name, sensor, outcome, fault, stuck):
    finding = diagnose(ultrasonics, query, scenario_scans(name), sensor=sensor)
    assert finding.outcome == outcome, finding.reason
    assert finding.evidence.get("fault") == fault
    assert finding.evidence["stuck"] == stuck


# ------------------------------------------------------------------------------------------
# Missing and malformed data, parameters, robustness
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "scans",
    [None, np.zeros((0, 24)), np.zeros((2, 3, 4)), np.array([["a", "b"]]), [[1.0, 2.0], [3.0]], "ring.csv"],
    ids=["missing", "empty", "3-d", "strings", "ragged", "string"],
)
def test_no_usable_scans_is_an_error(ultrasonics, query, scans):
    finding = diagnose(ultrasonics, query, scans)
    assert finding.outcome == "error" and finding.reason


def test_scans_of_another_sensor_do_not_count(ultrasonics, query, healthy):
    q = query("sonar_left", scans={"sonar_right": healthy[0][:, :12]}, params=PARAMS)
    assert ultrasonics.diagnostic(q).outcome == "error"


@pytest.mark.parametrize(
    "params",
    [
        {"min_range": 11.0},
        {"max_range": "10"},
        {"stuck_scans": 1},
        {"stuck_scans": 3.0},
        {"max_dropout": 1.5},
        {"stuck_others": -0.1},
        {"min_range": float("nan")},
    ],
)
def test_bad_params_are_an_error(ultrasonics, query, healthy, params):
    assert diagnose(ultrasonics, query, healthy[0], **params).outcome == "error"


def test_needs_one_sensor(ultrasonics, query, healthy):
    q = query(("sonar_left", "sonar_right"), scans={"sonar_left": healthy[0], "sonar_right": healthy[0]})
    assert ultrasonics.diagnostic(q).outcome == "error"


def test_integer_scans_are_accepted(ultrasonics, query):
    scans = np.array([[1, 2, 3, 4], [2, 3, 4, 5], [3, 4, 5, 6]])
    assert diagnose(ultrasonics, query, scans).outcome == "denied"


ranges = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=32),
    st.sampled_from([0.0, 0.15, 10.0, -0.0]),
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(scans=hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=2, min_side=1, max_side=12),
                        elements=ranges),
       selftest=st.sampled_from([None, "pass", "fail", "weird"]))
def test_never_raises(ultrasonics, query, scans, selftest):
    finding = diagnose(ultrasonics, query, scans, selftest=selftest)
    assert isinstance(finding, Finding) and finding.outcome in ("confirmed", "denied")
    assert finding.outcome in FINDINGS


def test_the_knowledge_base_can_resolve_it(ultrasonics, query, sensors_root, scenario_scans):
    function = resolve("ultrasonics:diagnostic", [sensors_root])
    q = query("ultrasonics", scans={"ultrasonics": scenario_scans("ring.csv")}, params=PARAMS)
    assert call(function, q).outcome == "denied"


# ------------------------------------------------------------------------------------------
# echo_challenge: the sonar arcs' echo pre-condition, corroborated by the laser
# ------------------------------------------------------------------------------------------

#: The hallway_door pre-condition sonar_echo (knowledge/hallway_door/preconditions.yaml).
ECHO_EXPECTED = {"sonar_left": {"max_silent": 1, "span": [-0.5, 89.5]},
                 "sonar_right": {"max_silent": 1, "span": [-90.5, -0.5]}}
ECHO_PARAMS = {"max_range": 10.0, "laser_span": [-90.5, 89.5], "surface_within": 9.0}


def echo(ultrasonics, query, scenario_scans, left="ring_corner_left.csv",
         right="ring_corner_right.csv", laser="laser_corner.csv", expected=None, **params):
    scans = {"sonar_left": scenario_scans(left), "sonar_right": scenario_scans(right)}
    if laser is not None:
        scans["laser"] = scenario_scans(laser)
    return ultrasonics.echo_challenge(query(
        ("sonar_left", "sonar_right"), scans=scans, uses=("laser",),
        params={"expected": expected or ECHO_EXPECTED, **ECHO_PARAMS, **params}))


def test_echo_holds_on_the_real_corner_window(ultrasonics, query, scenario_scans):
    finding = echo(ultrasonics, query, scenario_scans)
    assert finding.outcome == "denied", finding.reason
    assert finding.evidence["silent"] == {"sonar_left": [], "sonar_right": []}


def test_transducers_silent_where_the_laser_sees_a_wall_violate_it(ultrasonics, query,
                                                                   scenario_scans):
    finding = echo(ultrasonics, query, scenario_scans, right="ring_corner_right_silent.csv")
    assert finding.outcome == "confirmed"
    assert finding.sensors == ("sonar_right",)
    assert finding.evidence["silent"]["sonar_right"] == [5, 6, 7, 8]
    # The laser sees the right-hand wall about a metre away in those sectors.
    assert all(0.5 < r < 2.0 for r in finding.evidence["laser_ranges"]["sonar_right"])


def test_silent_transducers_up_to_max_silent_are_tolerated(ultrasonics, query, scenario_scans):
    expected = {**ECHO_EXPECTED, "sonar_right": {"max_silent": 4, "span": [-90.5, -0.5]}}
    finding = echo(ultrasonics, query, scenario_scans, right="ring_corner_right_silent.csv",
                   expected=expected)
    assert finding.outcome == "denied"


def test_an_arc_that_hears_nothing_is_left_to_its_diagnostic(ultrasonics, query, scenario_scans):
    finding = echo(ultrasonics, query, scenario_scans, left="ring_left_dead.csv")
    assert finding.outcome == "inconclusive"
    assert finding.inconclusive == ("sonar_left",)


def test_a_dead_laser_sees_no_wall_so_it_would_deny_the_change(ultrasonics, query,
                                                              scenario_scans):
    """Why the laser's diagnostic gates the challenge: trusted, a dead laser denies the change."""
    finding = echo(ultrasonics, query, scenario_scans, right="ring_corner_right_silent.csv",
                   laser="laser_corner_dead.csv")
    assert finding.outcome == "denied"


def test_without_a_laser_scan_the_challenge_is_inconclusive(ultrasonics, query, scenario_scans):
    finding = echo(ultrasonics, query, scenario_scans, laser=None)
    assert finding.outcome == "inconclusive"
    assert finding.inconclusive == ("sonar_left", "sonar_right")


@pytest.mark.parametrize("change", [
    {"uses": ()},
    {"params": {"expected": {"sonar_left": {"span": [10, 5]}}}},
    {"params": {"expected": {"sonar_left": {"span": [0, 90], "max_silent": -1}}}},
    {"params": {"expected": {"sonar_left": {"span": [0, 90]}}, "surface_within": 20.0}},
    {"params": {"expected": {"sonar_left": {"span": [0, 90]}}, "laser_span": "wide"}},
])
def test_bad_echo_parameters_are_an_error(ultrasonics, query, scenario_scans, change):
    fields = {"scans": {"sonar_left": scenario_scans("ring_corner_left.csv"),
                        "laser": scenario_scans("laser_corner.csv")},
              "uses": ("laser",), "params": {"expected": ECHO_EXPECTED["sonar_left"]}, **change}
    finding = ultrasonics.echo_challenge(query("sonar_left", **fields))
    assert finding.outcome == "error", finding


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(sonar=hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=2, min_side=1, max_side=12),
                        elements=ranges),
       laser=hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=2, min_side=1, max_side=40),
                        elements=ranges))
def test_echo_challenge_never_raises(ultrasonics, query, sonar, laser):
    finding = ultrasonics.echo_challenge(query(
        "sonar_left", scans={"sonar_left": sonar, "laser": laser}, uses=("laser",),
        params={"expected": {"sonar_left": ECHO_EXPECTED["sonar_left"]}, **ECHO_PARAMS}))
    assert finding.outcome in ("confirmed", "denied", "inconclusive")


# -- REP 117 readings, dead arcs, dropouts and in-range noise -----------------------------------


def test_rep117_infinities_are_no_return_and_too_close_not_out_of_range(ultrasonics, query,
                                                                        healthy):
    window = healthy[0].copy()
    window[-1, 5] = np.inf   # no return: as the firmware's maximum range
    window[-1, 9] = -np.inf  # an object nearer than the minimum range
    finding = diagnose(ultrasonics, query, window)
    assert finding.evidence["out_of_range"] == [] and finding.evidence["invalid_newest"] == []


def test_a_nan_or_zero_in_the_newest_scan_is_an_invalid_reading(ultrasonics, query, healthy):
    for value in (np.nan, 0.0):
        window = healthy[0].copy()
        window[-1, 7] = value
        finding = diagnose(ultrasonics, query, window)
        assert finding.outcome == "confirmed" and "invalid" in finding.evidence["faults"]
        assert finding.evidence["invalid_newest"] == [7]


def test_a_dead_arc_where_the_ring_heard_near_echoes_is_found(ultrasonics, query, scenario_scans):
    ring = scenario_scans("ring_corner.csv")  # Killian 106-111: walls within 3 m on the right
    near = [i for i in range(24) if ring[-2, i] < 3.0]
    run = next(near[k:k + 3] for k in range(len(near) - 2) if near[k + 2] - near[k] == 2)
    for reading in (10.0, np.inf):
        dead = ring.copy()
        dead[-1, run] = reading
        finding = diagnose(ultrasonics, query, dead, stuck_scans=5)
        assert finding.outcome == "confirmed" and "dead_arc" in finding.evidence["faults"]
        assert finding.evidence["vanished"] == [run]
    assert diagnose(ultrasonics, query, ring, stuck_scans=5).outcome == "denied"


def test_in_range_noise_is_found_by_disagreement_over_time_and_the_ring(ultrasonics, query, rings):
    rng = np.random.default_rng(5)
    window = rings[858:864].copy()  # a corner of the log, healthy
    assert diagnose(ultrasonics, query, window, stuck_scans=10**6).outcome == "denied"
    echo = window < 10.0
    window[echo] = np.clip(window[echo] + rng.normal(0, 0.6, int(echo.sum())), 0.2, 10.0)
    finding = diagnose(ultrasonics, query, window, stuck_scans=10**6)
    assert finding.outcome == "confirmed" and "noisy" in finding.evidence["faults"]
    assert finding.evidence["disagreement"]["temporal"] > 0.6


# -- regression: a healthy laser's no-return beams, a dead arc that never heard -----------------

#: The knowledge base's laser diagnostic (knowledge/hallway_door/diagnostics.yaml).
LASER_PARAMS = {"min_range": 0.05, "max_range": 50.0, "stuck_scans": 5, "max_dropout": 0.25,
                "min_run": 30}


def test_regression_a_lasers_over_range_beams_are_no_return_not_a_malfunction(ultrasonics, query,
                                                                              killian):
    """The Killian laser reads beyond its 50 m (51.05) where nothing echoes, near walls too
    (glass, grazing angles): REP 117 marks those readings above the maximum, and the diagnostic
    took them for dropouts ('invalid'), so the laser failed its diagnostic as the ring's backup
    on the replay and sfxeh pruned the ring with the stuck transducer instead of replacing it."""
    from sfxeh.fusion.validity import RangeLimits, validity_of

    limits = RangeLimits(0.05, 50.0)
    seen = 0
    for start in range(1125, 1245 - 6, 3):  # the replay log's stretch of the corridor
        scans = killian.ranges[start:start + 6]
        codes = validity_of(scans, limits)
        seen += int((codes != 0).any())
        finding = ultrasonics.diagnostic(query("laser", scans={"laser": scans},
                                               validity={"laser": codes}, params=LASER_PARAMS))
        faults = finding.evidence.get("faults", [])
        assert not {"invalid", "dropout", "out_of_range", "dead_arc"} & set(faults), \
            (start, finding.reason)
    assert seen >= 20  # most windows (26 of 38) have beams above the maximum


def test_a_run_silent_between_near_echoes_is_left_to_the_echo_challenge(ultrasonics, query,
                                                                        scenario_scans):
    """A run that hears nothing in every scan while both its neighbours echo near is what a
    smooth wall met at a grazing angle gives (the sonar_echo pre-condition, scenarios 26 and 27),
    as well as a dead arc that never heard: the diagnostic does not call it a malfunction (a test
    that did so named scenario 27's silent arc a dead one)."""
    ring = scenario_scans("ring_corner.csv")
    near = [i for i in range(1, 22) if ring[-1, i - 1] < 3.0 and ring[-1, i + 2] < 3.0]
    silent = ring.copy()
    silent[:, near[0]:near[0] + 2] = 10.0
    finding = diagnose(ultrasonics, query, silent, stuck_scans=5)
    assert "dead_arc" not in finding.evidence.get("faults", []), finding.reason


def test_the_knowledge_bases_dead_arc_reach_keeps_its_false_alarm_rate(ultrasonics, query, rings):
    """hallway_door's near of 4 m (diagnostics.yaml): the dead-arc tests in at most 0.6 % of
    the Killian log's healthy 6-scan windows (0.49 % measured)."""
    arcs = total = 0
    for start in range(0, rings.shape[0] - 6):
        finding = diagnose(ultrasonics, query, rings[start:start + 6], stuck_scans=10**6,
                           near=4.0)
        total += 1
        arcs += "dead_arc" in finding.evidence.get("faults", [])
    assert arcs / total <= 0.006, (arcs, total)
