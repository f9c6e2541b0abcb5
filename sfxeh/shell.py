"""The interactive shell: the paper's "interactive version of SFX" (section 4.1) with SFX-EH behind it.

The demonstrations of section 4 were run by typing, for each body of evidence of the sensing plan,
the belief SFX would have computed (``Enter belief for Cornerness (Ultrasonics):``), after which
SFX ran, detected the failure and called SFX-EH (Figures 5-6).  This module reproduces that loop and
adds what a person at the keyboard needs around it: changing the world the tests read (images,
range scans, self-tests), re-running, undoing a repair, inspecting the EHKS and the trace, and
saving the session as a scenario file that ``sfxeh run`` replays with the same result.

It is split so that all of it can be tested without a terminal:

* :class:`Session` holds the state (knowledge base, plan in force, beliefs, world, runs, repairs)
  and does no input or output at all;
* :class:`Shell` parses what was typed and talks through an injected :class:`Console`;
* the consoles (:class:`LineConsole` for piped input, :class:`PromptConsole` with prompt_toolkit's
  history and line editing on a terminal, :class:`PlainConsole` with ``input()`` when
  prompt_toolkit cannot start) write through functions the CLI passes in, so ``sfxeh.cli`` stays
  the one place that owns the streams and the exit code.
"""

from __future__ import annotations

import json
import logging
import enum
import os
import re
import shlex
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Mapping, Protocol, Sequence, TextIO

import yaml

from .common.atomic import write_text_atomic
from .fusion.belief import Belief
from .common.errors import InputError, PathError, Problem
from .common.files import is_directory, is_regular_file, output_target
from .handling.handler import ExceptionHandler, Result, with_method
from .knowledge import (KnowledgeBase, knowledge_folder_problem, load_knowledge,
                        resolve_knowledge_path)
from .fusion.plan import SensingPlan
from .render.account import STYLES, render
from .common.resources import builtin_knowledge, scenarios_root
from .io.scenario import SELFTEST_OUTCOMES, load_scenario
from .common.errors import Problems
from .io.expectation import compare
from .io.worlddata import read_image, read_ranges, read_values, typed_reading
from .io.scenario import expect_document, relative_or_absolute, world_document
from .render.transcript import belief_entry
from .fusion.validity import validity_of
from .fusion.vocabulary import DataKind
from .fusion.world import World

log = logging.getLogger(__name__)

#: The embedded default: the world of the paper's demonstration (section 4.2, Figures 5-6).
DEFAULT_SCENARIO = "01_dim_lights.yaml"
PROMPT = "sfxeh> "
BELIEF_PROMPT = "Enter belief for "
CONFIRM_QUIT = "Unsaved work: discard it and quit? [y/N] "
CONFIRM_OVERWRITE = "{path} exists: overwrite it? [y/N] "

BELIEF_HELP = (
    "Enter support, against and dontknow: three numbers from 0 to 1 that sum to 1, separated by "
    "spaces or commas (1 0 0, 0.8, 0.1, 0.1, 1/3 1/3 1/3) or named in any order (s=1 a=0 d=0; "
    "also support=, against=, dontknow=).  An empty answer keeps the current belief; Ctrl-C "
    "cancels the entry."
)

_NAMES = {"s": 0, "support": 0, "a": 1, "against": 1, "d": 2, "dk": 2, "dontknow": 2}
_LABELS = ("support", "against", "dontknow")
_EXAMPLE = "enter support against dontknow, e.g. 1 0 0 or s=1 a=0 d=0 (? for help)"



class _ScenarioDumper(yaml.SafeDumper):
    """PyYAML's safe dumper, taking the vocabulary's StrEnum members as the strings they are
    (a saved scenario's expect: holds the result's words); PyYAML itself is left as it is."""


_ScenarioDumper.add_multi_representer(
    enum.StrEnum, lambda dumper, word: dumper.represent_str(str(word)))

class CommandError(InputError):
    """What was typed cannot be done; the message is the reason shown before asking again."""


# -- beliefs as typed ------------------------------------------------------------------------------


def _number(token: str) -> float:
    """One value as typed; fractions are accepted because thirds cannot be typed as decimals."""
    try:
        return float(Fraction(token)) if "/" in token else float(token)
    except (ValueError, ZeroDivisionError):
        raise CommandError(f"{token!r} is not a number") from None


