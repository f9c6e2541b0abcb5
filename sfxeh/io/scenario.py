"""Scenario files: the unit users run and share (a YAML file; every key is in the README).

Loading validates everything and reads the world data (images with OpenCV, range scans as CSV)
before anything runs, so a bad scenario is an :class:`~sfxeh.common.errors.ScenarioError` naming
``file:line`` and never a half-run.
"""

from __future__ import annotations

import itertools
import math
import os
from array import array
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from ..fusion.belief import Belief
from ..common.errors import BeliefError, InputError, KnowledgeError, PathError, Problem, ScenarioError
from .extraction import ExtractedBelief, extract_beliefs, has_data
from ..common.files import open_input, read_input, size_words
from ..handling.handler import ExceptionHandler, Result, with_choice, with_method, with_termination
from .imagedecoder import decode_image
from ..knowledge import (CHOICES, METHODS, TERMINATIONS, KnowledgeBase, Topic,
                        knowledge_folder_problem, load_knowledge, resolve_knowledge_path)
from ..fusion.plan import SensingPlan
from ..common.located import Located, LocatedList, load_yaml, plain
from ..fusion.strategy import PRECONDITION_STATES
from ..fusion.world import World

TOP_KEYS = ("name", "description", "knowledge", "plan", "beliefs", "world", "expect",
            "termination", "choose", "method", "topics", "rate")
#: The keys ``sfxeh replay`` reads; ``beliefs``, ``world`` and ``expect`` are ``sfxeh run``'s.
REPLAY_KEYS = ("name", "description", "knowledge", "plan", "termination", "choose", "method",
               "topics", "rate")
WORLD_KEYS = ("images", "ranges", "selftest", "environment", "available")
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
        handler = handler or ExceptionHandler(self.kb)
        return handler.handle(self.plan, self.beliefs, self.world)


