"""The replay timeline picture: the percept's belief over time, what went wrong and what the
handler did, and each sensor's time in the plan.

Drawn with matplotlib through a :class:`~matplotlib.figure.Figure` and its own canvas, never
pyplot: no window opens, the user's global backend is not chosen, and their matplotlib settings
do not restyle it (the defaults, inside a context that restores them).

Three panels share the log-time axis:

- the fused belief's support, against and don't-know, stacked;
- the events: with a ground truth, each scripted event as a bar coloured by its cause (hatched
  and marked *missed* when no cycle within it classified that cause of that sensor); the
  stretches of cycles where SFX detected a failure, in a colour of their own (never the red of
  "against"); and the planner alerts;
- one lane per sensor that was ever in the plan in force (or that an event names), with the
  stretches it was in the plan, a marker where a cause naming it was classified (coloured by
  cause type) and where it was restored.

Nothing is labelled one by one: each kind of mark appears once, in a legend beside the panels
(outside the data), so a log with hundreds of errant expectations reads as well as one with
three.  The layout engine keeps tick labels and the legend inside the picture.
"""

from __future__ import annotations

import io
from typing import Any, Mapping, Sequence

from ..fusion.vocabulary import CauseType
from ..io.cyclerecord import belief_of, kind_of, lanes, listed, sensors_of
from ..io.groundtruth import GroundTruth, score

#: The belief's colours, then the colours of what happened: a failure is violet, so that it is
#: never read as the red of "against".
SUPPORT, AGAINST, DONTKNOW = "#4c9a2a", "#c0392b", "#bdc3c7"
FAILURE = "#7d3c98"
ALERT = "#34495e"
IN_PLAN = "#2980b9"
RESTORED = "#16a085"
#: Per cause type, its colour; another type takes OTHER.
CAUSE_COLOURS: dict[str, str] = {CauseType.ENVIRONMENTAL_CHANGE: "#f39c12",
                                 CauseType.SENSOR_MALFUNCTION: "#a04000",
                                 CauseType.ERRANT_EXPECTATION: "#7f8c8d"}
OTHER = "#95a5a6"


def draw(records: Sequence[Mapping[str, Any]], sensors: Sequence[str], title: str = "",
         truth: GroundTruth | None = None) -> bytes:
    """The timeline of ``records`` (plain data, oldest first) as PNG bytes; ``sensors`` in the
    order of their lanes (those never in a plan and named by no event are left out), ``truth``
    the log's ground truth, whose events are drawn."""
    import matplotlib.style

    with matplotlib.style.context("default"):
        buffer = io.BytesIO()
        figure(records, sensors, title, truth).savefig(buffer, format="png")
        return buffer.getvalue()


def _spans(times: Sequence[float], on: Sequence[bool], step: float) -> list[tuple[float, float]]:
    """(start, width) of each run of consecutive cycles where ``on`` holds; a cycle lasts until
    the next one (the last: ``step``)."""
    out: list[tuple[float, float]] = []
    start: float | None = None
    for index, t in enumerate(times):
        if on[index] and start is None:
            start = t
        last = index + 1 == len(times)
        if start is not None and (last or not on[index + 1]):
            end = t + step if last else times[index + 1]
            out.append((start, end - start))
            start = None
    return out


