"""The perceptual process bounded by what a log holds, not by what its stamps or options claim:
cycles by the log's real span and gaps, the rate at 1000 Hz, the samples kept by what a cycle
reads.  What would run for ever runs in a bounded child process (tests/unit/bounded.py)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bounded import cli, run_bounded  # noqa: E402
from test_process import DATA, IMAGES, KB, RING  # noqa: E402

from sfxeh import InputError, PerceptualProcess, Sample  # noqa: E402
from sfxeh.running.process import GAP_SECONDS  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
YEAR = 365.25 * 24 * 3600


def test_a_log_whose_last_message_is_146_years_on_is_cycled_by_its_span(tmp_path: Path) -> None:
    pytest.importorskip("rosbags")
    from test_rosbag import scan_msg, write_bag

    start = 100.0
    stamps = [start + t for t in (0.0, 0.5, 1.0)] + [start + 146 * YEAR]
    bag = write_bag(tmp_path / "log", [("/scan", s, scan_msg(1.0, np.full(180, 3.0)))
                                       for s in stamps])  # log time 146 years on; header not
    done = run_bounded(cli("replay", str(bag), str(REPO / "knowledge" / "hallway_door"),
                           "--topic", "laser=/scan", "--json"), memory=2 << 30, timeout=120)
    assert done.code == 0, done.stderr
    lines = [json.loads(line) for line in done.stdout.splitlines()]
    cycles = [line for line in lines if "summary" not in line]
    quiet = PerceptualProcess(KB).quiet_after()
    # the cycles of the second of data, those of the quiet time after it, and the last one
    assert len(cycles) <= 10 * (1.0 + quiet) + 3
    assert cycles[-1]["stamp"] == pytest.approx(stamps[-1], abs=0.2)
    assert "cycles skipped" in done.stderr


def test_a_gap_skips_the_cycles_after_its_quiet_time_and_says_so() -> None:
    process = PerceptualProcess(KB, rate=10)
    quiet = process.quiet_after()
    samples = [Sample(t, "ultrasonics", "ranges", RING) for t in (0.0, 0.1, 1000.0)]
    records = list(process.run(samples))
    stamps = [r.stamp for r in records]
    assert stamps[:2] == [0.0, pytest.approx(0.1)]
    assert max(s for s in stamps if s < 1000.0) <= 0.1 + quiet + 0.1  # the quiet time, then none
    assert stamps[-1] == pytest.approx(1000.0)
    (gap,) = process.gaps
    assert gap.end == 1000.0 and gap.cycles > 9000 and "cycles skipped" in str(gap)
    assert quiet == max(KB.stale_after_of(s) for s in KB.sensors) + GAP_SECONDS


def test_a_log_without_gaps_runs_every_cycle() -> None:
    process = PerceptualProcess(KB, rate=10)
    samples = [Sample(t / 10, "ultrasonics", "ranges", RING) for t in range(50)]
    assert len(list(process.run(samples))) == 50 and process.gaps == []


@pytest.mark.parametrize("rate", ["1e300", "1001"])
def test_a_rate_option_past_1000_hz_is_refused(tmp_path: Path, rate: str) -> None:
    pytest.importorskip("rosbags")
    from test_rosbag import scan_msg, write_bag

    bag = write_bag(tmp_path / "log", [("/scan", s, scan_msg(s, np.full(180, 3.0)))
                                       for s in (1.0, 2.0)])
    done = run_bounded(cli("replay", str(bag), str(REPO / "knowledge" / "hallway_door"),
                           "--topic", "laser=/scan", "--rate", rate), memory=2 << 30,
                       timeout=60)
    assert done.code == 2, done.stderr
    assert "1000" in done.stderr


def test_the_process_refuses_a_rate_past_1000_hz() -> None:
    with pytest.raises(InputError, match="at most 1000 cycles per second"):
        PerceptualProcess(KB, rate=1e300)
    assert PerceptualProcess(KB, rate=1000).rate == 1000


def test_many_large_frames_at_one_log_time_keep_only_what_a_cycle_reads() -> None:
    """20 full frames at one log time: the process keeps ``history`` of them, not 20."""
    frame = IMAGES[("bw_camera", False)]
    process = PerceptualProcess(KB, rate=10)
    for _ in range(20):
        process.feed(Sample(1.0, "bw_camera", "image", frame))
    kept = process._items[("bw_camera", "image")]
    assert len(kept) == process.history
    record = process.cycle(1.0)
    assert record.stamp == 1.0


#: (stamp, sensor) of the samples fed, and the stamps cycled, in order, by hypothesis.
events = st.lists(st.one_of(
    st.tuples(st.just("feed"), st.integers(0, 8), st.sampled_from(["ultrasonics", "selftest"])),
    st.tuples(st.just("cycle"), st.integers(0, 8), st.just(""))), max_size=40)


@settings(max_examples=60, deadline=None)
@given(events)
def test_pruning_never_drops_what_a_later_cycle_would_read(sequence: list[Any]) -> None:
    """The window every cycle sees is the same as without pruning, whatever the order of
    samples (any stamp order, as threads feed) and cycles (forward in log time, as a process
    cycles)."""
    pruned = PerceptualProcess(KB, rate=10, history=2)
    whole = PerceptualProcess(KB, rate=10, history=2)
    whole._prune = lambda items, stamp, keep: None  # type: ignore[method-assign]
    now = 0
    for kind, stamp, what in sequence:
        if kind == "feed":
            sample = (Sample(float(stamp), "ultrasonics", "ranges", RING) if what == "ultrasonics"
                      else Sample(float(stamp), "ultrasonics", "selftest", "pass"))
            pruned.feed(sample)
            whole.feed(sample)
        else:
            now = max(stamp, now)
            assert _seen(pruned._window(float(now))) == _seen(whole._window(float(now)))


def _seen(window: dict[tuple[str, str], list[Any]]) -> dict[tuple[str, str], list[Any]]:
    return {key: [(item[0], item[1]) for item in items] for key, items in window.items()}


def test_data_folder_is_the_projects() -> None:
    assert (DATA / "ring_corner.csv").is_file()
