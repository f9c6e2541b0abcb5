"""The replay timeline picture: the percept's belief over time and each sensor's time in the plan.

Drawn with matplotlib through a :class:`~matplotlib.figure.Figure` and its own canvas, never
pyplot: no window opens, the user's global backend is not chosen, and their matplotlib settings
do not restyle it (the defaults, inside a context that restores them). The top panel stacks the fused belief's
support, against and don't-know over log time, with a faint vertical mark at each failing cycle
(red), a labelled one where a classified cause starts (black) and at each restoration (green); one lane per sensor below shows the stretches
when it was in the plan in force.
"""

from __future__ import annotations

import io
from typing import Any, Mapping, Sequence

from ..io.cyclerecord import belief_of, kind_of, lanes, listed, sensors_of


def draw(records: Sequence[Mapping[str, Any]], sensors: Sequence[str], title: str = "") -> bytes:
    """The timeline of ``records`` (plain data, oldest first) as PNG bytes."""
    import matplotlib.style

    with matplotlib.style.context("default"):
        return _draw(records, sensors, title)


def _draw(records: Sequence[Mapping[str, Any]], sensors: Sequence[str], title: str) -> bytes:
    from matplotlib.figure import Figure

    start = float(records[0].get("stamp", 0.0)) if records else 0.0
    times = [float(r.get("stamp", 0.0)) - start for r in records]
    beliefs = [belief_of(r.get("fused")) or (0.0, 0.0, 1.0) for r in records]
    figure = Figure(figsize=(11, 3.2 + 0.35 * len(sensors)), dpi=100)
    grid = figure.add_gridspec(2, 1, height_ratios=[3, max(1, 0.35 * len(sensors))], hspace=0.08)
    top = figure.add_subplot(grid[0])
    bottom = figure.add_subplot(grid[1], sharex=top)
    if records:
        top.stackplot(times, [b[0] for b in beliefs], [b[1] for b in beliefs],
                      [b[2] for b in beliefs], labels=["support", "against", "don't know"],
                      colors=["#4c9a2a", "#c0392b", "#bdc3c7"], step="post")
    previous: set[str] = set()
    for t, record in zip(times, records):
        if record.get("failure"):
            top.axvline(t, color="#c0392b", linewidth=0.6, alpha=0.3)
        # a cause found again cycle after cycle is marked once, where it starts
        now = {f"{kind_of(c)}:{','.join(sensors_of(c))}" for c in listed(record.get("causes"))}
        onsets = [c for c in listed(record.get("causes"))
                  if f"{kind_of(c)}:{','.join(sensors_of(c))}" not in previous]
        previous = now
        for cause in onsets:
            top.axvline(t, color="black", linewidth=1.2)
            named = ", ".join(sensors_of(cause))
            top.annotate(f"{kind_of(cause)}" + (f": {named}" if named else ""), (t, 1.0),
                         rotation=90, fontsize=7, va="top", ha="right",
                         xytext=(-2, -2), textcoords="offset points")
        for restored in listed(record.get("restored")):
            top.axvline(t, color="#27ae60", linewidth=1.2, linestyle="--")
            top.annotate("restored " + ", ".join(sensors_of(restored) or (kind_of(restored),)),
                         (t, 0.0), rotation=90, fontsize=7, va="bottom", ha="right",
                         xytext=(-2, 2), textcoords="offset points")
    top.set_ylim(0, 1)
    top.set_ylabel("fused belief")
    top.legend(loc="upper left", fontsize=7, ncol=3, framealpha=0.8)
    top.set_title(title or "sfxeh replay", fontsize=10)
    top.tick_params(labelbottom=False)
    membership = lanes(records, sensors)
    step = (times[1] - times[0]) if len(times) > 1 else 1.0
    for row, sensor in enumerate(sensors):
        spans = [(t, (times[i + 1] if i + 1 < len(times) else t + step) - t)
                 for i, (t, on) in enumerate(zip(times, membership[sensor])) if on]
        bottom.broken_barh(spans, (row - 0.35, 0.7), facecolors="#2980b9")
    bottom.set_yticks(range(len(sensors)), list(sensors), fontsize=8)
    bottom.set_ylim(-0.6, len(sensors) - 0.4)
    bottom.invert_yaxis()
    bottom.set_xlabel("log time (s)")
    figure.subplots_adjust(left=0.14, right=0.98, top=0.92, bottom=0.1)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


__all__ = ["draw"]