class _Problems:
    def __init__(self, label: str) -> None:
        self.label = label
        self.items: list[Problem] = []

    def add(self, line: int | None, message: str) -> None:
        self.items.append(Problem(self.label, line, message))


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
        out.items.extend(check_expect(expect, label))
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
            ) -> tuple[Located, _Problems, KnowledgeBase, SensingPlan, dict[str, Topic],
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
    out = _Problems(label)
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


def _topics(out: _Problems, data: Located, kb: KnowledgeBase, path: Path) -> dict[str, Topic]:
    """``topics:``: per sensor, what sensors.yaml's ``topic:`` may say (transforms resolved in
    the knowledge base's sensor modules), each problem at its line."""
    from ..knowledge.sensors import SensorsFile
    from ..sensing.sensormodule import sensor_roots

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


def _rate(out: _Problems, data: Located) -> float | None:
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


def _beliefs(out: _Problems, data: Located, kb: KnowledgeBase, plan: SensingPlan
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


def _world(out: _Problems, data: Located, kb: KnowledgeBase, base: Path) -> World:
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
            world = world.with_scans(sensor, scans, str(base / value))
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
                     labels: Mapping[str, str] | None = None) -> World:
    """``world`` (default: an empty one) with the frames, range scans and self-test outcomes
    read from the given files, as a scenario's ``world:`` reads them (``sfxeh try``).

    Each problem names ``labels[kind + "." + sensor]`` (default ``world.images.SENSOR``...) as
    its file; any problem raises :class:`ScenarioError` listing them all, and nothing is kept.
    """
    world = world or World()
    labels = labels or {}
    problems: list[Problem] = []
    decoded: ImageCache = {}
    wanted = (("images", "image", images or {}), ("ranges", "ranges", ranges or {}),
              ("selftest", None, selftest or {}))
    for key, data, table in wanted:
        for sensor, value in table.items():
            out = _Problems(labels.get(f"{key}.{sensor}", f"world.{key}.{sensor}"))
            if not _reads(out, kb, sensor, data, None):  # the problem's file names the entry
                pass
            elif key == "images":
                frames = [read_image(out, Path(p), None, sensor, decoded) for p in value]
                if not out.items:
                    world = world.with_frames(sensor, frames, [str(p) for p in value])
            elif key == "ranges":
                scans = read_ranges(out, Path(value), None, sensor)
                if scans is not None and not out.items:
                    world = world.with_scans(sensor, scans, str(value))
            elif value not in SELFTEST_OUTCOMES:
                out.add(None, f"self-test outcome must be pass or fail, got {value!r}")
            else:
                world = world.with_selftest(sensor, value)
            problems.extend(out.items)
    if problems:
        raise ScenarioError(problems)
    return world


def _table(out: _Problems, raw: Located, key: str) -> Located:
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


def _known(out: _Problems, kb: KnowledgeBase, sensor: str, line: int | None, where: str = ""
           ) -> bool:
    if sensor in kb.sensors:
        return True
    place = f" in {where}" if where else ""
    out.add(line, f"sensor {sensor!r}{place} is not declared in {kb.root / 'sensors.yaml'}")
    return False


def _reads(out: _Problems, kb: KnowledgeBase, sensor: str, data: str | None, line: int | None,
           where: str = "") -> bool:
    """Whether ``sensor`` is declared and reads ``data`` (``image`` or ``ranges``; None: any),
    for a world's entry of its data: a scenario's ``world:`` and ``sfxeh try``'s files alike."""
    if not _known(out, kb, sensor, line, where):
        return False
    if data is not None and kb.sensors[sensor].data != data:
        out.add(line, f"sensor {sensor!r} does not read "
                f"{'images' if data == 'image' else 'range scans'} (its data is "
                f"{kb.sensors[sensor].data!r})")
        return False
    return True


#: Default pixel limit of one image (width x height): above the largest camera sensors in use
#: (45-50 megapixels), far below what a decompression bomb claims.  $SFXEH_MAX_IMAGE_PIXELS
#: overrides it.
MAX_IMAGE_PIXELS = 50_000_000
#: An image file larger than this is refused unread (a 50-megapixel PNG is under 150 MiB).
MAX_IMAGE_BYTES = 256 << 20


def max_image_pixels() -> int:
    """The pixel limit in force: $SFXEH_MAX_IMAGE_PIXELS if set, else :data:`MAX_IMAGE_PIXELS`."""
    text = os.environ.get("SFXEH_MAX_IMAGE_PIXELS", "").strip().replace("_", "")
    if not text:
        return MAX_IMAGE_PIXELS
    if not text.isdigit() or int(text) <= 0:
        raise InputError(f"SFXEH_MAX_IMAGE_PIXELS must be a positive whole number of pixels, "
                         f"got {os.environ['SFXEH_MAX_IMAGE_PIXELS']!r}")
    return int(text)


#: Decoded frames (or why a file is not one) by file identity, within one load.
ImageCache = dict[tuple[int, int, int, int], "np.ndarray | str"]


def read_image(out: _Problems, path: Path, line: int | None, sensor: str,
               cache: ImageCache | None = None, max_pixels: int | None = None
               ) -> np.ndarray | None:
    """An 8-bit gray or BGR image, or a problem saying why the file is not one.

    The dimensions are read from the header first (:mod:`sfxeh.io.imageheader`) and the frame is
    decoded only within ``max_pixels`` (default :func:`max_image_pixels`).  With ``cache``, a
    file listed many times is read and decoded once (the frames are then one array): the cache
    is looked up by the file's identity before the file is read.
    """
    try:
        limit = max_pixels if max_pixels is not None else max_image_pixels()
    except InputError as exc:
        out.add(line, str(exc))
        return None
    key = _identity(path) if cache is not None else None
    found = cache.get(key) if cache is not None and key is not None else None
    if found is None:
        try:
            data = read_input(path, MAX_IMAGE_BYTES)
        except PathError as exc:
            return _unreadable(out, line, f"image file for {sensor}", path, exc)
        except InputError as exc:
            out.add(line, str(exc))
            return None
        found = decode_image(data, limit)
        if cache is not None and key is not None:
            cache[key] = found
    if isinstance(found, str):
        out.add(line, f"image file for {sensor} {found}: {path}")
        return None
    return found


def _unreadable(out: _Problems, line: int | None, what: str, path: Path, exc: PathError) -> None:
    """Record why a world file cannot be read ("image file for bw_camera not found: x.png")."""
    out.add(line, f"{what} {'not found' if exc.missing else exc.problem}: {path}")


def _identity(path: Path) -> tuple[int, int, int, int] | None:
    try:
        info = os.stat(path)
    except (OSError, ValueError):  # ValueError: a NUL character in the name
        return None
    return info.st_dev, info.st_ino, info.st_mtime_ns, info.st_size


#: A range file larger than this is refused unread (a day of 1081-beam scans at 40 Hz is ~2 GiB;
#: scenarios hold seconds of them).
MAX_RANGE_BYTES = 256 << 20
#: A longer line of a range file is refused (a 1081-beam laser scan is ~8 KiB).
MAX_RANGE_LINE = 1 << 20


def read_ranges(out: _Problems, path: Path, line: int | None, sensor: str) -> np.ndarray | None:
    """Range scans: one scan per line, one column per transducer, metres (``#`` comments).

    Read line by line into one flat array of doubles, so memory is about 8 bytes per value (the
    text of a value takes 5 to 8), not a Python float and a list slot per value.
    """
    try:
        stream = open_input(path, MAX_RANGE_BYTES)
    except PathError as exc:
        return _unreadable(out, line, f"range file for {sensor}", path, exc)

    def bad(number: int, message: str) -> None:
        out.items.append(Problem(str(path), number, f"range scan for {sensor}{message}"))

    values = array("d")
    width = None
    with stream:
        for number in itertools.count(1):
            try:
                raw = stream.readline(MAX_RANGE_LINE + 1)
            except OSError as exc:
                out.add(line, f"range file for {sensor} cannot be read: {path}: "
                        f"{exc.strerror or exc}")
                return None
            if not raw:
                break
            if len(raw) > MAX_RANGE_LINE and not raw.endswith(b"\n"):
                bad(number, f": line longer than {size_words(MAX_RANGE_LINE)} (one scan per "
                    "line, one column per transducer)")
                return None
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                bad(number, f": not UTF-8 text ({exc.reason} at byte {exc.start})")
                return None
            stripped = text.split("#", 1)[0].strip()
            if not stripped:
                continue
            cells = stripped.split(",")
            try:
                row = [float(c) for c in cells]
            except ValueError:
                bad(number, f": not numbers: {stripped[:60]!r}")
                return None
            if width is None:
                width = len(row)
            elif len(row) != width:
                bad(number, f" has {len(row)} columns, expected {width} (one per transducer)")
                return None
            if any(math.isinf(v) for v in row):
                bad(number, ": infinite range")
                return None
            values.extend(row)
    if width is None:
        out.add(line, f"range file for {sensor} holds no scan: {path}")
        return None
    return np.frombuffer(values, dtype=float).reshape(-1, width)


# -- expect: what the JSON result must hold ----------------------------------------------------------


#: How a list of the result is compared with the list ``expect:`` gives: ``exact`` (the default:
#: the same number of items, item by item in order), ``set`` or its synonym ``unordered`` (the same
#: number of items, in any order), ``contains`` (each listed item is in the result, in any order;
#: the result may hold others).  In the last two each listed item needs an item of its own.
COMPARISONS = ("exact", "set", "unordered", "contains")


@dataclass(frozen=True)
class Shape:
    """What the JSON result holds at one place, as far as checking ``expect:`` needs to know:
    ``list`` (of ``item``), ``map`` (with known ``fields``; others are ``any``), ``keyed`` (keys
    are ids, such as sensors, each value an ``item``), ``scalar``, or ``any`` (not described)."""

    kind: str
    item: "Shape | None" = None
    fields: Mapping[str, "Shape"] = field(default_factory=dict)

    def at(self, key: str) -> "Shape":
        if self.kind == "map":
            return self.fields.get(key, ANY)
        if self.kind == "keyed" and self.item is not None:
            return self.item
        return ANY

    def items(self) -> "Shape":
        return self.item if self.kind == "list" and self.item is not None else ANY

    @property
    def what(self) -> str:
        return {"map": "a mapping", "keyed": "a mapping", "scalar": "a single value"}.get(
            self.kind, "a list")


ANY = Shape("any")
_ONE = Shape("scalar")
_IDS = Shape("list", _ONE)


def _map(**fields: Shape) -> Shape:
    return Shape("map", fields=MappingProxyType(fields))


def _list(item: Shape) -> Shape:
    return Shape("list", item)


_FAILURE = _map(step=_ONE, errors=_list(_map(kind=_ONE, sensors=_IDS)), conflict=_ONE)
_TEST = _map(name=_ONE, kind=_ONE, sensors=_IDS, outcome=_ONE, implicated=_IDS,
             inconclusive=_IDS, reason=_ONE, why=_ONE, round=_ONE, elapsed_ms=_ONE, found=_IDS)
_CAUSE = _map(type=_ONE, sensors=_IDS, precondition=_ONE, scheme=_ONE, case=_ONE)
_FINDING = _map(test=_ONE, type=_ONE, sensor=_ONE, precondition=_ONE, reason=_ONE)
_RECOVERY = _map(action=_ONE, removed=_IDS, added=_IDS, plan=_ONE, reason=_ONE, steps=_IDS)
_FUSED = _map(support=_ONE, against=_ONE, dontknow=_ONE, conflict=_ONE)
_ROUND = _map(round=_ONE, plan=_ONE, failure=_FAILURE, suspects=_IDS,
              suspect_rounds=_list(_IDS), tests=_list(_TEST), confirmed=_IDS,
              findings=_list(_FINDING), widened=_IDS, reused=_IDS, causes=_list(_CAUSE),
              deadline_reached=_ONE, recovery=_RECOVERY, fused=_FUSED)
#: The JSON result of ``sfxeh run --json`` (README, "JSON output"), where ``expect:`` looks.
RESULT = _map(
    scenario=_ONE, name=_ONE, method=_ONE, percept=_ONE, status=_ONE, plan=_ONE,
    failure=_FAILURE, suspects=_IDS, tests=_list(_TEST), causes=_list(_CAUSE),
    findings=_list(_FINDING), recovery=_RECOVERY, fused=_FUSED, rounds=_list(_ROUND),
    trace=_ROUND, elapsed_ms=_ONE, notes=_IDS,
    beliefs=Shape("keyed", _map(belief=_list(_ONE), source=_ONE, extractor=_ONE)),
)


def _comparison(value: Any, shape: Shape) -> tuple[str, Any] | None:
    """``(word, items)`` when ``value`` is a comparison (a mapping whose one key is a comparison
    word) where the result may hold a list; ``None`` otherwise."""
    if shape.kind not in ("list", "any") or not isinstance(value, dict) or len(value) != 1:
        return None
    word, items = next(iter(value.items()))
    return (str(word), items) if word in COMPARISONS else None


def check_expect(expect: Any, label: str) -> list[Problem]:
    """Every mistake in an ``expect:`` block that no run could satisfy, at its line: an unknown
    comparison word, a comparison of something that is not a list (in the block or in the
    result), a single value or a mapping where the result holds a list."""
    out = _Problems(label)
    stack: list[tuple[Any, Shape, str, int | None]] = [(expect, RESULT, "", None)]
    while stack:
        value, shape, where, line = stack.pop()
        if isinstance(value, dict):
            keys = list(value)
            first = value.line_of(keys[0]) if isinstance(value, Located) and keys else line
            form = _comparison(value, shape)
            if form is None and shape.kind == "list":
                if len(keys) == 1:
                    problem = (f"unknown comparison {str(keys[0])!r} (allowed: "
                               f"{', '.join(COMPARISONS)})")
                else:
                    problem = ("the result holds a list here: give a list, or one comparison "
                               f"of lists ({', '.join(COMPARISONS)}), got a mapping"
                               + (f" with keys {', '.join(repr(str(k)) for k in keys)}"
                                  if keys else ""))
                out.add(first, f"{_expect_at(where)}: {problem}")
                continue
            if form is None and len(keys) == 1 and keys[0] in COMPARISONS \
                    and shape.kind in ("scalar", "map"):
                whose = f"{where} is {shape.what} in the result" if where else \
                    f"the result is {shape.what}"
                out.add(first, f"{_expect_at(where, keys[0])}: {keys[0]} compares lists, but "
                        f"{whose}, not a list")
                continue
            if form is None:
                for key in reversed(keys):
                    key_line = value.line_of(key) if isinstance(value, Located) else line
                    path = f"{where}.{key}" if where else str(key)
                    stack.append((value[key], shape.at(str(key)), path, key_line))
                continue
            word, items = form
            if not isinstance(items, list):
                out.add(first, f"{_expect_at(where, word)}: {word} compares lists: give a list "
                        f"of items, got {_short(plain(items))}")
                continue
            where, line = f"{where}.{word}", first
        elif isinstance(value, list):
            items = value
        elif shape.kind == "list":
            out.add(line, f"{_expect_at(where)}: the result holds a list here: give a list, or "
                    f"a comparison such as {{contains: [...]}}, got {_short(value)}")
            continue
        else:
            continue
        inner = shape.items()
        for index in reversed(range(len(items))):
            item_line = items.line_of(index) if isinstance(items, LocatedList) else line
            stack.append((items[index], inner, f"{where}[{index}]", item_line))
    return out.items


def _expect_at(where: str, word: str = "") -> str:
    return ".".join(part for part in ("expect", where, word) if part)


def compare(expected: Any, actual: Any, where: str = "") -> list[str]:
    """Differences between an ``expect:`` block and the JSON result: mappings give a subset of
    the keys, lists compare as :data:`COMPARISONS` says, numbers within 0.01."""
    return _compare(expected, actual, where, RESULT if not where else ANY)


def _compare(expected: Any, actual: Any, where: str, shape: Shape) -> list[str]:
    label = where or "result"
    form = _comparison(expected, shape)
    if form is not None and isinstance(form[1], list):
        word, items = form
        if word == "exact":
            return _compare(items, actual, where, shape)
        return _unordered(word, items, actual, label, shape.items())
    if isinstance(expected, dict):
        if not isinstance(actual, dict):
            return [f"{label}: expected a mapping {_short(expected)}, got {_short(actual)}"]
        diffs: list[str] = []
        for key, value in expected.items():
            if key not in actual:
                diffs.append(f"{label}.{key}: expected {_short(value)}, key absent")
            else:
                diffs.extend(_compare(value, actual[key], f"{where}.{key}" if where else key,
                                      shape.at(key)))
        return diffs
    if isinstance(expected, list):
        if not isinstance(actual, list):
            return [f"{label}: expected {_short(expected)}, got {_short(actual)}"]
        if len(expected) != len(actual):
            return [f"{label}: expected {len(expected)} item(s) {_short(expected)}, got "
                    f"{len(actual)}: {_short(actual)}"]
        diffs = []
        for index, (e, a) in enumerate(zip(expected, actual)):
            diffs.extend(_compare(e, a, f"{label}[{index}]", shape.items()))
        return diffs
    if isinstance(expected, (int, float)) and not isinstance(expected, bool) \
            and isinstance(actual, (int, float)) and not isinstance(actual, bool):
        try:
            close = abs(float(expected) - float(actual)) <= 0.01
        except OverflowError:  # an integer too large for a float
            close = expected == actual
        return [] if close else [f"{label}: expected {expected}, got {actual}"]
    if expected != actual:
        return [f"{label}: expected {_short(expected)}, got {_short(actual)}"]
    return []


def _unordered(word: str, expected: list[Any], actual: Any, label: str, item: Shape
               ) -> list[str]:
    """``set`` / ``unordered`` / ``contains``: each listed item matched to its own item of the
    result (a maximum matching, so an item given loosely never takes the one another needs)."""
    label = f"{label} ({word})"
    if not isinstance(actual, list):
        return [f"{label}: expected a list {_short(expected)}, got {_short(actual)}"]
    if word != "contains" and len(expected) != len(actual):
        return [f"{label}: expected {len(expected)} item(s) in any order {_short(expected)}, got "
                f"{len(actual)}: {_short(actual)}"]
    fits = [[j for j, a in enumerate(actual) if not _compare(e, a, label, item)]
            for e in expected]
    pairs = matching(fits, len(actual))
    diffs = []
    for index, e in enumerate(expected):
        if pairs[index] >= 0:
            continue
        if fits[index]:
            diffs.append(f"{label}: {_short(e)} matches only items of the result that other "
                         f"listed items need (each listed item needs its own): {_short(actual)}")
        else:
            diffs.append(f"{label}: no item of the result matches {_short(e)}; got "
                         f"{_short(actual)}")
    return diffs


def matching(fits: list[list[int]], size: int) -> list[int]:
    """A maximum matching of the listed items to items of the result: for each listed item, the
    index of its own item of the result (among ``fits``, those it matches), or -1.

    Augmenting paths found breadth-first, without recursion, so a long list cannot exhaust the
    stack."""
    owner = [-1] * size          # item of the result -> listed item matched to it
    match = [-1] * len(fits)     # listed item -> item of the result
    for start in range(len(fits)):
        parent: dict[int, int] = {}
        queue, free = [start], -1
        while queue and free < 0:
            following = []
            for listed in queue:
                for candidate in fits[listed]:
                    if candidate in parent:
                        continue
                    parent[candidate] = listed
                    if owner[candidate] < 0:
                        free = candidate
                        break
                    following.append(owner[candidate])
                if free >= 0:
                    break
            queue = following
        while free >= 0:
            listed = parent[free]
            previous = match[listed]
            match[listed], owner[free] = free, listed
            free = previous
    return match


#: The parts of the result the side-by-side table shows: (key, keys whose value reads alone,
#: keys shown as key=value).
TABLE = (("status", (), ()), ("tests", ("name", "outcome"), ()),
         ("causes", ("type", "precondition", "sensors"), ()),
         ("recovery", ("action",), ("removed", "added", "plan")),
         ("fused", (), ("support", "against", "dontknow")))
#: Characters of one cell of the expected column, at most (twice as many in the actual one).
CELL = 56


def side_by_side(expected: Mapping[str, Any], actual: Mapping[str, Any]) -> list[str]:
    """The status, tests (with outcomes), causes, recovery and fused belief that ``expect:``
    gives beside those of the result, a row per item, ``!`` before each row that differs.

    Items compared in any order (``set``, ``contains``) stand beside the item of the result
    they are matched to; an item of the result beside nothing is one no listed item matches
    (a difference, except under ``contains``)."""
    rows: list[tuple[bool, str, str, str]] = []
    for key, bare, labeled in TABLE:
        shape = RESULT.at(key)
        given, value = key in expected, actual.get(key)
        want = expected.get(key)
        form = _comparison(want, shape)
        title = f"{key} ({form[0]})" if form is not None and form[0] != "exact" else key
        if form is not None:
            want = form[1]
        if shape.kind != "list" or not isinstance(value, list) or \
                (given and not isinstance(want, list)):
            cell = _cell(want, bare, labeled, None) if given else "(not in expect:)"
            rows.append((given and bool(_compare(expected[key], value, key, shape)), title,
                         cell, _cell(value, bare, labeled, _keys(want))))
            continue
        start, word = len(rows), form[0] if form else "exact"
        for e, a in _paired(word, want if given else None, value, shape.items()):
            rows.append((given and _row_differs(word, e, a, shape.items()), "",
                         "" if e is None else _cell(e, bare, labeled, None),
                         "" if a is None else _cell(a, bare, labeled, _keys(e))))
        if not given:
            rows[start:start] = [(False, title, "(not in expect:)", "")]
        elif len(rows) == start:
            rows.append((False, title, "[]", "[]"))
        else:
            rows[start] = (rows[start][0], title) + rows[start][2:]
    width = max([len("expected (expect:)")] + [len(r[2]) for r in rows])
    title_width = max(len(r[1]) for r in rows)
    lines = [f"  {'':{title_width}}  {'expected (expect:)':{width}}  actual (result)"]
    for differs, title, want_text, got_text in rows:
        lines.append(f"{'!' if differs else ' '} {title:{title_width}}  {want_text:{width}}  "
                     f"{got_text}".rstrip())
    return lines


def _row_differs(word: str, listed: Any, result: Any, item: Shape) -> bool:
    if result is None:  # a listed item that no item of the result matches
        return True
    if listed is None:  # an item of the result that no listed item stands for
        return word != "contains"
    return bool(_compare(listed, result, "", item))


def _paired(word: str, expected: list[Any] | None, actual: list[Any], item: Shape
            ) -> list[tuple[Any, Any]]:
    """(listed item or None, item of the result or None), in the order of the result."""
    if expected is None:
        return [(None, a) for a in actual]
    if word == "exact":
        return [(expected[i] if i < len(expected) else None,
                 actual[i] if i < len(actual) else None)
                for i in range(max(len(expected), len(actual)))]
    fits = [[j for j, a in enumerate(actual) if not _compare(e, a, "", item)] for e in expected]
    match = matching(fits, len(actual))
    partner = {j: i for i, j in enumerate(match) if j >= 0}
    pairs = [(expected[partner[j]] if j in partner else None, a) for j, a in enumerate(actual)]
    return pairs + [(e, None) for i, e in enumerate(expected) if match[i] < 0]


def _keys(expected: Any) -> tuple[str, ...]:
    return tuple(str(k) for k in expected) if isinstance(expected, dict) else ()


def _cell(value: Any, bare: tuple[str, ...], labeled: tuple[str, ...],
          more: tuple[str, ...] | None) -> str:
    """One item as a cell: the values of its ``bare`` keys, then ``key=value`` for its
    ``labeled`` keys and for ``more`` keys (those the listed item beside it gives); ``more`` None
    (a listed item): for all its other keys."""
    if isinstance(value, dict) and (bare or labeled):
        shown = bare + labeled
        others = [k for k in (value if more is None else more) if k not in shown]
        parts = [_text(value[k]) for k in bare if value.get(k) is not None]
        parts += [f"{k}={_text(value[k])}" for k in labeled + tuple(others) if k in value]
        text = " ".join(parts)
    else:
        text = _text(value)
    limit = CELL if more is None else 2 * CELL
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _text(value: Any) -> str:
    form = _comparison(value, ANY)
    if form is not None:
        return f"{form[0]} {_text(form[1])}"
    if isinstance(value, list):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_text(v)}" for k, v in value.items()) + "}"
    if value is None:
        return "null"
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        digits = f"{value:.3f}".rstrip("0")
        return digits + "0" if digits.endswith(".") else digits
    return str(value)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) < 200 else text[:197] + "..."


__all__ = ["COMPARISONS", "KNOWLEDGE_MARKERS", "RESULT", "Scenario", "Shape", "check_expect",
           "compare", "is_knowledge_folder", "load_replay_scenario", "load_scenario", "matching",
           "read_image",
           "read_ranges", "scenario_files", "side_by_side", "world_from_files"]
