"""The perceptual process (sfxeh.running.process) over a timeline made of the real scenario data.

The timeline: the b&w camera and the colour camcorder at 10 frames a second, a slow pan across
the rendered hallway photographs (so no two frames are equal and the camera diagnostic's frozen
test stays quiet), their dimmed copies (hallway_dark_*.png: two histogram compressions, the
camcorder's auto-gain) while the lights are down; the sonar ring's six real Killian scans
(ring_corner.csv) 2.4 s apart, as the log's laser reports.  (tests/unit/test_processes.py is
about independent handlers in parallel, not this.)
"""

from __future__ import annotations

import json
import re
import threading
from dataclasses import replace
from pathlib import Path
from typing import Callable

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sfxeh import CaseLibrary, InputError, PerceptualProcess, Sample, load_knowledge
from sfxeh.running.process import CycleRecord

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "scenarios" / "data"
KB = load_knowledge(REPO / "knowledge" / "hallway_door")
FPS = 10
SCAN_PERIOD = 2.4
END = 12.0


def _image(name: str) -> np.ndarray:
    image = cv2.imread(str(DATA / name), cv2.IMREAD_UNCHANGED)
    assert image is not None, name
    return image


IMAGES = {(camera, dark): _image(f"hallway_{'dark_' if dark else ''}{kind}.png")
          for camera, kind in (("bw_camera", "bw"), ("color_camera", "color"))
          for dark in (False, True)}
RING = np.loadtxt(DATA / "ring_corner.csv", delimiter=",", ndmin=2)


def timeline(dark: Callable[[float], bool] = lambda t: 4.0 <= t < 7.0,
             camera_until: dict[str, float] | None = None, ring: bool = True,
             end: float = END) -> list[Sample]:
    """Samples in stamp order; ``dark(t)`` says when the lights are down; a camera listed in
    ``camera_until`` sends no frame in [start, stop)."""
    out = []
    gaps = camera_until or {}
    for i in range(int(round(end * FPS)) + 1):
        t = i / FPS
        x = abs(i % 80 - 40)  # a slow pan, to and fro
        for camera in ("bw_camera", "color_camera"):
            gap = gaps.get(camera)
            if gap is not None and gap[0] <= t < gap[1]:
                continue
            out.append(Sample(t, camera, "image", IMAGES[(camera, dark(t))][:, x:x + 600]))
    if ring:
        out += [Sample(j * SCAN_PERIOD, "ultrasonics", "ranges", row) for j, row in enumerate(RING)]
    return sorted(out, key=lambda s: (s.stamp, s.sensor))


def comparable(record: CycleRecord) -> dict:
    data = record.to_json()
    data.pop("elapsed_ms")
    return data


@pytest.fixture(scope="module")
def dim_run() -> list[CycleRecord]:
    return list(PerceptualProcess(KB).run(timeline()))


# -- the dim-lights timeline ---------------------------------------------------------------------


def test_dim_lights_prune_the_bw_camera_and_it_returns_after_the_lights(dim_run):
    by_stamp = {round(r.stamp, 3): r for r in dim_run}
    assert len(dim_run) == int(END * FPS) + 1
    failures = [r for r in dim_run if r.status != "no_failure"]
    # one failure, at the first dim frame: the conflict of Figure 5, the light classified
    assert [round(r.stamp, 3) for r in failures] == [4.0]
    onset = failures[0]
    assert onset.failure["errors"][0]["kind"] == "high_conflict"
    assert onset.causes == ({"type": "environmental_change", "sensors": ["bw_camera"],
                             "precondition": "light_intensity", "scheme": "prune"},)
    assert onset.recovery["action"] == "prune" and onset.recovery["removed"] == ["bw_camera"]
    assert onset.sensors_after == ("ultrasonics", "color_camera")
    # pruned while dim, the repaired plan in force
    for t in (4.1, 5.0, 6.9):
        assert by_stamp[t].sensors == ("ultrasonics", "color_camera"), t
        assert by_stamp[t].fused["support"] > 0.9
    restored = [r for r in dim_run if r.restored]
    assert len(restored) == 1
    back = restored[0]
    assert back.restored[0]["sensor"] == "bw_camera" and back.restored[0]["plan"] == "door"
    assert back.restored[0]["test"] == "challenge:light_intensity"
    assert back.sensors == ("ultrasonics", "bw_camera", "color_camera")
    assert 7.0 + 2 * KB.restore_interval <= back.stamp <= 7.0 + 3 * KB.restore_interval + 0.1
    # healthy stretches: the full plan, no failure
    for r in dim_run:
        if r.stamp < 4.0 or r.stamp >= back.stamp:
            assert r.sensors == ("ultrasonics", "bw_camera", "color_camera"), r.stamp
            assert r.status == "no_failure" and r.stale == (), r.stamp


