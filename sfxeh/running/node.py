"""sfxeh as a live ROS 2 node: the perceptual process fed by subscriptions, cycling on ROS time.

A driver above the exception handler, as the replay is (ARCHITECTURE.md): one
:class:`~sfxeh.running.process.PerceptualProcess` per percept, fed by one subscription per
sensor topic, each message made a sample by the conversion the replay uses
(:class:`~sfxeh.io.topicfeed.TopicFeed` and :mod:`sfxeh.io.rosmsg`: the same message types,
encodings, 16-bit scales, Range rings, transforms and driver self-tests).

- **Subscriptions.**  A topic's type is read from the ROS graph (the replay reads it from the
  log); a topic not advertised yet is looked for again every second, and its sensor is STALE
  meanwhile.  Sensor-data QoS by default (best effort, keep last ``qos_depth``), or reliable
  (``-p qos_reliability:=reliable``).  A sample is stamped with its message's ``header.stamp``
  (the time the driver took the data; the arrival time on the node's clock when the driver leaves
  it zero), and a message that cannot be used is skipped: an encoding not read, a frame over the
  pixel limit, a stamp not later than the topic's previous one (out of order or duplicate), a
  stamp more than ``max_stamp_ahead`` seconds ahead of the node's clock, a topic of a type that
  does not fit its sensor.  Each (topic, reason) is warned about once, then counted; the
  sensor's data grows stale as in the replay.
- **Cycles.**  A timer on the node's clock (ROS time: ``use_sim_time`` with a ``/clock`` makes
  the cycles deterministic) runs cycle *k* at ``start + k / rate``, ``start`` the stamp of the
  first sample, as the replay does; the rate is the knowledge base's unless given.  A node that
  falls more than a second behind runs the newest cycle due and says how many it skipped.
- **Outputs.**  ``/diagnostics`` (``diagnostic_msgs/msg/DiagnosticArray``) on every change and
  at least once a second of ROS time, with the statuses the replay writes
  (:mod:`sfxeh.io.diagnosticstatus`); ``~/cycle`` (``std_msgs/msg/String``): each cycle's record,
  the JSON line ``sfxeh replay --json`` prints; ``~/alert`` (``std_msgs/msg/String``, JSON,
  reliable and transient-local, so a planner that starts late gets the last one): the planner's
  alert (an errant expectation, or a recovery that failed) with its causes, findings and the
  plan in force, each time a new one is raised.
- **The external entry point.**  ``~/report_failure`` (``std_msgs/msg/String``, JSON
  ``{"kind": "high_conflict", "sensors": ["bw_camera", "ultrasonics"]}`` or ``{"errors":
  {kind: [sensors], ...}}``, reliable): another failure detector reports a failure; the node
  handles it at once on the data at hand (:meth:`PerceptualProcess.cycle` with ``reported``)
  and answers on ``~/cycle`` (and ``~/alert`` if the planner must act).  A topic, not a
  service: ROS 2 has no standard service whose request is a failure's kind and sensors, a
  custom interface would need a compiled interface package that no wheel on the package index
  carries, and the answer is a cycle like any other, which a planner already reads on
  ``~/cycle`` and ``~/alert``.

:func:`ros_environment` says what the environment of a process that loads ``rclpy`` from the
``[ros]`` extra's wheels must hold (the wheels' library folders on ``LD_LIBRARY_PATH``, read by the
dynamic loader only at process start, and the middleware); the command line re-executes itself
with it when needed, so a plain virtual environment works.
"""

from __future__ import annotations

import glob
import json
import logging
import math
import os
import re
import sysconfig
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

from ..common.errors import InputError
from ..common.jsonsafe import finite
from ..handling.record import result_json
from ..io.diagnosticstatus import DiagnosticStatuses, Status, changed
from ..io.rosmsg import TYPES_FOR, Unusable
from ..io.topicfeed import Omission, Route, TopicFeed, routes_for
from ..knowledge import METHODS
from .process import CycleRecord, PerceptualProcess

