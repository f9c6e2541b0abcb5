"""Scenario files handled one after another: what ``sfxeh run`` does, for Python.

>>> from sfxeh.running.batch import run_scenarios
>>> for run in run_scenarios(["scenarios/"], check=True):    # doctest: +SKIP
...     print(run.path, run.status, run.verdict)

One exception handler is built per knowledge base and method and reused for every scenario that
names it (a handler is built once, reset per exception).  A scenario that is invalid input is a
run with its error and no result; the next scenario runs all the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

from ..common.errors import InputError, SfxehError
from ..common.files import is_directory
from ..io.expectation import compare


def scenario_paths(paths: Iterable[str]) -> list[Path]:
    """The files each path names: itself, or a folder's scenarios (a knowledge base's folder is
    refused: it holds no scenarios)."""
    from ..io.scenario import is_knowledge_folder, scenario_files

    files: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if not is_directory(path):
            files.append(path)
        elif is_knowledge_folder(path):
            raise InputError(f"{path} is a knowledge base, not a folder of scenarios: give its "
                             "scenarios (sfxeh check validates a knowledge base)")
        else:
            files.extend(scenario_files(path))
    return files



@dataclass(frozen=True)
class ScenarioRun:
    """One scenario handled: its result's JSON record, or the error that kept it from running,
    and with ``check``, the differences from its ``expect:`` block."""

    path: Path
    data: dict[str, Any] | None          # the result's record, with the scenario's name and beliefs
    scenario: Any = None                 # sfxeh.io.scenario.Scenario
    error: SfxehError | None = None
    mismatches: tuple[str, ...] | None = None  # None: not checked, or no expect: block

    @property
    def status(self) -> str | None:
        return None if self.data is None else self.data["status"]

    @property
    def verdict(self) -> str:
        """``ok``, ``MISMATCH`` or ``no expect`` when checked; ``""`` otherwise."""
        if self.mismatches is None:
            return "no expect" if self.scenario is not None and self.checked else ""
        return "MISMATCH" if self.mismatches else "ok"

    checked: bool = False


class ScenarioBatch:
    """Runs scenarios with one handler per knowledge base and method; ``cases``: a case library
    (:class:`sfxeh.handling.caselibrary.CaseLibrary`) the handlers recall and record in."""

    def __init__(self, method: str | None = None, cases: Any = None) -> None:
        self.method = method
        self.cases = cases
        self._handlers: dict[Any, Any] = {}

    def run(self, path: str | Path, check: bool = False) -> ScenarioRun:
        from ..handling.handler import ExceptionHandler
        from ..handling.record import beliefs_json
        from ..io.scenario import load_scenario

        path = Path(path)
        try:
            scenario = load_scenario(path, self.method)
        except SfxehError as error:
            return ScenarioRun(path, None, error=error, checked=check)
        kb = scenario.kb
        key = (kb.root, kb.method, kb.termination, kb.choose)
        handler = self._handlers.get(key)
        if handler is None:
            handler = self._handlers[key] = ExceptionHandler(scenario.kb, self.cases)
        result = scenario.run(handler)
        data = result.to_json(str(path))
        data["name"] = scenario.name
        data["beliefs"] = beliefs_json(scenario.beliefs_json())
        mismatches = None
        if check and scenario.expect is not None:
            mismatches = tuple(compare(scenario.expect, data))
        return ScenarioRun(path, data, scenario, None, mismatches, checked=check)


def run_scenarios(paths: Iterable[str | Path], *, method: str | None = None, check: bool = False,
                  cases: Any = None) -> Iterator[ScenarioRun]:
    """Each scenario the paths name (:func:`scenario_paths`), handled in turn."""
    batch = ScenarioBatch(method, cases)
    for path in scenario_paths(str(p) for p in paths):
        yield batch.run(path, check)


__all__ = ["ScenarioBatch", "ScenarioRun", "run_scenarios", "scenario_paths"]
