"""Scenario files: the unit users run and share (a YAML file; every key is in the README).

Loading validates everything and reads the world data (images with OpenCV, range scans as CSV)
before anything runs, so a bad scenario is an :class:`~sfxeh.common.errors.ScenarioError` naming
``file:line`` and never a half-run.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np


from ..fusion.belief import Belief
from ..common.errors import (BeliefError, InputError, KnowledgeError, Problem, Problems,
                             ScenarioError)
from .extraction import ExtractedBelief, extract_beliefs, has_data
from ..knowledge import (CHOICES, METHODS, TERMINATIONS, KnowledgeBase, Topic, with_choice,
                         with_method, with_termination,
                        knowledge_folder_problem, load_knowledge, resolve_knowledge_path)
from ..fusion.plan import SensingPlan
from ..common.located import Located, load_yaml, plain
from ..fusion.strategy import PRECONDITION_STATES
from ..fusion.validity import validity_of
from ..fusion.vocabulary import DataKind
from ..fusion.world import World
from .expectation import check_expect
from .worlddata import (ImageCache, read_history, read_image, read_ranges, read_values,
                        typed_reading)

if TYPE_CHECKING:
    from ..handling.handler import ExceptionHandler, Result

TOP_KEYS = ("name", "description", "knowledge", "plan", "beliefs", "world", "expect",
            "termination", "choose", "method", "topics", "rate")
#: The keys ``sfxeh replay`` reads; ``beliefs``, ``world`` and ``expect`` are ``sfxeh run``'s.
REPLAY_KEYS = ("name", "description", "knowledge", "plan", "termination", "choose", "method",
               "topics", "rate")
WORLD_KEYS = ("images", "ranges", "values", "history", "selftest", "environment", "available")
SELFTEST_OUTCOMES = ("pass", "fail")


@dataclass(frozen=True)
class Scenario:
    path: Path
    name: str
    kb: KnowledgeBase
    plan: SensingPlan
    beliefs: Mapping[str, Belief]
    world: World
    expect: Mapping[str, Any] | None
    raw: Mapping[str, Any] = field(default_factory=dict)
    #: Beliefs computed from world data by the knowledge base's extractors (hand-entered win).
    extracted: Mapping[str, ExtractedBelief] = field(default_factory=dict)
    #: For ``sfxeh replay``: per sensor its topic in a robot log (over the knowledge base's
    #: ``topic:``), and cycles per second (over the knowledge base's ``rate``).
    topics: Mapping[str, Topic] = field(default_factory=dict)
    rate: float | None = None

    def beliefs_json(self) -> dict[str, Any]:
        """Each belief with where it came from, for the JSON result and the account."""
        out: dict[str, Any] = {}
        for sensor, belief in self.beliefs.items():
            if sensor in self.extracted:
                out[sensor] = self.extracted[sensor].as_dict()
            else:
                out[sensor] = {"belief": list(belief.as_tuple()), "source": "entered"}
        return out

    def run(self, handler: ExceptionHandler | None = None) -> Result:
        from ..handling.handler import ExceptionHandler  # the engine: only when a scenario runs

        handler = handler or ExceptionHandler(self.kb)
        return handler.handle(self.plan, self.beliefs, self.world)


#: A folder holding one of these files is a knowledge base, not a folder of scenarios.
KNOWLEDGE_MARKERS = ("strategy.yaml", "sensors.yaml")
#: Folders of this name hold a scenario's world data (and knowledge bases of its own).
DATA_FOLDER = "data"


def is_knowledge_folder(folder: Path) -> bool:
    """Whether ``folder`` holds a knowledge base (its YAML files are no scenarios)."""
    return any((folder / name).is_file() for name in KNOWLEDGE_MARKERS)


def scenario_files(folder: Path) -> list[Path]:
    """The scenarios of a folder and its subfolders: every ``*.yaml`` file, in sorted order,
    except those in a knowledge-base folder (:data:`KNOWLEDGE_MARKERS`) or a folder named
    ``data`` below ``folder`` and everything under them, and hidden files and folders (a name
    starting with ``.``).  Folders reached through a symbolic link are not entered."""
    found: list[Path] = []
    for top, folders, files in os.walk(folder):
        here = Path(top)
        if is_knowledge_folder(here):
            folders[:] = []
            continue
        folders[:] = [name for name in folders
                      if not name.startswith(".") and name != DATA_FOLDER]
        found.extend(here / name for name in files
                     if name.endswith(".yaml") and not name.startswith("."))
    return sorted(found)


def load_scenario(path: str | Path, method: str | None = None, extract: bool = True, *,
                  parsed: Located | None = None, kb: KnowledgeBase | None = None) -> Scenario:
    """Load, validate and read the world of a scenario; ``method`` (the command line's) overrides
    the scenario's and the knowledge base's.  ``extract=False`` validates the same but leaves the
    beliefs the extractors would compute out (no sensor-module function is called: ``check``).
    A caller that has read the file already passes its mapping as ``parsed``, and the knowledge
    base it names, loaded, as ``kb``: neither is read nor validated again."""
    path = Path(path)
    label = str(path)
    data, out, kb, plan, topics, rate = _header(path, method, parsed, kb)
    beliefs = _beliefs(out, data, kb, plan)
    world = _world(out, data, kb, path.parent)
    extracted: dict[str, ExtractedBelief] = {}
    # Report a plan sensor with neither a belief nor an extractor and data even when other
    # problems stop the extractors from running, so one run lists every mistake.
    entered = set(data["beliefs"]) if isinstance(data.get("beliefs"), dict) else set()
    if not out.items and extract:
        extracted = extract_beliefs(kb, world, [s for s in kb.sensors if s not in beliefs])
        beliefs.update({s: e.belief for s, e in extracted.items()})
    extractable = {s for s in plan.sensors
                   if kb.sensors[s].extractor_function is not None and has_data(world, s)}
    missing = [s for s in plan.sensors
               if s not in entered and s not in extracted and s not in extractable]
    if missing:
        out.add(data.line_of("beliefs") if "beliefs" in data else data.line,
                f"no belief for sensor(s) {', '.join(missing)} of plan {plan.id!r}: give "
                "beliefs, or world data for sensors whose knowledge base declares an extractor"
                + (" (a scenario of topics: alone is for sfxeh replay LOG SCENARIO)"
                   if "topics" in data and "beliefs" not in data and "world" not in data else ""))
    expect = data.get("expect")
    if expect is not None and not isinstance(expect, dict):
        out.add(data.line_of("expect"), "expect must be a mapping (what the JSON result must "
                "hold: the keys it gives, lists compared as README's \"Scenario files\" says)")
    elif expect is not None:
        out.items.extend(check_expect(expect, label, kb))
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        out.add(data.line_of("name"), "name must be a string")
        name = path.stem
    if out.items:
        raise ScenarioError(out.items)
    return Scenario(path, name, kb, plan, MappingProxyType(beliefs), world,
                    plain(expect) if expect is not None else None, plain(data),
                    MappingProxyType(extracted), MappingProxyType(topics), rate)


def load_replay_scenario(path: str | Path, method: str | None = None) -> Scenario:
    """A scenario for ``sfxeh replay``: its knowledge base (with ``method``, ``termination``,
    ``choose`` applied, ``method`` the command line's over them), plan, ``topics`` and ``rate``,
    validated as :func:`load_scenario` validates them; ``beliefs``, ``world`` and ``expect`` (what
    ``sfxeh run`` reads) are not read, so the beliefs and world are empty."""
    path = Path(path)
    data, out, kb, plan, topics, rate = _header(path, method)
    if out.items:
        raise ScenarioError(out.items)
    name = data.get("name", path.stem)
    return Scenario(path, name if isinstance(name, str) else path.stem, kb, plan,
                    MappingProxyType({}), World(), None, plain(data), MappingProxyType({}),
                    MappingProxyType(topics), rate)


def _header(path: Path, method: str | None, parsed: Located | None = None,
            kb: KnowledgeBase | None = None
            ) -> tuple[Located, Problems, KnowledgeBase, SensingPlan, dict[str, Topic],
                       float | None]:
    """What every scenario gives: its keys checked, its knowledge base with the scenario's
    overrides, its plan, and the replay's topics and rate (problems so far in the second item).
    ``parsed`` and ``kb``: the file's mapping and its knowledge base, when the caller has them."""
    label = str(path)
    if parsed is not None:
        data: Any = parsed
    else:
        data, problems = load_yaml(path, label)
        if data is None or problems:
            raise ScenarioError(problems or [Problem(label, None, "empty scenario file")])
    if not isinstance(data, Located):
        raise ScenarioError([Problem(label, None, "a scenario must be a mapping of keys")])
    out = Problems(label)
    for key in data:
        if key not in TOP_KEYS:
            out.add(data.line_of(key), f"unknown key {key!r} (allowed: {', '.join(TOP_KEYS)})")
    for key in ("knowledge",):
        if key not in data:
            out.add(data.line, f"missing required key {key!r}")
    if out.items:
        raise ScenarioError(out.items)

    knowledge = data["knowledge"]
    if not isinstance(knowledge, str):
        raise ScenarioError([Problem(label, data.line_of("knowledge"),
                                     "knowledge must be a knowledge base name or a folder path")])
    if kb is None:
        kb = _knowledge_of(label, data, path)

    # Scenario keys that override a knowledge-base setting: (key, allowed values, how to apply).
    for key, allowed, override in (("method", METHODS, with_method),
                                   ("termination", TERMINATIONS, with_termination),
                                   ("choose", CHOICES, with_choice)):
        if key in data:
            value = data[key]
            if value not in allowed:
                out.add(data.line_of(key),
                        f"{key} must be one of {', '.join(allowed)}, got {value!r}")
            else:
                kb = override(kb, value)
    if data.get("method") == "paper":
        for key in ("termination", "choose"):
            if key in data:
                out.add(data.line_of(key), f"{key} does not combine with method paper: the "
                        "paper's method stops at the first confirmed environmental change and "
                        "applies each recovery case's first scheme as written (use method sfxeh "
                        f"to set {key})")
    if method is not None:
        if method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
        kb = with_method(kb, method)

    plan_id = data.get("plan", kb.strategy.initial)
    if not isinstance(plan_id, str) or not kb.strategy.has_plan(plan_id):
        out.add(data.line_of("plan"), f"plan {plan_id!r} is not in the sensing strategy of "
                f"{kb.name} (plans: {', '.join(kb.strategy.plan_ids)})")
        raise ScenarioError(out.items)
    plan = kb.strategy.plan(plan_id)

    topics = _topics(out, data, kb, path)
    rate = _rate(out, data)
    return data, out, kb, plan, topics, rate


def _topics(out: Problems, data: Located, kb: KnowledgeBase, path: Path) -> dict[str, Topic]:
    """``topics:``: per sensor, what sensors.yaml's ``topic:`` may say (transforms resolved in
    the knowledge base's sensor modules), each problem at its line."""
    from ..knowledge.sensors import SensorsFile
    from ..sensing import sensor_roots

    if "topics" not in data:
        return {}
    raw = data["topics"]
    if not isinstance(raw, Located):
        out.add(data.line_of("topics"), "topics must map sensor ids to a topic, a list of Range "
                "topics, or {name: ..., transform: ...} (as sensors.yaml's topic:)")
        return {}
    loader = SensorsFile(path.parent)
    loader.roots = sensor_roots(kb.root)
    topics: dict[str, Topic] = {}
    for sensor, value in raw.items():
        line = raw.line_of(sensor)
        if not _known(out, kb, sensor, line, "topics"):
            continue
        topic = loader.topic_value(path.name, value, line, f"topics: {sensor}",
                                   kb.sensors[sensor].data)
        if topic is not None:
            topics[sensor] = topic
    out.items.extend(loader.problems)
    return topics


def _rate(out: Problems, data: Located) -> float | None:
    if "rate" not in data:
        return None
    value = data["rate"]
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or not 0 < value <= 1000:
        out.add(data.line_of("rate"), f"rate must be a number of cycles per second above 0 and "
                f"at most 1000, got {value!r}")
        return None
    return float(value)


def _knowledge_of(label: str, data: Located, path: Path) -> KnowledgeBase:
    """The knowledge base the scenario's ``knowledge:`` names, loaded and validated."""
    knowledge = data["knowledge"]
    kb_path = resolve_knowledge_path(knowledge, path.parent)
    missing = knowledge_folder_problem(knowledge, kb_path)
    if missing is not None:
        raise ScenarioError([Problem(label, data.line_of("knowledge"), missing)])
    try:
        return load_knowledge(kb_path)
    except KnowledgeError as exc:
        raise ScenarioError([Problem(label, data.line_of("knowledge"),
                                     f"knowledge base {knowledge!r} fails check:")]
                            + list(p for p in exc.problems if p.severity == "error")) from None


def _beliefs(out: Problems, data: Located, kb: KnowledgeBase, plan: SensingPlan
             ) -> dict[str, Belief]:
    beliefs: dict[str, Belief] = {}
    if "beliefs" not in data:
        return beliefs
    raw = data["beliefs"]
    if not isinstance(raw, Located):
        out.add(data.line_of("beliefs"), "beliefs must map sensor ids to [support, against, dontknow]")
        return beliefs
    for sensor, value in raw.items():
        line = raw.line_of(sensor)
        if sensor not in kb.sensors:
            out.add(line, f"sensor {sensor!r} in beliefs is not declared in "
                    f"{kb.root / 'sensors.yaml'}")
            continue
        if isinstance(value, dict):
            extra = set(value) - {"support", "against", "dontknow"}
            if extra:
                out.add(line, f"belief for {sensor}: unknown key(s) {sorted(extra)}")
                continue
            value = [value.get("support"), value.get("against"), value.get("dontknow")]
        try:
            beliefs[sensor] = Belief.of(value, sensor)
        except BeliefError as exc:
            out.add(line, str(exc))
    return beliefs


def _world(out: Problems, data: Located, kb: KnowledgeBase, base: Path) -> World:
    raw = data.get("world")
    if raw is None:
        return World()
    if not isinstance(raw, Located):
        out.add(data.line_of("world"), "world must be a mapping")
        return World()
    for key in raw:
        if key not in WORLD_KEYS:
            out.add(raw.line_of(key), f"world: unknown key {key!r} (allowed: {', '.join(WORLD_KEYS)})")
    world = World()
    decoded: ImageCache = {}
    images = _table(out, raw, "images")
    for sensor, value in images.items():
        line = images.line_of(sensor)
        if not _reads(out, kb, sensor, "image", line, "world.images"):
            continue
        paths = value if isinstance(value, list) else [value]
        frames = []
        for item in paths:
            if not isinstance(item, str):
                out.add(line, f"world.images.{sensor}: expected a file path, got {item!r}")
                continue
            frame = read_image(out, base / item, line, sensor, decoded)
            if frame is not None:
                frames.append(frame)
        if frames and len(frames) == len(paths):
            world = world.with_frames(sensor, frames, [str(base / p) for p in paths])
    ranges = _table(out, raw, "ranges")
    for sensor, value in ranges.items():
        line = ranges.line_of(sensor)
        if not _reads(out, kb, sensor, "ranges", line, "world.ranges"):
            continue
        if not isinstance(value, str):
            out.add(line, f"world.ranges.{sensor}: expected a file path, got {value!r}")
            continue
        scans = read_ranges(out, base / value, line, sensor)
        if scans is not None:
            world = world.with_scans(sensor, scans, str(base / value),
                                     validity_of(scans, kb.sensors[sensor].range))
    values = _table(out, raw, "values")
    for sensor, value in values.items():
        line = values.line_of(sensor)
        if not _reads(out, kb, sensor, DataKind.SCALAR, line, "world.values"):
            continue
        readings = read_values(out, value, line, f"world.values.{sensor}")
        if readings is not None:
            world = world.with_values(sensor, readings, "world.values")
    history = _table(out, raw, "history")
    for sensor, value in history.items():
        line = history.line_of(sensor)
        if not _known(out, kb, sensor, line, "world.history"):
            continue
        past = read_history(out, kb, sensor, value, line, base, decoded)
        current = world.scans.get(sensor)
        if past is not None and past.scans is not None and current is not None \
                and past.scans.shape[1] != current.shape[1]:
            out.add(line, f"world.history.{sensor}: scans of {past.scans.shape[1]} transducers, "
                    f"the sensor's world.ranges has {current.shape[1]}")
        elif past is not None and past.values is not None:
            world = world.with_history(sensor, past, "world.history")
        elif past is not None:
            files = [value] if isinstance(value, str) else list(value)
            world = world.with_history(sensor, past, [str(base / f) for f in files])
    selftest = _table(out, raw, "selftest")
    for sensor, value in selftest.items():
        line = selftest.line_of(sensor)
        if not _known(out, kb, sensor, line, "world.selftest"):
            continue
        if value not in SELFTEST_OUTCOMES:
            out.add(line, f"world.selftest.{sensor}: must be pass or fail, got {value!r}")
            continue
        world = world.with_selftest(sensor, value)
    environment = _table(out, raw, "environment")
    env: dict[str, str] = {}
    for key, value in environment.items():
        line = environment.line_of(key)
        if key not in kb.preconditions:
            out.add(line, f"pre-condition {key!r} in world.environment is not declared in "
                    f"{kb.root / 'preconditions.yaml'}")
        elif value not in PRECONDITION_STATES:
            out.add(line, f"world.environment.{key}: must be ok or violated, got {value!r}")
        else:
            env[key] = value
    world = world.with_environment(env)
    if "available" in raw:
        available = raw["available"]
        if not isinstance(available, list) or not all(isinstance(s, str) for s in available):
            out.add(raw.line_of("available"), "world.available must be a list of sensor ids")
        else:
            for sensor in available:
                _known(out, kb, sensor, raw.line_of("available"), "world.available")
            world = replace(world, available=frozenset(available))
    return world



def world_from_files(kb: KnowledgeBase, images: Mapping[str, list[Path]] | None = None,
                     ranges: Mapping[str, Path] | None = None,
                     selftest: Mapping[str, str] | None = None, world: World | None = None,
                     labels: Mapping[str, str] | None = None,
                     values: Mapping[str, list[str]] | None = None) -> World:
    """``world`` (default: an empty one) with the frames, range scans and self-test outcomes
    read from the given files, and scalar readings from the given words (each a number, or
    ``nan``, ``inf``, ``-inf``, oldest first), as a scenario's ``world:`` reads them
    (``sfxeh try``).

    Each problem names ``labels[kind + "." + sensor]`` (default ``world.images.SENSOR``...) as
    its file; any problem raises :class:`ScenarioError` listing them all, and nothing is kept.
    """
    world = world or World()
    labels = labels or {}
    problems: list[Problem] = []
    decoded: ImageCache = {}
    wanted = (("images", "image", images or {}), ("ranges", "ranges", ranges or {}),
              ("values", DataKind.SCALAR, values or {}), ("selftest", None, selftest or {}))
    for key, data, table in wanted:
        for sensor, value in table.items():
            out = Problems(labels.get(f"{key}.{sensor}", f"world.{key}.{sensor}"))
            if not _reads(out, kb, sensor, data, None):  # the problem's file names the entry
                pass
            elif key == "images":
                frames = [read_image(out, Path(p), None, sensor, decoded) for p in value]
                if not out.items:
                    world = world.with_frames(sensor, frames, [str(p) for p in value])
            elif key == "ranges":
                scans = read_ranges(out, Path(value), None, sensor)
                if scans is not None and not out.items:
                    world = world.with_scans(sensor, scans, str(value),
                                             validity_of(scans, kb.sensors[sensor].range))
            elif key == "values":
                readings = read_values(out, [typed_reading(v) for v in value], None, "readings")
                if readings is not None and not out.items:
                    world = world.with_values(sensor, readings, "values")
            elif value not in SELFTEST_OUTCOMES:
                out.add(None, f"self-test outcome must be pass or fail, got {value!r}")
            else:
                world = world.with_selftest(sensor, value)
            problems.extend(out.items)
    if problems:
        raise ScenarioError(problems)
    return world


def _table(out: Problems, raw: Located, key: str) -> Located:
    value = raw.get(key)
    if value is None:
        empty = Located()
        empty.key_lines = {}
        return empty
    if not isinstance(value, Located):
        out.add(raw.line_of(key), f"world.{key} must be a mapping of sensor ids")
        empty = Located()
        empty.key_lines = {}
        return empty
    return value


def _known(out: Problems, kb: KnowledgeBase, sensor: str, line: int | None, where: str = ""
           ) -> bool:
    if sensor in kb.sensors:
        return True
    place = f" in {where}" if where else ""
    out.add(line, f"sensor {sensor!r}{place} is not declared in {kb.root / 'sensors.yaml'}")
    return False


def _reads(out: Problems, kb: KnowledgeBase, sensor: str, data: str | None, line: int | None,
           where: str = "") -> bool:
    """Whether ``sensor`` is declared and reads ``data`` (``image``, ``ranges`` or ``scalar``;
    None: any),
    for a world's entry of its data: a scenario's ``world:`` and ``sfxeh try``'s files alike."""
    if not _known(out, kb, sensor, line, where):
        return False
    if data is not None and kb.sensors[sensor].data != data:
        words = {"image": "images", "ranges": "range scans", "scalar": "scalar values"}
        out.add(line, f"sensor {sensor!r} does not read {words.get(data, data)} (its data is "
                f"{kb.sensors[sensor].data!r})")
        return False
    return True


#: Default pixel limit of one image (width x height): above the largest camera sensors in use
#: (45-50 megapixels), far below what a decompression bomb claims.  $SFXEH_MAX_IMAGE_PIXELS
#: overrides it.



# -- the scenario format's writer (a shell session saved as a scenario) -------------------------


def relative_or_absolute(path: str, folder: Path) -> str:
    """Relative to the saved file when the data lives beside or below it (so the two travel
    together), absolute otherwise (so the saved file can move on its own)."""
    absolute = Path(os.path.abspath(path))
    try:
        return absolute.relative_to(folder).as_posix()
    except ValueError:
        return str(absolute)


def world_document(world: World, folder: Path) -> dict[str, Any]:
    """A world as a scenario file's ``world:`` block: each file named relative to ``folder`` where
    it lies beside or below it; a world whose data came from no file cannot be written."""
    out: dict[str, Any] = {}
    images: dict[str, Any] = {}
    for sensor in world.frames:
        source = world.sources.get(f"images.{sensor}")
        files = list(source) if isinstance(source, (list, tuple)) else [source]
        if source is None or any(not isinstance(f, str) for f in files):
            raise InputError(f"the frames of {sensor} came from no file, so they cannot be saved")
        paths = [relative_or_absolute(f, folder) for f in files]
        images[sensor] = paths[0] if len(paths) == 1 else paths
    ranges: dict[str, str] = {}
    for sensor in world.scans:
        source = world.sources.get(f"ranges.{sensor}")
        if not isinstance(source, str):
            raise InputError(f"the scans of {sensor} came from no file, so they cannot be saved")
        ranges[sensor] = relative_or_absolute(source, folder)
    values = {sensor: _numbers(array) for sensor, array in world.values.items()}
    history: dict[str, list[Any]] = {}
    for sensor in world.history:
        if world.history[sensor].values is not None:
            history[sensor] = _numbers(world.history[sensor].values)
            continue
        source = world.sources.get(f"history.{sensor}")
        files = list(source) if isinstance(source, (list, tuple)) else [source]
        if source is None or any(not isinstance(f, str) for f in files):
            raise InputError(f"the history of {sensor} came from no file, so it cannot be saved")
        history[sensor] = [relative_or_absolute(f, folder) for f in files]
    if images:
        out["images"] = images
    if ranges:
        out["ranges"] = ranges
    if values:
        out["values"] = values
    if history:
        out["history"] = history
    if world.selftest:
        out["selftest"] = dict(world.selftest)
    if world.environment:
        out["environment"] = dict(world.environment)
    if world.available is not None:
        out["available"] = sorted(world.available)
    return out


def _numbers(array: Any) -> Any:
    """A scalar sensor's readings as a scenario gives them: one number, or a list oldest first
    (a reading that is not finite as its YAML float, ``.nan``, ``.inf``, ``-.inf``)."""
    readings = [float(v) for v in np.asarray(array, dtype=np.float64).reshape(-1)]
    return readings[0] if len(readings) == 1 else readings


def expect_document(data: Mapping[str, Any], same_plan_id: bool) -> dict[str, Any]:
    """The parts of a result a replay must reproduce (no timings, no file locations)."""
    failure = data["failure"]
    recovery = {k: data["recovery"][k] for k in ("action", "removed", "added", "plan")}
    if not same_plan_id:
        del recovery["plan"]
    return {
        "status": data["status"],
        "failure": None if failure is None else {"step": failure["step"],
                                                 "errors": failure["errors"]},
        "causes": [{k: c[k] for k in ("type", "sensors", "precondition", "scheme")}
                   for c in data["causes"]],
        "recovery": recovery,
        "fused": data["fused"],
    }


__all__ = ["expect_document", "relative_or_absolute", "world_document", "DATA_FOLDER", "KNOWLEDGE_MARKERS", "REPLAY_KEYS", "SELFTEST_OUTCOMES", "Scenario", "TOP_KEYS", "WORLD_KEYS", "is_knowledge_folder", "load_replay_scenario", "load_scenario", "scenario_files", "world_from_files"]
