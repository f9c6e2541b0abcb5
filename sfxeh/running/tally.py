"""The tally of a fault-injection campaign: what its case records add up to.

A :class:`Tally` is a bag of integer counts (one :class:`collections.Counter` with tuple keys)
plus the handling times, so two tallies merge by addition and the report does not depend on the
order in which batches finish: counts commute, times are sorted before any percentile is taken,
and every table is written in sorted key order.  Timings are the only values that vary between
two runs of the same campaign; they are kept under the report's ``timings`` key alone.

The words (README, "Fault-injection campaigns"):

* an *injected cause* is the ground-truth cause of a fault (an environmental change of a
  pre-condition on its dependent sensors, or a malfunction of a sensor); a fault whose cause is
  ``none`` is a healthy control; a case without injected causes is a *control*;
* a fault is *masked* when it does not make fusion fail (the case runner says which: all the
  faults of a case whose fusion did not fail, and in a failed case each fault whose own effect
  alone would not have failed it): a masked fault is no miss, and its cause, if classified
  anyway, no spurious cause; a case all of whose faults are masked is not scored;
* each cause is compared at three levels: its type, its type per sensor, and its type per
  pre-condition (environmental changes) -- a *label* at each level;
* per failed case, the labels both injected and classified are hits (the diagonal); each
  injected label not classified is *missed*, each classified one not injected is *spurious*;
  the confusion matrix pairs every missed label with every spurious one of the same case (what
  it was taken for), a missed label with none with ``(none)``, a spurious one with none from
  ``(none)``;
* an errant expectation (no cause found) is never injected: classified, it is no spurious cause
  but where the missed ones went (its column of the matrix);
* a case is diagnosed *exactly* when its classified labels (per sensor) are its injected ones;
* a *false alarm* is a control for which a cause other than an errant expectation was classified;
* a cause injected on a sensor whose body took no part in the failure (no suspect under step
  1's rule for its failure kind) is reported by the handler as a *finding*, not a cause: an
  injected label not classified but among the record's ``findings`` is *found as a finding*,
  counted apart from hits and misses (no miss, and not in the confusion matrix); a case is then
  exact when its classified labels are its injected ones less those found as findings;
* a case *ran out of time* when its record's ``overruns`` is not empty (a time budget ran out in
  every attempt the campaign gave it): it is counted like any other case and also under
  ``overruns``, per kind of budget and per budget, since its numbers depend on the load.
"""

from __future__ import annotations

from collections import Counter
from typing import Any, Iterable, Mapping, Sequence

LEVELS = ("type", "sensor", "precondition")
NONE = "(none)"
ERRANT = "errant_expectation"
CHANGE = "environmental_change"
MALFUNCTION = "sensor_malfunction"
HEALTHY = "none"
#: The keys of the counts that compare the methods case by case (not methods).
PAIRS = ("pair", "pair_behind")
#: The kinds of time budget a case can run out of: the keys of a record's ``overruns``
#: (sfxeh.running.injection.CaseRunner: fault ids, sensors, test names, and true), in their order.
OVERRUN_KINDS = ("injector", "extractor", "tests", "deadline")


def cause_labels(cause: Mapping[str, Any], level: str) -> set[str]:
    """The labels of one cause at ``level``: its type; its type per sensor; its type per
    pre-condition (an environmental change), else its type."""
    kind = str(cause.get("type"))
    if level == "sensor":
        sensors = [str(s) for s in cause.get("sensors") or ()]
        return {f"{kind}:{s}" for s in sensors} if sensors else {kind}
    if level == "precondition" and cause.get("precondition"):
        return {f"{kind}:{cause['precondition']}"}
    return {kind}


def _labels(causes: Iterable[Mapping[str, Any]], level: str) -> set[str]:
    found: set[str] = set()
    for cause in causes:
        found |= cause_labels(cause, level)
    return found


