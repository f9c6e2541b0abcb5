"""sfxeh.io.cyclerecord: the summary a replay's cycle records add up to."""

from __future__ import annotations

from sfxeh.io.cyclerecord import Summary


def test_regression_time_in_each_plan_tells_a_pruned_plan_from_the_whole() -> None:
    """A pruned plan keeps its name: the summary's plan time is keyed by name and sensors, so the
    time without the b&w camera shows."""
    summary = Summary()
    whole = {"id": "door", "sensors": ["ultrasonics", "bw_camera"]}
    pruned = {"id": "door", "sensors": ["ultrasonics"]}
    for stamp, plan in ((0.0, whole), (1.0, pruned), (3.0, pruned), (4.0, whole)):
        summary.add({"stamp": stamp, "plan": plan})
    assert summary.to_json()["plan_seconds"] == {"door: ultrasonics+bw_camera": 1.0,
                                                 "door: ultrasonics": 3.0}