def parse_belief(text: str) -> tuple[float, float, float]:
    """Three numbers (spaces or commas, optional brackets) or ``s=.. a=.. d=..`` in any order.

    Only the *form* is checked here; whether the numbers make a mass function is decided by
    :meth:`Belief.of`, so the shell and scenario files reject the same beliefs for the same reasons.
    """
    body = text.strip()
    if len(body) >= 2 and body[0] + body[-1] in ("[]", "()"):
        body = body[1:-1]
    body = re.sub(r"\s*=\s*", "=", body.strip())
    tokens = [t for t in re.split(r"[\s,;]+", body) if t]
    if not tokens:
        raise CommandError("no values, expected 3")
    named = [t for t in tokens if "=" in t]
    if named and len(named) != len(tokens):
        raise CommandError("mix of named and unnamed values: name all three (s=1 a=0 d=0) or none")
    if not named:
        numbers = [_number(t) for t in tokens]
        if len(numbers) != 3:
            raise CommandError(f"{len(numbers)} value{'s' if len(numbers) != 1 else ''}, expected 3")
        return numbers[0], numbers[1], numbers[2]
    values: list[float | None] = [None, None, None]
    for token in tokens:
        key, _, raw = token.partition("=")
        index = _NAMES.get(key.lower())
        if index is None:
            raise CommandError(f"unknown name {key!r} (use s, a, d or support, against, dontknow)")
        if values[index] is not None:
            raise CommandError(f"{_LABELS[index]} given twice")
        values[index] = _number(raw)
    support, against, dontknow = values
    if support is None or against is None or dontknow is None:
        missing = [_LABELS[i] for i, v in enumerate(values) if v is None]
        raise CommandError(f"missing {', '.join(missing)}")
    return support, against, dontknow


def _short(value: float) -> str:
    return f"{value:.15g}"   # enough digits that typing it back gives a sum within tolerance


def belief_text(belief: Belief) -> str:
    """A belief as it can be typed back in (so the placeholder is also a valid answer)."""
    return " ".join(_short(v) for v in belief.as_tuple())


# -- the session: state and operations, no input or output -----------------------------------------


@dataclass(frozen=True)
class Repair:
    """A change of the plan in force made by a run; ``undo`` restores what it records."""

    run: int
    plan_before: SensingPlan
    environment_before: Mapping[str, str]
    summary: str


@dataclass(frozen=True)
class RunRecord:
    """One run of SFX (and SFX-EH): its inputs, so ``save`` can write them, and its result."""

    number: int
    plan: SensingPlan
    beliefs: Mapping[str, Belief]
    world: World
    result: Result
    data: dict[str, Any]


