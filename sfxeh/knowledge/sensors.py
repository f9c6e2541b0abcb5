"""``sensors.yaml``: descriptions (features) and the robot's sensors."""

from __future__ import annotations

import difflib
from typing import Any, Mapping

from ..common.located import Located
from .base import _LoaderBase
from ..fusion.validity import RangeLimits
from .model import (
    DATA_KINDS, SENSOR_DISPLAY_KEYS, TOPIC_NAME, Description, SensorDisplay, SensorSpec, Topic,
    _kind,
)

#: The most earlier readings a sensor may keep (sensors.yaml ``history``).
MAX_HISTORY = 1000


class SensorsFile(_LoaderBase):
    """Loads ``sensors.yaml``."""

    def load_descriptions(self) -> dict[str, Description]:
        file = "sensors.yaml"
        doc = self.doc(file)
        out: dict[str, Description] = {}
        if doc is None:
            return out
        self.top(file, doc, ["descriptions", "sensors"], ["stale_after"])
        if "descriptions" not in doc:
            self.incomplete.add("description")
            return out
        table = self.mapping(file, doc["descriptions"], "descriptions", doc.line_of("descriptions"))
        if table is None:
            self.incomplete.add("description")
            return out
        for key, value in table.items():
            where = f"description {key!r}"
            if value is None:
                out[key] = Description(key, key)
                continue
            entry = self.mapping(file, value, where, table.line_of(key))
            if entry is None:
                self.rejected["description"].add(key)
                continue
            self.keys(file, entry, where, [], ["label"])
            out[key] = Description(key, self.string(file, entry, "label", where, key) or key)
        return out

    def load_sensors(self, descriptions: Mapping[str, Description]) -> dict[str, SensorSpec]:
        file = "sensors.yaml"
        doc = self.doc(file)
        out: dict[str, SensorSpec] = {}
        if doc is None:
            return out
        if "sensors" not in doc:
            self.incomplete.update(("sensor", "sensor type"))
            return out
        entries = self.items(file, doc, "sensors")
        first: dict[str, int] = {}
        pending_backups: list[tuple[str, list[tuple[str, int]]]] = []
        groups: dict[str, tuple[str, str, str]] = {}
        for index, entry in entries:
            sid, where = self.declaration(file, entry, "id", "sensor", index, first)
            ok = self.keys(file, entry, where, ["id", "type", "observes"],
                           ["label", "data", "selftest", "group", "backups", "budget",
                            "extractor", "stale_after", "topic", "range", "history",
                            "display"])
            stype = self.string(file, entry, "type", where) if "type" in entry else None
            if stype is None:
                self.incomplete.add("sensor type")
            observes = self.string(file, entry, "observes", where) if "observes" in entry else None
            if sid is None:
                continue
            if not ok or stype is None or observes is None:
                self.rejected["sensor"].add(sid)
                continue
            if self.undeclared("description", observes, descriptions):
                self.error(file, entry.line_of("observes"),
                           f"sensor {sid!r} observes description {observes!r}, which is not "
                           "declared under descriptions")
            data = self.string(file, entry, "data", where, "none") or "none"
            if data not in DATA_KINDS:
                guess = difflib.get_close_matches(data, DATA_KINDS, n=1, cutoff=0.6)
                hint = f" (did you mean {guess[0]!r}?)" if guess else ""
                self.error(file, entry.line_of("data"),
                           f"{where}: data must be one of {', '.join(DATA_KINDS)}, got "
                           f"{data!r}{hint}")
            selftest = entry.get("selftest", False)
            if not isinstance(selftest, bool):
                self.error(file, entry.line_of("selftest"),
                           f"{where}: selftest must be true or false, got {_kind(selftest)}")
                selftest = False
            group = self.string(file, entry, "group", where)
            if group is not None:
                seen = groups.get(group)
                if seen and (seen[0], seen[1]) != (stype, observes):
                    self.error(file, entry.line_of("group"),
                               f"sensor {sid!r} is in like-sensor group {group!r} with "
                               f"{seen[2]!r} but differs in type or description: like sensors "
                               "share both")
                groups.setdefault(group, (stype, observes, sid))
            backups: tuple[str, ...] = ()
            if "backups" in entry:
                listed = self.ids(file, entry, "backups", where, "sensor ids")
                if listed:
                    pending_backups.append((sid, listed))
                    backups = tuple(b for b, _ in listed)
            self.type_lines[sid] = entry.line_of("type")
            self.entries["sensor"][sid] = entry
            extractor, extractor_function, extractor_params = self.extractor(file, entry, where)
            out[sid] = SensorSpec(
                id=sid, type=stype, label=self.string(file, entry, "label", where, sid) or sid,
                observes=observes, data=data, bit=1 << len(out), selftest=selftest, group=group,
                backups=backups, budget=self.budget(file, entry, where, None),
                extractor=extractor, extractor_function=extractor_function,
                extractor_params=extractor_params,
                stale_after=self.number(file, entry, "stale_after", where, 0.0, 86400.0, None,
                                        positive=True),
                topic=self.topic(file, entry, where, data),
                range=self.limits(file, entry, where, data),
                history=self.integer(file, entry, "history", where, 0, MAX_HISTORY, 0),
                display=SensorDisplay(**self.display(file, entry, where, SENSOR_DISPLAY_KEYS)),
            )
        for sid, listed in pending_backups:
            for backup, line in listed:
                if backup == sid:
                    self.error(file, line, f"sensor {sid!r} names itself as its backup")
                elif self.undeclared("sensor", backup, out):
                    self.not_declared(file, line, "sensor", backup, f"sensor {sid!r} backups")
        if not out and not first and "sensor" not in self.incomplete:
            self.error(file, doc.line_of("sensors"), "no sensors declared")
        return out

    def load_staleness(self, sensors: Mapping[str, SensorSpec]) -> dict[str, float]:
        """sensors.yaml ``stale_after: {default: seconds, <sensor type>: seconds}``."""
        file = "sensors.yaml"
        doc = self.doc(file)
        if doc is None or "stale_after" not in doc:
            return {}
        table = self.mapping(file, doc["stale_after"], "stale_after", doc.line_of("stale_after"))
        if table is None:
            return {}
        types = {s.type for s in sensors.values()}
        out: dict[str, float] = {}
        for key in table:
            if key != "default" and self.undeclared("sensor type", key, types):
                self.error(file, table.line_of(key), f"stale_after: {key!r} is neither default "
                           "nor a sensor type of sensors.yaml")
                continue
            seconds = self.number(file, table, key, "stale_after", 0.0, 86400.0, None,
                                  positive=True)
            if seconds is not None:
                out[str(key)] = seconds
        return out

    def limits(self, file: str, entry: Located, where: str, data: str) -> RangeLimits | None:
        """A range sensor's ``range: {min: metres, max: metres}`` (or ``[min, max]``)."""
        if "range" not in entry:
            return None
        line = entry.line_of("range")
        if data != "ranges":
            self.error(file, line, f"{where}: range gives a range sensor's [min, max]; this "
                       f"sensor's data is {data}")
            return None
        value = entry["range"]
        if isinstance(value, list) and len(value) == 2:
            low, high = value
        elif isinstance(value, dict):
            table = self.mapping(file, value, f"{where}: range", line)
            if table is None or not self.keys(file, table, f"{where}: range", ["min", "max"], []):
                return None
            low, high = table["min"], table["max"]
        else:
            self.error(file, line, f"{where}: range must be {{min: metres, max: metres}} or "
                       f"[min, max], got {_kind(value)}")
            return None
        if not all(not isinstance(v, bool) and isinstance(v, (int, float)) for v in (low, high)):
            self.error(file, line, f"{where}: range min and max must be numbers of metres, "
                       f"got {_kind(low)} and {_kind(high)}")
            return None
        try:
            return RangeLimits(float(low), float(high))
        except ValueError as exc:
            self.error(file, line, f"{where}: range: {exc}")
            return None

    def topic_names(self, file: str, value: Any, where: str, line: int | None
                    ) -> tuple[str, ...] | None:
        names = [value] if isinstance(value, str) else value
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            self.error(file, line, f"{where} must be a topic name or a list of them, got "
                       f"{_kind(value)}")
            return None
        bad = [n for n in names if not TOPIC_NAME.match(n)]
        if bad:
            self.error(file, line, f"{where}: {bad[0]!r} is not a ROS topic name")
            return None
        if len(set(names)) != len(names):
            self.error(file, line, f"{where} names a topic twice")
            return None
        return tuple(names)

    def topic(self, file: str, entry: Located, where: str, data: str) -> Topic | None:
        """A sensor's ``topic:`` entry (see :meth:`topic_value`)."""
        if "topic" not in entry:
            return None
        return self.topic_value(file, entry["topic"], entry.line_of("topic"), f"{where}: topic",
                                data)

    def topic_value(self, file: str, value: Any, line: int | None, label: str,
                    data: str) -> Topic | None:
        """``/name``, ``[/range_0, /range_1, ...]`` or ``{name: /scan, transform:
        module:function, params: {...}, selftest: /diagnostics, status: driver, scale: 0.05}``
        (sensors.yaml ``topic:``, a scenario's ``topics:``) of a sensor whose data is ``data``:
        a transform makes ranges, a scale reads 16-bit images."""
        if not isinstance(value, dict):
            names = self.topic_names(file, value, label, line)
            return Topic(names) if names else None
        table = self.mapping(file, value, label, line)
        if table is None or not self.keys(file, table, label, ["name"],
                                          ["transform", "params", "selftest", "status", "scale"]):
            return None
        names = self.topic_names(file, table["name"], f"{label}: name", table.line_of("name"))
        transform = function = None
        if "transform" in table and data != "ranges":
            self.error(file, table.line_of("transform"), f"{label}: transform makes a range "
                       f"sensor's ranges (from a LaserScan or Range topic); this sensor's data "
                       f"is {data}")
        elif "transform" in table:
            transform = str(table["transform"])
            function = self.function(file, table, "transform", f"{label} transform", None)
        if "scale" in table and data != "image":
            self.error(file, table.line_of("scale"), f"{label}: scale reads a 16-bit image "
                       f"into 8 bits; this sensor's data is {data}")
        selftest = None
        if "selftest" in table:
            listed = self.topic_names(file, table["selftest"], f"{label}: selftest",
                                      table.line_of("selftest"))
            if listed and len(listed) != 1:
                self.error(file, table.line_of("selftest"), f"{label}: selftest is one topic")
            selftest = listed[0] if listed else None
        status = self.string(file, table, "status", label) if "status" in table else None
        scale = self.number(file, table, "scale", label, 0.0, 255.0, None, positive=True)
        if names is None:
            return None
        return Topic(names, transform, function, self.params(file, table, label), selftest, status,
                     scale)