if TYPE_CHECKING:
    from ..fusion.plan import SensingPlan
    from ..handling.caselibrary import CaseLibrary
    from ..knowledge import KnowledgeBase, Topic

log = logging.getLogger(__name__)

#: The middleware the ``[ros]`` extra installs (``ros-rmw-fastrtps-cpp``).
DEFAULT_RMW = "rmw_fastrtps_cpp"
#: Set in the environment of a process that :func:`ros_environment` prepared (no second re-exec).
PREPARED = "SFXEH_ROS_ENVIRONMENT"
#: The extra that brings rclpy and the message packages.
EXTRA_HINT = "pip install 'sfxeh[ros]'"
#: Seconds of ROS time between two /diagnostics when nothing changes.
DIAGNOSTICS_PERIOD = 1.0
TICK_SLACK = 1e-6  # seconds: a cycle is due this much before its tick (see _tick)
#: The failure kinds another detector may report.
FAILURE_KINDS = ("missing_data", "high_uncertainty", "high_conflict")


class RosUnavailable(InputError):
    """rclpy (the optional extra ``ros``) is not installed or cannot be loaded."""


# --------------------------------------------------------------------------------------------
# The environment rclpy needs
# --------------------------------------------------------------------------------------------


def _library_folders() -> list[str]:
    """The folders the ROS wheels put shared libraries in: ``<prefix>/lib`` of each install
    scheme that has rclpy, and the ``ros_*.libs`` folders beside the packages (auditwheel's)."""
    out: list[str] = []
    for scheme in dict.fromkeys([sysconfig.get_default_scheme(),
                                 f"{os.name}_user" if os.name == "posix" else "nt_user"]):
        try:
            paths = sysconfig.get_paths(scheme)
        except KeyError:
            continue
        for key in ("purelib", "platlib"):
            site = paths.get(key)
            if not site or not os.path.isdir(os.path.join(site, "rclpy")):
                continue
            lib = os.path.join(paths["data"], "lib")
            if os.path.isdir(lib):
                out.append(lib)
            out.extend(sorted(p for p in glob.glob(os.path.join(site, "ros_*.libs"))
                              if os.path.isdir(p)))
    return list(dict.fromkeys(os.path.realpath(p) for p in out))


def ros_environment(environ: Mapping[str, str]) -> dict[str, str] | None:
    """The environment to re-execute with so that rclpy loads from the ``[ros]`` wheels, or None
    when ``environ`` already serves (or no wheels are installed: importing says so then).

    The dynamic loader reads ``LD_LIBRARY_PATH`` only when a process starts, so the wheels'
    library folders must be on it before Python starts; this puts them first and names the
    middleware (``RMW_IMPLEMENTATION``, :data:`DEFAULT_RMW` unless set).  Everything else
    (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``, a Fast DDS profile) is the user's and
    kept."""
    if environ.get(PREPARED):
        return None
    folders = _library_folders()
    present = [p for p in environ.get("LD_LIBRARY_PATH", "").split(os.pathsep) if p]
    real = {os.path.realpath(p) for p in present}
    lacking = [f for f in folders if f not in real]
    if not lacking:
        return None
    env = dict(environ)
    env["LD_LIBRARY_PATH"] = os.pathsep.join(lacking + present)
    env.setdefault("RMW_IMPLEMENTATION", DEFAULT_RMW)
    env[PREPARED] = "1"
    return env


def choose_middleware(environ: Any) -> None:
    """Name the middleware the extra installs when the user named none (read by ``rclpy.init``,
    so setting it in this process is enough); RosUnavailable when the one named is not there."""
    if not str(environ.get("RMW_IMPLEMENTATION", "")).strip():
        environ["RMW_IMPLEMENTATION"] = DEFAULT_RMW
    check_middleware(environ)


