"""Data coverage: whether the worlds of a knowledge base's scenarios hold the data its tests need.

``sfxeh check KB --scenarios DIR`` loads every scenario in DIR that names KB with the scenario
loader (so unreadable images and range files, unknown sensors and the other mistakes that make a
scenario invalid are errors at the scenario's ``file:line``, exactly as ``sfxeh run`` reports
them), without running the extractors: no sensor-module function is called.  Then, for each
valid one, it asks which sensors the handling may read data from, and warns where the world has
none: a missing frame or scan does not make the scenario invalid, it makes a test inconclusive
(or a diagnostic find a fault on no evidence, or ``replace`` refuse a backup).

The sensors that need data are those of the scenario's plan (their diagnostics, and the
challenges of the pre-conditions they depend on), the sensors those challenges use actively,
and the backups of the plan's sensors that the scenario gives a belief or data for (``replace``
checks a backup with its own challenges and diagnostic, and needs its belief at hand: entered,
or from its extractor and data; a backup with neither is simply not in this world).
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

from ..common.errors import Problem, ScenarioError
from .extraction import has_data
from ..knowledge import KnowledgeBase, resolve_knowledge_path
from .scenario import Scenario, load_scenario
from ..common.located import Located, load_yaml
from ..fusion.vocabulary import challenge_name, diagnostic_name

#: Where a world gives each kind of data.
_WORLD_KEY = {"image": "images", "ranges": "ranges", "scalar": "values"}


def names_knowledge(path: Path, kb: KnowledgeBase) -> Located | None:
    """The file's top-level mapping if it is a scenario naming ``kb`` (its ``knowledge:``
    resolved as the scenario loader resolves it), else None: another knowledge base's scenario,
    a knowledge base's own YAML file, a file that is not YAML."""
    data, problems = load_yaml(path)
    if problems or not isinstance(data, Located) or not isinstance(data.get("knowledge"), str):
        return None
    try:
        named = resolve_knowledge_path(data["knowledge"], path.parent).resolve()
    except OSError:
        return None
    return data if named == Path(kb.root).resolve() else None


def check_scenarios(kb: KnowledgeBase, files: Iterable[Path]) -> tuple[list[Problem], int]:
    """Every problem of the scenarios among ``files`` that name ``kb``, and how many there were."""
    problems: list[Problem] = []
    checked = 0
    for path in files:
        data = names_knowledge(path, kb)
        if data is None:
            continue
        checked += 1
        try:
            # Read and validated once: the file by names_knowledge, the knowledge base by check.
            scenario = load_scenario(path, extract=False, parsed=data, kb=kb)
        except ScenarioError as exc:
            problems.extend(p for p in exc.problems if p.severity == "error")
            continue
        problems.extend(_coverage(scenario, data))
    return problems, checked


def _coverage(scenario: Scenario, data: Located) -> list[Problem]:
    kb, world, plan = scenario.kb, scenario.world, scenario.plan
    readers: dict[str, list[str]] = {}  # sensor -> the tests and roles that read its data
    roles: dict[str, str] = {}

    def reads(sensor: str, role: str, tests: Iterable[str]) -> None:
        roles.setdefault(sensor, role)
        for test in tests:
            if test not in readers.setdefault(sensor, []):
                readers[sensor].append(test)

    def tests_of(sensor: str) -> list[str]:
        diagnostic = kb.diagnostic_for(sensor)
        own = [f"{diagnostic_name(sensor)} ({diagnostic.reference})"] if diagnostic else []
        return [f"{challenge_name(p.id)} ({p.challenge})" for p in kb.preconditions_of(sensor)] + own

    out: list[Problem] = []
    where = str(scenario.path)
    challenged = {p.id: p for s in plan.sensors for p in kb.preconditions_of(s)}
    for sensor in plan.sensors:
        reads(sensor, f"of plan {plan.id!r}", tests_of(sensor))
    for pre in challenged.values():
        for user in pre.uses:
            diagnostic = kb.diagnostic_for(user)
            reads(user, f"used actively by the {pre.id} challenge",
                  [f"{challenge_name(pre.id)} ({pre.challenge})"]
                  + ([f"{diagnostic_name(user)} ({diagnostic.reference})"] if diagnostic else []))
            if diagnostic is None and kb.sensors[user].selftest and user not in world.selftest:
                out.append(Problem(where, _line(data, "selftest"),
                                   f"sensor {user!r} (used actively by the {pre.id} challenge) "
                                   "has no diagnostic and no outcome in world.selftest: the "
                                   f"{pre.id} challenge would be inconclusive", "warning"))
    for sensor in plan.sensors:
        for backup in kb.sensors[sensor].backups:
            if backup in plan.sensors:
                continue
            spec = kb.sensors[backup]
            at_hand = backup in scenario.beliefs or (spec.extractor_function is not None
                                                     and has_data(world, backup))
            if not at_hand and not has_data(world, backup):
                continue  # not in this world at all: replace refuses it, saying so
            reads(backup, f"backup of {sensor!r}", tests_of(backup))
            if not at_hand:
                out.append(Problem(where, data.line_of("beliefs") if "beliefs" in data
                                   else data.line,
                                   f"backup {backup!r} of {sensor!r} has no belief in beliefs"
                                   + (" and no data for its extractor" if spec.extractor else "")
                                   + ": replace would refuse it (no evidence at hand)", "warning"))
    for sensor, tests in readers.items():
        kind = kb.sensors[sensor].data
        if kind == "none" or not tests or has_data(world, sensor):
            continue
        key = _WORLD_KEY[kind]
        out.append(Problem(where, _line(data, key),
                           f"sensor {sensor!r} ({roles[sensor]}) has no {kind} data in "
                           f"world.{key}: {', '.join(tests)} would get none from it",
                           "warning"))
    return out


def _line(data: Located, world_key: str) -> int | None:
    """The line of ``world.<world_key>``, else of ``world``, else of the scenario's top."""
    world = data.get("world")
    if isinstance(world, Located):
        return world.line_of(world_key) if world_key in world else data.line_of("world")
    return data.line or 1


__all__ = ["check_scenarios", "names_knowledge"]
