"""``diagnostics.yaml``: a diagnostic per sensor type."""

from __future__ import annotations

from typing import Mapping

from .base import _LoaderBase
from .model import DEFAULT_BUDGET, Diagnostic, SensorSpec


class DiagnosticsFile(_LoaderBase):
    """Loads ``diagnostics.yaml``."""

    def load_diagnostics(self, sensors: Mapping[str, SensorSpec]) -> dict[str, Diagnostic]:
        file = "diagnostics.yaml"
        doc = self.doc(file)
        out: dict[str, Diagnostic] = {}
        if doc is None:
            return out
        self.top(file, doc, [], ["diagnostics"])
        types = {s.type for s in sensors.values()}
        first: dict[str, int] = {}
        for index, entry in self.items(file, doc, "diagnostics"):
            stype, where = self.declaration(file, entry, "type", "diagnostic", index, first,
                                            "diagnostic for sensor type")
            where = where.replace("diagnostic for sensor type", "diagnostic for type")
            ok = self.keys(file, entry, where, ["type", "function"], ["params", "budget"])
            if stype is None:
                continue
            if not ok:
                self.rejected["diagnostic"].add(stype)
                continue
            if self.undeclared("sensor type", stype, types):
                self.error(file, entry.line_of("type"), f"{where}: no sensor in sensors.yaml has "
                           f"type {stype!r}")
                self.incomplete.add("diagnostic")  # a misspelt type: which one it meant is unknown
            self.entries["diagnostic"][stype] = entry
            out[stype] = Diagnostic(
                stype, str(entry["function"]), self.function(file, entry, "function", where),
                self.params(file, entry, where),
                self.budget(file, entry, where, DEFAULT_BUDGET) or DEFAULT_BUDGET,
            )
        return out