@dataclass
class Session:
    """What the shell works on: the plan in force, the beliefs, the world and what happened.

    After a run whose recovery repairs or replaces the plan, the repaired plan is the plan in force
    (as in the paper, where SFX is called again with the repaired plan) and the environmental
    changes the run confirmed are remembered in the world; ``undo`` restores both.
    """

    kb: KnowledgeBase
    plan: SensingPlan
    world: World
    origin: str
    beliefs: dict[str, Belief] = field(default_factory=dict)
    repairs: list[Repair] = field(default_factory=list)
    runs: list[RunRecord] = field(default_factory=list)
    unsaved: bool = False      # anything done since the last save (asked about before quitting)
    stale: bool = False        # the plan or world changed since the last run
    handler: ExceptionHandler | None = None
    style: str = "sfxeh"       # how runs are shown: sfxeh's account or the paper's transcript

    # -- opening ---------------------------------------------------------------------------------

    @classmethod
    def open(cls, knowledge: str | None = None, plan_id: str | None = None,
             scenario: str | Path | None = None, method: str | None = "paper",
             style: str = "sfxeh") -> "Session":
        """The embedded default, a scenario's knowledge/plan/world, or a knowledge base alone.

        The default world (the images and range file of the paper's demonstration) is only used
        with the knowledge base it was made for; any other knowledge base starts with an empty
        world.  A scenario's beliefs become the current beliefs, so Enter at each prompt keeps them.
        ``method`` (``paper``, the default: the shell mirrors the paper's simulator; ``sfxeh``;
        None: the scenario's or the knowledge base's) overrides the scenario's and the knowledge
        base's;
        ``style`` (``sfxeh`` or ``paper``) is how the runs are shown.
        """
        if knowledge is not None and scenario is not None:
            raise CommandError("use --knowledge or --scenario, not both (a scenario names its "
                               "knowledge base)")
        beliefs: dict[str, Belief] = {}
        if scenario is not None:
            loaded = load_scenario(scenario)
            kb, plan, world, origin = loaded.kb, loaded.plan, loaded.world, str(scenario)
            beliefs = dict(loaded.beliefs)
        elif knowledge is not None:
            root = resolve_knowledge_path(knowledge)
            missing = knowledge_folder_problem(knowledge, root)
            if missing is not None:
                raise CommandError(missing)
            kb = load_knowledge(root)
            default = load_scenario(scenarios_root() / DEFAULT_SCENARIO)
            same = kb.root == default.kb.root
            plan = kb.strategy.initial_plan
            world = default.world if same else World()
            origin = f"knowledge base {kb.name}" + (f", world of {DEFAULT_SCENARIO}" if same else "")
        else:
            default = load_scenario(scenarios_root() / DEFAULT_SCENARIO)
            kb, plan, world = default.kb, default.plan, default.world
            origin = f"knowledge base {kb.name}, world of {DEFAULT_SCENARIO}"
        if plan_id is not None:
            if not kb.strategy.has_plan(plan_id):
                raise CommandError(f"plan {plan_id!r} is not in the sensing strategy of {kb.name} "
                                   f"(plans: {', '.join(kb.strategy.plan_ids)})")
            plan = kb.strategy.plan(plan_id)
        if method is not None:
            kb = with_method(kb, method)
        session = cls(kb, plan, world, origin, beliefs)
        session.set_style(style)
        return session

    def set_style(self, style: str) -> None:
        if style not in STYLES:
            raise CommandError(f"unknown style {style!r} (styles: {', '.join(STYLES)})")
        self.style = style

    # -- beliefs and runs ------------------------------------------------------------------------

    def entries(self) -> list[tuple[str, str]]:
        """(sensor, "Description (Sensor)") per body of evidence's sensor, in the plan's order."""
        out: list[tuple[str, str]] = []
        for body in self.plan.bodies:
            for sensor in body.sensors:
                if all(sensor != s for s, _ in out):
                    label = f"{self.kb.description_label(body.description)} ({self.kb.label(sensor)})"
                    out.append((sensor, label))
        return out

    def set_beliefs(self, beliefs: Mapping[str, Belief]) -> None:
        self.beliefs.update(beliefs)
        self.unsaved = True

    def run(self) -> RunRecord:
        """SFX execution on the plan in force and, on failure, SFX-EH; the repaired plan stays."""
        missing = [label for sensor, label in self.entries() if sensor not in self.beliefs]
        if missing:
            raise CommandError(f"no belief yet for {', '.join(missing)}: type beliefs")
        if self.handler is None:
            self.handler = ExceptionHandler(self.kb)
        plan, beliefs, world = self.plan, MappingProxyType(dict(self.beliefs)), self.world
        result = self.handler.handle(plan, beliefs, world)
        number = len(self.runs) + 1
        data = result.to_json(None)
        data["name"] = f"shell run {number}"
        record = RunRecord(number, plan, beliefs, world, result, data)
        self.runs.append(record)
        if result.final_plan != plan:
            learned: dict[str, str] = {}
            for rnd in result.rounds:
                learned.update(rnd.recovery.environment)
            self.repairs.append(Repair(number, plan, world.environment, _repair_summary(data)))
            self.plan = result.final_plan
            self.world = world.with_environment(learned)
        self.unsaved, self.stale = True, False
        return record

    @property
    def last(self) -> RunRecord | None:
        return self.runs[-1] if self.runs else None

    def undo(self) -> Repair:
        """Go back to the plan (and known environment) in force before the last repair."""
        if not self.repairs:
            raise CommandError("nothing to undo: no run has repaired the plan in force")
        repair = self.repairs.pop()
        self.plan = repair.plan_before
        self.world = replace(self.world, environment=MappingProxyType(dict(repair.environment_before)))
        self.unsaved = self.stale = True
        return repair

    # -- the world -------------------------------------------------------------------------------

    def sensor(self, name: str, data: str | None = None) -> str:
        """A declared sensor id (any case), optionally one that reads ``data``; else the reason."""
        found = next((s for s in self.kb.sensors if s.lower() == name.lower()), None)
        fitting = [s for s, spec in self.kb.sensors.items() if data is None or spec.data == data]
        if found is None:
            raise CommandError(f"unknown sensor {name!r} (sensors: {', '.join(fitting)})")
        if data is not None and self.kb.sensors[found].data != data:
            raise CommandError(f"sensor {found} does not read {_DATA_WORDS[data]} (its data is "
                               f"{self.kb.sensors[found].data!r}; these do: {', '.join(fitting)})")
        return found

    def set_image(self, sensor: str, files: Sequence[str]) -> int:
        """The camera's frames, oldest to newest (the last file is the current image)."""
        sensor = self.sensor(sensor, "image")
        paths = [_absolute(f) for f in files]
        problems = Problems(sensor)
        decoded: dict[Any, Any] = {}  # a file listed many times is decoded once
        frames = [read_image(problems, Path(p), None, sensor, decoded) for p in paths]
        _raise_problems(problems)
        self._change(self.world.with_frames(sensor, [f for f in frames if f is not None], paths))
        return len(paths)

    def set_ranges(self, sensor: str, file: str) -> tuple[int, int]:
        """The range sensor's scans (one per line, one column per transducer)."""
        sensor = self.sensor(sensor, "ranges")
        path = _absolute(file)
        problems = Problems(sensor)
        scans = read_ranges(problems, Path(path), None, sensor)
        _raise_problems(problems)
        assert scans is not None
        self._change(self.world.with_scans(sensor, scans, path,
                                           validity_of(scans, self.kb.sensors[sensor].range)))
        rows, columns = scans.shape
        return int(rows), int(columns)

    def set_values(self, sensor: str, words: Sequence[str]) -> int:
        """The scalar sensor's readings, oldest first (each a number, or nan for no reading)."""
        sensor = self.sensor(sensor, DataKind.SCALAR)
        problems = Problems(sensor)
        readings = read_values(problems, [typed_reading(w) for w in words], None, "readings")
        _raise_problems(problems)
        assert readings is not None
        self._change(self.world.with_values(sensor, readings, "values"))
        return int(readings.size)

    def set_selftest(self, sensor: str, outcome: str) -> str:
        sensor = self.sensor(sensor)
        if outcome.lower() not in SELFTEST_OUTCOMES:
            raise CommandError(f"self-test outcome must be pass or fail, got {outcome!r}")
        self._change(self.world.with_selftest(sensor, outcome.lower()))
        return sensor

    def _change(self, world: World) -> None:
        self.world = world
        self.unsaved = self.stale = True

    # -- saving ----------------------------------------------------------------------------------

    def strategy_plan_id(self, plan: SensingPlan) -> str | None:
        """The id under which a scenario file can name ``plan``: its own, or an equal plan's."""
        strategy = self.kb.strategy
        if strategy.has_plan(plan.id) and strategy.plan(plan.id) == plan:
            return plan.id
        for entry in strategy.entries:
            other = entry.plan
            if (other.percept, other.graph, other.thresholds) == (plan.percept, plan.graph,
                                                                    plan.thresholds):
                return other.id
        return None

    def scenario_document(self, target: Path) -> dict[str, Any]:
        """The last run as a scenario: knowledge, plan, beliefs, world and the result as expect:."""
        record = self.last
        if record is None:
            raise CommandError("nothing to save yet: no run in this session (type beliefs or run)")
        plan_id = self.strategy_plan_id(record.plan)
        if plan_id is None:
            raise CommandError(
                f"run {record.number} started from a repaired plan ({_plan_line(record.plan)}) "
                "that is not in the sensing strategy, and a scenario file names its plan by id: "
                "undo, run, then save")
        folder = Path(os.path.abspath(target)).parent
        doc: dict[str, Any] = {
            "name": f"sfxeh shell session, run {record.number} ({self.origin})",
            "description": "Saved by `sfxeh shell`; `sfxeh run --check` on this file replays the "
                           "run and compares the result with expect:.",
            "knowledge": self._knowledge_reference(folder),
        }
        shipped = load_knowledge(self.kb.root)
        if self.kb.method != shipped.method:
            doc["method"] = self.kb.method
        if self.kb.termination != shipped.termination and not self.kb.paper:
            doc["termination"] = self.kb.termination
        if self.kb.choose != shipped.choose and not self.kb.paper:
            doc["choose"] = self.kb.choose
        doc["plan"] = plan_id
        doc["beliefs"] = {s: list(b.as_tuple()) for s, b in record.beliefs.items()}
        world = world_document(record.world, folder)
        if world:
            doc["world"] = world
        doc["expect"] = expect_document(record.data, same_plan_id=plan_id == record.plan.id)
        return doc

    def _knowledge_reference(self, folder: Path) -> str:
        shipped = builtin_knowledge(self.kb.name)
        if shipped is not None and shipped.resolve() == self.kb.root:
            return self.kb.name
        return relative_or_absolute(str(self.kb.root), folder)

    def save(self, target: str | Path) -> Path:
        """Write the last run as a scenario, atomically, after checking that it replays the same.

        The replay check runs on the temporary file before it replaces ``target``, so a file that
        would not reproduce the session is never written.
        """
        if str(target) == "-":
            raise CommandError("save needs a file name: the saved scenario is replayed from its "
                               "file before it is kept, so it cannot go to stdout")
        path = Path(os.path.expanduser(str(target)))
        if is_directory(path):
            raise CommandError(f"{path} is a directory: give a file name (e.g. {path / 'session.yaml'})")
        try:
            # A link is followed: the scenario's relative data paths are made for its target.
            path = output_target(path)
        except PathError as exc:
            raise CommandError(f"cannot save: {exc}") from None
        doc = self.scenario_document(path)
        text = "# Saved by `sfxeh shell`.  Replay: sfxeh run --check " + path.name + "\n" + \
            yaml.dump(doc, Dumper=_ScenarioDumper, sort_keys=False, default_flow_style=None,
                      allow_unicode=True,
                           width=100)

        def replays(candidate: Path) -> None:
            scenario = load_scenario(candidate)
            data = scenario.run().to_json(str(candidate))
            diffs = compare(scenario.expect, data)
            if diffs:
                raise CommandError("the saved scenario would not replay the run: " + "; ".join(diffs))

        try:
            written = write_text_atomic(path, text, check=replays)
        except PathError as exc:  # the path changed kind since it was checked
            raise CommandError(f"cannot save: {exc}") from None
        except OSError as exc:
            raise CommandError(f"cannot save {path}: {exc.strerror or exc}") from None
        self.unsaved = self.stale   # changes made after the last run are still not in a file
        return written


