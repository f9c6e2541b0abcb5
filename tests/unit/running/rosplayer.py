"""A robot log played to a live ROS 2 graph in log time, for the node's tests and benchmarks.

Messages are read with rosbags and deserialized into rclpy messages field by field (each
``header.stamp`` set to the message's log time, as the replay stamps samples); ``/clock`` follows
log time, so a node with ``use_sim_time`` cycles on it.  Every user of this module sets
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` of its own first
(:func:`local_ros`): DDS traffic stays on this machine.
"""

from __future__ import annotations

import array
import dataclasses
import os
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np


def local_ros(domain: int) -> None:
    """Keep DDS on this machine, on a domain of the caller's own (0..101 are valid with the
    default port mapping)."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(domain)


def domain_for(name: str) -> int:
    """A ROS domain for one test, from its name and the process id (two test runs at once
    rarely share one).  Under pytest-xdist each worker draws from a band of its own (the
    workers' tests run at the same time; a worker's own run one after another), so two tests
    running at once in one suite never share a domain."""
    workers = max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1))
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    index = int(worker[2:]) if worker[2:].isdigit() else 0
    band = 100 // min(workers, 100)
    return 1 + (index % workers) * band + (sum(name.encode()) * 31 + os.getpid()) % band


def to_rclpy(message: Any, msgtype: str) -> Any:
    """A rosbags message as the rclpy message of the same type, field by field."""
    from sfxeh.running.node import message_class

    out = message_class(msgtype)()
    types = out.get_fields_and_field_types()
    for field in dataclasses.fields(message):
        name = field.name
        if name not in types:
            continue
        value = getattr(message, name)
        current = getattr(out, name)
        kind = types[name]
        if dataclasses.is_dataclass(value):
            setattr(out, name, to_rclpy(value, _full(kind)))
        elif isinstance(value, list) and kind.startswith("sequence<") and "/" in kind:
            inner = _full(kind[len("sequence<"):].rstrip(">"))
            setattr(out, name, [to_rclpy(v, inner) for v in value])
        elif isinstance(current, array.array):
            packed = array.array(current.typecode)
            packed.frombytes(np.ascontiguousarray(value, dtype=np.dtype(current.typecode)).tobytes())
            setattr(out, name, packed)
        elif isinstance(current, bytes):
            setattr(out, name, bytes([int(value)]))
        elif isinstance(value, np.ndarray):
            setattr(out, name, value.tolist())
        else:
            setattr(out, name, type(current)(value) if current is not None else value)
    return out


def _full(kind: str) -> str:
    package, name = kind.split("/")[0], kind.split("/")[-1]
    return f"{package}/msg/{name}"


def bag_messages(bag: Path, topics: set[str] | None = None) -> Iterator[tuple[str, str, float, Any]]:
    """(topic, message type, log time s, rclpy message) of a bag, in log order, each header
    stamped with its log time."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if topics is None or c.topic in topics]
        for connection, timestamp, raw in reader.messages(connections=connections):
            message = to_rclpy(reader.deserialize(raw, connection.msgtype), connection.msgtype)
            stamp(message, timestamp / 1e9)
            yield connection.topic, connection.msgtype, timestamp / 1e9, message


def stamp(message: Any, seconds: float) -> None:
    if hasattr(message, "header"):
        ns = int(round(seconds * 1e9))
        message.header.stamp.sec = ns // 10**9
        message.header.stamp.nanosec = ns % 10**9


class Player:
    """Publishers for a bag's topics and ``/clock`` on a node of its own."""

    def __init__(self, context: Any, qos_depth: int = 1000) -> None:
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.node = Node("sfxeh_test_player", context=context)
        self._qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=qos_depth,
                               reliability=ReliabilityPolicy.RELIABLE)
        self._publishers: dict[str, Any] = {}
        from rosgraph_msgs.msg import Clock

        self._clock = self.node.create_publisher(Clock, "/clock", 10)

    def publisher(self, topic: str, msgtype: str, qos: Any = None) -> Any:
        from sfxeh.running.node import message_class

        if topic not in self._publishers:
            self._publishers[topic] = self.node.create_publisher(
                message_class(msgtype), topic, qos or self._qos)
        return self._publishers[topic]

    def publish(self, topic: str, msgtype: str, message: Any) -> None:
        self.publisher(topic, msgtype).publish(message)

    def clock(self, seconds: float) -> None:
        from builtin_interfaces.msg import Time
        from rosgraph_msgs.msg import Clock

        ns = int(round(seconds * 1e9))
        self._clock.publish(Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)))

    def matched(self, count: int, timeout: float = 10.0, but: tuple[str, ...] = ()) -> bool:
        """Wait until every publisher (but those of the topics ``but``) has ``count``
        subscribers."""
        return wait_for(lambda: all(p.get_subscription_count() >= count
                                    for t, p in self._publishers.items() if t not in but),
                        timeout)


def wait_for(condition: Callable[[], bool], timeout: float = 10.0, step: float = 0.002) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(step)
    return condition()
