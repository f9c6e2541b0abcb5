"""ROS logs as sample sources and diagnostics sinks: rosbag2 (sqlite3 and MCAP) and ROS 1 bags.

Reading and writing go through the ``rosbags`` library (pure Python, no ROS install) and raw images
through ``rosbags-image``; nothing here decodes a message by hand.  A bag is read in log time (the
time the recorder received each message), and each message of a mapped topic becomes a
:class:`~sfxeh.io.stream.Sample` of its sensor:

- ``sensor_msgs/msg/Image``: ``mono8``, ``8UC1``, ``bgr8``, ``rgb8``, ``bgra8``, ``rgba8`` become
  the uint8 gray or BGR frame the camera modules read; 16-bit ``mono16`` and ``16UC1`` (depth)
  become 8 bits by the topic's ``scale:`` (value x scale, rounded, clipped to 0..255: ``0.051``
  maps depth in millimetres up to 5 m), by default 255/65535 (the full 16-bit range, the factor
  ``rosbags-image`` converts by).
- ``sensor_msgs/msg/CompressedImage``: JPEG or PNG, its header checked against the pixel limit of
  scenario images (``$SFXEH_MAX_IMAGE_PIXELS``) before OpenCV decodes it.
- ``sensor_msgs/msg/LaserScan``: the ranges in metres.  As the message definition says, values
  outside ``[range_min, range_max]`` are discarded: they read ``range_max`` (no return, as a sonar
  that hears no echo), ``-inf`` (too close, REP 117) reads ``range_min``.
- ``sensor_msgs/msg/Range``: several topics, in the declared order, form one ring; a ring sample
  is emitted each time every transducer has reported again.  ``+inf`` reads ``max_range``,
  ``-inf`` ``min_range`` and NaN (an erroneous reading) ``max_range``.
- ``diagnostic_msgs/msg/DiagnosticArray``: the status named for the sensor is its on-board
  self-test: ``OK`` and ``WARN`` pass, ``ERROR`` fails, ``STALE`` says nothing.

A knowledge base may name a transform per topic (``module:function`` of its sensor modules, for
example a laser scan to a sonar ring).  It is sensor-module code, so it is called across the same
boundary as extractors and diagnostics (:mod:`sfxeh.sensing`): with a read-only
:class:`~sfxeh.sensing.SensorQuery`, in the isolation in force, within the sensor's budget,
its result checked into a :class:`~sfxeh.sensing.Reading`.  A transform that raises,
overruns, returns no ranges, ranges of the wrong shape or NaN has that message skipped (and after
:data:`MAX_OVERRUNS` overruns in a row it is called no more).  A sensor's ranges keep the width of
its first reading; a message of another width is skipped.

What makes the log unusable (not a bag, truncated or corrupt, empty, a topic not in it, a topic
whose type does not fit the sensor's data) is an :class:`~sfxeh.common.errors.InputError` naming the bag,
the topic and the message index.  A message that cannot be used (an unsupported image encoding, a
frame that does not decode, a log time earlier than the one before) is skipped and reported in
:attr:`BagSource.problems`: that sensor's data grows old and the perceptual process marks it
STALE, while the rest of the replay goes on.

:func:`write_diagnostics` writes a copy of a bag with ``/diagnostics`` added: one
``diagnostic_msgs/msg/DiagnosticArray`` per cycle with one status per sensor and one for the
percept, so ``rqt_runtime_monitor`` and Foxglove show sfxeh's view next to the raw data.
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from ..common.errors import InputError, PathError
from ..common.files import describe, output_target
from .imagedecoder import decode_image
from .cyclerecord import belief_of, kind_of, plan_name, plan_sensors, record_data, sensors_of
from .stream import Sample

if TYPE_CHECKING:
    from ..knowledge import KnowledgeBase, Topic

log = logging.getLogger(__name__)

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
RANGE = "sensor_msgs/msg/Range"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"

#: The message types that can carry each kind of sensor data (sensors.yaml ``data``).
TYPES_FOR: Mapping[str, tuple[str, ...]] = {
    "image": (IMAGE, COMPRESSED),
    "ranges": (LASER_SCAN, RANGE),
}
#: Raw image encodings read, and the OpenCV layout each becomes (``rosbags-image`` names).
ENCODINGS: Mapping[str, str] = {
    "mono8": "mono8", "8UC1": "mono8", "mono16": "mono8", "16UC1": "mono8",
    "bgr8": "bgr8", "rgb8": "bgr8", "bgra8": "bgr8", "rgba8": "bgr8",
}
#: diagnostic_msgs/msg/DiagnosticStatus levels.
OK, WARN, ERROR, STALE = 0, 1, 2, 3
#: A transform that overran its budget this many times in a row is called no more (on thread
#: isolation each overrun leaves a thread running; the sensor stays stale for the rest of the log).
MAX_OVERRUNS = 3
#: The topic write_diagnostics adds.
DIAGNOSTICS_TOPIC = "/diagnostics"


@dataclass(frozen=True)
class LogProblem:
    """A message skipped (its sensor's data grows stale), for the replay's account."""

    sensor: str
    topic: str
    index: int  # 0-based index of the message on its topic
    stamp: float
    reason: str

    def __str__(self) -> str:
        return (f"sensor {self.sensor!r}: topic {self.topic} message {self.index} "
                f"(t={self.stamp:.3f} s): {self.reason}")


@dataclass(frozen=True)
class _Route:
    sensor: str
    topic: str
    role: str  # "data" or "selftest"
    position: int = 0  # a Range topic's transducer


def _bag_error(path: Path, what: str) -> InputError:
    return InputError(f"robot log {str(path)!r}: {what}")


def topic_map(kb: "KnowledgeBase", overrides: Mapping[str, str] | None = None,
              scenario: Mapping[str, "Topic"] | None = None) -> dict[str, "Topic"]:
    """The sensors to read and their topics, the command line over the scenario over the
    knowledge base: the knowledge base's ``topic:`` entries, each replaced whole by a scenario's
    ``topics:`` entry, then its topic names overridden (or a sensor added) by ``overrides``
    {sensor: topic[,topic...]} from the command line (a transform, scale or self-test topic of
    the entry it overrides stays)."""
    from ..knowledge import Topic

    out = {sid: spec.topic for sid, spec in kb.sensors.items() if spec.topic is not None}
    out.update(scenario or {})
    for sid, text in (overrides or {}).items():
        if sid not in kb.sensors:
            raise InputError(f"--topic {sid}={text}: sensor {sid!r} is not declared in "
                             f"{kb.name}'s sensors.yaml (sensors: {', '.join(kb.sensors)})")
        names = tuple(n.strip() for n in text.split(",") if n.strip())
        if not names:
            raise InputError(f"--topic {sid}=: no topic given")
        old = out.get(sid)
        out[sid] = Topic(names) if old is None else replace(old, names=names)
    if not out:
        raise InputError(f"knowledge base {kb.name!r} names no topic for any sensor: add "
                         "`topic:` to its sensors in sensors.yaml, `topics:` to a scenario, or "
                         "give --topic SENSOR=/topic")
    return out


def _open_reader(path: Path) -> Any:
    from rosbags.highlevel import AnyReader

    if not path.exists():
        raise PathError(str(path), describe(path), "cannot read robot log")
    # rosbags takes a ROS 1 bag as a file and a rosbag2 as its folder; a bare .mcap or .db3 file
    # of a rosbag2 without its metadata.yaml is read from its folder.
    target = path
    if path.is_file() and path.suffix in (".mcap", ".db3") and (path.parent / "metadata.yaml").is_file():
        target = path.parent
    try:
        reader = AnyReader([target])
        reader.open()
    except Exception as exc:  # rosbags raises its own errors and plain ones for garbled files
        raise _bag_error(path, f"cannot be opened as a rosbag2 or ROS 1 bag: {exc}") from None
    return reader


class BagSource:
    """The samples of a robot log for a topic map, in log time; iterate it once.

    ``problems`` collects the messages skipped so far (see the module).
    """

    def __init__(self, path: str | os.PathLike[str], kb: "KnowledgeBase",
                 topics: Mapping[str, "Topic"] | None = None, *,
                 required: Iterable[str] | None = None) -> None:
        self.path = Path(path)
        self.kb = kb
        self.topics = dict(topics) if topics is not None else topic_map(kb)
        #: Sensors whose topics must be in the log (given on the command line); by default all.
        #: A knowledge-base topic of another sensor that the log lacks leaves that sensor stale.
        self.required = set(self.topics if required is None else required)
        self.problems: list[LogProblem] = []
        self._widths: dict[str, int] = {}
        self._overruns: dict[str, int] = {}
        self._runner: Any = None  # the sensor-module runner of the transforms, made when needed
        self._reader = _open_reader(self.path)
        try:
            self._routes = self._check()
        except BaseException:
            self._reader.close()
            raise

    def _check(self) -> dict[str, list[_Route]]:
        """Every mapped topic is in the log with a type that fits its sensor: else InputError."""
        reader = self._reader
        if reader.message_count == 0:
            raise _bag_error(self.path, "is empty (no messages)")
        types = {c.topic: c.msgtype for c in reader.connections}
        listing = ", ".join(f"{t} ({m})" for t, m in sorted(types.items()))
        routes: dict[str, list[_Route]] = {}
        for sid, topic in self.topics.items():
            spec = self.kb.sensors[sid]
            allowed = TYPES_FOR.get(spec.data, ())
            if not allowed:
                raise InputError(f"sensor {sid!r} has data {spec.data!r} in sensors.yaml: no "
                                 "ROS message type carries it (image or ranges)")
            absent = [n for n in topic.names if n not in types]
            if absent and sid not in self.required:
                self.problems.append(LogProblem(sid, absent[0], 0, 0.0, "topic not in the log"))
                log.warning("sensor %r: topic %s is not in the log: stale throughout", sid,
                            absent[0])
                continue
            for position, name in enumerate(topic.names):
                if name not in types:
                    raise _bag_error(self.path, f"has no topic {name} (for sensor {sid!r}); its "
                                     f"topics: {listing}")
                msgtype = types[name]
                if msgtype not in allowed:
                    raise _bag_error(self.path, f"topic {name} carries {msgtype}, which does not "
                                     f"fit the {spec.data} data of sensor {sid!r} (expected "
                                     f"{' or '.join(allowed)})")
                if len(topic.names) > 1 and msgtype != RANGE:
                    raise _bag_error(self.path, f"sensor {sid!r} names {len(topic.names)} topics: "
                                     f"only sensor_msgs/msg/Range topics form a ring, {name} "
                                     f"carries {msgtype}")
                routes.setdefault(name, []).append(_Route(sid, name, "data", position))
            if topic.selftest is not None and topic.selftest not in types:
                log.warning("sensor %r: self-test topic %s is not in the log", sid, topic.selftest)
            elif topic.selftest is not None:
                if types.get(topic.selftest) != DIAGNOSTICS:
                    raise _bag_error(self.path, f"self-test topic {topic.selftest} of sensor "
                                     f"{sid!r} carries {types[topic.selftest]}, not {DIAGNOSTICS}")
                routes.setdefault(topic.selftest, []).append(_Route(sid, topic.selftest, "selftest"))
        if not routes:
            raise _bag_error(self.path, f"has none of the topics the knowledge base names "
                             f"({', '.join(n for t in self.topics.values() for n in t.names)}); "
                             f"its topics: {listing}")
        return routes

    def __iter__(self) -> Iterator[Sample]:
        reader = self._reader
        connections = [c for c in reader.connections if c.topic in self._routes]
        counts: dict[str, int] = {}
        last = -math.inf
        rings: dict[str, list[float | None]] = {
            sid: [None] * len(t.names) for sid, t in self.topics.items() if len(t.names) > 1}
        total = 0
        try:
            stream = reader.messages(connections=connections)
            while True:
                topic = "?"
                try:
                    connection, timestamp, raw = next(stream)
                except StopIteration:
                    break
                except Exception as exc:  # a truncated chunk, a corrupt record
                    raise _bag_error(self.path, f"is truncated or corrupt after message {total} "
                                     f"(log order): {type(exc).__name__}: {exc}") from None
                total += 1
                topic = connection.topic
                index = counts.get(topic, 0)
                counts[topic] = index + 1
                stamp = timestamp / 1e9
                routes = self._routes[topic]
                if stamp < last:
                    for route in routes:
                        self._problem(route, index, stamp, f"log time {stamp:.6f} s is earlier "
                                      f"than the message before it ({last:.6f} s): skipped")
                    continue
                last = stamp
                try:
                    message = reader.deserialize(raw, connection.msgtype)
                except Exception as exc:
                    for route in routes:
                        self._problem(route, index, stamp, f"does not deserialize as "
                                      f"{connection.msgtype}: {exc}")
                    continue
                for route in routes:
                    try:
                        sample = self._sample(route, connection.msgtype, message, stamp, rings)
                    except _Skip as skip:
                        self._problem(route, index, stamp, str(skip))
                        continue
                    if sample is not None:
                        yield sample
        finally:
            reader.close()
            if self._runner is not None:
                self._runner.close()

    def _problem(self, route: _Route, index: int, stamp: float, reason: str) -> None:
        problem = LogProblem(route.sensor, route.topic, index, stamp, reason)
        self.problems.append(problem)
        log.warning("%s", problem)

    def _sample(self, route: _Route, msgtype: str, message: Any, stamp: float,
                rings: dict[str, list[float | None]]) -> Sample | None:
        sid = route.sensor
        topic = self.topics[sid]
        if route.role == "selftest":
            wanted = topic.status or sid
            for status in message.status:
                if wanted in (status.name, status.hardware_id):
                    level = int(status.level)
                    if level == STALE:
                        return None
                    return Sample(stamp, sid, "selftest", "fail" if level == ERROR else "pass")
            return None
        if msgtype == IMAGE:
            return Sample(stamp, sid, "image", image(message, topic.scale))
        if msgtype == COMPRESSED:
            return Sample(stamp, sid, "image", compressed_image(message, topic.scale))
        if msgtype == LASER_SCAN:
            ranges = laser_ranges(message)
            extra = {"angle_min": float(message.angle_min),
                     "angle_increment": float(message.angle_increment),
                     "range_min": float(message.range_min), "range_max": float(message.range_max)}
            return self._ranges(stamp, sid, topic, ranges, extra)
        # Range: one transducer of a ring (or a one-transducer sensor)
        reading = range_reading(message)
        if len(topic.names) == 1:
            return self._ranges(stamp, sid, topic, np.array([reading]), {})
        ring = rings[sid]
        ring[route.position] = reading
        if any(r is None for r in ring):
            return None
        data = np.array(ring, dtype=np.float64)
        rings[sid] = [None] * len(ring)
        return self._ranges(stamp, sid, topic, data, {})

    def _ranges(self, stamp: float, sid: str, topic: "Topic", ranges: np.ndarray,
                geometry: Mapping[str, float]) -> Sample:
        """A ranges sample of ``sid``: through its transform if it has one, and as wide as its
        first one (the process keeps scans of one width)."""
        data = self._transform(sid, topic, ranges, geometry)
        width = self._widths.setdefault(sid, data.size)
        if data.size != width:
            what = f"transform {topic.transform} returned" if topic.transform else "has"
            raise _Skip(f"{what} {data.size} ranges, the sensor's earlier data had {width}")
        return Sample(stamp, sid, "ranges", data)

    def _transform(self, sid: str, topic: "Topic", ranges: np.ndarray,
                   geometry: Mapping[str, float]) -> np.ndarray:
        """The topic's reading through the knowledge base's transform, called across the
        sensor-module boundary (:mod:`sfxeh.sensing`) like extractors and diagnostics: in
        the isolation in force, within the sensor's budget, its result checked; whatever goes
        wrong skips this message (:class:`_Skip`)."""
        if topic.transform_function is None:
            return ranges
        from ..knowledge import DEFAULT_BUDGET
        from ..sensing import Reading, SensorQuery, new_runner

        overruns = self._overruns.get(sid, 0)
        if overruns >= MAX_OVERRUNS:
            raise _Skip(f"transform {topic.transform} is no longer called: it overran its "
                        f"budget {overruns} times in a row")
        scan = ranges.reshape(1, -1).copy()
        scan.flags.writeable = False
        query = SensorQuery(sensors=(sid,), params={**topic.params, **geometry},
                            scans={sid: scan}, types={sid: self.kb.sensors[sid].type})
        budget = self.kb.sensors[sid].budget or DEFAULT_BUDGET
        if self._runner is None:
            self._runner = new_runner()
        result, timed_out = self._runner.run(topic.transform_function, query, budget, Reading)
        if timed_out:
            self._overruns[sid] = overruns + 1
            raise _Skip(f"transform {topic.transform} gave no answer within its budget of "
                        f"{budget:.3f} s")
        self._overruns[sid] = 0
        if not isinstance(result, Reading):
            raise _Skip(f"transform {topic.transform} failed: {result.reason}")
        return np.array(result.ranges)


class _Skip(Exception):
    """This message cannot be used; its sensor goes on without it."""


def scaled(frame: np.ndarray, scale: float | None) -> np.ndarray:
    """A 16-bit frame in the 8 bits the camera modules read: value x ``scale``, rounded and
    clipped to 0..255 (None: 255/65535, the full 16-bit range, the factor ``rosbags-image``
    converts 16 to 8 bits by)."""
    factor = 255.0 / 65535.0 if scale is None else scale
    return np.clip(np.rint(frame.astype(np.float64) * factor), 0, 255).astype(np.uint8)


def image(message: Any, scale: float | None = None) -> np.ndarray:
    """A sensor_msgs/msg/Image as a uint8 gray or BGR frame (rows padded by ``step`` allowed);
    a 16-bit one (``mono16``, ``16UC1`` depth) read by ``rosbags-image`` and brought to 8 bits
    by ``scale`` (the topic's ``scale:``, :func:`scaled`)."""
    from rosbags.image import ImageError, image_to_cvimage

    encoding = str(message.encoding)
    if encoding not in ENCODINGS:
        raise _Skip(f"image encoding {encoding!r} is not supported (supported: "
                    f"{', '.join(ENCODINGS)})")
    channels = {"mono8": 1, "8UC1": 1, "mono16": 2, "16UC1": 2}.get(encoding)
    bytes_per_pixel = channels or (3 if encoding in ("bgr8", "rgb8") else 4)
    height, width, step = int(message.height), int(message.width), int(message.step)
    row = width * bytes_per_pixel
    data = np.asarray(message.data, dtype=np.uint8).reshape(-1)
    if height < 1 or width < 1 or step < row or data.size < step * height:
        raise _Skip(f"image {width}x{height} {encoding} with step {step} needs "
                    f"{step * height} bytes, the message has {data.size}")
    packed = data[: step * height].reshape(height, step)[:, :row].copy().reshape(-1)
    frame = _RawImage(encoding, height, width, bool(message.is_bigendian), packed)
    wide = encoding in ("mono16", "16UC1")
    try:  # rosbags-image reads the pixels (byte order included) and converts colour spaces
        out = image_to_cvimage(frame, None if wide else ENCODINGS[encoding])  # type: ignore[arg-type]
    except (ImageError, ValueError, TypeError) as exc:
        raise _Skip(f"image {encoding} does not convert: {exc}") from None
    if wide:  # 16 to 8 bits by the stated scale, rounded (rosbags-image would truncate)
        out = scaled(out, scale)
    return np.ascontiguousarray(out, dtype=np.uint8)


@dataclass(frozen=True)
class _RawImage:
    encoding: str
    height: int
    width: int
    is_bigendian: bool
    data: np.ndarray


def compressed_image(message: Any, scale: float | None = None) -> np.ndarray:
    """A sensor_msgs/msg/CompressedImage (JPEG or PNG) as a uint8 gray or BGR frame, decoded as a
    scenario's image file is (``sfxeh.io.imagedecoder``); a 16-bit PNG brought to 8 bits by
    ``scale`` (the topic's ``scale:``, as :func:`scaled`)."""
    from .worlddata import max_image_pixels

    frame = decode_image(bytes(np.asarray(message.data, dtype=np.uint8)), max_image_pixels(),
                         formats=("JPEG", "PNG"),
                         scale_16bit=True if scale is None else float(scale))
    if isinstance(frame, str):
        raise _Skip(f"compressed image ({message.format!r}) {frame}")
    return frame


def laser_ranges(message: Any) -> np.ndarray:
    """A LaserScan's ranges in metres, discarded values as the module says."""
    low, high = float(message.range_min), float(message.range_max)
    ranges = np.asarray(message.ranges, dtype=np.float64).copy()
    if ranges.size == 0:
        raise _Skip("laser scan has no ranges")
    too_close = ranges == -np.inf
    outside = ~np.isfinite(ranges) | (ranges < low) | (ranges > high)
    ranges[outside] = high
    ranges[too_close] = low
    return ranges


def range_reading(message: Any) -> float:
    """One Range message's reading in metres (REP 117 for the infinities)."""
    value, low, high = float(message.range), float(message.min_range), float(message.max_range)
    if value == -math.inf:
        return low
    if not math.isfinite(value) or value > high:
        return high
    return max(value, low)


# --------------------------------------------------------------------------------------------
# /diagnostics out
# --------------------------------------------------------------------------------------------


def _text(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True, default=str)


def diagnostic_statuses(record: Mapping[str, Any], sensors: Sequence[str], percept: str,
                        reasons: Mapping[str, str] | None = None) -> list[dict[str, Any]]:
    """One status per sensor and one for the percept, as plain dicts (name, level, message,
    hardware_id, values): the ROS levels mean OK (fused, in the plan), WARN (not in the plan,
    or fused with a repair in force), ERROR (a failure not recovered, or the sensor named as its
    cause) and STALE (no fresh data)."""
    reasons = reasons or {}
    in_plan = set(plan_sensors(record))
    beliefs = record.get("beliefs") or {}
    causes = [c for c in (record.get("causes") or [])]
    stale = record.get("stale") or {}
    stale = stale if isinstance(stale, dict) else {s: "stale" for s in stale}
    status = str(record.get("status", ""))
    recovery = record.get("recovery")
    blamed = {s for c in causes for s in sensors_of(c)}
    plan_name_ = plan_name(record.get("plan"))
    out = []
    for sid in sensors:
        values = {"belief": _text(belief_of(beliefs.get(sid))), "in_plan": str(sid in in_plan).lower(),
                  "plan": plan_name_}
        if sid in stale:
            why = reasons.get(sid) or (stale[sid] if isinstance(stale[sid], str) else "stale")
            level, message = STALE, f"stale: {why}"
        elif sid in blamed:
            own = [c for c in causes if sid in sensors_of(c)]
            level, message = ERROR, f"cause: {', '.join(kind_of(c) for c in own)}"
            values["cause"] = _text(own)
        elif sid not in in_plan:
            level, message = WARN, "not in the plan in force"
        else:
            level, message = OK, "in the plan"
        out.append({"name": f"sfxeh: {sid}", "hardware_id": sid, "level": level,
                    "message": message, "values": values})
    failure = record.get("failure")
    # the handler's statuses (sfxeh.handling.result.STATUSES): a failure recovered or re-planned is WARN,
    # the planner alerted (no recovery) ERROR; a cycle without failure OK; stale data STALE.
    if status == "planner_alerted":
        level = ERROR
    elif record.get("failure") or status in ("recovered", "replanned"):
        level = WARN
    elif status in ("stale", "missing_data"):
        level = STALE
    else:
        level = OK
    values = {"belief": _text(belief_of(record.get("fused"))), "status": status, "plan": plan_name_,
              "cause": _text(causes), "recovery": _text(recovery),
              "restored": _text(record.get("restored") or [])}
    out.append({"name": f"sfxeh: {percept}", "hardware_id": "sfxeh", "level": level,
                "message": status + (f": {kind_of(failure)}" + (
                    f" ({', '.join(sensors_of(failure.get('errors', [])))})"
                    if isinstance(failure, dict) else "") if failure else ""),
                "values": values})
    return out


def write_diagnostics(in_bag: str | os.PathLike[str], out_bag: str | os.PathLike[str],
                      records: Iterable[Any], *, sensors: Sequence[str] = (), percept: str = "percept",
                      problems: Iterable[LogProblem] = ()) -> Path:
    """Write a copy of ``in_bag`` with ``/diagnostics`` added, one DiagnosticArray per cycle
    record at the cycle's stamp; the path written.

    A rosbag2 becomes a rosbag2 folder with MCAP storage (its messages copied byte for byte), a
    ROS 1 bag a ROS 1 bag file.  The copy is built in a temporary folder beside ``out_bag`` and
    renamed into place, so a reader never sees half a bag; ``out_bag`` must be new, or a bag of
    the same kind written earlier (replaced); a ``/diagnostics`` topic of the input is left out.
    """
    source = Path(in_bag)
    target = Path(out_bag)
    reader = _open_reader(source)
    ros1 = not getattr(reader, "is2", True)
    ours = (target.is_file() and target.suffix == ".bag") if ros1 else (
        target.is_dir() and (target / "metadata.yaml").is_file())
    if target.exists() and not ours:
        reader.close()
        kind = "a ROS 1 .bag file" if ros1 else "a rosbag2 folder"
        raise PathError(str(target), f"exists and is not {kind}", "cannot write bag")
    try:
        parent = (target.parent if target.exists() else output_target(target).parent) or Path(".")
        temp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent))
    except OSError as exc:
        reader.close()
        raise InputError(f"cannot write bag {str(target)!r}: {exc.strerror or exc}") from None
    except BaseException:
        reader.close()
        raise
    bag = temp / ("bag.bag" if ros1 else "bag")
    skipped = sorted(problems, key=lambda p: p.stamp)
    try:
        try:
            _copy_with_diagnostics(reader, bag, ros1, _diagnostic_arrays(
                records, sensors, percept, skipped, ros1))
        finally:
            reader.close()
        if target.exists():
            old = temp / "old"
            os.replace(target, old)
        os.replace(bag, target)
    except InputError:
        raise
    except Exception as exc:  # rosbags' writer errors, a full disk
        raise InputError(f"cannot write bag {str(target)!r}: {type(exc).__name__}: {exc}") from None
    finally:
        shutil.rmtree(temp, ignore_errors=True)
    return target


