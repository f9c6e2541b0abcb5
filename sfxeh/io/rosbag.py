"""ROS logs as sample sources and diagnostics sinks: rosbag2 (sqlite3 and MCAP) and ROS 1 bags.

Reading and writing go through the ``rosbags`` library (pure Python, no ROS install) and raw images
through ``rosbags-image``; nothing here decodes a message by hand.  A bag is read in log time (the
time the recorder received each message), and each message of a mapped topic becomes a
:class:`~sfxeh.io.stream.Sample` of its sensor:

what each message means is :mod:`sfxeh.io.topicfeed`'s (the routing of topics to sensors: Range
rings, transforms, driver self-tests) and :mod:`sfxeh.io.rosmsg`'s (each message type and
encoding), the conversion the live ROS 2 node shares.

What makes the log unusable (not a bag, truncated or corrupt, empty, a topic not in it, a topic
whose type does not fit the sensor's data) is an :class:`~sfxeh.common.errors.InputError` naming the bag,
the topic and the message index.  A message that cannot be used (an unsupported image encoding, a
frame that does not decode, a log time earlier than the one before) is skipped and reported in
:attr:`BagSource.problems`: that sensor's data grows old and the perceptual process marks it
STALE, while the rest of the replay goes on.

:func:`write_diagnostics` writes a copy of a bag with ``/diagnostics`` added: one
``diagnostic_msgs/msg/DiagnosticArray`` per cycle with the statuses the live node publishes
(:mod:`sfxeh.io.diagnosticstatus`), so ``rqt_runtime_monitor`` and Foxglove show sfxeh's view next
to the raw data.
"""

from __future__ import annotations

import logging
import math
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path, PurePath
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Mapping, Sequence

from ..common.errors import InputError, PathError
from ..common.files import describe, described, input_problem, output_target, read_input, refuse_input
from . import decompression
from .cyclerecord import record_data
from .diagnosticstatus import DiagnosticStatuses
from .rosmsg import DIAGNOSTICS, ERROR, OK, STALE, WARN, Unusable
from .stream import Sample
from .topicfeed import Route, TopicFeed, routes_for

if TYPE_CHECKING:
    from ..knowledge import KnowledgeBase, Topic

log = logging.getLogger(__name__)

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


#: The largest rosbag2 ``metadata.yaml`` read (bytes); a recorder's is a few kilobytes.
MAX_METADATA_BYTES = 16 * 1024 * 1024


def _regular(path: Path, what: str) -> None:
    """InputError unless ``path`` is a regular file (a FIFO would block the read for ever, a
    device never ends)."""
    problem = input_problem(path, sys.maxsize)
    if problem is not None:
        raise PathError(str(path), problem, f"cannot read {what}")


def _storage_files(folder: Path) -> list[Path]:
    """The storage files a rosbag2 folder's metadata.yaml names (as the bag library finds
    them: by name, in the folder), metadata.yaml checked first: a regular file within
    MAX_METADATA_BYTES.  Empty when it names none the way the library reads them."""
    import yaml

    metadata = folder / "metadata.yaml"
    problem = input_problem(metadata, MAX_METADATA_BYTES)
    if problem is not None:
        raise PathError(str(metadata), problem, "cannot read robot log metadata")
    try:
        data = yaml.safe_load(read_input(metadata, MAX_METADATA_BYTES))
        names = data["rosbag2_bagfile_information"]["relative_file_paths"]
        return [folder / PurePath(str(name)).name for name in names]
    except Exception:  # the bag library says what is wrong with it
        return []


def _checked_target(path: Path) -> Path:
    """What the bag library is given for ``path``, every file it will read checked first."""
    if not path.exists():
        what, missing = described(path)
        raise PathError(str(path), f"is {what}", "cannot read robot log", missing=missing)
    # rosbags takes a ROS 1 bag as a file and a rosbag2 as its folder; a bare .mcap or .db3 file
    # of a rosbag2 without its metadata.yaml is read from its folder.
    target = path
    if not path.is_dir():
        _regular(path, "robot log")
        if path.suffix in (".mcap", ".db3") and os.path.lexists(path.parent / "metadata.yaml"):
            target = path.parent
    if target.is_dir() and os.path.lexists(target / "metadata.yaml"):
        for storage in _storage_files(target):
            if os.path.lexists(storage):
                _regular(storage, "robot log storage file")
    return target


