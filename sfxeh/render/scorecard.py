"""A campaign's report as tables (``report.md``) and pictures (PNG): a confusion heatmap per
method, the accuracy per fault, and a threshold sweep's accuracy and false alarms per value.

Everything here reads the report's data (:meth:`sfxeh.running.tally.Tally.report` with the campaign's
keys), never the case records, and writes the timings in a section of their own at the end
(``## Timings``), so two runs of one campaign give the same text up to that line.
"""

from __future__ import annotations

import io
from typing import Any, Mapping, Sequence

TIMINGS_HEADING = "## Timings"
SHORT = {"environmental_change": "change", "sensor_malfunction": "malfunction",
         "errant_expectation": "errant expectation"}


def short(label: str) -> str:
    """``environmental_change:bw_camera`` as ``change bw_camera``."""
    kind, _, rest = label.partition(":")
    return f"{SHORT.get(kind, kind)} {rest}".strip()


def _of(part: int, whole: int) -> str:
    return f"{part} of {whole} ({100 * part / whole:.1f} %)" if whole else f"{part} of 0"


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join("---" if i == 0 else "---:" for i in range(len(header))) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines + [""]


def _rate(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def _overruns(section: Mapping[str, Any]) -> str:
    """The cases that ran out of time, per kind: ``2 (extractor 1, tests 1)``, or ``0``."""
    overruns = section.get("overruns") or {}
    kinds = [f"{kind} {overruns[kind]}" for kind in ("injector", "extractor", "tests", "deadline")
             if overruns.get(kind)]
    return f"{overruns.get('cases', 0)} ({', '.join(kinds)})" if kinds else "0"


def markdown(report: Mapping[str, Any], title: str = "") -> str:
    campaign = report["campaign"]
    methods: Mapping[str, Any] = report["methods"]
    names = sorted(methods)
    knowledge = str(campaign["knowledge"]).rstrip("/").rsplit("/", 1)[-1]
    most = (f"at most {campaign['max_faults']}" if campaign["max_faults"] is not None
            else "as many as the fault model allows of")
    lines = [f"# {title or 'Fault-injection campaign: ' + knowledge}", "",
             f"Knowledge base `{campaign['knowledge']}`, fault model "
             f"`{campaign['faults'] or 'faults.yaml of the knowledge base'}`; seed "
             f"{campaign['seed']}, {campaign['cases']:,} cases of {most} simultaneous faults, methods {', '.join(names)}; "
             f"{report['batches']['total']} batches of {campaign['batch_size']}."]
    if not report["complete"]:
        lines.append(f"**Incomplete**: batches {', '.join(map(str, report['batches']['missing']))}"
                     " are missing (`--resume` runs them).")
    late = {m: (methods[m].get("overruns") or {}).get("cases", 0) for m in names}
    if any(late.values()):
        lines.append("**Load-dependent**: a time budget ran out in every run of "
                     + ", ".join(f"{n} {m} case{'s' if n != 1 else ''}" for m, n in late.items())
                     + " (\"ran out of time\" below; \"Time budgets that ran out\" says which):"
                     " their records, and the numbers they count in, may differ on another "
                     "run or machine.")
    lines += ["", "## Summary", ""]
    rows: list[tuple[str, Any]] = [
        ("cases", lambda s: s["cases"]),
        ("ran out of time (counted below, load-dependent)", _overruns),
        ("cases in error (not counted below)",
         lambda s: ", ".join(f"{k} {n}" for k, n in s["errors"].items()) or "0"),
        ("healthy controls", lambda s: s["controls"]["cases"]),
        ("false alarms on controls", lambda s: _of(s["controls"]["false_alarms"],
                                                    s["controls"]["cases"])),
        ("controls whose fusion failed", lambda s: s["controls"]["failed"]),
        ("cases with injected faults", lambda s: s["faulted"]["cases"]),
        ("masked (fusion did not fail)", lambda s: _of(s["faulted"]["masked"],
                                                       s["faulted"]["cases"])),
        ("exact diagnoses of the failed ones", lambda s: _of(s["exact"]["correct"],
                                                             s["exact"]["cases"])),
        ("causes missed", lambda s: s["missed"]),
        ("causes found as findings (neither hit nor miss)",
         lambda s: (s.get("found_as_finding") or {}).get("causes", 0)),
        ("spurious causes", lambda s: s["spurious"]),
        ("recovery: resumed fusion on the true side",
         lambda s: _of(s["recovery"]["true_side"], s["recovery"]["handled"])),
        ("tests per handling", lambda s: f"{_rate(s['tests']['mean'])} "
                                         f"({s['tests']['total']} in {s['tests']['handlings']})"),
        ("malfunction missed behind a found environmental change",
         lambda s: _of(s["malfunction_behind_change"]["malfunction_missed"],
                       s["malfunction_behind_change"]["change_found"])),
    ]
    lines += _table([""] + names, [[label] + [cell(methods[m]) for m in names]
                                   for label, cell in rows])
    comparison = report.get("comparison") or {}
    if comparison.get("cases"):
        lines += ["## Both methods on the same cases", "",
                  "Failed cases with injected faults, each diagnosed exactly (right) or not "
                  "(wrong) by each method.", ""]
        lines += _table(["verdict", "cases"],
                        [[v.replace("+", ", "), n] for v, n in comparison["verdicts"].items()])
        behind = comparison.get("malfunction_behind_change") or {}
        if behind.get("cases"):
            lines += ["Cases with an environmental change and a malfunction injected where both "
                      "methods found the change: was the malfunction found too?", ""]
            lines += _table(["verdict", "cases"],
                            [[v.replace("+", ", "), n] for v, n in behind["verdicts"].items()])
    for level, words in (("type", "per cause type"), ("sensor", "per sensor"),
                         ("precondition", "per pre-condition")):
        labels = sorted({lab for m in names for lab in methods[m]["causes"][level]})
        lines += [f"## Precision and recall {words}", ""]
        header = ["cause", "injected"] + [f"{m} {w}" for m in names
                                          for w in ("precision", "recall")]
        lines += _table(header, [
            [short(lab), max(methods[m]["causes"][level].get(lab, {}).get("injected", 0)
                             for m in names)]
            + [_rate(methods[m]["causes"][level].get(lab, {}).get(w))
               for m in names for w in ("precision", "recall")] for lab in labels])
    for m in names:
        for level in ("type", "sensor", "precondition"):
            matrix = methods[m]["confusion"][level]
            if not matrix["rows"]:
                continue
            lines += [f"## Confusion ({m}, {level}): injected (rows) against classified", ""]
            lines += _table(["injected \\ classified"] + [short(c) for c in matrix["columns"]],
                            [[short(r)] + row for r, row in zip(matrix["rows"],
                                                                 matrix["counts"])])
    faults = sorted({f for m in names for f in methods[m]["per_fault"]})
    lines += ["## Accuracy per fault", "",
              "Diagnosed: the fault's cause was among the classified causes, of the cases with "
              "the fault whose fusion failed. Found as a finding: the cause was on sensors "
              "whose bodies took no part in the failure, and the handler reported it as a "
              "finding, not a cause (step 2's hypotheses explain the failure); such a case is "
              "neither a hit nor a miss and is left out of the fault's share. A cause on "
              "several sensors (the lights, for both cameras) is diagnosed when its part on "
              "the failed bodies is classified and the rest found as findings.", ""]

    def share(entry: Mapping[str, Any]) -> str:
        diagnosed, failed = entry.get("diagnosed", 0), entry.get("failed", 0)
        noted = entry.get("as_finding", 0)
        return _of(diagnosed, failed - noted) + (f", {noted} as findings" if noted else "")

    lines += _table(["fault", "cases", "masked"] + [f"{m} diagnosed" for m in names], [
        [f, max(methods[m]["per_fault"].get(f, {}).get("cases", 0) for m in names),
         max(methods[m]["per_fault"].get(f, {}).get("masked", 0) for m in names)]
        + [share(methods[m]["per_fault"].get(f, {})) for m in names]
        for f in faults])
    budgets = sorted({b for m in names for b in (methods[m].get("overruns") or {})
                      .get("by_budget", {})})
    if budgets:
        lines += ["## Time budgets that ran out", "",
                  "Cases in which the budget ran out in every run the campaign gave them "
                  "(`--overrun-retries`).", ""]
        lines += _table(["budget"] + names, [
            [b.replace(":", " ", 1)] + [methods[m]["overruns"]["by_budget"].get(b, 0)
                                        for m in names] for b in budgets])
    recoveries = sorted({r for m in names for r in methods[m]["recovery"]["by_recovery"]})
    lines += ["## Recovery", ""]
    lines += _table(["recovery"] + names, [
        [r] + [methods[m]["recovery"]["by_recovery"].get(r, 0) for m in names]
        for r in recoveries])
    sweep = report.get("sweep")
    if sweep:
        lines += [f"## Sweep of `{sweep['key']}`", ""]
        lines += _table(["value"] + [f"{m} {w}" for m in names
                                     for w in ("exact", "false alarms")], [
            [f"{point['value']} (now)" if point.get("current") else point["value"]]
            + [x for m in names for x in (
                _of(point["methods"][m]["exact"]["correct"], point["methods"][m]["exact"]["cases"]),
                _of(point["methods"][m]["controls"]["false_alarms"],
                    point["methods"][m]["controls"]["cases"]))]
            for point in sweep["values"]])
    timings = report.get("timings") or {}
    lines += [TIMINGS_HEADING, "", "These vary from run to run; nothing above does.", ""]
    lines += _table(["", *names], [
        ["handlings timed", *[timings.get(m, {}).get("handlings", 0) for m in names]],
        ["handling ms p50", *[timings.get(m, {}).get("handling_ms_p50") for m in names]],
        ["handling ms p99", *[timings.get(m, {}).get("handling_ms_p99") for m in names]]])
    run = timings.get("run")
    if run:
        lines += [f"Run: {run['executor']}"
                  + (f" on {run['workers']} processes" if run.get("workers") else "")
                  + f", {run['cases_run']} cases in {run['seconds']} s"
                  + (f" ({run['cases_per_second']} cases/s)" if run.get("cases_per_second")
                     else "") + ".", ""]
    return "\n".join(lines)


def summary_lines(report: Mapping[str, Any]) -> list[str]:
    """The few lines ``sfxeh campaign`` prints: per method, side by side."""
    methods = report["methods"]
    names = sorted(methods)
    rows = [
        ("cases", lambda s: str(s["cases"])),
        ("exact diagnoses", lambda s: _of(s["exact"]["correct"], s["exact"]["cases"])),
        ("masked faulted cases", lambda s: _of(s["faulted"]["masked"], s["faulted"]["cases"])),
        ("causes missed / spurious", lambda s: f"{s['missed']} / {s['spurious']}"),
        ("causes found as findings", lambda s: str(s.get("found_as_finding", {})
                                                   .get("causes", 0))),
        ("false alarms on controls", lambda s: _of(s["controls"]["false_alarms"],
                                                    s["controls"]["cases"])),
        ("recovery on the true side", lambda s: _of(s["recovery"]["true_side"],
                                                     s["recovery"]["handled"])),
        ("tests per handling", lambda s: _rate(s["tests"]["mean"])),
        ("malfunction missed behind a change",
         lambda s: _of(s["malfunction_behind_change"]["malfunction_missed"],
                       s["malfunction_behind_change"]["change_found"])),
        ("errors", lambda s: ", ".join(f"{k} {n}" for k, n in s["errors"].items()) or "0"),
        ("ran out of time", _overruns),
    ]
    cells = [[label] + [cell(methods[m]) for m in names] for label, cell in rows]
    timings = report.get("timings") or {}
    cells.append(["handling ms p50 / p99"] + [
        f"{timings.get(m, {}).get('handling_ms_p50')} / {timings.get(m, {}).get('handling_ms_p99')}"
        for m in names])
    widths = [max(len(str(row[i])) for row in cells + [[""] + names]) for i in range(len(names) + 1)]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip([""] + names, widths)).rstrip()]
    lines += ["  ".join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip() for row in cells]
    sweep = report.get("sweep")
    if sweep:
        lines.append(f"sweep {sweep['key']} (now {sweep['current']}):")
        for point in sweep["values"]:
            now = " (now)" if point.get("current") else ""
            lines.append(f"  {point['value']}{now}: " + "; ".join(
                f"{m} exact {_of(point['methods'][m]['exact']['correct'], point['methods'][m]['exact']['cases'])}, "
                f"false alarms {_of(point['methods'][m]['controls']['false_alarms'], point['methods'][m]['controls']['cases'])}"
                for m in names))
    return lines