def check_middleware(environ: Mapping[str, str]) -> None:
    """A RosUnavailable naming ``RMW_IMPLEMENTATION`` when its library is nowhere to be found
    (rclpy would fail deep inside ``rclpy.init`` with a less clear message)."""
    chosen = environ.get("RMW_IMPLEMENTATION", "").strip()
    if not chosen:
        return
    folders = _library_folders() + [p for p in environ.get("LD_LIBRARY_PATH", "").split(
        os.pathsep) if p]
    if not any(os.path.exists(os.path.join(f, f"lib{chosen}.so")) for f in folders):
        raise RosUnavailable(f"RMW_IMPLEMENTATION={chosen}: no lib{chosen}.so on LD_LIBRARY_PATH "
                             f"or in the installed ROS wheels (the optional extra 'ros' brings "
                             f"{DEFAULT_RMW}; unset RMW_IMPLEMENTATION to use it)")


def import_rclpy() -> Any:
    """rclpy, or RosUnavailable saying which extra to install or what failed to load."""
    import importlib.util

    if importlib.util.find_spec("rclpy") is None:
        raise RosUnavailable("sfxeh node needs the ROS 2 Python client (rclpy), the optional "
                             f"extra 'ros': {EXTRA_HINT}")
    try:
        import rclpy
        import diagnostic_msgs.msg  # noqa: F401
        import rosgraph_msgs.msg  # noqa: F401
        import sensor_msgs.msg  # noqa: F401
        import std_msgs.msg  # noqa: F401
    except ImportError as exc:
        raise RosUnavailable(f"the ROS 2 client does not load: {exc} (reinstall the extra: "
                             f"{EXTRA_HINT})") from None
    return rclpy


def message_class(msgtype: str) -> Any:
    """The rclpy class of a message type name (``sensor_msgs/msg/Image``)."""
    import importlib

    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


# --------------------------------------------------------------------------------------------
# Settings
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class NodeSettings:
    """What the command line gives the node; ROS parameters of the same names override the
    first three (``--ros-args -p rate:=5 -p method:=paper``)."""

    rate: float | None = None
    method: str | None = None
    qos_reliability: str = "best_effort"
    qos_depth: int = 10
    max_stamp_ahead: float = 1.0
    stamp: str = "header"  # or "arrival"
    ros_args: tuple[str, ...] = ()


def cycles_due(now: float, start: float, rate: float, done: int) -> int:
    """How many cycles are due at ROS time ``now`` when ``done`` ran since ``start`` (cycle *k*
    at ``start + k / rate``, as the replay ticks).

    Both times are seconds since the epoch as floats, whose step there is about a quarter of a
    microsecond: a clock published at a tick's nanosecond can read a step before
    ``start + k / rate``, so a cycle is due ``TICK_SLACK`` before its tick."""
    return math.floor((now - start + TICK_SLACK) * rate) + 1 - done


def _parameter_error(name: str, value: Any, what: str) -> InputError:
    return InputError(f"ROS parameter {name}: {what}, got {value!r}")


def validated(values: Mapping[str, Any], kb_rate: float) -> dict[str, Any]:
    """The node's parameters checked: InputError naming the parameter and what is wrong."""
    out = dict(values)
    rate = out.get("rate")
    if rate in (None, 0.0) and not isinstance(rate, bool):
        rate = kb_rate
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) \
            or rate <= 0:
        raise _parameter_error("rate", values.get("rate"), "cycles per second must be above 0")
    out["rate"] = float(rate)
    method = out.get("method") or ""
    if method and method not in METHODS:
        raise _parameter_error("method", method, f"must be one of {', '.join(METHODS)}")
    out["method"] = method or None
    if out.get("qos_reliability") not in ("best_effort", "reliable"):
        raise _parameter_error("qos_reliability", out.get("qos_reliability"),
                               "must be best_effort or reliable")
    depth = out.get("qos_depth")
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 1:
        raise _parameter_error("qos_depth", depth, "must be a whole number of messages above 0")
    ahead = out.get("max_stamp_ahead")
    if isinstance(ahead, bool) or not isinstance(ahead, (int, float)) or not ahead > 0:
        raise _parameter_error("max_stamp_ahead", ahead, "must be seconds above 0")
    if out.get("stamp") not in ("header", "arrival"):
        raise _parameter_error("stamp", out.get("stamp"), "must be header or arrival")
    return out