def _copy_with_diagnostics(reader: Any, bag: Path, ros1: bool,
                           arrays: Iterator[tuple[int, str, Any]]) -> None:
    """Every message of ``reader`` but its /diagnostics, raw, with ``arrays`` merged in time."""
    if ros1:
        from rosbags.rosbag1 import Writer as Writer1

        writer: Any = Writer1(bag)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        out_conns: dict[int, Any] = {}
        for connection in reader.connections:
            if connection.topic != DIAGNOSTICS_TOPIC:
                out_conns[connection.id] = writer.add_connection(
                    connection.topic, connection.msgtype, typestore=reader.typestore)
        first = next(arrays, None)
        diag = None if first is None else writer.add_connection(
            DIAGNOSTICS_TOPIC, DIAGNOSTICS, typestore=first[2])
        pending = first
        for connection, timestamp, raw in reader.messages(
                connections=[c for c in reader.connections if c.id in out_conns]):
            while pending is not None and pending[0] <= timestamp:
                writer.write(diag, pending[0], pending[1])
                pending = next(arrays, None)
            writer.write(out_conns[connection.id], timestamp, raw)
        while pending is not None:
            writer.write(diag, pending[0], pending[1])
            pending = next(arrays, None)


def _diagnostic_arrays(records: Iterable[Any], sensors: Sequence[str], percept: str,
                       skipped: Sequence[LogProblem], ros1: bool
                       ) -> Iterator[tuple[int, bytes, Any]]:
    """(log time ns, serialized DiagnosticArray, typestore) per record, in ROS 2 (CDR) or ROS 1
    form; a stale sensor's message gives the reason of the last message of it skipped before the
    cycle, if any ("image encoding ... is not supported (topic ... message 12)")."""
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.LATEST)
    types = typestore.types
    Array = types["diagnostic_msgs/msg/DiagnosticArray"]
    Status = types["diagnostic_msgs/msg/DiagnosticStatus"]
    KeyValue = types["diagnostic_msgs/msg/KeyValue"]
    Header = types["std_msgs/msg/Header"]
    Time = types["builtin_interfaces/msg/Time"]
    serialize = typestore.serialize_ros1 if ros1 else typestore.serialize_cdr
    reasons: dict[str, str] = {}
    upcoming = iter(skipped)
    following = next(upcoming, None)
    for seq, record in enumerate(records):  # in stamp order, as the skipped messages
        data = record_data(record)
        while following is not None and following.stamp <= float(data["stamp"]):
            reasons[following.sensor] = (f"{following.reason} (topic {following.topic} "
                                         f"message {following.index})")
            following = next(upcoming, None)
        nanoseconds = int(round(float(data["stamp"]) * 1e9))
        stamp = Time(sec=nanoseconds // 10**9, nanosec=nanoseconds % 10**9)
        header = Header(seq=seq, stamp=stamp, frame_id="") if ros1 else Header(stamp=stamp,
                                                                                 frame_id="")
        statuses = [
            Status(level=s["level"], name=s["name"], message=s["message"],
                   hardware_id=s["hardware_id"],
                   values=[KeyValue(key=k, value=v) for k, v in s["values"].items()])
            for s in diagnostic_statuses(data, sensors or sorted(data.get("beliefs") or {}),
                                         percept, reasons)
        ]
        yield nanoseconds, bytes(serialize(Array(header=header, status=statuses), DIAGNOSTICS)), \
            typestore


def read_diagnostics(bag: str | os.PathLike[str]) -> list[tuple[float, list[dict[str, Any]]]]:
    """The ``/diagnostics`` of a bag as (stamp, statuses) read back with rosbags."""
    path = Path(bag)
    reader = _open_reader(path)
    out = []
    try:
        connections = [c for c in reader.connections if c.topic == DIAGNOSTICS_TOPIC]
        for connection, timestamp, raw in reader.messages(connections=connections):
            message = reader.deserialize(raw, connection.msgtype)
            out.append((timestamp / 1e9, [
                {"name": s.name, "hardware_id": s.hardware_id,
                 "level": int(s.level),
                 "message": s.message, "values": {kv.key: kv.value for kv in s.values}}
                for s in message.status]))
    finally:
        reader.close()
    return out


__all__ = ["BagSource", "LogProblem", "topic_map", "write_diagnostics", "read_diagnostics",
           "diagnostic_statuses", "OK", "WARN", "ERROR", "STALE"]