def figure(records: Sequence[Mapping[str, Any]], sensors: Sequence[str], title: str = "",
           truth: GroundTruth | None = None) -> Any:
    """The timeline as a :class:`matplotlib.figure.Figure` (what :func:`draw` renders), in the
    matplotlib settings in force."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    start = float(records[0].get("stamp", 0.0)) if records else 0.0
    origin = truth.t0 if truth is not None else start
    times = [float(r.get("stamp", 0.0)) - origin for r in records]
    step = (times[1] - times[0]) if len(times) > 1 else 1.0
    beliefs = [belief_of(r.get("fused")) or (0.0, 0.0, 1.0) for r in records]
    membership = lanes(records, sensors)
    named = {e.sensor for e in truth.events} if truth is not None else set()
    shown = [s for s in sensors if any(membership[s]) or s in named]

    rows = ["failure", "planner alerted"] + (["truth"] if truth is not None else [])
    picture = Figure(figsize=(12, 4.2 + 0.32 * (len(shown) + len(rows))), dpi=100,
                    layout="constrained")
    grid = picture.add_gridspec(3, 1, height_ratios=[3, 0.3 * len(rows) + 0.3,
                                                     0.32 * max(1, len(shown)) + 0.3])
    top = picture.add_subplot(grid[0])
    middle = picture.add_subplot(grid[1], sharex=top)
    bottom = picture.add_subplot(grid[2], sharex=top)
    handles: list[Any] = [Patch(color=SUPPORT, label="support"),
                          Patch(color=AGAINST, label="against"),
                          Patch(color=DONTKNOW, label="don't know")]
    if records:
        top.stackplot(times, [b[0] for b in beliefs], [b[1] for b in beliefs],
                      [b[2] for b in beliefs], colors=[SUPPORT, AGAINST, DONTKNOW], step="post")
    top.set_ylim(0, 1)
    top.set_ylabel("fused belief")
    top.set_title(title or "sfxeh replay", fontsize=10)
    top.tick_params(labelbottom=False)

    # -- the events panel: truth, failures, planner alerts ------------------------------------
    place = {name: index for index, name in enumerate(rows)}
    failing = [bool(r.get("failure")) for r in records]
    if any(failing):
        # a bar per run of failing cycles, and a tick per cycle: one cycle is a tenth of a
        # second, too thin to see as a bar on a log of minutes
        middle.broken_barh(_spans(times, failing, step), (place["failure"] - 0.35, 0.7),
                           facecolors=FAILURE)
        at = [t for t, flag in zip(times, failing) if flag]
        middle.plot(at, [place["failure"]] * len(at), linestyle="none", marker="|",
                    markersize=11, color=FAILURE)
        handles.append(Patch(color=FAILURE, label="failure detected (SFX)"))
    alerted = [t for t, r in zip(times, records)
               if isinstance(r.get("recovery"), Mapping)
               and r["recovery"].get("action") == "alert_planner"]
    if alerted:
        middle.plot(alerted, [place["planner alerted"]] * len(alerted), linestyle="none",
                    marker="|", markersize=11, color=ALERT)
        handles.append(Line2D([], [], linestyle="none", marker="|", markersize=11, color=ALERT,
                              label="planner alerted"))
    kinds_seen: dict[str, str] = {}
    missing = False
    if truth is not None:
        scored = score(records, truth) if records else None
        for index, event in enumerate(truth.events):
            colour = CAUSE_COLOURS.get(event.cause, OTHER)
            missed = scored is not None and scored.events[index].detected_at is None
            middle.broken_barh([(event.onset, event.end - event.onset)],
                               (place["truth"] - 0.35, 0.7), facecolors=colour,
                               edgecolor="black" if missed else colour,
                               hatch="//" if missed else None, alpha=0.85)
            text = f"{event.name}: missed" if missed else event.name
            label = middle.text(event.onset, place["truth"], f" {text}", fontsize=7,
                                va="center", ha="left", clip_on=True)
            # up to the next event's onset: names of events close in time never run into
            # each other
            following = [e.onset for e in truth.events if e.onset > event.onset]
            if following:  # the last one: up to the axes' edge
                label.set_clip_path(Rectangle((event.onset, place["truth"] - 0.5),
                                              min(following) - event.onset, 1.0,
                                              transform=middle.transData))
            kinds_seen.setdefault(event.cause, colour)
            missing = missing or missed
        handles.extend(Patch(color=colour, label=f"truth: {kind.replace('_', ' ')}")
                       for kind, colour in kinds_seen.items())
        if missing:
            handles.append(Patch(facecolor="white", edgecolor="black", hatch="//",
                                 label="truth event missed"))
    middle.set_yticks(range(len(rows)), rows, fontsize=8)
    middle.set_ylim(-0.6, len(rows) - 0.4)
    middle.invert_yaxis()
    middle.tick_params(labelbottom=False)

    # -- the sensor lanes: in the plan, causes classified, restorations -----------------------
    causes_seen: dict[str, str] = {}
    restorations = False
    for row, sensor in enumerate(shown):
        bottom.broken_barh(_spans(times, membership[sensor], step), (row - 0.3, 0.6),
                           facecolors=IN_PLAN, alpha=0.55)
        previous: set[str] = set()
        marks: dict[str, list[float]] = {}
        for t, record in zip(times, records):
            now = {kind_of(c) for c in listed(record.get("causes")) if sensor in sensors_of(c)}
            for kind in now - previous:  # where a cause of the sensor starts
                marks.setdefault(kind, []).append(t)
            previous = now
        for kind, at in marks.items():
            colour = CAUSE_COLOURS.get(kind, OTHER)
            causes_seen.setdefault(kind, colour)
            bottom.plot(at, [row] * len(at), linestyle="none", marker="v", markersize=8,
                        color=colour, markeredgecolor="black", markeredgewidth=0.5)
        back = [t for t, record in zip(times, records)
                if sensor in {str(r.get("sensor")) for r in listed(record.get("restored"))
                              if isinstance(r, Mapping)}]
        if back:
            restorations = True
            bottom.plot(back, [row] * len(back), linestyle="none", marker="^", markersize=8,
                        color=RESTORED, markeredgecolor="black", markeredgewidth=0.5)
    handles.append(Patch(color=IN_PLAN, alpha=0.55, label="in the plan"))
    handles.extend(Line2D([], [], linestyle="none", marker="v", markersize=8, color=colour,
                          markeredgecolor="black", markeredgewidth=0.5,
                          label=f"classified: {kind.replace('_', ' ')}")
                   for kind, colour in causes_seen.items())
    if restorations:
        handles.append(Line2D([], [], linestyle="none", marker="^", markersize=8,
                              color=RESTORED, markeredgecolor="black", markeredgewidth=0.5,
                              label="restored"))
    bottom.set_yticks(range(len(shown)), list(shown), fontsize=8)
    bottom.set_ylim(-0.6, max(1, len(shown)) - 0.4)
    bottom.invert_yaxis()
    bottom.set_xlabel("seconds from the ground truth's t0" if truth is not None
                      else "log time (s)")
    if times:
        low = min(times[0], 0.0) if truth is not None else times[0]
        high = max([times[-1] + step] + [e.end for e in truth.events] if truth else
                   [times[-1] + step])
        pad = 0.01 * (high - low or 1.0)  # a marker at either end is drawn whole
        bottom.set_xlim(low - pad, high + pad)
    picture.legend(handles=handles, loc="outside right upper", fontsize=8, frameon=False)
    return picture


__all__ = ["draw", "figure"]
