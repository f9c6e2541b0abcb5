"""sfxeh.running.process over the shipped Killian log: what its findings cache may not change."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

pytest.importorskip("rosbags")

from sfxeh.handling import engine  # noqa: E402
from sfxeh.io import rosbag  # noqa: E402
from sfxeh.knowledge import load_knowledge  # noqa: E402
from sfxeh.running import process as process_module  # noqa: E402
from sfxeh.running.process import PerceptualProcess  # noqa: E402

from test_rosbag import killian_bag  # noqa: E402
from unbudgeted import ToTheEnd  # noqa: E402

__all__ = ["killian_bag"]  # the fixture, shared
REPO = Path(__file__).resolve().parents[3]


@pytest.mark.data
def test_regression_replay_records_are_the_same_with_and_without_the_findings_cache(
        killian_bag: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(engine, "new_runner", ToTheEnd)
    monkeypatch.setattr(process_module, "new_runner", ToTheEnd)
    kb = replace(load_knowledge(REPO / "knowledge" / "hallway_door"), deadline=3600.0)
    samples = list(rosbag.BagSource(killian_bag, kb, rosbag.topic_map(kb)))
    runs = {}
    for cached in (True, False):
        process = PerceptualProcess(kb, findings_cache=cached)
        records = [r.to_json() for r in process.run(samples)]
        for record in records:
            record.pop("elapsed_ms")  # how long a cycle took: the only field allowed to differ
        runs[cached] = (records, process.findings)
    (with_cache, findings), (without, none) = runs[True], runs[False]
    assert none is None and findings is not None
    assert findings.hits > 0  # the cache answered calls, so the comparison means something
    assert len(with_cache) == len(without) > 1000
    assert any(r["failure"] for r in without) and any(r["retests"] for r in without)
    assert with_cache == without