def _open_reader(path: Path) -> Any:
    from rosbags.highlevel import AnyReader

    target = _checked_target(path)
    decompression.install()
    try:
        reader = AnyReader([target])
        reader.open()
    except InputError:  # a decompression limit
        raise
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
        self._feed = TopicFeed(kb, self.topics)
        self._reader = _open_reader(self.path)
        try:
            self._routes = self._check()
        except BaseException:
            self._reader.close()
            raise

    def _check(self) -> dict[str, list[Route]]:
        """Every mapped topic is in the log with a type that fits its sensor: else InputError."""
        reader = self._reader
        if reader.message_count == 0:
            raise _bag_error(self.path, "is empty (no messages)")
        types = {c.topic: c.msgtype for c in reader.connections}
        listing = ", ".join(f"{t} ({m})" for t, m in sorted(types.items()))
        routes, omissions = routes_for(self.kb, self.topics, types)
        stale: set[str] = set()
        for left in omissions:
            sid = left.sensor
            if left.carried is not None and left.role == "selftest":
                raise _bag_error(self.path, f"self-test topic {left.topic} of sensor {sid!r} "
                                 f"carries {left.carried}, not {DIAGNOSTICS}")
            if left.carried is not None:
                raise _bag_error(self.path, f"topic {left.topic} carries {left.carried}, which "
                                 f"does not fit the {left.data} data of sensor {sid!r} (expected "
                                 f"{' or '.join(left.expected)})")
            if left.role == "selftest":
                log.warning("sensor %r: self-test topic %s is not in the log", sid, left.topic)
            elif sid in self.required:
                raise _bag_error(self.path, f"has no topic {left.topic} (for sensor {sid!r}); "
                                 f"its topics: {listing}")
            elif sid not in stale:
                stale.add(sid)
                self.problems.append(LogProblem(sid, left.topic, 0, 0.0, "topic not in the log"))
                log.warning("sensor %r: topic %s is not in the log: stale throughout", sid,
                            left.topic)
        routes = {name: [r for r in rs if r.sensor not in stale] for name, rs in routes.items()}
        routes = {name: rs for name, rs in routes.items() if rs}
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
        total = 0
        try:
            stream = reader.messages(connections=connections)
            while True:
                topic = "?"
                try:
                    connection, timestamp, raw = next(stream)
                except StopIteration:
                    break
                except InputError:  # a decompression limit
                    raise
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
                        sample = self._feed.sample(route, message, stamp)
                    except Unusable as skip:
                        self._problem(route, index, stamp, str(skip))
                        continue
                    if sample is not None:
                        yield sample
        finally:
            reader.close()
            self._feed.close()

    def _problem(self, route: Route, index: int, stamp: float, reason: str) -> None:
        problem = LogProblem(route.sensor, route.topic, index, stamp, reason)
        self.problems.append(problem)
        log.warning("%s", problem)


# --------------------------------------------------------------------------------------------
# /diagnostics out
# --------------------------------------------------------------------------------------------


def write_diagnostics(in_bag: str | os.PathLike[str], out_bag: str | os.PathLike[str],
                      records: Iterable[Any], *, sensors: Sequence[str] = (), percept: str = "percept",
                      problems: Iterable[LogProblem] = (), prefix: str = "sfxeh") -> Path:
    """Write a copy of ``in_bag`` with ``/diagnostics`` added, one DiagnosticArray per cycle
    record at the cycle's stamp; the path written.

    A rosbag2 becomes a rosbag2 folder with MCAP storage (its messages copied byte for byte), a
    ROS 1 bag a ROS 1 bag file.  The copy is built in a temporary folder beside ``out_bag`` and
    renamed into place, so a reader never sees half a bag; ``out_bag`` must be new, or a bag of
    the same kind written earlier (replaced; through a symbolic link, its target), and never
    the input itself (:func:`output_bag_target`); a ``/diagnostics`` topic of the input is left
    out.
    """
    source = Path(in_bag)
    target = output_bag_target(in_bag, out_bag)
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
                records, sensors, percept, skipped, ros1, prefix))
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


def output_bag_target(in_bag: str | os.PathLike[str], out_bag: str | os.PathLike[str]) -> Path:
    """Where :func:`write_diagnostics` writes for ``out_bag``: a symbolic link's target (the
    link stays a link), never a path that is, holds or lies in the input log (PathError, before
    anything is read or written)."""
    target = Path(out_bag)
    if target.is_symlink():
        if not target.exists():
            raise PathError(str(target), describe(target), "cannot write bag")
        target = Path(os.path.realpath(target))
    refuse_input(target, [in_bag], "cannot write bag")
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
                       skipped: Sequence[LogProblem], ros1: bool, prefix: str = "sfxeh"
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
    tracker: DiagnosticStatuses | None = None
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
        if tracker is None:
            tracker = DiagnosticStatuses(percept, sensors or sorted(data.get("beliefs") or {}),
                                         prefix=prefix)
        statuses = [
            Status(level=s.level, name=s.name, message=s.message, hardware_id=s.hardware_id,
                   values=[KeyValue(key=k, value=v) for k, v in s.values])
            for s in tracker.update(data, reasons)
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


__all__ = ["BagSource", "LogProblem", "MAX_METADATA_BYTES", "output_bag_target", "topic_map",
           "write_diagnostics", "read_diagnostics", "OK", "WARN", "ERROR", "STALE"]