def _masked_ids(record: Mapping[str, Any]) -> set[str]:
    """The ids of the faults the record says were masked: a list of ids, or a flag for all."""
    masked = record.get("masked")
    if isinstance(masked, (list, tuple)):
        return {str(m) for m in masked}
    if masked or not record.get("failed"):
        return {str(f.get("id")) for f in record.get("faults") or ()}
    return set()


def _split(record: Mapping[str, Any]) -> tuple[list[Mapping[str, Any]], list[Mapping[str, Any]]]:
    """The injected faults that showed (unmasked) and those that were masked."""
    masked = _masked_ids(record)
    faults = [f for f in record.get("faults") or ()
              if (f.get("cause") or {}).get("type", HEALTHY) != HEALTHY]
    return ([f for f in faults if str(f.get("id")) not in masked],
            [f for f in faults if str(f.get("id")) in masked])


def _scored_labels(record: Mapping[str, Any], level: str) -> tuple[set[str], set[str]]:
    """(injected, classified) labels of a failed case at ``level``: a masked fault's cause is
    neither injected (not a miss) nor, if it is classified anyway, spurious."""
    live, masked = _split(record)
    injected = _labels((f["cause"] for f in live), level)
    neutral = _labels((f["cause"] for f in masked), level) - injected
    return injected, _labels(record.get("causes") or (), level) - neutral


def _as_findings(record: Mapping[str, Any], level: str, injected: set[str],
                 classified: set[str]) -> set[str]:
    """The injected labels not classified but found as findings (see the module)."""
    return (injected - classified) & _labels(record.get("findings") or (), level)


def _exact(record: Mapping[str, Any]) -> bool:
    injected, classified = _scored_labels(record, "sensor")
    return classified - {ERRANT} == injected - _as_findings(record, "sensor", injected, classified)


def _recovery_word(record: Mapping[str, Any]) -> str:
    """What the recovery did, as one word: the scheme (or status) the record names."""
    recovery = record.get("recovery")
    if isinstance(recovery, Mapping):
        for key in ("scheme", "action", "status"):
            if recovery.get(key):
                return str(recovery[key])
        return "none"
    return str(recovery) if recovery else "none"


def _rate(part: int, whole: int) -> float | None:
    return round(part / whole, 4) if whole else None


