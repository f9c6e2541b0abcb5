"""A runner that lets every sensor-module call run to its end, for tests that compare two runs.

A budget is wall-clock time: one running out on a loaded machine (or in a garbage collector's
pause of the test process) changes a record, and a comparison of two runs would then report a
difference that is the machine's, not the lever's under test.  Tests of budgets and deadlines
themselves use the real runners (tests/unit/sensing)."""

from __future__ import annotations

from typing import Any, Sequence

import pytest

from sfxeh.sensing import Finding, Runner


class ToTheEnd:
    """sfxeh's thread runner with every budget and deadline left out."""

    isolation = "thread"

    def __init__(self) -> None:
        self.runner = Runner()

    def warm(self) -> None:
        self.runner.warm()

    def close(self) -> None:
        self.runner.close()

    def run(self, function: Any, query: Any, budget: float | None, expected: type = Finding
            ) -> tuple[Any, bool]:
        return self.runner.run(function, query, None, expected)

    def run_many(self, calls: Sequence[Any], deadline: float | None = None,
                 elapsed: list[float] | None = None) -> list[tuple[Any, bool]]:
        return self.runner.run_many([(f, q, None, e) for f, q, _, e in calls], None, elapsed)


def without_budgets(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every runner the handler, the extraction and the perceptual process make is ToTheEnd."""
    from sfxeh.handling import engine
    from sfxeh.io import extraction
    from sfxeh.running import process

    for module in (engine, extraction, process):
        monkeypatch.setattr(module, "new_runner", ToTheEnd)
