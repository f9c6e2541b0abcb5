"""A robot log replayed through a perceptual process: what ``sfxeh replay`` does, for Python.

>>> from sfxeh.running.replay import open_replay
>>> replay = open_replay("killian/", "hallway_door")          # doctest: +SKIP
>>> for record in replay.cycles():                             # doctest: +SKIP
...     print(record["stamp"], record["status"])
>>> replay.summary.lines()                                     # doctest: +SKIP

:func:`open_replay` checks everything before the first cycle (the knowledge base or replay
scenario, the topics, the log's storage and message types), so a bad input is an
:class:`~sfxeh.common.errors.InputError` naming the file, topic or field and nothing has run.
:meth:`Replay.cycles` yields each cycle's JSON-ready record as the process produces it;
:func:`replay` runs the whole log and returns the records, the summary and, given a ground truth,
its score.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping

from ..common.errors import InputError, SfxehError
from ..io.cyclerecord import Summary
from ..knowledge import KnowledgeBase, load_knowledge, resolve_knowledge_path


def topic_overrides(values: Mapping[str, str] | None) -> dict[str, str]:
    """``{sensor: topic}`` checked: each sensor and topic named (a ring of Range topics as
    ``/a,/b,...``)."""
    out: dict[str, str] = {}
    for sensor, topic in (values or {}).items():
        if not str(sensor).strip() or not str(topic).strip():
            raise InputError(f"topic override {sensor!r}={topic!r}: give SENSOR=/topic (several "
                             "Range topics of a ring: SENSOR=/a,/b,...)")
        out[str(sensor).strip()] = str(topic).strip()
    return out


@dataclass
class Replay:
    """A log opened for replay: the knowledge base, the process and the source, checked."""

    log: str
    kb: KnowledgeBase
    process: Any                      # sfxeh.running.process.PerceptualProcess
    source: Any                       # sfxeh.io.rosbag.BagSource
    mapping: Mapping[str, Any]        # sensor -> topic(s) read
    summary: Summary = field(default_factory=Summary)
    records: list[dict[str, Any]] = field(default_factory=list)

    @property
    def sensors(self) -> list[str]:
        """The knowledge base's sensors the log feeds, in the knowledge base's order."""
        return [s for s in self.kb.sensors if s in self.mapping]

    @property
    def problems(self) -> list[Any]:
        """The messages skipped so far (each a :class:`sfxeh.io.rosbag.LogProblem`)."""
        return list(self.source.problems)

    def cycles(self) -> Iterator[dict[str, Any]]:
        """Each cycle's record as JSON-ready data, as it is made; also kept in ``records`` and
        added to ``summary``.  A log found truncated or corrupt part way raises its
        :class:`~sfxeh.common.errors.SfxehError` after the cycles before it were yielded."""
        try:
            for record in self.process.run(self.source):
                data = self.summary.add(record)
                self.records.append(data)
                yield data
        finally:
            self.summary.skipped = len(self.source.problems)

    def timeline(self) -> bytes:
        """The timeline picture (PNG) of the cycles so far."""
        from ..render.timeline import draw

        return draw(self.records, self.sensors, f"{self.kb.percept_label}: {Path(self.log).name}")

    def write_bag(self, output: str | Path) -> None:
        """A copy of the log with the cycles' ``/diagnostics`` added (never over the log)."""
        from ..io import rosbag

        rosbag.write_diagnostics(self.log, output, self.records, sensors=self.sensors,
                                 percept=self.kb.percept_label, problems=self.source.problems)


def open_replay(log: str | Path, knowledge: str | Path, *, topics: Mapping[str, str] | None = None,
                rate: float | None = None, method: str | None = None) -> Replay:
    """Open ``log`` (a rosbag2 folder or file, or a ROS 1 bag) for replay with ``knowledge`` (a
    knowledge base's folder or shipped name, or a replay scenario ``.yaml`` whose ``topics:``,
    ``plan:``, ``method:`` and ``rate:`` apply; ``topics``, ``rate`` and ``method`` win)."""
    overrides = topic_overrides(topics)
    plan = None
    scenario_topics: dict[str, Any] = {}
    if Path(knowledge).suffix in (".yaml", ".yml"):
        from ..io.scenario import load_replay_scenario

        scenario = load_replay_scenario(knowledge, method)
        kb, plan, scenario_topics = scenario.kb, scenario.plan, dict(scenario.topics)
        rate = rate if rate is not None else scenario.rate
        method = None  # applied by the scenario's loader, over the scenario's own
    else:
        kb = load_knowledge(resolve_knowledge_path(str(knowledge)))
    try:
        from ..io import rosbag
        from .process import PerceptualProcess
    except ImportError as exc:  # pragma: no cover - a broken install
        raise SfxehError(f"replay cannot start: {exc} (reinstall sfxeh: pip install sfxeh)")
    mapping = rosbag.topic_map(kb, overrides, scenario_topics)
    source = rosbag.BagSource(str(log), kb, mapping, required={*overrides, *scenario_topics})
    process = PerceptualProcess(kb, plan, rate=rate, method=method)
    return Replay(str(log), kb, process, source, mapping)


@dataclass(frozen=True)
class ReplayResult:
    """A whole replay: every cycle's record, the summary and, given a ground truth, its score."""

    records: tuple[dict[str, Any], ...]
    summary: Summary
    problems: tuple[Any, ...]
    truth: Any = None                 # sfxeh.io.groundtruth.Score, or None

    def to_json(self) -> dict[str, Any]:
        body = self.summary.to_json()
        if self.truth is not None:
            body["truth"] = self.truth.to_json()
        return body


def replay(log: str | Path, knowledge: str | Path, *, topics: Mapping[str, str] | None = None,
           rate: float | None = None, method: str | None = None,
           truth: str | Path | None = None) -> ReplayResult:
    """Replay the whole log (see :func:`open_replay`); ``truth``: a ground-truth file to score
    the cycles against (:mod:`sfxeh.io.groundtruth`), read before anything runs."""
    expected = None
    if truth is not None:
        from ..io.groundtruth import load_truth

        expected = load_truth(str(truth))
    opened = open_replay(log, knowledge, topics=topics, rate=rate, method=method)
    for _ in opened.cycles():
        pass
    return ReplayResult(tuple(opened.records), opened.summary, tuple(opened.problems),
                        score_truth(opened.records, expected))


def score_truth(records: list[dict[str, Any]], expected: Any) -> Any:
    """The ground truth's score of ``records`` (None without a truth or without cycles)."""
    if expected is None or not records:
        return None
    from ..io.groundtruth import score

    return score(records, expected)


__all__ = ["Replay", "ReplayResult", "open_replay", "replay", "score_truth", "topic_overrides"]