def test_every_record_is_strict_json(dim_run):
    for record in dim_run:
        text = json.dumps(record.to_json(), allow_nan=False)
        assert json.loads(text)["stamp"] == record.stamp


def test_restore_tests_are_spaced_by_the_interval_and_need_consecutive_passes(dim_run):
    tests = [(r.stamp, t) for r in dim_run for t in r.retests]
    assert tests, "the pruned camera was never re-tested"
    stamps = [s for s, _ in tests]
    assert all(b - a >= KB.restore_interval - 1e-9 for a, b in zip(stamps, stamps[1:]))
    assert stamps[0] >= 4.0 + KB.restore_interval - 1e-9
    # dim: the challenge confirms the violation and the count stays at 0; lit: 1, 2, 3, back
    dim = [t for s, t in tests if s < 7.0]
    lit = [t for s, t in tests if s >= 7.0]
    assert dim and all(t["outcome"] == "confirmed" and t["passes"] == 0 for t in dim)
    assert [t["passes"] for t in lit] == list(range(1, KB.restore_passes + 1))
    assert all(t["outcome"] == "denied" for t in lit)


def test_more_passes_needed_restore_later():
    kb = replace(KB, restore_passes=5)
    records = list(PerceptualProcess(kb).run(timeline()))
    back = [r for r in records if r.restored]
    assert len(back) == 1
    passes = [t["passes"] for r in records for t in r.retests if r.stamp >= 7.0]
    assert passes == [1, 2, 3, 4, 5]
    assert back[0].stamp >= 7.0 + 4 * kb.restore_interval


def test_no_flapping_when_the_light_flickers_after_the_dim_stretch():
    """After the dim stretch the light alternates each second between dim and lit, in step with
    the restore interval: every other test passes, so the count never reaches three and the
    plan is not toggled."""
    def dark(t: float) -> bool:
        return 4.0 <= t < 7.0 or t >= 7.0 and int(t) % 2 == 1
    records = list(PerceptualProcess(KB).run(timeline(dark=dark)))
    outcomes = [t["outcome"] for r in records for t in r.retests if r.stamp >= 7.0]
    assert "denied" in outcomes and "confirmed" in outcomes
    assert max(t["passes"] for r in records for t in r.retests) < KB.restore_passes
    assert not any(r.restored for r in records)
    changes = [r.stamp for r in records if r.sensors_after != r.sensors]
    assert changes == [4.0]


def test_regression_a_restored_plan_that_would_fail_is_refused():
    """The light is back and the challenge passes, but the b&w camera now sees the hallway on
    its side (the lit photograph turned 90 degrees: the door frame's lines run across): its
    belief is against the door, so restoring would make the plan fail at once and it stays
    out."""
    turned = cv2.rotate(IMAGES[("bw_camera", False)], cv2.ROTATE_90_CLOCKWISE)
    samples = [s if not (s.sensor == "bw_camera" and s.stamp >= 7.0)
               else Sample(s.stamp, s.sensor, "image",
                           turned[int(round(s.stamp * FPS)) % 40:][:600])
               for s in timeline()]
    records = list(PerceptualProcess(KB).run(samples))
    refused = [t for r in records for t in r.retests if "refused" in t]
    assert refused and "would fail" in refused[0]["refused"]
    assert not any(r.restored for r in records)
    assert all(r.status == "no_failure" for r in records if r.stamp > 4.0)


