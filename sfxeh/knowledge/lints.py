"""The checks across files: what no single file's schema can see (a corroborator that cannot
be checked, a sensor read that declares no data, backups that cannot take a sensor's place,
keys a function does not read, pre-conditions outside every plan)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

from .. import sensing
from ..common.located import Located, LocatedList
from ..fusion.strategy import SensingStrategy

from .base import _LoaderBase
from .model import (Description, Diagnostic, Precondition, RecoveryCase, SensorSpec, _kind,
                    _unresolved)
from .sourcekeys import DATA_FIELDS, data_fields, source_keys


#: How a problem names a function whose keys were read from its source.
FROM_SOURCE = ", as its source reads them"


class CrossFileLints(_LoaderBase):
    """The checks that need several files, run once every file is loaded."""

    def undiagnosed(self, sensors: Mapping[str, SensorSpec],
                    diagnostics: Mapping[str, Diagnostic]) -> None:
        """Warn about sensor types no diagnostic examines (at the first such sensor's type)."""
        if "diagnostic" in self.incomplete:
            return
        found: dict[str, list[str]] = {}
        for spec in sensors.values():
            if spec.type not in diagnostics and spec.type not in self.rejected["diagnostic"]:
                found.setdefault(spec.type, []).append(spec.id)
        for stype, ids in found.items():
            self.warn("sensors.yaml", self.type_lines.get(ids[0]),
                      f"sensor type {stype!r} ({'sensor' if len(ids) == 1 else 'sensors'} "
                      f"{', '.join(ids)}) has no diagnostic in "
                      "diagnostics.yaml: a malfunction of it can never be confirmed")

    def unchecked_uses(self, sensors: Mapping[str, SensorSpec],
                       preconditions: Mapping[str, Precondition],
                       diagnostics: Mapping[str, Diagnostic]) -> None:
        """A challenge may rely on a sensor it uses actively only when that sensor can be checked
        first (a diagnostic for its type, or an on-board self-test): an error at the ``uses``
        entry otherwise, since a broken corroborator would confirm or deny a change unseen."""
        if "diagnostic" in self.incomplete:
            return
        for pre in preconditions.values():
            where, lines = self.use_lines.get(pre.id, (f"pre-condition {pre.id!r}", {}))
            for user in pre.uses:
                spec = sensors[user]
                if (spec.selftest or spec.type in diagnostics or spec.data == "none"
                        or spec.type in self.rejected["diagnostic"]):
                    continue  # (without data, without_data says what to do)
                self.error("preconditions.yaml", lines.get(user),
                           f"{where} uses sensor {user!r} actively, but {user!r} cannot be "
                           f"checked: no diagnostic for its type {spec.type!r} in "
                           f"diagnostics.yaml and no on-board self-test; add a diagnostic for "
                           f"type {spec.type!r} to diagnostics.yaml or 'selftest: true' to "
                           f"sensor {user!r} in sensors.yaml")

    def sensor_line(self, sid: str, key: str) -> int | None:
        """The line of a sensor's ``key``, or of its ``id`` when the key is left to its default."""
        entry = self.entries["sensor"].get(sid)
        if entry is None:
            return None
        return entry.line_of(key) if key in entry else entry.line_of("id")

    def without_data(self, sensors: Mapping[str, SensorSpec],
                     preconditions: Mapping[str, Precondition],
                     diagnostics: Mapping[str, Diagnostic]) -> None:
        """A sensor that declares ``data: none`` gives its sensor modules nothing but, with
        ``selftest: true``, its self-test outcome.  So it may be used actively or diagnosed only
        with a self-test (the outcome is what the function reads); a challenge needs the data of
        its dependent sensors unless it uses a sensor with data actively (that sensor may then
        measure the environment for them); and an extractor of such a sensor would never run.
        One error per sensor, at its ``data``, naming every function that needs its data."""
        needs: dict[str, list[str]] = {}
        testable: dict[str, bool] = {}  # whether a self-test would do for every need

        def need(sid: str, what: str, selftest_does: bool) -> None:
            needs.setdefault(sid, []).append(what)
            testable[sid] = testable.get(sid, True) and selftest_does

        for pre in preconditions.values():
            for user in pre.uses:
                if sensors[user].data == "none" and not sensors[user].selftest:
                    need(user, f"the {pre.id} challenge, which uses it actively", True)
            if not any(sensors[u].data != "none" for u in pre.uses):
                for sid in pre.expected:
                    if sensors[sid].data == "none":
                        need(sid, f"the {pre.id} challenge, which it depends on (and which uses "
                             "no sensor with data actively)", False)
        for sid, spec in sensors.items():
            diagnostic = diagnostics.get(spec.type)
            if diagnostic is not None and spec.data == "none" and not spec.selftest:
                need(sid, f"the diagnostic for its type ({diagnostic.reference})", True)
            if spec.extractor is not None and spec.data == "none":
                need(sid, f"its extractor ({spec.extractor})", False)
        for sid, what in needs.items():
            fix = ("; declare its data (image, ranges or scalar), or 'selftest: true' if its "
                   "on-board self-test is all they read" if testable[sid] else
                   "; declare its data (image, ranges or scalar)")
            self.error("sensors.yaml", self.sensor_line(sid, "data"),
                       f"sensor {sid!r} has data: none, but its data is read by "
                       f"{'; '.join(what)}{fix}")

    def misread_data(self, sensors: Mapping[str, SensorSpec],
                     diagnostics: Mapping[str, Diagnostic]) -> None:
        """An extractor or diagnostic that reads another kind of data than its sensor's (a
        scalar sensor's extractor that reads ``query.frames``) would get none of it, every
        time: an error at the sensor's extractor, or at the diagnostic's function, naming what
        the source reads and what the sensor sends.  Only functions whose source can be read
        and that read some data field directly (or in a helper of their module) are judged."""
        judged: set[tuple[str, int | None]] = set()
        for sid, spec in sensors.items():
            field = DATA_FIELDS.get(spec.data)
            if field is None:
                continue
            table = self.entries["sensor"][sid].get("extractor")
            uses = []
            if spec.extractor_function not in (None, _unresolved) and isinstance(table, Located):
                uses.append((spec.extractor_function, spec.extractor or "", "its extractor",
                             "sensors.yaml", table.line_of("function")))
            diagnostic = diagnostics.get(spec.type)
            if diagnostic is not None and diagnostic.function not in (None, _unresolved):
                uses.append((diagnostic.function, diagnostic.reference,
                             f"the diagnostic for its type {spec.type!r}", "diagnostics.yaml",
                             self.entries["diagnostic"][spec.type].line_of("function")))
            for function, reference, role, file, line in uses:
                read = data_fields(function)
                if not read or field in read or (file, line) in judged:
                    continue
                judged.add((file, line))
                kinds = {v: k for k, v in DATA_FIELDS.items()}
                what = " and ".join(f"query.{f} ({kinds[f]} data)" for f in sorted(read))
                self.error(file, line, f"sensor {sid!r} sends {spec.data} data (query.{field}), "
                           f"but {role}, {reference}, reads {what}: it would get none; name a "
                           f"function that reads query.{field}, or correct the sensor's data")

    def self_corroboration(self, preconditions: Mapping[str, Precondition]) -> None:
        """A sensor whose data is subject to a pre-condition cannot vouch for it: when the
        pre-condition is violated its data is what the change spoils."""
        for pre in preconditions.values():
            where, lines = self.use_lines.get(pre.id, (f"pre-condition {pre.id!r}", {}))
            for user in pre.uses:
                if user in pre.expected:
                    self.error("preconditions.yaml", lines.get(user),
                               f"{where} uses sensor {user!r} actively, but {user!r} depends on "
                               "it too (under expected): a sensor cannot corroborate a "
                               "pre-condition its own data is subject to")

    def unlike_backups(self, descriptions: Mapping[str, Description],
                       sensors: Mapping[str, SensorSpec],
                       strategy: SensingStrategy | None) -> None:
        """Warn about backups that ``replace`` cannot put in the sensor's place (recovery,
        ``viable_backup``): one observing another description is attached as a body of its own
        under the percept instead, and one of another type is refused among like sensors.
        ``strategy`` is None when some plan is not known (the like sensors in plans are not)."""
        bodies: dict[str, tuple[str, str]] = {}  # sensor -> (its body, plan) where it has company
        for entry in strategy.entries if strategy is not None else ():
            for body in entry.plan.bodies:
                if len(body.sensors) > 1:
                    for sid in body.sensors:
                        bodies.setdefault(sid, (body.description, entry.plan.id))
        for sid, spec in sensors.items():
            entry = self.entries["sensor"][sid]
            listed = entry.get("backups")
            for index, backup in enumerate(spec.backups):
                if backup not in sensors or backup == sid:
                    continue
                line = listed.line_of(index) if isinstance(listed, LocatedList) else None
                other = sensors[backup]
                if spec.observes not in descriptions or other.observes not in descriptions:
                    continue  # reported as not declared
                if other.observes != spec.observes:
                    self.warn("sensors.yaml", line,
                              f"sensor {sid!r} backup {backup!r} observes {other.observes!r}, "
                              f"not {spec.observes!r}: replace would not put it in the place "
                              f"of {sid!r} but prune that body of evidence and attach {backup!r} "
                              f"under the percept as a body of {other.observes!r}")
                elif other.type != spec.type and (spec.group or sid in bodies):
                    where = (f"group {spec.group!r}" if spec.group else
                             f"body {bodies[sid][0]!r} of plan {bodies[sid][1]!r}")
                    self.warn("sensors.yaml", line,
                              f"sensor {sid!r} backup {backup!r} has type {other.type!r}, but "
                              f"{sid!r} is one of a set of like sensors of type {spec.type!r} "
                              f"({where}): replace never puts a sensor of another type among "
                              "like sensors")

    def unplanned_preconditions(self, sensors: Mapping[str, SensorSpec],
                                preconditions: Mapping[str, Precondition],
                                strategy: SensingStrategy | None) -> None:
        """Warn about a pre-condition none of whose sensors is in a plan: classification only
        challenges the pre-conditions of the plan's sensors, so it is challenged only when
        ``replace`` checks a backup that depends on it, or never.  ``strategy`` is None when
        some plan is not known."""
        if strategy is None or "sensor" in self.incomplete:
            return
        planned = {s for entry in strategy.entries for s in entry.plan.sensors}
        backups = {b for spec in sensors.values() for b in spec.backups}
        for pre in preconditions.values():
            if not pre.expected or planned & set(pre.expected):
                continue
            names = ", ".join(pre.expected)
            standing_in = [s for s in pre.expected if s in backups]
            line = self.entries["pre-condition"][pre.id].line_of("id")
            if standing_in:
                self.warn("preconditions.yaml", line,
                          f"pre-condition {pre.id!r} is challenged only when replace brings in "
                          f"backup(s) {', '.join(standing_in)}: none of its sensors ({names}) is "
                          "in any plan")
            else:
                self.warn("preconditions.yaml", line,
                          f"pre-condition {pre.id!r} is never challenged: none of its sensors "
                          f"({names}) is in a plan or a backup")

    def unusable_schemes(self, sensors: Mapping[str, SensorSpec],
                         preconditions: Mapping[str, Precondition],
                         strategy: SensingStrategy | None, cases: Sequence[RecoveryCase],
                         method: str) -> None:
        """Warn about ``replace`` where it can never attach a backup: a case chosen for causes
        of sensors none of which has a backup; under method ``paper`` (each case's first scheme
        as written) a first ``replace`` that a sensor without a backup would meet, which alerts
        the planner for every such cause; and a ``replace`` alone, which does the same under
        either method.  The sensors considered are those a plan or a replacement can put in
        force; a case covers the causes no more specific case matches (the engine's order).
        ``strategy`` is None when some plan is not known."""
        if strategy is None or "sensor" in self.incomplete or any(
                p.severity == "error" and Path(p.file).name in (
                    "sensors.yaml", "preconditions.yaml", "recovery.yaml")
                for p in self.problems):
            return  # what the cases cover is not known while their declarations are wrong
        reachable = {s for entry in strategy.entries for s in entry.plan.sensors}
        frontier = list(reachable)
        while frontier:
            for backup in sensors[frontier.pop()].backups:
                if backup in sensors and backup not in reachable:
                    reachable.add(backup)
                    frontier.append(backup)
        covered: dict[int, list[str]] = {}
        for sid in sorted(reachable, key=list(sensors).index):
            spec = sensors[sid]
            keys = [("sensor_malfunction", None)] + [
                ("environmental_change", pid) for pid, pre in preconditions.items()
                if sid in pre.expected]
            for cause, pid in keys:
                index = _case_for(cases, cause, pid, spec)
                if index is not None:
                    covered.setdefault(index, []).append(sid)
        for index, case in enumerate(cases):
            if "replace" not in case.schemes:
                continue
            lines = self.scheme_lines.get(index, ())
            line = lines[case.schemes.index("replace")] if lines else None
            where = f"recovery case {index + 1} ({_case_words(case)})"
            mine = covered.get(index, [])
            bare = [s for s in mine if not sensors[s].backups]
            if not mine:
                continue  # a case no cause reaches: nothing to say about replace in particular
            rest = " or ".join(s for s in case.schemes if s != "replace")
            if len(bare) == len(mine):
                self.warn("recovery.yaml", line,
                          f"{where}: replace can never apply: {_sensors_words(bare)} in "
                          "sensors.yaml"
                          + (f", so the case never repairs the plan: {_INSTEAD}"
                             if case.schemes == ("replace",) else
                             "; under method paper, which applies the first scheme as "
                             f"written, the case never tries {rest}: {_INSTEAD}"
                             if case.schemes[0] == "replace" and method == "paper" else ""))
            elif bare and (case.schemes == ("replace",)
                           or method == "paper" and case.schemes[0] == "replace"):
                how = ("it lists no other scheme" if case.schemes == ("replace",) else
                       f"method paper applies the first scheme as written, so {rest} is "
                       "never tried")
                self.warn("recovery.yaml", line,
                          f"{where}: every {case.cause.replace('_', ' ')} of "
                          f"{', '.join(bare)} gets {_INSTEAD}: replace finds no backup for "
                          f"{'it' if len(bare) == 1 else 'them'} in sensors.yaml and {how}")

    def declared_keys(self, sensors: Mapping[str, SensorSpec],
                      preconditions: Mapping[str, Precondition],
                      diagnostics: Mapping[str, Diagnostic]) -> None:
        """Check ``params`` and ``expected`` against what each function declares it reads
        (``sfxeh.sensing.accepts``) or, for a function that declares nothing, the
        keys its source reads (:mod:`sfxeh.knowledge.sourcekeys`); where neither tells, one
        warning per function says its keys are not checked."""
        for pid, pre in preconditions.items():
            schema = self.schema_of(pre.function, pre.challenge, "preconditions.yaml",
                                    self.entries["pre-condition"][pid].line_of("challenge"),
                                    challenge=True)
            if schema is None:
                continue
            entry = self.entries["pre-condition"][pid]
            where = f"pre-condition {pid!r}"
            self.keys_read("preconditions.yaml", entry, "params", schema.params,
                           f"{where} params", self.reader(pre.function, pre.challenge))
            expected = entry["expected"]
            for sid in pre.expected:
                self.value_read("preconditions.yaml", expected, sid, schema.expected,
                                f"{where} expected.{sid}",
                                self.reader(pre.function, pre.challenge))
        for stype, diagnostic in diagnostics.items():
            entry = self.entries["diagnostic"][stype]
            schema = self.schema_of(diagnostic.function, diagnostic.reference,
                                    "diagnostics.yaml", entry.line_of("function"))
            if schema is not None:
                self.keys_read("diagnostics.yaml", entry, "params", schema.params,
                               f"diagnostic for type {stype!r} params",
                               self.reader(diagnostic.function, diagnostic.reference))
        for sid, spec in sensors.items():
            table = self.entries["sensor"][sid].get("extractor")
            if spec.extractor_function is None or not isinstance(table, Located):
                continue
            schema = self.schema_of(spec.extractor_function, spec.extractor or "",
                                    "sensors.yaml", table.line_of("function"))
            if schema is not None:
                self.keys_read("sensors.yaml", table, "params", schema.params,
                               f"sensor {sid!r} extractor params",
                               self.reader(spec.extractor_function, spec.extractor or ""))

    def schema_of(self, function: object, reference: str, file: str, line: int | None,
                  challenge: bool = False) -> sensing.Accepts | None:
        """What ``function`` declares, or what its source reads; None when nothing can be
        checked.  A function whose keys cannot (all) be read from its source is named in one
        warning, at the first place the knowledge base names it."""
        if function is None or function is _unresolved:
            return None
        declared = sensing.accepted(function)
        if declared is not None:
            return declared
        found = source_keys(function, challenge)
        if isinstance(found, str):
            why = [found]
            schema = None
        else:
            why = [*found.params_unknown, *found.expected_unknown]
            schema = found.accepts
        if why and reference not in self.unchecked_functions:
            self.unchecked_functions.add(reference)
            parts = ("params" if isinstance(found, str) or found.params_unknown else "",
                     "expected" if isinstance(found, str) and challenge
                     or not isinstance(found, str) and found.expected_unknown else "")
            what = " and ".join(p for p in parts if p)
            self.warn(file, line, f"the {what} keys {reference} reads are not checked: it "
                      f"declares none (@accepts) and its source cannot be followed ("
                      f"{'; '.join(why[:3])}{'; ...' if len(why) > 3 else ''}); declare them "
                      "with @accepts(params=..., expected=...)")
        return schema

    @staticmethod
    def reader(function: object, reference: str) -> str:
        """How a function is named in a key's problem: declared, or read from its source."""
        return reference if sensing.accepted(function) is not None else \
            f"{reference}{FROM_SOURCE}"

    def keys_read(self, file: str, owner: Located, key: str,
                  schema: Mapping[str, sensing.Key] | None, where: str,
                  reference: str) -> None:
        """``owner[key]`` (a ``params`` mapping, absent: empty) against ``schema``."""
        if schema is None:
            return
        table = owner.get(key)
        if table is None:
            table = Located()
            table.key_lines = {}
            table.line = owner.line_of(key) if key in owner else owner.line
        if not isinstance(table, Located) or id(table) in self.rejected_tables:
            return  # reported where params are read
        self.keys_against(file, table, schema, where, reference)

    def value_read(self, file: str, owner: Located, key: str,
                   schema: Mapping[str, sensing.Key] | sensing.Key | None, where: str,
                   reference: str) -> None:
        """One sensor's value under ``expected`` against a schema of keys, or one kind."""
        if schema is None:
            return
        value = owner[key]
        if isinstance(schema, sensing.Key):
            if not schema.fits(value):
                self.error(file, owner.line_of(key), f"{where} must be {schema.described()} "
                           f"for {reference}, got {_kind(value)}")
        elif not isinstance(value, Located):
            self.error(file, owner.line_of(key), f"{where} must be a mapping (keys "
                       f"{', '.join(schema)}, read by {reference}), got {_kind(value)}")
        else:
            self.keys_against(file, value, schema, where, reference)

    def keys_against(self, file: str, table: Located, schema: Mapping[str, sensing.Key],
                     where: str, reference: str) -> None:
        label = f"{where} (read by {reference})"
        if not schema and reference.endswith(FROM_SOURCE):
            # the source reads no key here at all: keys given are unused (a stub, a test
            # double), not a misspelling of one it reads; said, not refused
            for name in table:
                self.warn(file, table.line_of(name), f"{where}: {name!r} is never read: the "
                          f"source of {reference[:-len(FROM_SOURCE)]} reads no key here")
            return
        self.keys(file, table, label, [k for k, spec in schema.items() if spec.required],
                  [k for k, spec in schema.items() if not spec.required])
        for name, value in table.items():
            spec = schema.get(name)
            if spec is not None and not spec.fits(value):
                self.error(file, table.line_of(name), f"{label}: {name} must be "
                           f"{spec.described()}, got {_kind(value)}")


#: What a replace that is not viable falls through to (section 3.2.2: the recovery, then the
#: sensing strategy, then the planner).
_INSTEAD = ("a new plan from the sensing strategy instead, or an alert to the planner where no "
            "plan fits")


def _case_for(cases: Sequence[RecoveryCase], cause: str, precondition: str | None,
              spec: SensorSpec) -> int | None:
    """The case the engine chooses for ``cause`` of sensor ``spec`` (an environmental change:
    of pre-condition ``precondition``): the most specific that matches, then the first."""
    sensor, sensor_type = (spec.id, spec.type) if cause == "sensor_malfunction" else ("", "")
    best: tuple[int, int] | None = None
    for index, case in enumerate(cases):
        if case.cause != cause or case.precondition not in (None, precondition) \
                or case.sensor not in (None, sensor) or case.sensor_type not in (None, sensor_type):
            continue
        if best is None or case.specificity > best[0]:
            best = (case.specificity, index)
    return best[1] if best is not None else None


def _case_words(case: RecoveryCase) -> str:
    parts = [case.cause] + [f"{k} {v}" for k, v in (("precondition", case.precondition),
                                                     ("sensor_type", case.sensor_type),
                                                     ("sensor", case.sensor)) if v]
    return ", ".join(parts)


def _sensors_words(ids: Sequence[str]) -> str:
    return (f"{ids[0]}, the one sensor it is chosen for, has no backup" if len(ids) == 1 else
            f"none of the sensors it is chosen for ({', '.join(ids)}) has a backup")