def _figure(width: float, height: float) -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=100, layout="constrained")


def _png(figure: Any) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", bbox_inches="tight", metadata={"Software": None})
    return buffer.getvalue()


def confusion_picture(report: Mapping[str, Any], level: str = "sensor") -> bytes:
    """One heatmap per method: each row (an injected cause) as fractions of that row, with the
    counts written in the cells."""
    methods = report["methods"]
    names = sorted(methods)
    sizes = [methods[m]["confusion"][level] for m in names]
    rows = max((len(s["rows"]) for s in sizes), default=1)
    columns = max((len(s["columns"]) for s in sizes), default=1)
    figure = _figure(max(6.0, 0.6 * columns + 3) * len(names), max(3.0, 0.45 * rows + 2.2))
    for n, (name, matrix) in enumerate(zip(names, sizes)):
        axes = figure.add_subplot(1, len(names), n + 1)
        counts = matrix["counts"] or [[0]]
        shares = [[c / (sum(row) or 1) for c in row] for row in counts]
        axes.imshow(shares, cmap="Blues", vmin=0, vmax=1, aspect="auto")
        for i, row in enumerate(counts):
            for j, value in enumerate(row):
                if value:
                    axes.text(j, i, str(value), ha="center", va="center", fontsize=7,
                              color="white" if shares[i][j] > 0.6 else "black")
        axes.set_xticks(range(len(matrix["columns"])),
                        [short(c) for c in matrix["columns"]], rotation=40, ha="right",
                        fontsize=7)
        axes.set_yticks(range(len(matrix["rows"])), [short(r) for r in matrix["rows"]],
                        fontsize=7)
        axes.set_xlabel("classified cause", fontsize=8)
        axes.set_ylabel("injected cause", fontsize=8)
        axes.set_title(f"{name}: confusion per {level}", fontsize=9)
    return _png(figure)


