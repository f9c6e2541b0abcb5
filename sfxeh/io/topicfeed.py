"""A knowledge base's topics as the samples of its sensors: what each message on them means.

The one place where a message on a sensor's topic becomes a :class:`~sfxeh.io.stream.Sample`,
shared by the replay of a robot log (:mod:`sfxeh.io.rosbag`, messages deserialized by
``rosbags``) and the live ROS 2 node (:mod:`sfxeh.running.node`, messages from ``rclpy``
subscriptions).  It reads only the messages' fields by name, so a rosbags dataclass and an rclpy
message convert alike, and leaves the decoding of each message type to the conversion functions
of :mod:`sfxeh.io.rosmsg` (images, laser scans, Range readings, self-test levels).

A :class:`TopicFeed` is made for a topic map (:func:`~sfxeh.io.rosbag.topic_map`) and the message
type each topic carries; :meth:`TopicFeed.samples` takes one message:

- a sensor's data topic gives that sensor's sample: an image, a scalar reading (a std_msgs
  Float64 or Float32), or ranges through the topic's
  transform (sensor-module code, called across the boundary of
  :mod:`sfxeh.sensing` in the isolation in force and within the sensor's budget),
  as wide as the sensor's first reading;
- the Range topics of a ring give one ring sample each time every transducer has reported again;
- a self-test topic (``diagnostic_msgs/msg/DiagnosticArray``) gives the sensor's on-board
  self-test from the status named for it: ``OK`` and ``WARN`` pass, ``ERROR`` fails, ``STALE``
  says nothing.

A message that cannot be used raises :class:`Unusable` with the reason; the caller skips it (its
sensor's data grows stale) and says so.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from ..common.errors import InputError
from .rosmsg import (COMPRESSED, DIAGNOSTICS, ERROR, FLOAT32, FLOAT64, IMAGE, LASER_SCAN, RANGE,
                     STALE, TYPES_FOR, Unusable, compressed_image, image, laser_ranges, level_of,
                     range_reading, scalar_reading)
from ..fusion.validity import validity_of
from .stream import Sample

if TYPE_CHECKING:
    from ..knowledge import KnowledgeBase, Topic

log = logging.getLogger(__name__)

#: A transform that overran its budget this many times in a row is called no more (on thread
#: isolation each overrun leaves a thread running; the sensor stays stale from then on).
MAX_OVERRUNS = 3


@dataclass(frozen=True)
class Route:
    """Where the messages of one topic go: a sensor's data (``position``: a Range topic's
    transducer in its ring) or its self-test."""

    sensor: str
    topic: str
    role: str  # "data" or "selftest"
    msgtype: str
    position: int = 0


@dataclass(frozen=True)
class Omission:
    """A topic of the map that is not routed: absent (``carried`` None) or carrying a message
    type its sensor cannot read (``expected`` lists those it can)."""

    sensor: str
    topic: str
    role: str  # "data" or "selftest"
    carried: str | None
    expected: tuple[str, ...]
    data: str  # the sensor's data (sensors.yaml ``data``)

    def __str__(self) -> str:
        what = "self-test topic" if self.role == "selftest" else "topic"
        if self.carried is None:
            return f"sensor {self.sensor!r}: {what} {self.topic} is not there"
        return (f"sensor {self.sensor!r}: {what} {self.topic} carries {self.carried}, which does "
                f"not fit its {'self-test' if self.role == 'selftest' else self.data} (expected "
                f"{' or '.join(self.expected)})")


def routes_for(kb: "KnowledgeBase", topics: Mapping[str, "Topic"],
               types: Mapping[str, str]) -> tuple[dict[str, list[Route]], list[Omission]]:
    """The routes of every topic of ``topics`` found in ``types`` ({topic: message type}) with a
    type its sensor reads, and the topics left out (:class:`Omission`).

    A sensor whose data no ROS message type carries, or several data topics that are not all
    Range topics, is an InputError: the topic map cannot be read at all."""
    routes: dict[str, list[Route]] = {}
    left_out: list[Omission] = []
    for sid, topic in topics.items():
        spec = kb.sensors[sid]
        allowed = TYPES_FOR.get(spec.data, ())
        if not allowed:
            raise InputError(f"sensor {sid!r} has data {spec.data!r} in sensors.yaml: no ROS "
                             "message type carries it (image, ranges or scalar)")
        for position, name in enumerate(topic.names):
            msgtype = types.get(name)
            if msgtype is None or msgtype not in allowed:
                left_out.append(Omission(sid, name, "data", msgtype, allowed, spec.data))
                continue
            if len(topic.names) > 1 and msgtype != RANGE:
                raise InputError(f"sensor {sid!r} names {len(topic.names)} topics: only "
                                 f"sensor_msgs/msg/Range topics form a ring, {name} carries "
                                 f"{msgtype}")
            routes.setdefault(name, []).append(Route(sid, name, "data", msgtype, position))
        if topic.selftest is None:
            continue
        msgtype = types.get(topic.selftest)
        if msgtype != DIAGNOSTICS:
            left_out.append(Omission(sid, topic.selftest, "selftest", msgtype, (DIAGNOSTICS,),
                                     spec.data))
        else:
            routes.setdefault(topic.selftest, []).append(
                Route(sid, topic.selftest, "selftest", msgtype))
    return routes, left_out


class TopicFeed:
    """The samples a topic map's messages give, one message at a time (see the module).

    Not thread-safe: one caller feeds it (the replay's loop, the node's executor)."""

    def __init__(self, kb: "KnowledgeBase", topics: Mapping[str, "Topic"]) -> None:
        self.kb = kb
        self.topics = topics  # the caller's map, as it stands at each message
        self._rings: dict[str, list[tuple[float, int] | None]] = {
            sid: [None] * len(t.names) for sid, t in self.topics.items() if len(t.names) > 1}
        self._widths: dict[str, int] = {}
        self._overruns: dict[str, int] = {}
        self._runner: Any = None  # the sensor-module runner of the transforms, made when needed

    def close(self) -> None:
        """End the transforms' runner (its worker process, if any)."""
        if self._runner is not None:
            self._runner.close()
            self._runner = None

    def sample(self, route: Route, message: Any, stamp: float) -> Sample | None:
        """The sample of ``route``'s sensor this message gives at ``stamp`` (None: nothing yet,
        a ring still waiting for transducers, or a self-test that says nothing), or
        :class:`Unusable`."""
        sid = route.sensor
        topic = self.topics[sid]
        if route.role == "selftest":
            wanted = topic.status or sid
            for status in message.status:
                if wanted in (status.name, status.hardware_id):
                    level = level_of(status.level)
                    if level == STALE:
                        return None
                    return Sample(stamp, sid, "selftest", "fail" if level == ERROR else "pass")
            return None
        if route.msgtype == IMAGE:
            return Sample(stamp, sid, "image", image(message, topic.scale))
        if route.msgtype == COMPRESSED:
            return Sample(stamp, sid, "image", compressed_image(message, topic.scale))
        if route.msgtype in (FLOAT64, FLOAT32):
            return Sample(stamp, sid, "scalar", np.array([scalar_reading(message)]))
        if route.msgtype == LASER_SCAN:
            ranges, validity = laser_ranges(message)
            extra = {"angle_min": float(message.angle_min),
                     "angle_increment": float(message.angle_increment),
                     "range_min": float(message.range_min), "range_max": float(message.range_max)}
            return self._ranges(stamp, sid, topic, ranges, validity, extra)
        # Range: one transducer of a ring (or a one-transducer sensor), with its REP 117 code
        reading = range_reading(message)
        if len(topic.names) == 1:
            return self._ranges(stamp, sid, topic, np.array([reading[0]]),
                                np.array([reading[1]], dtype=np.uint8), {})
        ring = self._rings[sid]
        ring[route.position] = reading
        if any(r is None for r in ring):
            return None
        values = np.array([r[0] for r in ring if r is not None], dtype=np.float64)
        codes = np.array([r[1] for r in ring if r is not None], dtype=np.uint8)
        self._rings[sid] = [None] * len(ring)
        return self._ranges(stamp, sid, topic, values, codes, {})

    def _ranges(self, stamp: float, sid: str, topic: "Topic", ranges: np.ndarray,
                validity: np.ndarray, geometry: Mapping[str, float]) -> Sample:
        """A ranges sample of ``sid`` with its validity (:mod:`sfxeh.fusion.validity`): through
        its transform if it has one (whose ranges are then judged against the sensor's
        ``range:``), and as wide as its first one (the process keeps scans of one width)."""
        if topic.transform_function is not None:
            ranges = self._transform(sid, topic, ranges, validity, geometry)
            validity = validity_of(ranges, self.kb.sensors[sid].range)
        width = self._widths.setdefault(sid, ranges.size)
        if ranges.size != width:
            what = f"transform {topic.transform} returned" if topic.transform else "has"
            raise Unusable(f"{what} {ranges.size} ranges, the sensor's earlier data had {width}")
        return Sample(stamp, sid, "ranges", ranges, validity)

    def _transform(self, sid: str, topic: "Topic", ranges: np.ndarray, validity: np.ndarray,
                   geometry: Mapping[str, float]) -> np.ndarray:
        """The topic's reading through the knowledge base's transform, called across the
        sensor-module boundary like extractors and diagnostics: in the isolation in force,
        within the sensor's budget, its result checked; whatever goes wrong makes this message
        :class:`Unusable`."""
        from ..knowledge import DEFAULT_BUDGET
        from ..sensing import Reading, SensorQuery, new_runner

        overruns = self._overruns.get(sid, 0)
        if overruns >= MAX_OVERRUNS:
            raise Unusable(f"transform {topic.transform} is no longer called: it overran its "
                           f"budget {overruns} times in a row")
        scan = ranges.reshape(1, -1).copy()
        scan.flags.writeable = False
        codes = validity.reshape(1, -1).copy()
        codes.flags.writeable = False
        query = SensorQuery(sensors=(sid,), params={**topic.params, **geometry},
                            scans={sid: scan}, validity={sid: codes},
                            types={sid: self.kb.sensors[sid].type})
        budget = self.kb.sensors[sid].budget or DEFAULT_BUDGET
        if self._runner is None:
            self._runner = new_runner()
        result, timed_out = self._runner.run(topic.transform_function, query, budget, Reading)
        if timed_out:
            self._overruns[sid] = overruns + 1
            raise Unusable(f"transform {topic.transform} gave no answer within its budget of "
                           f"{budget:.3f} s")
        self._overruns[sid] = 0
        if not isinstance(result, Reading):
            raise Unusable(f"transform {topic.transform} failed: {result.reason}")
        return np.array(result.ranges)


__all__ = ["MAX_OVERRUNS", "Omission", "Route", "TopicFeed", "routes_for"]
