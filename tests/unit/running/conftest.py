"""Campaigns run serially in the test process itself: the allocator setting (which every
process that runs cases applies, sfxeh.common.allocator) is recorded, not applied, there, so
that the test process keeps returning freed memory as it did (its peak resident memory is what
the bounded children of later tests inherit, tests/unit/common/bounded.py)."""

from __future__ import annotations

from typing import Iterator

import pytest

from sfxeh.running import campaign


@pytest.fixture(autouse=True)
def allocator_calls(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[str]]:
    calls: list[str] = []
    monkeypatch.setattr(campaign, "keep_freed_memory",
                        lambda: calls.append("keep_freed_memory") or True)
    yield calls