def accuracy_picture(report: Mapping[str, Any]) -> bytes:
    """Per fault, the share of its failed cases whose cause was classified, per method."""
    methods = report["methods"]
    names = sorted(methods)
    faults = sorted({f for m in names for f in methods[m]["per_fault"]})
    figure = _figure(8.0, max(2.5, 0.22 * len(faults) * len(names) + 1.2))
    axes = figure.add_subplot(1, 1, 1)
    height = 0.8 / max(1, len(names))
    for n, name in enumerate(names):
        entries = [methods[name]["per_fault"].get(f, {}) for f in faults]
        values = [e.get("accuracy") or 0.0 for e in entries]
        positions = [i + n * height for i in range(len(faults))]
        axes.barh(positions, values, height=height, label=name)
        for y, value, entry in zip(positions, values, entries):
            words = (f"{entry.get('diagnosed', 0)}/{entry['failed']}" if entry.get("failed")
                     else f"masked in all {entry.get('cases', 0)}")
            axes.text(min(value, 0.8) + 0.01, y, words, va="center", fontsize=6)
    axes.set_yticks([i + 0.4 - height / 2 for i in range(len(faults))], faults, fontsize=7)
    axes.set_xlim(0, 1)
    axes.invert_yaxis()
    axes.set_xlabel("diagnosed / failed cases with the fault", fontsize=8)
    axes.set_title("accuracy per fault", fontsize=9)
    axes.legend(fontsize=7, loc="lower right")
    return _png(figure)


