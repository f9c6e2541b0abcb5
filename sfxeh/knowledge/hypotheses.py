"""``hypotheses.yaml``: the partial causal model, the termination rule and the method."""

from __future__ import annotations

from .base import _LoaderBase
from .model import CAUSES, FAILURE_KINDS, METHODS, TERMINATIONS


class HypothesesFile(_LoaderBase):
    """Loads ``hypotheses.yaml``."""

    def load_hypotheses(self) -> tuple[dict[str, tuple[str, ...]], str, str]:
        file = "hypotheses.yaml"
        doc = self.doc(file)
        out: dict[str, tuple[str, ...]] = {}
        if doc is None:
            return out, TERMINATIONS[0], METHODS[0]
        self.top(file, doc, ["hypotheses"], ["termination", "method"])
        termination = (self.string(file, doc, "termination", file, TERMINATIONS[0])
                       or TERMINATIONS[0])
        if termination not in TERMINATIONS:
            self.error(file, doc.line_of("termination"),
                       f"termination must be one of {', '.join(TERMINATIONS)}, got {termination!r}")
            termination = TERMINATIONS[0]
        method = self.string(file, doc, "method", file, METHODS[0]) or METHODS[0]
        if method not in METHODS:
            self.error(file, doc.line_of("method"),
                       f"method must be one of {', '.join(METHODS)}, got {method!r}")
            method = METHODS[0]
        if method == "paper" and termination != "paper" and "termination" in doc:
            self.warn(file, doc.line_of("termination"),
                      f"termination {termination} does not apply under method paper, which stops "
                      "at the first confirmed environmental change")
        if "hypotheses" not in doc:
            self.incomplete.add("hypothesis")
            return out, termination, method
        table = self.mapping(file, doc["hypotheses"], "hypotheses", doc.line_of("hypotheses"))
        if table is None:
            self.incomplete.add("hypothesis")
            return out, termination, method
        for kind in table:
            line = table.line_of(kind)
            if kind not in FAILURE_KINDS:
                self.error(file, line, f"hypotheses: unknown failure kind {kind!r} (known: "
                           f"{', '.join(FAILURE_KINDS)})")
                self.incomplete.add("hypothesis")
                continue
            listed = self.ids(file, table, kind, "hypotheses", "causes",
                              f"hypotheses for {kind}")
            if listed is None:
                self.incomplete.add("hypothesis")
                continue
            good: list[str] = []
            for cause, cause_line in listed:
                if cause not in CAUSES[:2]:
                    self.error(file, cause_line, f"hypotheses for {kind}: unknown cause {cause!r} "
                               "(candidates are environmental_change and sensor_malfunction; "
                               "errant_expectation is what is left when none is confirmed)")
                elif cause in good:
                    self.error(file, cause_line, f"hypotheses for {kind}: {cause} is listed twice")
                else:
                    good.append(cause)
            out[kind] = tuple(good)
        return out, termination, method
