"""``preconditions.yaml``: environmental pre-conditions and the challenges that test them."""

from __future__ import annotations

from typing import Mapping

from .base import _LoaderBase
from .model import (
    DEFAULT_BUDGET, PRECONDITION_DISPLAY_KEYS, Precondition, PreconditionDisplay, SensorSpec,
    _plain,
)


class PreconditionsFile(_LoaderBase):
    """Loads ``preconditions.yaml``."""

    def load_preconditions(self, sensors: Mapping[str, SensorSpec]) -> dict[str, Precondition]:
        file = "preconditions.yaml"
        doc = self.doc(file)
        out: dict[str, Precondition] = {}
        if doc is None:
            return out
        self.top(file, doc, [], ["preconditions"])
        first: dict[str, int] = {}
        for index, entry in self.items(file, doc, "preconditions"):
            pid, where = self.declaration(file, entry, "id", "pre-condition", index, first)
            ok = self.keys(file, entry, where, ["id", "expected", "challenge"],
                           ["attribute", "uses", "params", "budget", "display"])
            if pid is None:
                continue
            expected = None
            if "expected" in entry:
                expected = self.mapping(file, entry["expected"], f"{where}: expected",
                                        entry.line_of("expected"))
            if not ok or expected is None or not self.finite(file, expected, f"{where}: expected"):
                self.rejected["pre-condition"].add(pid)
                continue
            if not expected:
                self.error(file, entry.line_of("expected"),
                           f"{where}: expected names no sensor that depends on it")
            dependent, _ = self.refs(file, ((s, expected.line_of(s)) for s in expected), "sensor",
                                     f"{where} expected", sensors)
            uses: tuple[str, ...] = ()
            if "uses" in entry:
                listed = self.ids(file, entry, "uses", where, "sensor ids")
                uses, _ = self.refs(file, listed or (), "sensor", f"{where} uses", sensors)
                self.use_lines[pid] = (where, dict(listed or ()))
            self.entries["pre-condition"][pid] = entry
            out[pid] = Precondition(
                id=pid, attribute=self.string(file, entry, "attribute", where, pid) or pid,
                expected=_plain({s: expected[s] for s in dependent}),
                challenge=str(entry["challenge"]),
                function=self.function(file, entry, "challenge", f"{where} challenge"),
                uses=uses, params=self.params(file, entry, where),
                budget=self.budget(file, entry, where, DEFAULT_BUDGET) or DEFAULT_BUDGET,
                display=PreconditionDisplay(**self.display(file, entry, where,
                                                           PRECONDITION_DISPLAY_KEYS)),
            )
        return out