def test_two_repairs_outstanding_return_one_by_one_to_the_plan_they_were_removed_from():
    """The lights dim at 4 s (the b&w camera pruned); at 5 s the sonar ring's on-board self-test
    fails and its belief turns against the door (it is replaced by its backup, the laser, whose
    real Killian scans it passes its diagnostic on).  The lights come back at 7 s: the b&w
    camera returns into the plan that still has the laser in the ring's place; the self-test
    passes again from 8 s: the ring returns, and the plan is exactly the paper's plan again."""
    laser = np.loadtxt(DATA / "laser_corner.csv", delimiter=",", ndmin=2)

    def fault(t: float) -> bool:
        return 5.0 <= t < 8.0
    samples = timeline()
    samples += [Sample(j * SCAN_PERIOD, "laser", "ranges", row) for j, row in enumerate(laser)]
    samples += [Sample(i / FPS, "ultrasonics", "belief",
                       (0.0, 0.8, 0.2) if fault(i / FPS) else (0.9, 0.0, 0.1))
                for i in range(int(END * FPS) + 1)]
    samples += [Sample(i / 2, "ultrasonics", "selftest", "fail" if fault(i / 2) else "pass")
                for i in range(int(END * 2) + 1)]
    samples.sort(key=lambda s: (s.stamp, s.sensor))
    records = list(PerceptualProcess(KB).run(samples))
    by_stamp = {round(r.stamp, 3): r for r in records}
    assert by_stamp[4.0].recovery["removed"] == ["bw_camera"]
    replaced = by_stamp[5.0]
    assert replaced.causes[0]["type"] == "sensor_malfunction"
    assert (replaced.recovery["action"], replaced.recovery["removed"],
            replaced.recovery["added"]) == ("replace", ["ultrasonics"], ["laser"])
    assert replaced.sensors_after == ("laser", "color_camera")
    back = [(r.stamp, r.restored[0], r.sensors) for r in records if r.restored]
    assert [b[1]["sensor"] for b in back] == ["bw_camera", "ultrasonics"]
    (t_bw, bw, plan_bw), (t_ring, ring, plan_ring) = back
    assert t_bw < t_ring and bw["replaced_by"] is None and ring["replaced_by"] == "laser"
    assert plan_bw == ("laser", "bw_camera", "color_camera")
    assert plan_ring == KB.strategy.plan("door").sensors
    assert ring["test"] == "diagnostic:ultrasonics" and t_ring >= 8.0 + 2 * KB.restore_interval
    assert records[-1].plan_after == "door" and records[-1].sensors_after == plan_ring


# -- push and pull -------------------------------------------------------------------------------


def test_pushed_from_callback_threads_gives_the_records_of_the_pull_run(dim_run):
    """One thread per sensor plays its driver's callback, feeding its samples as a simulated
    clock passes their stamps; the main loop runs each cycle once every callback has caught up
    with it.  The records are those of the pull run."""
    samples = timeline()
    process = PerceptualProcess(KB)
    sensors = sorted({s.sensor for s in samples})
    clock = {"now": -1.0, "done": False}
    fed = {s: -1.0 for s in sensors}
    condition = threading.Condition()

    def callback_loop(sensor: str) -> None:
        mine = [s for s in samples if s.sensor == sensor]
        for sample in mine:
            with condition:
                condition.wait_for(lambda: clock["now"] >= sample.stamp or clock["done"])
            process.feed(sample)
            with condition:
                fed[sensor] = sample.stamp
                condition.notify_all()
        with condition:
            fed[sensor] = float("inf")
            condition.notify_all()

    threads = [threading.Thread(target=callback_loop, args=(s,)) for s in sensors]
    for thread in threads:
        thread.start()
    pushed = []
    start, last = samples[0].stamp, samples[-1].stamp
    k = 0
    try:
        while start + k / process.rate <= last:
            tick = start + k / process.rate
            with condition:
                clock["now"] = tick
                condition.notify_all()
                # caught up: every sample stamped at or before the tick is fed
                condition.wait_for(lambda: all(
                    fed[s] == float("inf") or next((x.stamp for x in samples if x.sensor == s
                                                    and x.stamp > fed[s]), float("inf")) > tick
                    for s in sensors), timeout=30)
            pushed.append(process.cycle(tick))
            k += 1
    finally:
        with condition:
            clock["done"] = True
            condition.notify_all()
        for thread in threads:
            thread.join(timeout=30)
    assert [comparable(r) for r in pushed] == [comparable(r) for r in dim_run]


