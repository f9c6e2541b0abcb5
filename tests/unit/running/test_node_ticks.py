"""When the node's cycles are due (sfxeh.running.node.cycles_due): no ROS needed."""

from __future__ import annotations

import math

from hypothesis import given, strategies as st

from sfxeh.running.node import cycles_due


def test_a_tick_a_float_step_early_still_runs_its_cycle() -> None:
    """Regression: a /clock published at the nanosecond of start + k / rate reads as a float a
    step (about 0.24 µs at epoch seconds) before start + k / rate; the cycle then did not run
    and a node on sim time waited for ever (the Killian log through bench_node stalled at its
    second cycle)."""
    start = 1790000000.0
    tick = start + 1 / 10.0
    early = math.nextafter(tick, -math.inf)
    assert cycles_due(early, start, 10.0, 1) == 1
    assert cycles_due(tick, start, 10.0, 1) == 1


@given(start=st.floats(1.0e9, 2.0e9), rate=st.sampled_from([1.0, 5.0, 10.0, 30.0, 100.0]),
       k=st.integers(0, 100_000))
def test_each_tick_read_back_from_nanoseconds_runs_exactly_its_cycle(start: float, rate: float,
                                                                    k: int) -> None:
    tick = start + k / rate
    now = round(tick * 1e9) / 1e9     # the tick as a /clock message carries it, read back
    assert cycles_due(now, start, rate, k) == 1      # the cycle due now, and only that one
    assert cycles_due(now, start, rate, k + 1) == 0  # once it ran, nothing until the next tick
    halfway = start + (k + 0.5) / rate
    assert cycles_due(halfway, start, rate, k + 1) == 0
