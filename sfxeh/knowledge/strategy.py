"""``strategy.yaml``: the sensing strategy: percept, thresholds, plans, activation conditions,
initial plan."""

from __future__ import annotations

from typing import Mapping

from ..fusion.plan import SensingPlan, Thresholds, _bodies, find_cycle
from ..common.located import Located, LocatedList
from ..fusion.strategy import PRECONDITION_STATES, Activation, SensingStrategy, StrategyEntry

from .base import _LoaderBase
from .model import (DEFAULT_HISTORY, DEFAULT_RATE, Description, Precondition, SensorSpec,
                    _reachable)


class StrategyFile(_LoaderBase):
    """Loads ``strategy.yaml``."""

    def load_strategy(self, descriptions: Mapping[str, Description],
                      sensors: Mapping[str, SensorSpec],
                      preconditions: Mapping[str, Precondition]
                      ) -> tuple[SensingStrategy | None, str]:
        file = "strategy.yaml"
        doc = self.doc(file)
        if doc is None:
            return None, ""
        if not self.top(file, doc, ["percept", "plans"], ["label", "initial", "thresholds", "rate",
                                                          "history"]):
            return None, ""
        percept = self.string(file, doc, "percept", file)
        if percept is None:
            return None, ""
        label = self.string(file, doc, "label", file, percept) or percept
        for kind, table in (("description", descriptions), ("sensor", sensors)):
            if percept in table:
                self.error(file, doc.line_of("percept"), f"percept {percept!r} is also declared as "
                           f"a {kind} in sensors.yaml")
                return None, label
        base = self.thresholds(file, doc, Thresholds(), "strategy")
        entries: list[StrategyEntry] = []
        lines: dict[str, int] = {}
        for index, entry in self.items(file, doc, "plans"):
            pid, where = self.declaration(file, entry, "id", "plan", index, lines)
            ok = self.keys(file, entry, where, ["id", "graph"], ["activation", "thresholds"])
            if pid is None or not ok:
                continue
            plan = self.plan(file, entry, pid, percept, descriptions, sensors, base)
            activation = self.activation(file, entry, pid, plan, sensors, preconditions)
            if plan is not None and activation is not None:
                entries.append(StrategyEntry(plan, activation))
        initial = self.string(file, doc, "initial", file) if "initial" in doc else None
        if initial is None and entries and "initial" not in doc:
            initial = entries[0].plan.id
        elif initial is not None and initial not in lines and lines:
            self.error(file, doc.line_of("initial"), f"initial plan {initial!r} is not one of the "
                       f"plans ({', '.join(lines) or 'none'})")
        if not lines and "plans" in doc and isinstance(doc["plans"], LocatedList):
            self.error(file, doc.line_of("plans"), "the sensing strategy has no plan")
        self.shadowed(file, entries, lines, initial)
        if not entries or initial is None or initial not in {e.plan.id for e in entries}:
            return None, label
        bits = tuple((s.id, s.bit) for s in sensors.values())
        return SensingStrategy(percept, tuple(entries), initial, bits), label

    def thresholds(self, file: str, entry: Located, base: Thresholds, where: str) -> Thresholds:
        if "thresholds" not in entry:
            return base
        table = self.mapping(file, entry["thresholds"], f"{where} thresholds",
                             entry.line_of("thresholds"))
        if table is None:
            return base
        where = f"{where} thresholds"
        names = ("missing_data", "high_uncertainty", "high_conflict")
        self.keys(file, table, where, [], names)
        values, valid = {}, True
        for key in names:
            number = self.number(file, table, key, where, 0.0, 1.0, getattr(base, key))
            valid = valid and number is not None
            values[key] = number if number is not None else getattr(base, key)
        if (valid and values["high_uncertainty"] > values["missing_data"]
                and ("high_uncertainty" in table or "missing_data" in table)):
            key = "high_uncertainty" if "high_uncertainty" in table else "missing_data"
            line = table.line_of(key)
            self.error(file, line, f"{where}: high_uncertainty {values['high_uncertainty']:g} is "
                       f"above missing_data {values['missing_data']:g}")
        return Thresholds(**values)

    def plan(self, file: str, entry: Located, pid: str, percept: str,
             descriptions: Mapping[str, Description], sensors: Mapping[str, SensorSpec],
             base: Thresholds) -> SensingPlan | None:
        where = f"plan {pid!r}"
        thresholds = self.thresholds(file, entry, base, where)
        graph_raw = self.mapping(file, entry["graph"], f"{where} graph", entry.line_of("graph"))
        if graph_raw is None:
            return None
        graph: dict[str, tuple[str, ...]] = {}
        broken: set[str] = set()  # nodes whose children are not a list (reported)
        ok = True
        # Structure first: each node and the list of its children.
        for node in graph_raw:
            listed = self.ids(file, graph_raw, node, where, "ids",
                              f"{where} graph: children of {node!r}")
            if listed is None:
                ok = False
                broken.add(node)
            else:
                graph[node] = tuple(child for child, _ in listed)
        typo = False  # an undeclared node: its parent's "has no children" is the same mistake
        for node in graph:
            line = graph_raw.line_of(node)
            if node in sensors or node in self.rejected["sensor"]:
                self.error(file, line, f"{where} graph: sensor {node!r} cannot have children")
                ok = False
            elif node != percept and self.undeclared("description", node, descriptions):
                self.error(file, line, f"{where} graph: node {node!r} is neither the percept "
                           f"{percept!r} nor a declared description")
                ok, typo = False, True
            elif node != percept and node not in descriptions:
                ok = False
        if percept not in graph and ok:
            self.error(file, entry.line_of("graph"), f"{where} graph has no root node for the "
                       f"percept {percept!r}")
            return None
        cycle = find_cycle(percept, graph)
        if cycle:
            self.error(file, graph_raw.line_of(cycle[-2]), f"{where} is not a DAG: cycle "
                       + " -> ".join(cycle))
            return None
        unresolved = False  # a child that is not declared: its node may look unreachable
        for node, children in graph.items():
            line = graph_raw.line_of(node)
            for child in children:
                if child in broken:
                    continue
                if child in graph or child in sensors or child == percept:
                    if (child in sensors and node in descriptions
                            and sensors[child].observes in descriptions
                            and sensors[child].observes != node):
                        self.error(file, line, f"{where} graph: sensor {child!r} observes "
                                   f"{sensors[child].observes!r}, not {node!r}")
                        ok = False
                    continue
                ok, unresolved = False, True
                if child in descriptions:
                    if not typo:
                        self.error(file, line, f"description {child!r} in {where} graph has no "
                                   "children")
                elif node == percept:
                    if self.undeclared("description", child, descriptions):
                        self.not_declared(file, line, "description", child, f"{where} graph")
                elif self.undeclared("sensor", child, sensors):
                    self.not_declared(file, line, "sensor", child, f"{where} graph")
        if percept not in graph:
            return None
        reachable = _reachable(percept, graph)
        for node in graph:
            if node not in reachable and not unresolved and not typo:
                self.error(file, graph_raw.line_of(node), f"{where} graph: node {node!r} is not "
                           f"reachable from the percept {percept!r}")
                ok = False
        if not ok:
            return None
        bodies = _bodies(percept, graph)
        if not bodies:
            self.error(file, entry.line_of("graph"), f"{where} has no body of evidence")
            return None
        for body in bodies:
            kinds = {sensors[s].type for s in body.sensors}
            if len(kinds) > 1:
                self.error(file, graph_raw.line_of(body.description),
                           f"{where}: body of evidence {body.description!r} mixes sensor types "
                           f"{', '.join(sorted(kinds))}; like sensors must share one type")
                ok = False
        used = [s for b in bodies for s in b.sensors]
        twice = sorted({s for s in used if used.count(s) > 1})
        if twice:
            self.error(file, entry.line_of("graph"), f"{where}: sensor(s) {', '.join(twice)} "
                       "observe more than one body of evidence")
            ok = False
        return SensingPlan(pid, percept, tuple(graph.items()), thresholds) if ok else None

    def activation(self, file: str, entry: Located, pid: str, plan: SensingPlan | None,
                   sensors: Mapping[str, SensorSpec],
                   preconditions: Mapping[str, Precondition]) -> Activation | None:
        where = f"plan {pid!r} activation"
        before = self.errors()
        if "activation" not in entry:
            if plan is None:
                return None
            return Activation(sum(sensors[s].bit for s in plan.sensors))
        table = self.mapping(file, entry["activation"], where, entry.line_of("activation"))
        if table is None:
            return None
        self.keys(file, table, where, [], ["sensors", "environment"])
        needed: tuple[str, ...] = plan.sensors if plan is not None else ()
        if "sensors" in table:
            listed = self.ids(file, table, "sensors", where, "sensor ids")
            if listed is not None:
                needed, complete = self.refs(file, listed, "sensor", where, sensors)
                missing = [s for s in plan.sensors if s not in needed] if plan else []
                if missing and complete:
                    self.warn(file, table.line_of("sensors"), f"{where} does not require "
                              f"sensor(s) {', '.join(missing)} that the plan uses")
        env: list[tuple[str, str]] = []
        if "environment" in table:
            envmap = self.mapping(file, table["environment"], f"{where} environment",
                                  table.line_of("environment"))
            for key, state in (envmap or {}).items():
                line = envmap.line_of(key) if envmap is not None else None
                if key not in preconditions:
                    if self.undeclared("pre-condition", key, preconditions):
                        self.not_declared(file, line, "pre-condition", key, where)
                elif state not in PRECONDITION_STATES:
                    self.error(file, line, f"{where}: {key} must be one of "
                               f"{', '.join(PRECONDITION_STATES)}, got {state!r}")
                else:
                    env.append((key, state))
        if self.errors() > before:  # not what the author meant: keep it out of the comparisons
            return None
        return Activation(sum(sensors[s].bit for s in needed if s in sensors), tuple(env))

    def shadowed(self, file: str, entries: list[StrategyEntry], lines: Mapping[str, int],
                 initial: str | None) -> None:
        """Warn about plans that earlier plans with weaker conditions always win over.

        Re-selection excludes the plan being replaced, so a plan behind exactly one such plan is
        still chosen when that one fails; behind two or more it never is.  The initial plan is
        chosen directly and is not concerned.
        """
        for j, later in enumerate(entries):
            if later.plan.id == initial:
                continue
            b = later.activation
            winners = [e.plan.id for e in entries[:j]
                       if (e.activation.sensor_mask & ~b.sensor_mask) == 0
                       and set(e.activation.environment) <= set(b.environment)]
            line = lines.get(later.plan.id)
            if len(winners) == 1:
                self.warn(file, line, f"plan {later.plan.id!r} is only selected to replace plan "
                          f"{winners[0]!r}: plan {winners[0]!r} comes first and its activation "
                          "conditions hold whenever these do")
            elif winners:
                names = ", ".join(repr(w) for w in winners)
                self.warn(file, line, f"plan {later.plan.id!r} can never be selected: plans "
                          f"{names} come first and the activation conditions of each hold "
                          "whenever these do")

    def load_process(self) -> tuple[float, int]:
        """strategy.yaml ``rate`` (cycles per second) and ``history`` (frames/scans kept)."""
        file = "strategy.yaml"
        doc = self.doc(file)
        if doc is None:
            return DEFAULT_RATE, DEFAULT_HISTORY
        rate = self.number(file, doc, "rate", file, 0.0, 1000.0, DEFAULT_RATE, positive=True)
        history = self.integer(file, doc, "history", file, 1, 1000, DEFAULT_HISTORY)
        return rate or DEFAULT_RATE, history