_DATA_WORDS = {"image": "images", "ranges": "range scans", "scalar": "scalar values"}


#: The longest command line the shell splits (a file name is at most 4,096 bytes on Linux).
MAX_COMMAND_LINE = 65_536
#: Characters of a rejection's reason shown, at most (it quotes what was typed).
MESSAGE_LIMIT = 1000


def quoted(text: str, limit: int = MESSAGE_LIMIT) -> str:
    """``text`` cut to ``limit`` characters, saying how long it was."""
    return text if len(text) <= limit else f"{text[:limit]}...[{len(text):,} characters]"


def _absolute(file: str) -> str:
    return os.path.abspath(os.path.expanduser(file))


def _raise_problems(problems: Problems) -> None:
    if problems.items:
        raise CommandError("; ".join(_problem_text(p) for p in problems.items))


def _problem_text(problem: Problem) -> str:
    return problem.message if problem.line is None else f"{problem.location()}: {problem.message}"


def _repair_summary(data: Mapping[str, Any]) -> str:
    rec = data["recovery"]
    parts = [rec["action"]]
    if rec["removed"]:
        parts.append(f"removed {', '.join(rec['removed'])}")
    if rec["added"]:
        parts.append(f"added {', '.join(rec['added'])}")
    return ", ".join(parts)