def test_feed_order_does_not_matter():
    """Samples fed all at once, newest first, give the records of the pull run at the same
    ticks: a cycle sees exactly the samples stamped at or before it."""
    samples = timeline(end=5.0)
    pulled = list(PerceptualProcess(KB).run(samples))
    process = PerceptualProcess(KB)
    for sample in reversed(samples):
        process.feed(sample)
    pushed = [process.cycle(r.stamp) for r in pulled]
    assert [comparable(r) for r in pushed] == [comparable(r) for r in pulled]


BELIEFS = [(0.9, 0.0, 0.1), (0.0, 0.8, 0.2), (0.5, 0.2, 0.3), (0.0, 0.0, 1.0), (0.1, 0.0, 0.9)]


@settings(max_examples=10, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 15), st.sampled_from(
    ["ultrasonics", "bw_camera", "color_camera"]), st.sampled_from(BELIEFS)),
    min_size=1, max_size=30, unique_by=lambda x: (x[0], x[1])), st.randoms(use_true_random=False))
def test_property_any_feed_order_gives_the_pull_records(stream, rng):
    """Entered beliefs at random stamps (failures, stale sensors, repairs and restorations
    among them), fed in a random order, then cycled at the pull run's ticks: the same
    records.  (Two samples of one sensor with one stamp are taken in the order fed.)"""
    samples = sorted((Sample(t / 10, sensor, "belief", belief) for t, sensor, belief in stream),
                     key=lambda s: s.stamp)
    pulled = list(PerceptualProcess(KB).run(samples))
    shuffled = list(samples)
    rng.shuffle(shuffled)
    process = PerceptualProcess(KB)
    for sample in shuffled:
        process.feed(sample)
    assert [comparable(process.cycle(r.stamp)) for r in pulled] == [comparable(r) for r in pulled]


# -- staleness -----------------------------------------------------------------------------------


def test_a_sensor_that_never_reported_is_stale_from_the_start():
    records = list(PerceptualProcess(KB).run(timeline(ring=False, end=1.0)))
    first = records[0]
    assert first.stale == ("ultrasonics",)
    assert first.beliefs["ultrasonics"]["source"] == "stale"
    assert first.beliefs["ultrasonics"]["belief"] == [0.0, 0.0, 1.0]
    assert first.beliefs["ultrasonics"]["error"] == "stale: no data yet"
    assert first.failure["errors"][0] == {"kind": "missing_data", "sensors": ["ultrasonics"]}


def test_a_camera_that_stops_sending_goes_stale_is_pruned_and_returns():
    """The camcorder sends nothing from 3 s to 6 s: once its newest frame is older than its
    stale_after it contributes missing data with the reason, its diagnostic (no frames) finds it
    malfunctioning, and when frames come back it passes its diagnostic and returns."""
    limit = KB.stale_after_of("color_camera")
    records = list(PerceptualProcess(KB).run(timeline(
        dark=lambda t: False, camera_until={"color_camera": (3.0, 6.0)})))
    stale = [r for r in records if r.stale]
    assert stale, "the camcorder never went stale"
    first = stale[0]
    assert first.stale == ("color_camera",)
    assert first.stamp > 2.9 + limit - 1e-9 and first.stamp <= 2.9 + limit + 0.1 + 1e-9
    assert first.beliefs["color_camera"]["source"] == "stale"
    assert first.beliefs["color_camera"]["error"].startswith("stale: newest data")
    assert first.failure["errors"][0]["kind"] == "missing_data"
    assert first.causes[0]["type"] == "sensor_malfunction"
    assert first.sensors_after == ("ultrasonics", "bw_camera")
    # no cycle before the gap and none after the return fails
    back = [r for r in records if r.restored]
    assert len(back) == 1 and back[0].restored[0]["test"] == "diagnostic:color_camera"
    assert back[0].stamp >= 6.0 + (KB.restore_passes - 1) * KB.restore_interval
    assert all(r.status == "no_failure" for r in records if r.stamp < 3.0 + limit
               or r.stamp >= back[0].stamp)


