"""``recovery.yaml``: the cache of recovery cases, rounds, the deadline, how schemes are chosen."""

from __future__ import annotations

from typing import Any, Mapping

from ..common.located import Located, LocatedList
from ..fusion.strategy import PRECONDITION_STATES

from .base import _LoaderBase
from .model import (CAUSES, CHOICES, DEFAULT_PROVEN_AFTER, DEFAULT_RESTORE_INTERVAL,
                    DEFAULT_RESTORE_PASSES, SCHEMES, Precondition, RecoveryCase,
                    SchemeCondition, SensorSpec, _kind)


class RecoveryFile(_LoaderBase):
    """Loads ``recovery.yaml``."""

    def load_recovery(self, sensors: Mapping[str, SensorSpec],
                      preconditions: Mapping[str, Precondition],
                      hypotheses: Mapping[str, tuple[str, ...]]
                      ) -> tuple[list[RecoveryCase], int, float]:
        file = "recovery.yaml"
        doc = self.doc(file)
        cases: list[RecoveryCase] = []
        if doc is None:
            return cases, 3, 2.0
        self.top(file, doc, ["cases"], ["max_rounds", "deadline", "choose", "restore",
                                        "proven_after"])
        rounds = doc.get("max_rounds", 3)
        if isinstance(rounds, bool) or not isinstance(rounds, int) or not 1 <= rounds <= 100:
            self.error(file, doc.line_of("max_rounds"), f"max_rounds must be an integer in "
                       f"[1, 100], got {_kind(rounds)}")
            rounds = 3
        deadline = self.number(file, doc, "deadline", file, 0.0, 3600.0, 2.0, positive=True) or 2.0
        producible = {c for causes in hypotheses.values() for c in causes} | {"errant_expectation"}
        types = {s.type for s in sensors.values()}
        seen: dict[tuple[Any, ...], int] = {}
        before = self.errors()
        for index, entry in self.items(file, doc, "cases"):
            line = entry.line
            where = f"recovery case {index + 1}"
            if not self.keys(file, entry, where, ["cause"],
                             ["precondition", "sensor_type", "sensor", "scheme", "schemes"]):
                continue
            cause = entry["cause"]
            if cause not in CAUSES:
                self.error(file, entry.line_of("cause"), f"{where}: unknown cause {cause!r} "
                           f"(known: {', '.join(CAUSES)})")
                continue
            if cause not in producible and "hypothesis" not in self.incomplete:
                self.error(file, entry.line_of("cause"),
                           f"{where} is for cause {cause!r}, which no hypothesis in "
                           "hypotheses.yaml can produce")
            precondition = self.string(file, entry, "precondition", where)
            if precondition is not None:
                if cause != "environmental_change":
                    self.error(file, entry.line_of("precondition"),
                               f"{where}: a pre-condition only applies to cause "
                               "environmental_change")
                elif self.undeclared("pre-condition", precondition, preconditions):
                    self.not_declared(file, entry.line_of("precondition"), "pre-condition",
                                      precondition, where)
            sensor_type = self.string(file, entry, "sensor_type", where)
            if sensor_type is not None and self.undeclared("sensor type", sensor_type, types):
                self.error(file, entry.line_of("sensor_type"),
                           f"sensor type {sensor_type!r} in {where} is not declared: no sensor in "
                           "sensors.yaml has that type")
            sensor = self.string(file, entry, "sensor", where)
            if sensor is not None:
                if self.undeclared("sensor", sensor, sensors):
                    self.not_declared(file, entry.line_of("sensor"), "sensor", sensor, where)
                elif (sensor in sensors and sensor_type is not None
                      and sensors[sensor].type != sensor_type):
                    self.error(file, entry.line_of("sensor"),
                               f"{where} can never match: sensor {sensor!r} has type "
                               f"{sensors[sensor].type!r}, not {sensor_type!r}")
            parsed = self.schemes(file, entry, where, sensors, preconditions)
            if parsed is None:
                continue
            schemes, conditions = parsed
            key = (cause, precondition, sensor_type, sensor)
            if key in seen:
                self.warn(file, line, f"{where} matches the same causes as recovery case "
                          f"{seen[key] + 1}: only one of them is ever chosen")
            seen.setdefault(key, index)
            self.scheme_lines[len(cases)] = self.listed_lines
            cases.append(RecoveryCase(cause, schemes, precondition, sensor_type, sensor,
                                      f"{self.rel(file)}:{line}", conditions))
        if (self.errors() == before and "cases" in doc
                and not any(c.cause == "errant_expectation" for c in cases)):
            self.warn(file, doc.line_of("cases"), "no recovery case for errant_expectation: the "
                      "planner is alerted by default")
        return cases, rounds, deadline

    def load_restore(self) -> tuple[float, int, int]:
        """recovery.yaml ``restore: {interval: seconds, passes: n}`` and ``proven_after``."""
        file = "recovery.yaml"
        doc = self.doc(file)
        interval, passes = DEFAULT_RESTORE_INTERVAL, DEFAULT_RESTORE_PASSES
        if doc is None:
            return interval, passes, DEFAULT_PROVEN_AFTER
        proven = self.integer(file, doc, "proven_after", file, 1, 100000, DEFAULT_PROVEN_AFTER)
        if "restore" not in doc:
            return interval, passes, proven
        table = self.mapping(file, doc["restore"], "restore", doc.line_of("restore"))
        if table is None or not self.keys(file, table, "restore", [], ["interval", "passes"]):
            return interval, passes, proven
        found = self.number(file, table, "interval", "restore", 0.0, 86400.0, interval,
                            positive=True)
        interval = interval if found is None else found
        passes = self.integer(file, table, "passes", "restore", 1, 1000, passes)
        return interval, passes, proven

    def load_choice(self) -> str:
        doc = self.doc("recovery.yaml")
        if doc is None or "choose" not in doc:
            return CHOICES[0]
        choice = doc["choose"]
        if choice not in CHOICES:
            self.error("recovery.yaml", doc.line_of("choose"),
                       f"choose must be one of {', '.join(CHOICES)}, got {_kind(choice)}")
            return CHOICES[0]
        return str(choice)

    def schemes(self, file: str, entry: Located, where: str, sensors: Mapping[str, SensorSpec],
                preconditions: Mapping[str, Precondition]
                ) -> tuple[tuple[str, ...], tuple[SchemeCondition, ...]] | None:
        """A case's ``scheme`` (one) or ``schemes`` (a list; an item may carry ``when``)."""
        if "scheme" in entry and "schemes" in entry:
            self.error(file, entry.line_of("schemes"), f"{where}: give scheme or schemes, not both")
            return None
        listed: list[tuple[str, int, SchemeCondition]] = []
        if "schemes" in entry:
            value = entry["schemes"]
            if not isinstance(value, LocatedList):
                self.error(file, entry.line_of("schemes"), f"{where}: schemes must be a list of "
                           f"schemes, got {_kind(value)}")
                return None
            if not value:
                self.error(file, entry.line_of("schemes"), f"{where}: schemes is empty (give one "
                           f"of {', '.join(SCHEMES)})")
                return None
            for index, item in enumerate(value):
                line = value.line_of(index)
                if isinstance(item, str) and item.strip():
                    listed.append((item, line, SchemeCondition()))
                elif isinstance(item, Located):
                    parsed = self.conditional_scheme(file, item, where, sensors, preconditions)
                    if parsed is None:
                        return None
                    listed.append((parsed[0], line, parsed[1]))
                else:
                    self.error(file, line, f"{where}: schemes must be a list of schemes, got "
                               f"{_kind(item)} in it")
                    return None
        elif "scheme" in entry:
            one = self.string(file, entry, "scheme", where)
            if one is None:
                return None
            listed = [(one, entry.line_of("scheme"), SchemeCondition())]
        else:
            self.error(file, entry.line, f"{where}: needs a scheme (one of {', '.join(SCHEMES)})")
            return None
        bad = [(s, line) for s, line, _ in listed if s not in SCHEMES]
        for scheme, line in bad:
            self.error(file, line, f"{where}: unknown scheme {scheme!r} (known: "
                       f"{', '.join(SCHEMES)})")
        if bad:
            return None
        self.listed_lines = tuple(line for _, line, _ in listed)
        return tuple(s for s, _, _ in listed), tuple(c for _, _, c in listed)

    def conditional_scheme(self, file: str, item: Located, where: str,
                           sensors: Mapping[str, SensorSpec],
                           preconditions: Mapping[str, Precondition]
                           ) -> tuple[str, SchemeCondition] | None:
        """``{scheme: replace, when: {available: [ids], environment: {pre-condition: state}}}``."""
        if not self.keys(file, item, where, ["scheme"], ["when"]):
            return None
        name = self.string(file, item, "scheme", where)
        if name is None:
            return None
        if "when" not in item:
            return name, SchemeCondition()
        when = self.mapping(file, item["when"], f"{where}: when", item.line_of("when"))
        if when is None or not self.keys(file, when, f"{where}: when", [],
                                         ["available", "environment"]):
            return None
        available: tuple[str, ...] = ()
        if "available" in when:
            listed = self.ids(file, when, "available", where, "sensor ids")
            if listed is None:
                return None
            for sensor, line in listed:
                if self.undeclared("sensor", sensor, sensors):
                    self.not_declared(file, line, "sensor", sensor, f"{where} when")
            available = tuple(s for s, _ in listed)
        environment: list[tuple[str, str]] = []
        if "environment" in when:
            table = self.mapping(file, when["environment"], f"{where}: when environment",
                                 when.line_of("environment"))
            for key, state in (table or {}).items():
                line = table.line_of(key) if table is not None else None
                if self.undeclared("pre-condition", key, preconditions):
                    self.not_declared(file, line, "pre-condition", key, f"{where} when")
                elif state not in PRECONDITION_STATES:
                    self.error(file, line, f"{where}: when {key} must be one of "
                               f"{', '.join(PRECONDITION_STATES)}, got {_kind(state)}")
                else:
                    environment.append((key, str(state)))
        return name, SchemeCondition(available, tuple(environment))