# -- readable views --------------------------------------------------------------------------------


def _plan_line(plan: SensingPlan) -> str:
    return f"{plan.id}: " + ", ".join(f"{b.description}/{'+'.join(b.sensors)}" for b in plan.bodies)


def plan_text(session: Session) -> str:
    """The plan in force with its bodies of evidence, current beliefs and the repairs behind it."""
    kb, plan = session.kb, session.plan
    lines = [f"Plan in force: {plan.id} (percept {plan.percept})"]
    if session.repairs:
        last = session.repairs[-1]
        lines.append(f"  repaired by run {last.run} ({last.summary}); undo returns to "
                     f"{_plan_line(last.plan_before)}")
    lines.append("  bodies of evidence:")
    for index, body in enumerate(plan.bodies):
        for sensor in body.sensors:
            current = session.beliefs.get(sensor)
            belief = f"belief {belief_text(current)}" if current else "no belief yet"
            lines.append(f"    {index}. {kb.description_label(body.description)} "
                         f"({kb.label(sensor)}) [{body.description}/{sensor}]  {belief}")
    t = plan.thresholds
    lines.append(f"  thresholds: missing data {t.missing_data:g}, high uncertainty "
                 f"{t.high_uncertainty:g}, high conflict {t.high_conflict:g}")
    if session.world.environment:
        lines.append("  environment: " + ", ".join(f"{k} {v}" for k, v in
                                                   session.world.environment.items()))
    return "\n".join(lines)


def ehks_text(frame: Mapping[str, Any], kb: KnowledgeBase) -> str:
    """The six slots of the EHKS (section 3.2.1) from its JSON form, so both views agree."""
    lines = [f"  failure step: {frame['failure_step']}"]
    for error in frame["errors"]:
        lines.append(f"  error: {error['kind']} on {', '.join(error['sensors'])}")
    lines.append("  bodies of evidence:")
    for body in frame["bodies_of_evidence"]:
        belief = body["belief"]
        values = ("s={:.2f} a={:.2f} d={:.2f}".format(*belief) if belief else "none")
        data = ", ".join(f"{k} {_plain_value(v)}" for k, v in body["data"].items())
        lines.append(f"    {body['index']}. {kb.description_label(body['description'])} "
                     f"({kb.label(body['sensor'])}), type {body['type']}: belief {values}, "
                     f"status {body['status']}")
        if data:
            lines.append(f"       data: {data}")
    lines.append("  environmental pre-conditions:")
    for pre in frame["environmental_preconditions"] or []:
        expected = "; ".join(f"{s} {_plain_value(v)}" for s, v in pre["expected"].items())
        uses = f"; challenge uses {', '.join(pre['uses'])}" if pre["uses"] else ""
        lines.append(f"    {pre['id']} ({pre['attribute']}): expected {expected}; shared by "
                     f"{', '.join(pre['sensors']) or 'no sensor of the plan'}{uses}")
    if not frame["environmental_preconditions"]:
        lines.append("    none")
    lines.append(f"  sensing plan: {frame['plan']}")
    history = ", ".join(f"{h['name']} {h['outcome']}" for h in frame["history"])
    lines.append(f"  history: {history or 'no test run yet in this exception'}")
    return "\n".join(lines)


def _plain_value(value: Any) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_plain_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "x".join(str(v) for v in value) if all(isinstance(v, int) for v in value) \
            else "[" + ", ".join(_plain_value(v) for v in value) + "]"
    return str(value)


# -- consoles ----------------------------------------------------------------------------------------


class Console(Protocol):
    """Where the shell reads answers and writes text.

    ``read`` raises :class:`EOFError` at the end of input (Ctrl-D) and :class:`KeyboardInterrupt`
    on Ctrl-C; ``say`` is for results, ``warn`` for reasons something was rejected.
    """

    interactive: bool

    def read(self, prompt: str, placeholder: str = "") -> str: ...

    def say(self, text: str) -> None: ...

    def warn(self, text: str) -> None: ...


Writer = Callable[[str], None]


class LineConsole:
    """Piped input: one answer per line, no prompts, so a script's output is only the results.

    Rejections go to ``warn`` (the CLI sends it to stderr) with the input line number, which is
    what someone fixing a script needs.
    """

    interactive = False

    def __init__(self, stream: TextIO, say: Writer, warn: Writer) -> None:
        self.stream, self._say, self._warn = stream, say, warn
        self.line = 0

    def read(self, prompt: str, placeholder: str = "") -> str:
        # Bytes decoded with replacement, so a stray binary line is rejected as "not a number"
        # instead of ending the session with a UnicodeDecodeError.
        buffer = getattr(self.stream, "buffer", None)
        if buffer is not None:
            raw = buffer.readline()
            text = raw.decode(getattr(self.stream, "encoding", None) or "utf-8", errors="replace")
        else:
            text = self.stream.readline()
        if not text:
            raise EOFError
        self.line += 1
        return text.rstrip("\r\n")

    def say(self, text: str) -> None:
        self._say(text)

    def warn(self, text: str) -> None:
        self._warn(f"line {self.line}: {text}" if self.line else text)