def _percentile(ordered: Sequence[float], fraction: float) -> float | None:
    """Nearest-rank percentile of sorted values."""
    if not ordered:
        return None
    rank = max(1, -(-int(fraction * 1000) * len(ordered) // 1000))
    return round(float(ordered[min(rank, len(ordered)) - 1]), 3)


def _malfunction_behind_change(record: Mapping[str, Any]) -> bool | None:
    """Whether a found environmental change hid an injected malfunction in this case; None
    when the case has no such pair (or no change was found)."""
    if record.get("error") or not record.get("failed"):
        return None
    live = [f["cause"] for f in _split(record)[0]]
    changes = [c for c in live if c.get("type") == CHANGE]
    malfunctions = [c for c in live if c.get("type") == MALFUNCTION]
    found = _scored_labels(record, "sensor")[1]
    if not malfunctions or not any(cause_labels(c, "sensor") <= found for c in changes):
        return None
    return any(not cause_labels(c, "sensor") <= found for c in malfunctions)


class Tally:
    """Counts over case records, mergeable in any order (see the module)."""

    def __init__(self) -> None:
        self.counts: Counter[tuple[str, ...]] = Counter()
        self.handling_ms: dict[str, list[float]] = {}

    # -- adding -----------------------------------------------------------------------------

    def add_batch(self, records: Sequence[Mapping[str, Any]]) -> None:
        """The records of one batch: each counted, and the methods compared case by case (both
        methods of a case are always in the same batch)."""
        by_index: dict[int, dict[str, Mapping[str, Any]]] = {}
        for record in records:
            self.add(record)
            by_index.setdefault(int(record["index"]), {})[str(record["method"])] = record
        for pair in by_index.values():
            self._compare(pair)

    def add(self, record: Mapping[str, Any]) -> None:
        method = str(record["method"])
        count = self.counts
        count[(method, "cases")] += 1
        self._overruns(method, record.get("overruns") or {})
        error = record.get("error")
        if error:
            count[(method, "error", str(error.get("kind", "unknown")))] += 1
            return
        live, masked = _split(record)
        failed = bool(record.get("failed"))
        for fault in sorted({str(f.get("id")) for f in record.get("faults") or ()}):
            count[(method, "fault", fault, "cases")] += 1
        for fault in masked:
            count[(method, "fault", str(fault.get("id")), "masked")] += 1
        if not live and not masked:
            count[(method, "controls")] += 1
            if failed:
                count[(method, "controls_failed")] += 1
                if _labels(record.get("causes") or (), "type") - {ERRANT}:
                    count[(method, "false_alarms")] += 1
        else:
            count[(method, "faulted")] += 1
            count[(method, "faults_injected")] += len(live) + len(masked)
            count[(method, "masked_causes")] += len(masked)
            if not live:
                count[(method, "masked")] += 1
                return
        if not failed:
            return
        for level in LEVELS:
            injected, classified = _scored_labels(record, level)
            as_findings = _as_findings(record, level, injected, classified)
            for label in as_findings:
                count[(method, "as_finding", level, label)] += 1
            self._confusion(method, level, injected - as_findings, classified)
        if live:
            count[(method, "scored")] += 1
            count[(method, "exact")] += _exact(record)
            injected, found = _scored_labels(record, "sensor")
            noted = _as_findings(record, "sensor", injected, found)
            for fault in live:
                key = (method, "fault", str(fault.get("id")))
                labels = cause_labels(fault["cause"], "sensor")
                count[key + ("failed",)] += 1
                if labels <= noted:  # all of it on bodies outside the failure: no hit, no miss
                    count[key + ("as_finding",)] += 1
                elif labels <= found | noted:  # what explains the failure found, the rest noted
                    count[key + ("diagnosed",)] += 1
                    count[key + ("with_findings",)] += not labels <= found
            causes = [f["cause"] for f in live]
            if {CHANGE, MALFUNCTION} <= {str(c.get("type")) for c in causes}:
                self._behind_change(method, record)
        count[(method, "handled")] += 1
        count[(method, "recovery", _recovery_word(record))] += 1
        count[(method, "true_side")] += bool(record.get("correct_side"))
        count[(method, "tests")] += int(record.get("tests") or 0)
        timing = record.get("handling_ms")
        if timing is not None:
            self.handling_ms.setdefault(method, []).append(float(timing))

    def _overruns(self, method: str, overruns: Mapping[str, Any]) -> None:
        """Which time budgets ran out in a case: once per case, once per kind, once per
        budget (``extractor:bw_camera``, ``tests:challenge:light_intensity``, ``deadline``)."""
        kinds = [kind for kind in OVERRUN_KINDS if overruns.get(kind)]
        if not kinds:
            return
        self.counts[(method, "overrun", "cases")] += 1
        for kind in kinds:
            self.counts[(method, "overrun", kind)] += 1
            value = overruns[kind]
            names = sorted({str(v) for v in value}) if isinstance(value, (list, tuple)) else []
            for name in names or [""]:
                self.counts[(method, "overrun_budget", f"{kind}:{name}" if name else kind)] += 1

    def _confusion(self, method: str, level: str, injected: set[str], classified: set[str]
                   ) -> None:
        count = self.counts
        for label in injected & classified:
            count[(method, "matrix", level, label, label)] += 1
            count[(method, "hit", level, label)] += 1
        missed = sorted(injected - classified)
        spurious = sorted(classified - injected - {ERRANT})
        taken_for = spurious + ([ERRANT] if ERRANT in classified else [])
        for label in missed:
            count[(method, "missed", level, label)] += 1
            for other in taken_for or [NONE]:
                count[(method, "matrix", level, label, other)] += 1
        for label in spurious:
            count[(method, "spurious", level, label)] += 1
            if not missed:
                count[(method, "matrix", level, NONE, label)] += 1
        if ERRANT in classified and not missed:
            count[(method, "matrix", level, NONE, ERRANT)] += 1

    def _behind_change(self, method: str, record: Mapping[str, Any]) -> None:
        """A malfunction injected with an environmental change: did the environmental change
        that was found hide the malfunction (the paper's termination stops at the first)?"""
        self.counts[(method, "behind_change", "cases")] += 1
        hidden = _malfunction_behind_change(record)
        self.counts[(method, "behind_change", "change_found")] += hidden is not None
        self.counts[(method, "behind_change", "missed")] += bool(hidden)

    def _compare(self, pair: Mapping[str, Mapping[str, Any]]) -> None:
        if len(pair) < 2 or any(r.get("error") for r in pair.values()):
            return
        methods = sorted(pair)
        if any(not r.get("failed") or not _split(r)[0] for r in pair.values()):
            return
        verdict = "+".join(f"{m}:{'right' if _exact(pair[m]) else 'wrong'}" for m in methods)
        self.counts[("pair", verdict)] += 1
        behind = {m: _malfunction_behind_change(pair[m]) for m in methods}
        if all(b is not None for b in behind.values()):
            self.counts[("pair_behind", "+".join(
                f"{m}:{'missed' if behind[m] else 'found'}" for m in methods))] += 1

    def merge(self, other: "Tally") -> None:
        self.counts.update(other.counts)
        for method, times in other.handling_ms.items():
            self.handling_ms.setdefault(method, []).extend(times)

    # -- the report -------------------------------------------------------------------------

    def methods(self) -> list[str]:
        return sorted({key[0] for key in self.counts if key[0] not in PAIRS})

    def report(self) -> dict[str, Any]:
        """The report's data: ``methods`` (one section each, side by side), ``comparison``
        (both methods on the same cases) and ``timings`` (the only values that vary between
        two runs of one campaign)."""
        return {"methods": {m: self._method_report(m) for m in self.methods()},
                "comparison": self._comparison(),
                "timings": {m: self._timings(m) for m in self.methods()}}

    def _get(self, *key: str) -> int:
        return self.counts.get(key, 0)

    def _keyed(self, method: str, kind: str, level: str | None = None) -> dict[str, int]:
        """label -> count of the keys (method, kind[, level], label)."""
        prefix = (method, kind) + ((level,) if level else ())
        return {key[len(prefix)]: n for key, n in sorted(self.counts.items())
                if key[:len(prefix)] == prefix and len(key) == len(prefix) + 1}

    def _method_report(self, method: str) -> dict[str, Any]:
        get = lambda *key: self._get(method, *key)  # noqa: E731
        handled, controls = get("handled"), get("controls")
        scored = get("scored")
        section: dict[str, Any] = {
            "cases": get("cases"),
            "errors": self._keyed(method, "error"),
            "controls": {"cases": controls, "failed": get("controls_failed"),
                         "false_alarms": get("false_alarms"),
                         "false_alarm_rate": _rate(get("false_alarms"), controls)},
            "faulted": {"cases": get("faulted"), "causes": get("faults_injected"),
                        "masked": get("masked"), "masked_causes": get("masked_causes"),
                        "failed": scored},
            "exact": {"cases": scored, "correct": get("exact"),
                      "rate": _rate(get("exact"), scored)},
            "confusion": {}, "causes": {},
            "missed": sum(self._keyed(method, "missed", "type").values()),
            "spurious": sum(self._keyed(method, "spurious", "type").values()),
            "found_as_finding": {"causes": sum(self._keyed(method, "as_finding", "sensor")
                                               .values()),
                                 "by_label": self._keyed(method, "as_finding", "sensor")},
            "per_fault": self._per_fault(method),
            "recovery": {"handled": handled, "true_side": get("true_side"),
                         "rate": _rate(get("true_side"), handled),
                         "by_recovery": self._keyed(method, "recovery")},
            "tests": {"handlings": handled, "total": get("tests"),
                      "mean": _rate(get("tests"), handled)},
            "overruns": {"cases": get("overrun", "cases"),
                         **{kind: get("overrun", kind) for kind in OVERRUN_KINDS},
                         "by_budget": self._keyed(method, "overrun_budget")},
            "malfunction_behind_change": {
                "cases": get("behind_change", "cases"),
                "change_found": get("behind_change", "change_found"),
                "malfunction_missed": get("behind_change", "missed"),
                "rate": _rate(get("behind_change", "missed"),
                              get("behind_change", "change_found"))},
        }
        for level in LEVELS:
            section["confusion"][level] = self._matrix(method, level)
            section["causes"][level] = self._precision_recall(method, level)
        return section

    def _matrix(self, method: str, level: str) -> dict[str, Any]:
        prefix = (method, "matrix", level)
        cells = {key[3:]: n for key, n in self.counts.items() if key[:3] == prefix}
        rows = sorted({r for r, _ in cells} - {NONE}) + ([NONE] if any(r == NONE for r, _ in cells) else [])
        columns = sorted({c for _, c in cells} - {NONE, ERRANT})
        columns += [c for c in (ERRANT, NONE) if any(col == c for _, col in cells)]
        return {"rows": rows, "columns": columns,
                "counts": [[cells.get((r, c), 0) for c in columns] for r in rows]}

    def _precision_recall(self, method: str, level: str) -> dict[str, Any]:
        hits = self._keyed(method, "hit", level)
        missed = self._keyed(method, "missed", level)
        spurious = self._keyed(method, "spurious", level)
        out = {}
        for label in sorted(set(hits) | set(missed) | set(spurious)):
            tp, fn, fp = hits.get(label, 0), missed.get(label, 0), spurious.get(label, 0)
            out[label] = {"injected": tp + fn, "classified": tp + fp, "hits": tp,
                          "missed": fn, "spurious": fp,
                          "precision": _rate(tp, tp + fp), "recall": _rate(tp, tp + fn)}
        return out

    def _per_fault(self, method: str) -> dict[str, Any]:
        faults = sorted({key[2] for key in self.counts
                         if key[0] == method and key[1] == "fault"})
        out = {}
        for fault in faults:
            get = lambda what: self._get(method, "fault", fault, what)  # noqa: E731
            # found as a finding: neither a hit nor a miss, so out of the accuracy's whole
            out[fault] = {"cases": get("cases"), "masked": get("masked"),
                          "failed": get("failed"), "diagnosed": get("diagnosed"),
                          "as_finding": get("as_finding"),
                          "with_findings": get("with_findings"),
                          "accuracy": _rate(get("diagnosed"), get("failed") - get("as_finding"))}
        return out

    def _comparison(self) -> dict[str, Any]:
        verdicts = {key[1]: n for key, n in sorted(self.counts.items()) if key[0] == "pair"}
        behind = {key[1]: n for key, n in sorted(self.counts.items())
                  if key[0] == "pair_behind"}
        return {"cases": sum(verdicts.values()), "verdicts": verdicts,
                "malfunction_behind_change": {"cases": sum(behind.values()),
                                              "verdicts": behind}}

    def _timings(self, method: str) -> dict[str, Any]:
        times = sorted(self.handling_ms.get(method, ()))
        return {"handlings": len(times), "handling_ms_p50": _percentile(times, 0.50),
                "handling_ms_p99": _percentile(times, 0.99)}


__all__ = ["LEVELS", "OVERRUN_KINDS", "Tally", "cause_labels"]
