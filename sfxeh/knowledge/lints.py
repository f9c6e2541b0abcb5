"""The checks across files: what no single file's schema can see (a corroborator that cannot
be checked, a sensor read that declares no data, backups that cannot take a sensor's place,
keys a function does not read, pre-conditions outside every plan)."""

from __future__ import annotations

from typing import Mapping

from .. import sensing
from ..common.located import Located, LocatedList
from ..fusion.strategy import SensingStrategy

from .base import _LoaderBase
from .model import Description, Diagnostic, Precondition, SensorSpec, _kind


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
            fix = ("; declare its data (image or ranges), or 'selftest: true' if its on-board "
                   "self-test is all they read" if testable[sid] else
                   "; declare its data (image or ranges)")
            self.error("sensors.yaml", self.sensor_line(sid, "data"),
                       f"sensor {sid!r} has data: none, but its data is read by "
                       f"{'; '.join(what)}{fix}")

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

    def declared_keys(self, sensors: Mapping[str, SensorSpec],
                      preconditions: Mapping[str, Precondition],
                      diagnostics: Mapping[str, Diagnostic]) -> None:
        """Check ``params`` and ``expected`` against what each function declares it reads
        (``sfxeh.sensing.accepts``); a function that declares nothing is not checked."""
        for pid, pre in preconditions.items():
            schema = sensing.accepted(pre.function)
            if schema is None:
                continue
            entry = self.entries["pre-condition"][pid]
            where = f"pre-condition {pid!r}"
            self.keys_read("preconditions.yaml", entry, "params", schema.params,
                           f"{where} params", pre.challenge)
            expected = entry["expected"]
            for sid in pre.expected:
                self.value_read("preconditions.yaml", expected, sid, schema.expected,
                                f"{where} expected.{sid}", pre.challenge)
        for stype, diagnostic in diagnostics.items():
            schema = sensing.accepted(diagnostic.function)
            if schema is not None:
                self.keys_read("diagnostics.yaml", self.entries["diagnostic"][stype], "params",
                               schema.params, f"diagnostic for type {stype!r} params",
                               diagnostic.reference)
        for sid, spec in sensors.items():
            schema = sensing.accepted(spec.extractor_function)
            if schema is not None and isinstance(self.entries["sensor"][sid].get("extractor"),
                                                 Located):
                self.keys_read("sensors.yaml", self.entries["sensor"][sid]["extractor"],
                               "params", schema.params, f"sensor {sid!r} extractor params",
                               spec.extractor or "")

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
        self.keys(file, table, label, [k for k, spec in schema.items() if spec.required],
                  [k for k, spec in schema.items() if not spec.required])
        for name, value in table.items():
            spec = schema.get(name)
            if spec is not None and not spec.fits(value):
                self.error(file, table.line_of(name), f"{label}: {name} must be "
                           f"{spec.described()}, got {_kind(value)}")