class PlainConsole:
    """A terminal without prompt_toolkit: ``input()`` (with readline's editing when present)."""

    interactive = True

    def __init__(self, say: Writer, warn: Writer) -> None:
        self._say, self._warn = say, warn
        try:
            import readline  # noqa: F401  (line editing and history for input())
        except ImportError:  # pragma: no cover - Windows without pyreadline
            pass

    def read(self, prompt: str, placeholder: str = "") -> str:
        hint = f"[{placeholder}] " if placeholder else ""
        return input(prompt + hint)

    def say(self, text: str) -> None:
        self._say(text)

    def warn(self, text: str) -> None:
        self._warn(text)


class PromptConsole(PlainConsole):
    """A terminal with prompt_toolkit: line editing, and separate in-memory histories for
    commands and for beliefs (Up at a belief prompt recalls beliefs, not commands).

    Nothing is written to the user's home: the histories last as long as the session.  If
    prompt_toolkit fails while prompting (an unusual terminal), it falls back to ``input()``.
    """

    def __init__(self, say: Writer, warn: Writer) -> None:
        super().__init__(say, warn)
        from prompt_toolkit import PromptSession
        from prompt_toolkit.history import InMemoryHistory

        self.commands: Any = PromptSession(history=InMemoryHistory())
        self.beliefs: Any = PromptSession(history=InMemoryHistory())
        self.questions: Any = PromptSession(history=InMemoryHistory())  # y/n: kept apart
        self.broken = False

    def read(self, prompt: str, placeholder: str = "") -> str:
        if self.broken:
            return super().read(prompt, placeholder)
        session = (self.commands if prompt == PROMPT else
                   self.beliefs if prompt.startswith(BELIEF_PROMPT) else self.questions)
        hint: Any = [("fg:ansibrightblack", placeholder)] if placeholder else ""
        try:
            return str(session.prompt(prompt, placeholder=hint))
        except (EOFError, KeyboardInterrupt):
            raise
        except Exception as exc:  # the terminal cannot be driven: keep going without editing
            log.debug("prompt_toolkit failed", exc_info=True)
            self.broken = True
            self.warn(f"line editing stopped working ({type(exc).__name__}: {exc}); "
                      "using plain input")
            return super().read(prompt, placeholder)


def open_console(interactive: bool, stream: TextIO, say: Writer, warn: Writer) -> Console:
    """The console for this stdin: lines when piped; prompt_toolkit, else input(), on a terminal."""
    if not interactive:
        return LineConsole(stream, say, warn)
    try:
        return PromptConsole(say, warn)
    except Exception as exc:
        log.debug("prompt_toolkit did not start", exc_info=True)
        warn(f"line editing unavailable ({type(exc).__name__}: {exc}); using plain input")
        return PlainConsole(say, warn)


# -- the shell ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Command:
    name: str
    usage: str
    help: str
    run: Callable[[list[str]], None]
    arity: tuple[int, int | None]


def method_in_force(method: str) -> str:
    """The line that says, before the first prompt, which method handles the runs."""
    if method == "paper":
        return ("Method: paper (the paper's SFX-EH exactly, as its simulator ran it; sfxeh shell "
                "--method sfxeh for sfxeh's extensions)")
    return ("Method: sfxeh (the paper's method with sfxeh's extensions; sfxeh shell --method "
            "paper for the paper's exactly)")


