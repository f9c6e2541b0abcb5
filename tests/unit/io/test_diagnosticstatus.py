"""The /diagnostics statuses over a run of cycles: what a monitor sees outlasts the cycle."""

from __future__ import annotations

from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from sfxeh.io.diagnosticstatus import DiagnosticStatuses, changed
from sfxeh.io.rosmsg import ERROR, OK, STALE, WARN

SENSORS = ("bw_camera", "color_camera", "ultrasonics")
ENTRY = {"belief": [0.8, 0.1, 0.1], "source": "extracted", "error": None}

# one cycle: per sensor, what happens to it: None, "remove" (a cause removes it, if in the plan),
# "restore" (restored, if out), and which sensors are silent
cycle = st.tuples(st.lists(st.sampled_from([None, None, "remove", "restore"]),
                           min_size=3, max_size=3),
                  st.sets(st.sampled_from(SENSORS)), st.booleans())


def _records(cycles: list[Any]) -> tuple[list[dict[str, Any]], list[tuple[set[str], set[str], bool]]]:
    """Cycle records as the perceptual process writes them, and per cycle what must hold: the
    sensors out for a cause, the silent ones, whether the planner was alerted and no cycle
    has fused without failure since."""
    plan = set(SENSORS)
    out: set[str] = set()
    alerted = False
    records, truth = [], []
    for k, (events, silent, alert) in enumerate(cycles):
        causes, restored = [], []
        before = sorted(plan)
        for sid, event in zip(SENSORS, events):
            if event == "remove" and sid in plan and len(plan) > 1:
                plan.discard(sid)
                out.add(sid)
                causes.append({"type": "sensor_malfunction", "sensors": [sid],
                               "precondition": None, "scheme": "prune"})
            elif event == "restore" and sid in out:
                plan.add(sid)
                out.discard(sid)
                restored.append({"sensor": sid, "plan": "door"})
        status = "planner_alerted" if alert else ("recovered" if causes else "no_failure")
        alerted = alert or (alerted and status != "no_failure")
        beliefs = {s: ({"belief": [0, 0, 1], "source": "stale", "error": "stale: silent"}
                       if s in silent else ENTRY) for s in SENSORS if s in before or s not in silent}
        records.append({
            "stamp": float(k), "plan": {"id": "door", "sensors": before},
            "plan_after": {"id": "door", "sensors": sorted(plan)}, "beliefs": beliefs,
            "fused": [0.9, 0.0, 0.1], "status": status,
            "failure": {"errors": [{"kind": "high_conflict"}]} if causes or alert else None,
            "causes": causes, "recovery": {"action": "prune"} if causes else None,
            "restored": restored, "retests": [], "stale": sorted(silent & set(before)),
            "alert": "errant expectation" if alert else None})
        truth.append((set(out), set(silent), alerted))
    return records, truth


@settings(max_examples=200, deadline=None)
@given(st.lists(cycle, min_size=1, max_size=25))
def test_a_cause_holds_error_until_restored_and_silence_is_stale(cycles: list[Any]) -> None:
    records, truth = _records(cycles)
    tracker = DiagnosticStatuses("door", SENSORS)
    for record, (out, silent, alerted) in zip(records, truth):
        statuses = {s.name.split("/")[-1]: s for s in tracker.update(record)}
        for sid in SENSORS:
            level = statuses[sid].level
            if sid in silent:
                assert level == STALE, (record["stamp"], sid)
            elif sid in out:
                assert level == ERROR and "until restored" in statuses[sid].message
            else:
                assert level == OK
        percept = statuses["door"].level
        assert percept == (ERROR if alerted else WARN if out else OK)
        assert statuses["door"].name == "sfxeh/door" and statuses["bw_camera"].name == \
            "sfxeh/door/bw_camera"


def test_a_belief_moving_is_not_a_change_but_a_level_is() -> None:
    records, _ = _records([([None] * 3, set(), False)] * 2)
    tracker = DiagnosticStatuses("door", SENSORS)
    first = tracker.update(records[0])
    moved = dict(records[1], fused=[0.5, 0.2, 0.3])
    second = tracker.update(moved)
    assert not changed(first, second)
    silent = dict(records[1], stale=["bw_camera"], stamp=2.0)
    assert changed(second, tracker.update(silent))