def test_entered_beliefs_stand_for_the_extractor_and_go_stale_too():
    samples = [Sample(t / 10, s, "belief", (0.9, 0.0, 0.1))
               for t in range(0, 21) for s in ("ultrasonics", "bw_camera", "color_camera")
               if not (s == "bw_camera" and t > 2)]
    records = list(PerceptualProcess(KB).run(samples))
    assert records[0].beliefs["bw_camera"]["source"] == "entered"
    late = [r for r in records if r.stale]
    assert late and late[0].stale == ("bw_camera",)
    assert late[0].stamp > 0.2 + KB.stale_after_of("bw_camera") - 1e-9


# -- learning ------------------------------------------------------------------------------------


def test_the_case_library_learns_whether_the_repair_held(tmp_path):
    library = CaseLibrary(tmp_path / "cases.sqlite")
    records = list(PerceptualProcess(KB, cases=library).run(timeline()))
    onset = next(r for r in records if r.status != "no_failure")
    [case] = onset.recovery["cases"]
    assert library.get(case).success  # recorded as resumed fusion succeeded ...
    settled = [(r.stamp, s) for r in records for s in r.settled]
    # ... and settled a success after proven_after cycles of the repaired plan without failure
    assert settled == [(pytest.approx(4.0 + KB.proven_after / KB.rate), {"case": case,
                                                                          "success": True})]
    assert library.get(case).success and library.get(case).plan is not None


def test_a_repair_that_fails_again_within_the_trial_is_settled_as_a_failure(tmp_path):
    """The camcorder goes silent right after the b&w camera was pruned for the dim light: the
    repaired plan fails within proven_after cycles, so the case is a failure and keeps no plan
    for plan selection."""
    library = CaseLibrary(tmp_path / "cases.sqlite")
    kb = replace(KB, proven_after=30)  # longer than the camcorder takes to go stale
    records = list(PerceptualProcess(kb, cases=library).run(
        timeline(camera_until={"color_camera": (4.1, 8.0)})))
    first = next(r for r in records if r.status != "no_failure")
    [case] = first.recovery["cases"]
    settled = [s for r in records for s in r.settled if s["case"] == case]
    assert settled == [{"case": case, "success": False}]
    assert not library.get(case).success and library.get(case).plan is None


def test_the_papers_method_prunes_too_and_does_not_learn(tmp_path):
    library = CaseLibrary(tmp_path / "cases.sqlite")
    records = list(PerceptualProcess(KB, method="paper", cases=library).run(timeline(end=5.0)))
    onset = next(r for r in records if r.status != "no_failure")
    assert onset.recovery["action"] == "prune" and onset.recovery["cases"] == []
    assert library.cases() == []


# -- settings and bad input ----------------------------------------------------------------------


def test_the_callers_rate_wins_over_the_knowledge_base():
    records = list(PerceptualProcess(KB, rate=2).run(timeline(end=3.0, ring=False)))
    assert [r.stamp for r in records] == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    assert KB.rate == 10.0


@pytest.mark.parametrize("sample, message", [
    (Sample(0.0, "sonar", "ranges", [1.0]), "not declared in knowledge base"),
    (Sample(0.0, "ultrasonics", "image", np.zeros((4, 4), np.uint8)), "not image"),
    (Sample(0.0, "bw_camera", "image", np.zeros((4, 4), np.float32)), "uint8"),
    (Sample(float("nan"), "bw_camera", "image", np.zeros((4, 4), np.uint8)), "finite"),
    (Sample(0.0, "ultrasonics", "selftest", "ok"), "'pass' or 'fail'"),
    (Sample(0.0, "ultrasonics", "belief", (0.9, 0.9, 0.1)), "not a belief"),
    (Sample(0.0, "ultrasonics", "scan", [1.0]), "kind must be one of"),
])
def test_bad_samples_are_refused_with_the_sensor_named(sample, message):
    with pytest.raises(InputError, match=re.escape(message)):
        PerceptualProcess(KB).feed(sample)