class Shell:
    """Reads answers and commands from a console and acts on a session.

    :meth:`loop` returns the exit status for the CLI: 0, or 2 when a piped script had a line
    rejected (scripts should fail loudly; at a terminal the person saw the reason and retried).
    """

    def __init__(self, session: Session, console: Console) -> None:
        self.session, self.console = session, console
        self.status = 0
        self.quitting = False
        self.commands = {c.name: c for c in self._table()}

    def _table(self) -> list[Command]:
        return [
            Command("beliefs", "beliefs", "enter the beliefs again (Enter keeps one), then run",
                    lambda a: self.enter_beliefs(), (0, 0)),
            Command("run", "run", "run again with the current beliefs and world",
                    lambda a: self.run_once(), (0, 0)),
            Command("image", "image SENSOR FILE [FILE...]",
                    "set a camera's current image (several files: frames, oldest first)",
                    self._image, (2, None)),
            Command("ranges", "ranges SENSOR FILE", "set a range sensor's scans (CSV)",
                    self._ranges, (2, 2)),
            Command("values", "values SENSOR NUMBER [NUMBER...]",
                    "set a scalar sensor's readings, oldest first (nan: no reading)",
                    self._values, (2, None)),
            Command("selftest", "selftest SENSOR pass|fail", "set a sensor's on-board self-test",
                    self._selftest, (2, 2)),
            Command("plan", "plan", "show the plan in force", lambda a: self._plan(), (0, 0)),
            Command("ehks", "ehks [json]", "show the last EHKS as text, or as JSON",
                    self._ehks, (0, 1)),
            Command("trace", "trace", "the last run's trace as JSON", lambda a: self._trace(),
                    (0, 0)),
            Command("style", "style [sfxeh|paper]",
                    "show runs as sfxeh's account or as the paper's simulator printed them",
                    self._style, (0, 1)),
            Command("undo", "undo", "undo the last repair: back to the plan before it",
                    lambda a: self._undo(), (0, 0)),
            Command("save", "save FILE", "save the last run as a scenario for sfxeh run (a link: its target)",
                    self._save, (1, 1)),
            Command("help", "help [COMMAND]", "this list, or one command's use", self._help,
                    (0, 1)),
            Command("quit", "quit", "leave the shell (also exit, or Ctrl-D)",
                    lambda a: self._quit(), (0, 0)),
            Command("exit", "exit", "leave the shell", lambda a: self._quit(), (0, 0)),
        ]

    # -- the loop ----------------------------------------------------------------------------------

    def loop(self) -> int:
        """Ask for the beliefs and run, as the paper's simulator did; then take commands."""
        if self.console.interactive:
            self.console.say(f"sfxeh shell: {self.session.origin}, plan {self.session.plan.id}.\n"
                             f"{method_in_force(self.session.kb.method)}\n"
                             "Enter each belief as support against dontknow (e.g. 1 0 0); "
                             "type help for the commands.")
        self._guard(self.enter_beliefs)
        while not self.quitting:
            try:
                line = self.console.read(PROMPT)
            except KeyboardInterrupt:
                continue
            except EOFError:
                self._request_quit()
                continue
            self._guard(lambda: self.execute(line))
        return self.status

    def _guard(self, action: Callable[[], None]) -> None:
        """Run one entry or command so that nothing typed can end the session by accident."""
        try:
            action()
        except KeyboardInterrupt:
            self.console.say("cancelled")
        except EOFError:
            self._request_quit()
        except InputError as exc:
            self._reject(str(exc))
        except Exception as exc:  # a bug must not lose the session's work
            log.debug("shell command failed", exc_info=True)
            self.console.warn(f"internal error ({type(exc).__name__}: {exc}); the session "
                              "continues (sfxeh -vv shell shows the traceback)")
            self.status = max(self.status, 1)

    def _reject(self, reason: str) -> None:
        self.console.warn(quoted(reason))
        if not self.console.interactive:
            self.status = max(self.status, 2)

    def _confirm(self, question: str) -> bool:
        try:
            answer = self.console.read(question)
        except KeyboardInterrupt:
            return False
        except EOFError:
            return True
        return answer.strip().lower() in ("y", "yes")

    def _request_quit(self) -> None:
        if self.console.interactive and self.session.unsaved:
            if not self._confirm(CONFIRM_QUIT):
                self.console.say("not quitting (save FILE keeps the session)")
                return
        self.quitting = True

    def _quit(self) -> None:
        self.quitting = True

    # -- commands ------------------------------------------------------------------------------------

    def execute(self, line: str) -> None:
        """One command line; raises :class:`CommandError` with the reason when it cannot be done.

        A line longer than MAX_COMMAND_LINE characters is refused before it is split (splitting
        takes time growing with the square of a word's length: a megabyte-long ``save`` name
        took 21 s)."""
        if len(line) > MAX_COMMAND_LINE:
            raise CommandError(f"a command line is at most {MAX_COMMAND_LINE:,} characters; this "
                               f"one has {len(line):,}")
        try:
            words = shlex.split(line, comments=True)
        except ValueError as exc:
            raise CommandError(f"cannot read the command: {exc}") from None
        if not words:
            return
        name, args = words[0].lower(), words[1:]
        command = self.commands.get(name)
        if command is None:
            raise CommandError(f"unknown command {words[0]!r}; type help for the commands")
        low, high = command.arity
        if len(args) < low or (high is not None and len(args) > high):
            raise CommandError(f"usage: {command.usage}")
        command.run(args)

    def enter_beliefs(self) -> None:
        """Ask for each body of evidence's belief until it is valid, then run.

        Ctrl-C abandons the whole entry (the beliefs stay as they were); nothing is changed until
        every belief has been given.
        """
        entered: dict[str, Belief] = {}
        for sensor, label in self.session.entries():
            current = self.session.beliefs.get(sensor)
            while True:
                try:
                    text = self.console.read(f"{BELIEF_PROMPT}{label}: ",
                                             belief_text(current) if current else "")
                except EOFError:
                    if not self.console.interactive:
                        self._reject(f"input ended before the belief for {label}")
                    raise
                belief = self._belief(text, label, current)
                if belief is not None:
                    entered[sensor] = belief
                    self._echo(label, belief)
                    break
        self.session.set_beliefs(entered)
        self.run_once()

    def _echo(self, label: str, belief: Belief) -> None:
        """In the paper's style the entry reads as Figure 5a: the prompt (written here when the
        console shows none) and the belief as the simulator took it."""
        if self.session.style != "paper":
            return
        if not self.console.interactive:
            self.console.say(f"{BELIEF_PROMPT}{label}:")
        self.console.say(belief_entry(belief.as_tuple()))

    def _belief(self, text: str, label: str, current: Belief | None) -> Belief | None:
        answer = text.split("#", 1)[0].strip()
        if answer in ("?", "help"):
            self.console.say(BELIEF_HELP)
            return None
        if not answer:
            if current is not None:
                return current
            self._reject(f"rejected: no belief for {label}: {_EXAMPLE}")
            return None
        try:
            return Belief.of(parse_belief(answer), label)
        except InputError as exc:
            hint = f"; {_EXAMPLE}" if isinstance(exc, CommandError) else ""
            self._reject(f"rejected: {exc}{hint}")
            return None

    def run_once(self) -> None:
        record = self.session.run()
        self.console.say(render(record.data, self.session.kb, self.session.style))
        result = record.result
        if result.final_plan != record.plan:
            self.console.say(f"The plan in force is now {_plan_line(self.session.plan)}"
                             f" (undo returns to {record.plan.id} as it was).")
            lacking = [label for sensor, label in self.session.entries()
                       if sensor not in self.session.beliefs]
            if lacking:
                self.console.say(f"It needs beliefs for {', '.join(lacking)}: type beliefs.")
        self.console.say("")

    def _image(self, args: list[str]) -> None:
        sensor = self.session.sensor(args[0], "image")
        count = self.session.set_image(sensor, args[1:])
        frames = "frame" if count == 1 else "frames"
        self.console.say(f"{sensor}: {count} {frames}, current image {_absolute(args[-1])}; "
                         "type run to run again")

    def _ranges(self, args: list[str]) -> None:
        sensor = self.session.sensor(args[0], "ranges")
        rows, columns = self.session.set_ranges(sensor, args[1])
        self.console.say(f"{sensor}: {rows} scan(s) of {columns} transducers from "
                         f"{_absolute(args[1])}; type run to run again")

    def _values(self, args: list[str]) -> None:
        sensor = self.session.sensor(args[0], DataKind.SCALAR)
        count = self.session.set_values(sensor, args[1:])
        self.console.say(f"{sensor}: {count} reading{'' if count == 1 else 's'}, current "
                         f"{args[-1]}; type run to run again")

    def _selftest(self, args: list[str]) -> None:
        sensor = self.session.set_selftest(args[0], args[1])
        self.console.say(f"{sensor}: self-test {args[1].lower()}; type run to run again")

    def _style(self, args: list[str]) -> None:
        if args:
            self.session.set_style(args[0].lower())
        self.console.say(f"style {self.session.style}: runs are shown as "
                         + ("the paper's simulator printed them (Figures 5-6)"
                            if self.session.style == "paper" else "sfxeh's account"))

    def _plan(self) -> None:
        self.console.say(plan_text(self.session))

    def _last(self) -> RunRecord:
        record = self.session.last
        if record is None:
            raise CommandError("no run yet in this session (type beliefs or run)")
        return record

    def _ehks(self, args: list[str]) -> None:
        if args and args[0].lower() != "json":
            raise CommandError("usage: ehks [json]")
        record = self._last()
        rounds = record.result.rounds
        if not rounds:
            raise CommandError(f"run {record.number} had no failure, so no EHKS was built")
        frame = rounds[-1].ehks.as_dict()
        if args:
            self.console.say(json.dumps(frame, indent=2, default=str))
        else:
            self.console.say(f"EHKS of run {record.number}, round {len(rounds)} of {len(rounds)}")
            self.console.say(ehks_text(frame, self.session.kb))

    def _trace(self) -> None:
        record = self._last()
        data = record.data
        trace = data.get("trace") or data["rounds"]
        if not trace:
            raise CommandError(f"run {record.number} had no failure, so there is no trace")
        self.console.say(json.dumps(trace, indent=2, default=str))

    def _undo(self) -> None:
        repair = self.session.undo()
        self.console.say(f"undid the repair of run {repair.run} ({repair.summary}); the plan in "
                         f"force is {_plan_line(self.session.plan)} (type run)")

    def _save(self, args: list[str]) -> None:
        record = self._last()
        path = Path(os.path.expanduser(args[0]))
        if self.console.interactive and is_regular_file(path) \
                and not self._confirm(CONFIRM_OVERWRITE.format(path=path)):
            self.console.say("not saved")
            return
        written = self.session.save(path)
        note = ""
        if self.session.stale:
            note = ("; the plan or world changed after that run and is not in the file (type run, "
                    "then save, to keep it)")
        self.console.say(f"saved run {record.number} to {written}; sfxeh run --check {written} "
                         f"replays it{note}")

    def _help(self, args: list[str]) -> None:
        if args:
            command = self.commands.get(args[0].lower())
            if command is None:
                raise CommandError(f"unknown command {args[0]!r}; type help for the commands")
            self.console.say(f"{command.usage}\n  {command.help}")
            return
        width = max(len(c.usage) for c in self.commands.values())
        lines = ["Commands:"]
        lines += [f"  {c.usage.ljust(width)}  {c.help}" for c in self.commands.values()
                  if c.name != "exit"]
        lines.append("Ctrl-C cancels the current entry; Ctrl-D quits.  " + BELIEF_HELP)
        self.console.say("\n".join(lines))


__all__ = [
    "BELIEF_HELP", "CommandError", "Console", "LineConsole", "PlainConsole", "PromptConsole",
    "RunRecord", "Session", "Shell", "belief_text", "ehks_text", "open_console", "parse_belief",
    "plan_text",
]