# --------------------------------------------------------------------------------------------
# Warnings once per topic and reason
# --------------------------------------------------------------------------------------------


_NUMBER = re.compile(r"[-+]?\d[\d_,.]*(e[-+]?\d+)?")


@dataclass
class Skips:
    """Messages skipped, per (topic, reason with its numbers blanked): the first of each is
    warned about, the rest counted."""

    counts: dict[tuple[str, str], int] = field(default_factory=dict)
    last: dict[str, str] = field(default_factory=dict)  # per sensor, the newest reason

    def add(self, sensor: str, topic: str, reason: str) -> bool:
        """Count one; True when it is the first of its kind (the caller warns)."""
        key = (topic, _NUMBER.sub("#", reason))
        first = key not in self.counts
        self.counts[key] = self.counts.get(key, 0) + 1
        self.last[sensor] = f"{reason} (topic {topic})"
        return first

    def lines(self) -> list[str]:
        return [f"{topic}: {count} message(s) skipped: {reason}"
                for (topic, reason), count in sorted(self.counts.items())]


# --------------------------------------------------------------------------------------------
# The node
# --------------------------------------------------------------------------------------------


@dataclass
class NodeTiming:
    """Latencies in wall-clock seconds, the newest :data:`KEPT` of each (benchmarks read them):
    from a cycle's timer callback to its /diagnostics published (``to_diagnostics``, cycles that
    published), from a sample's arrival to the start of the first cycle that sees it
    (``to_first_use``), and each cycle's work (``work``)."""

    KEPT = 100_000
    to_diagnostics: deque[float] = field(default_factory=lambda: deque(maxlen=NodeTiming.KEPT))
    to_first_use: deque[float] = field(default_factory=lambda: deque(maxlen=NodeTiming.KEPT))
    work: deque[float] = field(default_factory=lambda: deque(maxlen=NodeTiming.KEPT))
    #: per sensor, (stamp, arrival) of samples no cycle has seen yet
    pending: dict[str, deque[tuple[float, float]]] = field(default_factory=dict)

    def arrived(self, sensor: str, stamp: float, at: float) -> None:
        self.pending.setdefault(sensor, deque(maxlen=self.KEPT)).append((stamp, at))

    def used(self, stamp: float, at: float) -> None:
        for queue in self.pending.values():
            kept = deque(maxlen=self.KEPT)
            for item in queue:
                if item[0] <= stamp:
                    self.to_first_use.append(at - item[1])
                else:
                    kept.append(item)
            queue.clear()
            queue.extend(kept)