def sweep_picture(sweep: Mapping[str, Any]) -> bytes:
    """Exact diagnoses and false alarms per swept value, per method."""
    figure = _figure(7.0, 3.6)
    axes = figure.add_subplot(1, 1, 1)
    values = [point["value"] for point in sweep["values"]]
    names = sorted(sweep["values"][0]["methods"]) if sweep["values"] else []
    ticks = list(range(len(values)))
    for name in names:
        exact = [p["methods"][name]["exact"]["rate"] or 0.0 for p in sweep["values"]]
        alarms = [p["methods"][name]["controls"]["false_alarm_rate"] or 0.0
                  for p in sweep["values"]]
        axes.plot(ticks, exact, marker="o", label=f"{name}: exact diagnoses")
        axes.plot(ticks, alarms, marker="x", linestyle="--", label=f"{name}: false alarms")
    axes.set_xticks(ticks, [f"{p['value']} (now)" if p.get("current") else str(p["value"])
                            for p in sweep["values"]], fontsize=8)
    axes.set_ylim(0, 1)
    axes.set_xlabel(sweep["key"], fontsize=8)
    axes.set_ylabel("share of cases", fontsize=8)
    axes.legend(fontsize=7)
    axes.set_title("threshold sweep", fontsize=9)
    return _png(figure)


__all__ = ["TIMINGS_HEADING", "accuracy_picture", "confusion_picture", "markdown", "short",
           "summary_lines", "sweep_picture"]