def test_a_source_out_of_stamp_order_is_refused():
    samples = [Sample(1.0, "ultrasonics", "ranges", RING[0]),
               Sample(0.5, "ultrasonics", "ranges", RING[1])]
    with pytest.raises(InputError, match=r"sample 1 \(sensor 'ultrasonics'\) at 0.500000 s is "
                                         "older than the one before it"):
        list(PerceptualProcess(KB).run(samples))


def test_a_ring_that_changes_its_transducer_count_is_refused():
    process = PerceptualProcess(KB)
    process.feed(Sample(0.0, "ultrasonics", "ranges", RING[0]))
    with pytest.raises(InputError, match="12 transducers, earlier scans had 24"):
        process.feed(Sample(1.0, "ultrasonics", "ranges", RING[1][:12]))


@pytest.mark.parametrize("kwargs, message", [
    ({"rate": 0}, "rate must be a finite number above 0"),
    ({"method": "clips"}, "method must be one of"),
    ({"plan": "hallway"}, "plan 'hallway' is not in the sensing strategy"),
])
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(InputError, match=message):
        PerceptualProcess(KB, **kwargs)


def test_fed_arrays_are_copied(dim_run):
    """A driver's callback may reuse its buffer: what was fed does not change."""
    frame = IMAGES[("bw_camera", False)][:, :600].copy()
    process = PerceptualProcess(KB)
    process.feed(Sample(0.0, "bw_camera", "image", frame))
    frame[:] = 0
    for sensor in ("color_camera", "ultrasonics"):
        first = next(s for s in timeline(end=0.0) if s.sensor == sensor)
        process.feed(first)
    record = process.cycle(0.0)
    assert record.beliefs["bw_camera"]["belief"] == dim_run[0].beliefs["bw_camera"]["belief"]
    assert record.status == "no_failure"


def test_regression_fed_ranges_are_one_read_only_copy_with_no_writable_base():
    """The copy made when a scan is fed is shaped in place: no view onto a writable array that
    a sensor module could reach through ``.base``."""
    scan = RING[0].copy()
    process = PerceptualProcess(KB)
    process.feed(Sample(0.0, "ultrasonics", "ranges", scan))
    scan[:] = 0.0
    kept, codes = process._items[("ultrasonics", "ranges")][0][2]  # the scan, its validity
    assert kept.flags.writeable is False and kept.base is not None  # a row of the fed block
    assert kept.base.base is None and kept.base.flags.writeable is False
    assert np.array_equal(kept, RING[0])
    assert codes.flags.writeable is False and not codes.any()      # every reading valid


def test_regression_the_worlds_scans_are_stacked_again_when_a_scan_arrives():
    """The stacked scans are kept while a sensor's window is unchanged, and never stale."""
    process = PerceptualProcess(KB)
    process.feed(Sample(0.0, "ultrasonics", "ranges", RING[0]))

    def scans(stamp: float) -> np.ndarray:
        return process._world(process._window(stamp), stamp)[0].scans["ultrasonics"]

    first, again = scans(0.0), scans(0.1)
    assert again is first and first.flags.writeable is False and first.shape == (1, RING.shape[1])
    process.feed(Sample(0.15, "ultrasonics", "ranges", RING[1]))
    later = scans(0.2)
    assert later is not first and np.array_equal(later, RING[:2])


# -- the documentation's example ----------------------------------------------------------------


def test_readme_running_over_time_example_runs(monkeypatch, capsys):
    """The how-to's example (docs/howto/feed-a-perceptual-process.md) prints what it shows."""
    page = REPO / "docs" / "howto" / "feed-a-perceptual-process.md"
    text = page.read_text(encoding="utf-8")
    code, shown = re.search(r"```python\n(.*?)```\n\n```console\n\$ python dimming.py\n(.*?)```",
                            text, re.S).groups()
    monkeypatch.chdir(REPO)
    exec(compile(code, str(page), "exec"), {})
    assert capsys.readouterr().out == shown