class SfxehNode:
    """The perceptual process of one knowledge base as a ROS 2 node (see the module).

    Made after ``rclpy.init``; :meth:`spin` runs it until :meth:`stop` (the command line calls
    that from its SIGINT/SIGTERM handler), then :meth:`close` flushes and destroys it."""

    def __init__(self, kb: "KnowledgeBase", topics: Mapping[str, "Topic"], *,
                 plan: "SensingPlan | str | None" = None, settings: NodeSettings = NodeSettings(),
                 cases: "CaseLibrary | None" = None, context: Any = None,
                 on_record: Callable[[dict[str, Any]], None] | None = None) -> None:
        import rclpy
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
        from rclpy.exceptions import ParameterException
        from rclpy.node import Node
        from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
        from std_msgs.msg import String

        self._rclpy = rclpy
        self.kb = kb
        self.topics = dict(topics)
        self._on_record = on_record
        self.node = Node("sfxeh", context=context)
        from rcl_interfaces.msg import ParameterDescriptor

        # typed by validated(), not by rclpy: -p rate:=5 (an integer) is 5 cycles a second
        loose = ParameterDescriptor(dynamic_typing=True)
        defaults = {"rate": float(settings.rate or 0.0), "method": settings.method or "",
                    "qos_reliability": settings.qos_reliability, "qos_depth": settings.qos_depth,
                    "max_stamp_ahead": float(settings.max_stamp_ahead), "stamp": settings.stamp}
        try:
            declared = {name: self.node.declare_parameter(name, value, loose).value
                        for name, value in defaults.items()}
        except (ParameterException, TypeError, ValueError) as exc:
            self.node.destroy_node()
            raise InputError(f"ROS parameter: {exc}") from None
        try:
            params = validated(declared, kb.rate)
            self.process = PerceptualProcess(kb, plan, rate=params["rate"],
                                             method=params["method"], cases=cases)
        except BaseException:
            self.node.destroy_node()
            raise
        self.params = params
        self.rate = self.process.rate
        self.name = self.node.get_name()
        self.feed = TopicFeed(self.process.kb, self.topics)
        self.statuses = DiagnosticStatuses(
            kb.strategy.percept, [s for s in kb.sensors if s in self.topics], prefix=self.name)
        self.skips = Skips()
        self.timing = NodeTiming()
        self.taken = 0            # messages made samples (or pending in a ring)
        self.cycles = 0
        self.skipped_cycles = 0
        self._lock = threading.Lock()
        self._start: float | None = None
        self._k = 0
        self._last_cycle = -math.inf
        self._last_stamp: dict[str, float] = {}
        self._routes: dict[str, list[Route]] = {}
        self._subscribed: dict[str, Any] = {}
        self._omitted: set[str] = set()
        self._published: list[Status] | None = None
        self._published_at = -math.inf
        self._alerted: tuple[Any, ...] | None = None
        self._stopped = threading.Event()

        reliability = (ReliabilityPolicy.RELIABLE if params["qos_reliability"] == "reliable"
                       else ReliabilityPolicy.BEST_EFFORT)
        self._qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=params["qos_depth"],
                               reliability=reliability, durability=DurabilityPolicy.VOLATILE)
        self._messages = MutuallyExclusiveCallbackGroup()
        self._cycling = MutuallyExclusiveCallbackGroup()
        self._diagnostics = self.node.create_publisher(
            message_class("diagnostic_msgs/msg/DiagnosticArray"), "/diagnostics", 10)
        self._cycle_out = self.node.create_publisher(String, "~/cycle", 100)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._alert_out = self.node.create_publisher(String, "~/alert", latched)
        self.node.create_subscription(
            String, "~/report_failure", self._report,
            QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE),
            callback_group=self._cycling)
        self._discover()
        self._timer = self.node.create_timer(1.0 / self.rate, self._tick,
                                             callback_group=self._cycling)
        # on sim time, a cycle runs as soon as /clock passes its tick (a timer fires in its
        # own phase, up to a period late); the clock's jump callbacks see each /clock update
        from rclpy.clock import JumpThreshold
        from rclpy.duration import Duration

        self._jumps = self.node.get_clock().create_jump_callback(
            JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=None,
                          on_clock_change=False),
            post_callback=lambda jump: self._tick())
        # the graph is read again every second of wall-clock time (also while ROS time stands)
        from rclpy.clock import Clock, ClockType

        self.node.create_timer(1.0, self._discover, callback_group=self._messages,
                               clock=Clock(clock_type=ClockType.STEADY_TIME))
        log.info("%s: %s at %g Hz (method %s), %d sensor topic(s)", self.name, kb.name,
                 self.rate, self.process.kb.method, sum(len(t.names) for t in self.topics.values()))

    # -- subscriptions -------------------------------------------------------------------------

    def _discover(self) -> None:
        """Subscribe to the map's topics that the graph now shows with a type that fits."""
        wanted = {n for t in self.topics.values() for n in t.names} | {
            t.selftest for t in self.topics.values() if t.selftest}
        if wanted <= set(self._subscribed):
            return
        advertised = dict(self.node.get_topic_names_and_types())
        types: dict[str, str] = {}
        for name in wanted:
            offered = advertised.get(name, [])
            fitting = [t for t in offered if t in _fitting(self.kb, self.topics, name)]
            if fitting or offered:
                types[name] = (fitting or offered)[0]
        routes, omissions = routes_for(self.kb, self.topics, types)
        for name, topic_routes in routes.items():
            if name in self._subscribed:
                continue
            self._routes[name] = topic_routes
            self._subscribed[name] = self.node.create_subscription(
                message_class(topic_routes[0].msgtype), name,
                lambda message, topic=name: self._take(topic, message), self._qos,
                callback_group=self._messages)
            log.info("%s: subscribed to %s (%s) for %s", self.name, name,
                     topic_routes[0].msgtype, ", ".join(r.sensor for r in topic_routes))
        for left in omissions:
            self._omission(left)

    def _omission(self, left: Omission) -> None:
        if left.carried is None:
            return  # not advertised yet: looked for again; its sensor is stale meanwhile
        if left.topic not in self._omitted:
            self._omitted.add(left.topic)
            self.skips.add(left.sensor, left.topic, str(left))
            log.warning("%s: %s; not subscribed", self.name, left)

    def _take(self, topic: str, message: Any) -> None:
        """One message: its samples fed to the process, or skipped with a warning once per
        topic and reason (each sensor reading the topic on its own: one that cannot use it does
        not keep it from another)."""
        routes = self._routes[topic]
        try:
            stamp = self._stamp_of(topic, message)
        except Unusable as exc:
            for route in routes:
                self._skip(route.sensor, topic, str(exc))
            stamp = None
        for route in routes if stamp is not None else ():
            try:
                sample = self.feed.sample(route, message, stamp)
                if sample is not None:
                    self.process.feed(sample)
                    self._fed(sample.sensor, stamp)
            except (Unusable, InputError) as exc:
                self._skip(route.sensor, topic, str(exc))
            except Exception as exc:  # a message no conversion expects: never a traceback
                self._skip(route.sensor, topic, f"cannot be used: {type(exc).__name__}: {exc}")
        with self._lock:
            self.taken += 1

    def _skip(self, sensor: str, topic: str, reason: str) -> None:
        if self.skips.add(sensor, topic, reason):
            log.warning("%s: sensor %r: topic %s: %s; skipped (said once for this topic and "
                        "reason)", self.name, sensor, topic, reason)

    def _fed(self, sensor: str, stamp: float) -> None:
        with self._lock:
            self.timing.arrived(sensor, stamp, time.monotonic())
            first = self._start is None
            if first or (self.cycles == 0 and stamp < self._start):
                self._start = stamp
        if first:  # the timer's phase from now on: close to start + k / rate
            self._timer.reset()

    def _stamp_of(self, topic: str, message: Any) -> float:
        now = self._now()
        header = getattr(message, "header", None)
        stamp = now
        if self.params["stamp"] == "header" and header is not None:
            # nanoseconds / 1e9, as the replay turns a log's time into seconds (the same float)
            given = (header.stamp.sec * 10**9 + header.stamp.nanosec) / 1e9
            if given > 0:
                stamp = given
        if stamp > now + self.params["max_stamp_ahead"]:
            raise Unusable(f"stamp {stamp:.6f} s is {stamp - now:.3f} s ahead of the node's "
                           f"clock (more than max_stamp_ahead {self.params['max_stamp_ahead']:g} s)")
        last = self._last_stamp.get(topic)
        if last is not None and stamp <= last:
            what = "the same as" if stamp == last else "earlier than"
            raise Unusable(f"stamp {stamp:.6f} s is {what} the topic's previous one "
                           f"({last:.6f} s)")
        self._last_stamp[topic] = stamp
        return stamp

    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds / 1e9

    # -- cycles --------------------------------------------------------------------------------

    def _tick(self) -> None:
        began = time.monotonic()
        now = self._now()
        with self._lock:
            start = self._start
        if start is None:
            self._publish_statuses(None, now)
            return
        due = cycles_due(now, start, self.rate, self._k)
        if due <= 0:
            return
        limit = max(1, int(math.ceil(self.rate)))
        if due > limit:  # more than a second behind: the newest cycle due, the rest skipped
            self.skipped_cycles += due - 1
            log.warning("%s: %d cycle(s) skipped: the node fell %.3f s behind", self.name,
                        due - 1, (due - 1) / self.rate)
            self._k += due - 1
            due = 1
        for _ in range(due):
            self._cycle(start + self._k / self.rate, began=began)
            self._k += 1

    def _cycle(self, stamp: float, reported: Mapping[str, Sequence[str]] | None = None, *,
               began: float | None = None) -> None:
        self._last_cycle = stamp
        began = time.monotonic() if began is None else began
        with self._lock:
            self.timing.used(stamp, time.monotonic())
        try:
            record = self.process.cycle(stamp, reported)
        except InputError as exc:  # a reported failure that does not fit the plan in force
            log.warning("%s: reported failure not handled: %s", self.name, exc)
            return
        self.cycles += 1
        data = record.to_json()
        # /diagnostics first: it is what a monitor waits for; the cycle's JSON and the alert
        # are written after it (their order among themselves is the replay's)
        if self._publish_statuses(data, stamp):
            self.timing.to_diagnostics.append(time.monotonic() - began)
        self._cycle_out.publish(_string(data))
        if self._on_record is not None:
            self._on_record(data)
        self.timing.work.append(record.elapsed_ms / 1000.0)
        self._publish_alert(record, data)

    def _publish_statuses(self, data: Mapping[str, Any] | None, stamp: float) -> bool:
        """Publish /diagnostics if the statuses changed or a period passed; whether it did."""
        if data is None:  # no cycle ran: the last statuses again, or "no data yet"
            if stamp - self._published_at < DIAGNOSTICS_PERIOD:
                return False
            statuses = self._published or self.statuses.waiting(
                self.process.plan.id, self.process.plan.sensors, stamp)
        else:
            statuses = self.statuses.update(data, self.skips.last)
            if not changed(self._published, statuses) and \
                    stamp - self._published_at < DIAGNOSTICS_PERIOD:
                self._published = statuses
                return False
        self._diagnostics.publish(diagnostic_array(statuses, stamp))
        self._published, self._published_at = statuses, stamp
        return True

    def _publish_alert(self, record: CycleRecord, data: Mapping[str, Any]) -> None:
        if record.status != "planner_alerted" or record.result is None:
            if record.status == "no_failure":
                self._alerted = None
            return
        full = result_json(record.result)
        alert = {"stamp": record.stamp, "alert": record.alert,
                 "causes": data.get("causes"), "findings": full.get("findings"),
                 "plan": data.get("plan_after"), "failure": data.get("failure"),
                 "reported": data.get("reported")}
        key = (alert["alert"], json.dumps(alert["causes"], sort_keys=True),
               json.dumps(alert["plan"], sort_keys=True))
        if key == self._alerted:
            return
        self._alerted = key
        self._alert_out.publish(_string(alert))
        log.warning("%s: planner alerted: %s", self.name, record.alert)

    # -- the external entry point ----------------------------------------------------------------

    def _report(self, message: Any) -> None:
        try:
            errors = parse_report(str(message.data), self.process.plan.sensors)
        except InputError as exc:
            if self.skips.add("~/report_failure", "~/report_failure", str(exc)):
                log.warning("%s: ~/report_failure: %s; ignored", self.name, exc)
            return
        self._tick()  # the cycles due first, so stamps only grow
        self._cycle(max(self._now(), self._last_cycle), errors)

    # -- running -------------------------------------------------------------------------------

    def spin(self, executor: Any = None) -> None:
        """Run the node's callbacks until :meth:`stop`."""
        from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

        # one thread: a callback runs to its end before the next, so nothing is in flight
        # when the node stops (messages wait in their queues while a cycle runs)
        own = executor is None
        executor = executor or SingleThreadedExecutor(context=self.node.context)
        executor.add_node(self.node)
        try:
            while not self._stopped.is_set() and self._rclpy.ok(context=self.node.context):
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.remove_node(self.node)
            if own:
                executor.shutdown(timeout_sec=5.0)

    def stop(self) -> None:
        self._stopped.set()

    def close(self) -> None:
        """Flush the last statuses, end the transforms' runner, destroy the node."""
        try:
            if self._published is not None:
                self._diagnostics.publish(diagnostic_array(self._published, self._now()))
        except Exception as exc:  # the context may already be shut down
            log.debug("last /diagnostics not published: %s", exc)
        self.feed.close()
        self.node.destroy_node()

    def summary_lines(self) -> list[str]:
        lines = [f"{self.name}: {self.cycles} cycle(s), {self.taken} message(s) taken"
                 + (f", {self.skipped_cycles} cycle(s) skipped for falling behind"
                    if self.skipped_cycles else "")]
        return lines + self.skips.lines()


def _fitting(kb: "KnowledgeBase", topics: Mapping[str, "Topic"], name: str) -> tuple[str, ...]:
    from ..io.rosmsg import DIAGNOSTICS

    out: list[str] = []
    for sid, topic in topics.items():
        if name in topic.names:
            out.extend(TYPES_FOR.get(kb.sensors[sid].data, ()))
        if name == topic.selftest:
            out.append(DIAGNOSTICS)
    return tuple(out)


def parse_report(text: str, plan_sensors: Sequence[str]) -> dict[str, list[str]]:
    """A ~/report_failure payload as {failure kind: sensors}: JSON ``{"kind": K, "sensors":
    [...]}`` or ``{"errors": {K: [...], ...}}``; InputError saying what is wrong."""
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise InputError(f"not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise InputError('give {"kind": KIND, "sensors": [SENSOR, ...]} or {"errors": {KIND: '
                         '[SENSOR, ...]}}')
    if "errors" in data:
        errors = data["errors"]
    elif "kind" in data:
        errors = {data["kind"]: data.get("sensors")}
    else:
        raise InputError('no "kind" (or "errors") in the report')
    if not isinstance(errors, dict) or not errors:
        raise InputError('"errors" must map failure kinds to lists of sensors')
    out: dict[str, list[str]] = {}
    for kind, sensors in errors.items():
        if kind not in FAILURE_KINDS:
            raise InputError(f"failure kind {kind!r} is not one of {', '.join(FAILURE_KINDS)}")
        if not isinstance(sensors, list) or not sensors or not all(
                isinstance(s, str) for s in sensors):
            raise InputError(f"the sensors of {kind} must be a non-empty list of sensor ids")
        unknown = [s for s in sensors if s not in plan_sensors]
        if unknown:
            raise InputError(f"{kind} names {', '.join(map(repr, unknown))}, not in the plan in "
                             f"force (sensors: {', '.join(plan_sensors)})")
        out[kind] = sensors
    return out


def _string(data: Any) -> Any:
    from std_msgs.msg import String

    clean, _ = finite(data)
    return String(data=json.dumps(clean, allow_nan=False))


def diagnostic_array(statuses: Sequence[Status], stamp: float) -> Any:
    """The statuses as an rclpy DiagnosticArray stamped ``stamp``."""
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    ns = max(0, int(round(stamp * 1e9)))
    out = DiagnosticArray()
    out.header.stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
    out.status = [DiagnosticStatus(level=bytes([s.level]), name=s.name, message=s.message,
                                   hardware_id=s.hardware_id,
                                   values=[KeyValue(key=k, value=v) for k, v in s.values])
                  for s in statuses]
    return out


__all__ = ["DEFAULT_RMW", "FAILURE_KINDS", "NodeSettings", "NodeTiming", "RosUnavailable", "SfxehNode",
           "Skips", "check_middleware", "choose_middleware", "diagnostic_array", "import_rclpy", "message_class",
           "parse_report", "ros_environment", "validated"]
