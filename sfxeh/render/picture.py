"""Pictures of sensing plans: the sensing strategy, and what a repair did to the plan in force.

A knowledge engineer reviews a strategy by looking at its plans (section 3.1: a DAG with the
percept at the root, descriptions below it and the sensors observing each description at the
leaves), and judges a repair by seeing at a glance which bodies of evidence were pruned and which
were added.  Both views are one small model, a :class:`Picture` of :class:`Panel` s, rendered four
ways: an indented text tree, Graphviz DOT, SVG and PNG.

SVG and PNG are one drawing: our own layered layout (percept on top, descriptions in the
middle, sensors at the bottom), drawn with matplotlib and saved in either format, so they work
after a plain ``pip install .``: no system Graphviz.  Users who want Graphviz's layout pipe the
DOT output into ``dot`` themselves; the built-in drawing does not depend on what is on PATH, so
the same command draws the same picture on every machine.  In the SVG each node is a group whose
id says what it is (``node.sensor.pruned:before/bw_camera``) and each line of text stays text.

Nothing here prints: the CLI does (ARCHITECTURE.md).  Problems a user can fix (an unknown plan,
an unknown knowledge base, an unwritable output file) raise :class:`~sfxeh.common.errors.InputError`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterable, Iterator, Mapping, Sequence

from ..common.atomic import write_output
from ..common.errors import InputError
from ..knowledge import (KnowledgeBase, knowledge_folder_problem, load_knowledge,
                        resolve_knowledge_path)
from ..fusion.plan import SensingPlan
from ..common.resources import knowledge_root
from ..fusion.strategy import StrategyEntry

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.backend_bases import RendererBase
    from matplotlib.figure import Figure
    from matplotlib.font_manager import FontProperties

    from ..handling.result import Result

logger = logging.getLogger(__name__)

FORMATS = ("text", "dot", "svg", "png")
#: How a node or an edge of a panel differs from the plan it is compared with.
KEPT, PRUNED, ADDED = "", "pruned", "added"
PERCEPT, DESCRIPTION, SENSOR = "percept", "description", "sensor"


# --------------------------------------------------------------------------------------------
# The model: what every renderer draws


@dataclass(frozen=True)
class PlanNode:
    """One node of a plan's DAG, with the labels the knowledge base gives it."""

    id: str
    level: str          # percept, description or sensor
    label: str
    detail: str = ""    # the sensor type, for sensors
    mark: str = KEPT    # pruned or added when the panel is compared with another plan

    def box_lines(self) -> tuple[str, ...]:
        """The lines drawn inside the node's box: label first, then what identifies it."""
        if self.level == PERCEPT:
            lines = [self.id, "percept"]
        elif self.level == SENSOR:
            lines = [self.label, f"{self.id}: {self.detail}"]
        else:
            lines = [self.label] + ([self.id] if self.id != self.label else [])
        if self.mark:
            lines.append(f"[{self.mark}]")
        return tuple(lines)

    def tree_text(self) -> str:
        """The node as one line of the text tree: id first, since ids are what YAML files use."""
        if self.level == PERCEPT:
            return f"{self.id} (percept)"
        if self.level == SENSOR:
            return f"{self.id} ({self.label}, {self.detail})"
        return f"{self.id} ({self.label})"


@dataclass(frozen=True)
class PlanEdge:
    parent: str
    child: str
    mark: str = KEPT


@dataclass(frozen=True)
class Panel:
    """One plan drawn on its own: a title, notes (activation conditions, changes) and the DAG.

    ``key`` is unique within a picture; DOT and SVG prefix node ids with it because the same
    description or sensor appears in several plans.
    """

    key: str
    title: str
    notes: tuple[str, ...]
    root: str
    nodes: tuple[PlanNode, ...]     # depth-first from the root, each node once
    edges: tuple[PlanEdge, ...]     # in the plan's child order

    def node(self, node_id: str) -> PlanNode:
        return self._nodes[node_id]

    def children(self, node_id: str) -> tuple[str, ...]:
        return self._children.get(node_id, ())

    def edge_mark(self, parent: str, child: str) -> str:
        return self._marks.get((parent, child), KEPT)

    # Lookups built once (a plan of thousands of sensors is drawn in one pass, not n squared).
    @cached_property
    def _nodes(self) -> Mapping[str, PlanNode]:
        return {n.id: n for n in self.nodes}

    @cached_property
    def _children(self) -> Mapping[str, tuple[str, ...]]:
        children: dict[str, list[str]] = {}
        for edge in self.edges:
            children.setdefault(edge.parent, []).append(edge.child)
        return {node: tuple(kids) for node, kids in children.items()}

    @cached_property
    def _marks(self) -> Mapping[tuple[str, str], str]:
        marks: dict[tuple[str, str], str] = {}
        for edge in self.edges:
            marks.setdefault((edge.parent, edge.child), edge.mark)
        return marks


@dataclass(frozen=True)
class Picture:
    title: str
    notes: tuple[str, ...]
    panels: tuple[Panel, ...]
    columns: int                    # panels per row in SVG and PNG


# --------------------------------------------------------------------------------------------
# Building pictures from a knowledge base or a handled exception


def open_knowledge(name_or_path: str) -> KnowledgeBase:
    """A shipped knowledge base by name, or a folder; InputError naming it when there is none."""
    path = resolve_knowledge_path(name_or_path)
    missing = knowledge_folder_problem(name_or_path, path)
    if missing is not None:
        root = knowledge_root()
        shipped = sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
        raise InputError(f"{missing}; shipped with sfxeh: {', '.join(shipped) or 'none'}")
    return load_knowledge(path)


def _reachable(plan: SensingPlan) -> tuple[list[str], list[tuple[str, str]]]:
    """Nodes depth-first from the percept (each once) and the edges among them, in child order."""
    graph = dict(plan.graph)
    order: list[str] = []
    seen: set[str] = set()
    pending: list[Iterator[str]] = [iter((plan.percept,))]  # no recursion: plans nest deep
    while pending:
        node = next(pending[-1], None)
        if node is None:
            pending.pop()
        elif node not in seen:
            seen.add(node)
            order.append(node)
            pending.append(iter(graph.get(node, ())))
    return order, [(p, c) for p in order for c in graph.get(p, ())]


def plan_panel(plan: SensingPlan, kb: KnowledgeBase, key: str, title: str,
               notes: Iterable[str] = (), other: SensingPlan | None = None,
               mark: str = KEPT) -> Panel:
    """A panel of ``plan``; with ``other``, what ``other`` lacks is marked ``mark``.

    Marking by comparing the two graphs, rather than trusting a recovery's ``removed`` list,
    also shows the descriptions that went with their last sensor and the bodies of a
    re-selected plan.
    """
    order, edges = _reachable(plan)
    graph = dict(plan.graph)
    other_nodes: set[str] = set()
    other_edges: set[tuple[str, str]] = set()
    if other is not None:
        found_nodes, found_edges = _reachable(other)
        other_nodes, other_edges = set(found_nodes), set(found_edges)

    def differs(present: bool) -> str:
        return mark if other is not None and not present else KEPT

    nodes = []
    for node in order:
        if node == plan.percept:
            level, label, detail = PERCEPT, node, ""
        elif node in graph:
            level, label, detail = DESCRIPTION, kb.description_label(node), ""
        else:
            spec = kb.sensors.get(node)
            level = SENSOR
            label, detail = (spec.label, spec.type) if spec else (node, "?")
        nodes.append(PlanNode(node, level, label, detail, differs(node in other_nodes)))
    return Panel(key, title, tuple(notes), plan.percept, tuple(nodes),
                 tuple(PlanEdge(p, c, differs((p, c) in other_edges)) for p, c in edges))


def activation_notes(entry: StrategyEntry, kb: KnowledgeBase) -> tuple[str, ...]:
    """Activation conditions and thresholds of a plan, as the paper states them."""
    mask = entry.activation.sensor_mask
    needed = [sensor for sensor, bit in kb.strategy.sensor_bits if bit & mask]
    environment = ", ".join(f"{pre} {state}" for pre, state in entry.activation.environment)
    t = entry.plan.thresholds
    return (f"activation: sensors 0x{mask:x} ({', '.join(needed) or 'none'})",
            f"environment: {environment or 'no pre-condition'}",
            f"thresholds: missing data {t.missing_data:.2f}, high uncertainty "
            f"{t.high_uncertainty:.2f}, high conflict {t.high_conflict:.2f}")


def strategy_picture(kb: KnowledgeBase, plan_id: str | None = None) -> Picture:
    """Every plan of the sensing strategy (or only ``plan_id``) with its activation conditions."""
    strategy = kb.strategy
    if plan_id is not None and not strategy.has_plan(plan_id):
        raise InputError(f"plan {plan_id!r} is not in the sensing strategy of {kb.name} "
                         f"(plans: {', '.join(strategy.plan_ids)})")
    panels = tuple(
        plan_panel(entry.plan, kb, entry.plan.id,
                   f"plan {entry.plan.id}" + (" [initial]" if entry.plan.id == strategy.initial
                                              else ""),
                   activation_notes(entry, kb))
        for entry in strategy.entries if plan_id in (None, entry.plan.id))
    bits = ", ".join(f"0x{bit:x} {sensor}" for sensor, bit in strategy.sensor_bits)
    return Picture(f"Sensing strategy for {strategy.percept} (knowledge base {kb.name})",
                   (f"initial plan: {strategy.initial}", f"sensor bits: {bits}"),
                   panels, min(3, len(panels)))


def _changed(panel: Panel) -> str:
    return ", ".join(n.id for n in panel.nodes if n.mark) or "nothing"


def repair_picture(kb: KnowledgeBase, result: "Result", name: str) -> Picture:
    """The plan before handling beside the plan after it: pruned and added nodes marked.

    With several rounds of handling the first plan before and the final plan after are shown,
    so the picture is the net effect; the notes list each round's action.
    """
    before, after = result.plan, result.final_plan
    notes = [f"scenario: {name}", f"status: {result.status}"]
    if not result.rounds:
        notes.append("no failure was detected: the plan was not repaired")
    for rnd in result.rounds:
        recovery = rnd.recovery
        line = f"round {rnd.index}: {recovery.action}"
        if recovery.removed:
            line += f", removed {', '.join(recovery.removed)}"
        if recovery.added:
            line += f", added {', '.join(recovery.added)}"
        if recovery.plan_after is not None:
            line += f" -> plan {recovery.plan_after.id}"
        notes.append(f"{line} ({recovery.reason})")
        if rnd.note:
            notes.append(f"round {rnd.index}: {rnd.note}")
    if result.alert:
        notes.append(f"planner alerted: {result.alert}")
    notes.append("key: pruned = red, dashed, crossed out; added = green")
    left = plan_panel(before, kb, "before", f"before: plan {before.id}", (), after, PRUNED)
    right = plan_panel(after, kb, "after", f"after: plan {after.id}", (), before, ADDED)
    left = replace(left, notes=(f"pruned: {_changed(left)}",))
    right = replace(right, notes=(f"added: {_changed(right)}",))
    return Picture(f"Repair of plan {before.id} (knowledge base {kb.name})",
                   tuple(notes), (left, right), 2)


def scenario_picture(path: str | Path, kb: KnowledgeBase) -> Picture:
    """Run a scenario and picture its repair; its knowledge base must be ``kb``.

    The check keeps labels and the scenario's plan from two different knowledge bases apart.
    """
    from ..io.scenario import load_scenario

    scenario = load_scenario(path)
    if scenario.kb.root.resolve() != kb.root.resolve():
        raise InputError(f"scenario {str(path)!r} uses knowledge base {scenario.kb.name!r} "
                         f"({scenario.kb.root}), not {kb.name!r} ({kb.root})")
    return repair_picture(scenario.kb, scenario.run(), scenario.name)


# --------------------------------------------------------------------------------------------
# Text


def render_text(picture: Picture) -> str:
    """The picture as indented trees, one block per panel (fits an 80-column terminal)."""
    lines = [picture.title, *picture.notes]
    for panel in picture.panels:
        lines += ["", panel.title, *(f"  {note}" for note in panel.notes)]
        lines += [f"  {line}" for line in _tree(panel)]
    return "\n".join(lines) + "\n"


def _tree(panel: Panel) -> list[str]:
    """A DAG as a tree: a node reached a second time is named again but not expanded."""
    lines = [_with_mark(panel.node(panel.root).tree_text(), panel.node(panel.root).mark)]
    shown = {panel.root}
    # Depth-first with an explicit stack (plans may nest deeper than Python's recursion limit).
    stack: list[tuple[str, str, Iterator[tuple[int, str]]]] = [
        (panel.root, "", iter(enumerate(panel.children(panel.root))))]
    while stack:
        node, prefix, todo = stack[-1]
        step = next(todo, None)
        if step is None:
            stack.pop()
            continue
        index, child = step
        last = index == len(panel.children(node)) - 1
        found = panel.node(child)
        text = _with_mark(found.tree_text(), found.mark or panel.edge_mark(node, child))
        again = child in shown
        lines.append(prefix + ("`-- " if last else "|-- ") + text
                     + ("  (shown above)" if again and panel.children(child) else ""))
        if not again:
            shown.add(child)
            stack.append((child, prefix + ("    " if last else "|   "),
                          iter(enumerate(panel.children(child)))))
    return lines


def _with_mark(text: str, mark: str) -> str:
    return f"{text}  [{mark}]" if mark else text


# --------------------------------------------------------------------------------------------
# Styles shared by DOT, SVG and PNG

RGB = tuple[int, int, int]


@dataclass(frozen=True)
class Style:
    fill: RGB
    stroke: RGB
    text: RGB
    width: float = 1.2
    dashed: bool = False
    cross: bool = False


_LEVEL_STYLE: Mapping[str, Style] = {
    PERCEPT: Style((219, 232, 246), (43, 87, 151), (0, 0, 0), 1.6),
    DESCRIPTION: Style((255, 242, 204), (138, 109, 29), (0, 0, 0)),
    SENSOR: Style((232, 232, 232), (85, 85, 85), (0, 0, 0)),
}
_RED, _GREEN, _GREY = (198, 40, 40), (46, 125, 50), (85, 85, 85)
_DOT_SHAPES: Mapping[str, str] = {PERCEPT: "ellipse", DESCRIPTION: "box", SENSOR: "box3d"}


def node_style(node: PlanNode) -> Style:
    """Level gives the colours; a mark overrides them so a change stands out in any format."""
    if node.mark == PRUNED:
        return Style((244, 244, 244), _RED, (138, 138, 138), 1.4, dashed=True, cross=True)
    if node.mark == ADDED:
        return Style((223, 243, 223), _GREEN, (0, 0, 0), 2.6)
    return _LEVEL_STYLE[node.level]


def edge_style(mark: str) -> Style:
    if mark == PRUNED:
        return Style(_RED, _RED, _RED, 1.4, dashed=True)
    if mark == ADDED:
        return Style(_GREEN, _GREEN, _GREEN, 2.4)
    return Style(_GREY, _GREY, _GREY, 1.2)


def _hex(color: RGB) -> str:
    return "#{:02x}{:02x}{:02x}".format(*color)


# --------------------------------------------------------------------------------------------
# Graphviz DOT


def _dot_quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _dot_label(lines: Iterable[str], align: str = "\\n") -> str:
    """A DOT label of several lines; ``\\l`` ends left-aligned lines, ``\\n`` centred ones."""
    escaped = [line.replace("\\", "\\\\").replace('"', '\\"') for line in lines]
    return '"' + align.join(escaped) + (align if align == "\\l" else "") + '"'


def _dot_attrs(attrs: Mapping[str, str]) -> str:
    return "[" + ", ".join(f"{k}={v}" for k, v in attrs.items()) + "]"


def dot_node_id(panel: Panel, node: str) -> str:
    """The DOT id of a node: panel key and node id, as one plan's node recurs in other panels."""
    return _dot_quote(f"{panel.key}/{node}")


def render_dot(picture: Picture) -> str:
    """Graphviz DOT, one cluster per panel and one statement per line (easy to diff and grep)."""
    left = "\\l"
    caption = {"label": _dot_label([picture.title, *picture.notes], left), "labelloc": "t",
               "labeljust": "l", "fontname": "Helvetica", "rankdir": "TB"}
    out = ["digraph sensing_plans {",
           f"  graph {_dot_attrs(caption)};",
           '  node [fontname="Helvetica", fontsize=11];',
           "  edge [arrowsize=0.7];"]
    for index, panel in enumerate(picture.panels):
        out.append(f"  subgraph {_dot_quote(f'cluster_{index}_{panel.key}')} {{")
        out.append(f"    label={_dot_label([panel.title, *panel.notes], left)};")
        out.append('    color="#bbbbbb";')
        for node in panel.nodes:
            style = node_style(node)
            styles = ["filled"] + (["rounded"] if node.level == DESCRIPTION else [])
            attrs = {"label": _dot_label(node.box_lines()), "shape": _DOT_SHAPES[node.level],
                     "style": _dot_quote(",".join(styles + (["dashed"] if style.dashed else []))),
                     "fillcolor": _dot_quote(_hex(style.fill)),
                     "color": _dot_quote(_hex(style.stroke)),
                     "fontcolor": _dot_quote(_hex(style.text)), "penwidth": f"{style.width:g}"}
            out.append(f"    {dot_node_id(panel, node.id)} {_dot_attrs(attrs)};")
        for edge in panel.edges:
            style = edge_style(edge.mark)
            attrs = {"color": _dot_quote(_hex(style.stroke)), "penwidth": f"{style.width:g}"}
            if style.dashed:
                attrs["style"] = "dashed"
            out.append(f"    {dot_node_id(panel, edge.parent)} -> "
                       f"{dot_node_id(panel, edge.child)} {_dot_attrs(attrs)};")
        out.append("  }")
    out.append("}")
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------------------------
# Layered layout, shared by SVG and PNG


@dataclass(frozen=True)
class Font:
    size: float
    bold: bool = False


TITLE_FONT, NOTE_FONT, NODE_FONT = Font(14, True), Font(11), Font(12)


@dataclass(frozen=True)
class TextBlock:
    x: float            # left edge, or the centre when ``centred``
    y: float            # top
    lines: tuple[str, ...]
    font: Font
    color: RGB = (0, 0, 0)
    centred: bool = False


@dataclass(frozen=True)
class NodeBox:
    panel: str
    node: PlanNode
    x: float            # top-left corner
    y: float
    w: float
    h: float

    @property
    def cx(self) -> float:
        return self.x + self.w / 2


@dataclass(frozen=True)
class Link:
    x1: float
    y1: float
    x2: float
    y2: float
    mark: str
    panel: str
    name: str           # parent>child


@dataclass(frozen=True)
class Frame:
    x: float
    y: float
    w: float
    h: float


@dataclass(frozen=True)
class Scene:
    width: float
    height: float
    frames: tuple[Frame, ...]
    texts: tuple[TextBlock, ...]
    links: tuple[Link, ...]
    boxes: tuple[NodeBox, ...]
    line_height: Callable[[Font], float]


_MARGIN, _PAD, _BOX_PAD_X, _BOX_PAD_Y, _HGAP, _VGAP = 16.0, 14.0, 10.0, 6.0, 18.0, 44.0
#: The largest picture drawn (PNG: matplotlib's Agg canvas takes 4 bytes a pixel, 200 MB at the
#: limit, and as much again to encode it; the paper's strategy is about 1700 x 800).  Checked on
#: the layout, before anything is allocated or written.
MAX_PICTURE_PIXELS = 50_000_000
MAX_PICTURE_SIDE = 32_000


def _block_size(lines: Sequence[str], font: Font, metrics: TextMetrics) -> tuple[float, float]:
    if not lines:
        return 0.0, 0.0
    return (max(metrics.width(line, font) for line in lines),
            len(lines) * metrics.line_height(font))


def _levels(panel: Panel) -> dict[str, int]:
    """Layer of each node: inner nodes by longest path from the root, sensors all at the bottom."""
    depth = {panel.root: 0}
    for node in panel.nodes:                    # depth-first order: parents come first...
        for child in panel.children(node.id):   # ...except for a DAG's shared nodes: relax
            depth[child] = max(depth.get(child, 0), depth[node.id] + 1)
    changed = True
    while changed:
        changed = False
        for edge in panel.edges:
            if depth[edge.child] < depth[edge.parent] + 1:
                depth[edge.child] = depth[edge.parent] + 1
                changed = True
    bottom = max([d for n, d in depth.items() if panel.node(n).level != SENSOR] + [0]) + 1
    return {n.id: bottom if n.level == SENSOR else depth[n.id] for n in panel.nodes}


def _panel_scene(panel: Panel, metrics: TextMetrics) -> tuple[float, float, list[object]]:
    """One panel at the origin: its width, height and elements.

    Sensors are placed left to right in depth-first order, each inner node is centred over its
    children, and a sweep per layer pushes overlapping boxes apart; for the flat plans of the
    paper this gives a tree without crossings.
    """
    sizes: dict[str, tuple[float, float]] = {}
    for node in panel.nodes:
        w, h = _block_size(node.box_lines(), NODE_FONT, metrics)
        w, h = w + 2 * _BOX_PAD_X, h + 2 * _BOX_PAD_Y
        if node.level == PERCEPT:           # an ellipse needs room around its text
            w, h = w * 1.35, h * 1.25
        sizes[node.id] = (w, h)
    level = _levels(panel)
    centre: dict[str, float] = {}
    cursor = 0.0
    for node in panel.nodes:
        if not panel.children(node.id):
            w = sizes[node.id][0]
            centre[node.id] = cursor + w / 2
            cursor += w + _HGAP

    # Each inner node over the mean of its children, children first (an explicit stack: plans
    # may nest deeper than Python's recursion limit).
    stack = [panel.root]
    while stack:
        node = stack[-1]
        if node in centre:
            stack.pop()
            continue
        waiting = [child for child in panel.children(node) if child not in centre]
        if waiting:
            stack.extend(waiting)
            continue
        xs = [centre[child] for child in panel.children(node)]
        centre[node] = sum(xs) / len(xs)
        stack.pop()
    for layer in sorted(set(level.values())):
        row = sorted((n for n in level if level[n] == layer), key=lambda n: centre[n])
        for left, right in zip(row, row[1:]):
            least = centre[left] + sizes[left][0] / 2 + _HGAP + sizes[right][0] / 2
            centre[right] = max(centre[right], least)
    lo = min(centre[n] - sizes[n][0] / 2 for n in centre)
    hi = max(centre[n] + sizes[n][0] / 2 for n in centre)

    head = (panel.title,)
    head_w, head_h = _block_size(head, TITLE_FONT, metrics)
    notes_w, notes_h = _block_size(panel.notes, NOTE_FONT, metrics)
    width = max(hi - lo, head_w, notes_w) + 2 * _PAD
    shift = _PAD + (width - 2 * _PAD - (hi - lo)) / 2 - lo
    top = _PAD + head_h + notes_h + _PAD
    layer_h = {layer: max(sizes[n][1] for n in level if level[n] == layer)
               for layer in set(level.values())}
    layer_top: dict[int, float] = {}
    y = top
    for layer in sorted(layer_h):
        layer_top[layer] = y
        y += layer_h[layer] + _VGAP
    height = y - _VGAP + _PAD

    boxes: dict[str, NodeBox] = {}
    for node in panel.nodes:
        w, h = sizes[node.id]
        layer = level[node.id]
        boxes[node.id] = NodeBox(panel.key, node, centre[node.id] + shift - w / 2,
                                 layer_top[layer] + (layer_h[layer] - h) / 2, w, h)
    elements: list[object] = [
        Frame(0, 0, width, height),
        TextBlock(_PAD, _PAD, head, TITLE_FONT),
        TextBlock(_PAD, _PAD + head_h, panel.notes, NOTE_FONT, (68, 68, 68)),
    ]
    for edge in panel.edges:
        a, b = boxes[edge.parent], boxes[edge.child]
        elements.append(Link(a.cx, a.y + a.h, b.cx, b.y, edge.mark, panel.key,
                             f"{edge.parent}>{edge.child}"))
    elements += list(boxes.values())
    return width, height, elements


def _moved(element: object, dx: float, dy: float) -> object:
    if isinstance(element, Link):
        return replace(element, x1=element.x1 + dx, y1=element.y1 + dy,
                       x2=element.x2 + dx, y2=element.y2 + dy)
    assert isinstance(element, (Frame, TextBlock, NodeBox))
    return replace(element, x=element.x + dx, y=element.y + dy)


def layout(picture: Picture, metrics: TextMetrics | None = None) -> Scene:
    """The whole picture: a caption on top, then the panels in rows of ``picture.columns``.

    Sizes are pixels of the PNG (CSS pixels of the SVG); text is measured by ``metrics``
    (matplotlib's, by default).
    """
    metrics = metrics or TextMetrics()
    caption = (picture.title,)
    title_w, title_h = _block_size(caption, TITLE_FONT, metrics)
    notes_w, notes_h = _block_size(picture.notes, NOTE_FONT, metrics)
    elements: list[object] = [TextBlock(_MARGIN, _MARGIN, caption, TITLE_FONT),
                              TextBlock(_MARGIN, _MARGIN + title_h, picture.notes, NOTE_FONT,
                                        (68, 68, 68))]
    y = _MARGIN + title_h + notes_h + _PAD
    width = max(title_w, notes_w) + 2 * _MARGIN
    panels = [_panel_scene(panel, metrics) for panel in picture.panels]
    columns = max(1, picture.columns)
    for start in range(0, len(panels), columns):
        x = _MARGIN
        row = panels[start:start + columns]
        row_h = max(h for _, h, _ in row)
        for panel_w, _, parts in row:       # frames of one row share its height
            elements += [_moved(replace(part, h=row_h) if isinstance(part, Frame) else part, x, y)
                         for part in parts]
            x += panel_w + _PAD
        width = max(width, x - _PAD + _MARGIN)
        y += row_h + _PAD
    height = y - _PAD + _MARGIN
    if width * height > MAX_PICTURE_PIXELS or max(width, height) > MAX_PICTURE_SIDE:
        raise InputError(
            f"the picture would be {width:.0f} x {height:.0f} pixels, more than the limit of "
            f"{MAX_PICTURE_PIXELS // 1_000_000} megapixels and {MAX_PICTURE_SIDE} pixels a side: "
            "draw one plan (--plan ID), or use --format text or dot (Graphviz lays out large "
            "graphs)")
    return Scene(width, height,
                 tuple(e for e in elements if isinstance(e, Frame)),
                 tuple(e for e in elements if isinstance(e, TextBlock)),
                 tuple(e for e in elements if isinstance(e, Link)),
                 tuple(e for e in elements if isinstance(e, NodeBox)),
                 metrics.line_height)


# --------------------------------------------------------------------------------------------
# SVG and PNG: one matplotlib drawing of the scene

#: Layout units are CSS pixels: the PNG is drawn at 96 dots per inch, so one unit is one pixel of
#: it, and the SVG (whose user units matplotlib writes in points) shows at the same size in a
#: browser.  Font sizes and line widths are given to matplotlib in points.
_DPI = 96.0
_PT = 72.0 / _DPI
_FAMILY = "DejaVu Sans"     # ships with matplotlib: PNG text is measured and drawn in one font
_ARROW_LENGTH, _ARROW_WIDTH = 9.0, 7.0
#: Set over matplotlib's defaults while drawing (a user's matplotlibrc or style, e.g.
#: ``savefig.bbox: tight`` or ``text.usetex``, must not change the picture): a fixed salt for the
#: ids matplotlib generates, so the SVG has the same bytes on every run, and text kept as text in
#: the SVG (searchable, selectable, and what the tests read).
_RC = {"svg.hashsalt": "sfxeh-picture", "svg.fonttype": "none", "text.usetex": False}


class TextMetrics:
    """Text sizes from matplotlib's Agg renderer, in the font the PNG is drawn with.

    Widths are cached: a strategy repeats its descriptions' and sensors' labels in every plan.
    """

    def __init__(self) -> None:
        from matplotlib.backends.backend_agg import RendererAgg

        self._renderer = RendererAgg(1, 1, _DPI)
        self._widths: dict[tuple[str, Font], float] = {}

    def width(self, text: str, font: Font) -> float:
        key = (text, font)
        if key not in self._widths:
            width, _, _ = self._renderer.get_text_width_height_descent(
                text, font_properties(font), ismath=False)
            self._widths[key] = float(width)
        return self._widths[key]

    def line_height(self, font: Font) -> float:
        return font.size * 1.3


@lru_cache(maxsize=None)
def font_properties(font: Font) -> "FontProperties":
    """The font of ``font`` (matplotlib copies it into each text, so one object serves all)."""
    from matplotlib.font_manager import FontProperties

    return FontProperties(family=_FAMILY, size=font.size * _PT,
                          weight="bold" if font.bold else "normal")


def _colour(color: RGB) -> tuple[float, float, float]:
    return (color[0] / 255, color[1] / 255, color[2] / 255)


def _gid(kind: str, mark: str, panel: str, name: str, level: str = "") -> str:
    """The id of a node's or an edge's group in the SVG: what it is, then which one.

    ``node.sensor.pruned:before/bw_camera``, ``edge.added:after/color>color_camera``: the part
    before the first colon is dot-separated classes (kind, level, mark), the rest names it.
    """
    classes = ".".join(part for part in (kind, level, mark) if part)
    return f"{classes}:{panel}/{name}"


@lru_cache(maxsize=None)
def _group_type() -> type["Artist"]:
    """An artist drawing others as one ``<g id=...>`` of the SVG (made on first use, so that
    text and DOT output never import matplotlib)."""
    from matplotlib.artist import Artist

    class Group(Artist):
        def __init__(self, gid: str, parts: Sequence[Artist]) -> None:
            super().__init__()
            self.set_gid(gid)
            self.parts = tuple(parts)

        def draw(self, renderer: "RendererBase") -> None:
            renderer.open_group("group", gid=self.get_gid())
            for part in self.parts:
                part.draw(renderer)
            renderer.close_group("group")

    return Group


def _group(gid: str, parts: Sequence["Artist"]) -> "Artist":
    return _group_type()(gid, parts)


class _Drawing:
    """A scene turned into matplotlib artists on a figure, in the scene's pixel coordinates."""

    def __init__(self, scene: Scene) -> None:
        from matplotlib.figure import Figure
        from matplotlib.transforms import Affine2D

        self.scene = scene
        self.figure = Figure(figsize=(math.ceil(scene.width) / _DPI,
                                      math.ceil(scene.height) / _DPI),
                             dpi=_DPI, facecolor="white")
        # scene pixels (y down) -> inches (y up) -> the renderer's dots, at whatever dpi it uses
        self.transform = (Affine2D().scale(1 / _DPI, -1 / _DPI)
                          .translate(0, math.ceil(scene.height) / _DPI)
                          + self.figure.dpi_scale_trans)

    def add(self, artist: "Artist") -> "Artist":
        artist.set_transform(self.transform)
        artist.set_figure(self.figure)
        return artist

    def text(self, block: TextBlock) -> list["Artist"]:
        from matplotlib.text import Text

        height = self.scene.line_height(block.font)
        properties = font_properties(block.font)
        return [self.add(Text(block.x, block.y + (index + 0.78) * height, line,
                              color=_colour(block.color), fontproperties=properties,
                              ha="center" if block.centred else "left", va="baseline",
                              parse_math=False))
                for index, line in enumerate(block.lines)]

    def frame(self, frame: Frame) -> "Artist":
        from matplotlib.patches import FancyBboxPatch

        return self.add(FancyBboxPatch((frame.x, frame.y), frame.w, frame.h,
                                       boxstyle="round,pad=0,rounding_size=6", fill=False,
                                       edgecolor="#bbbbbb", linewidth=_PT))

    def link(self, link: Link) -> "Artist":
        from matplotlib.patches import PathPatch, Polygon
        from matplotlib.path import Path as MplPath

        style = edge_style(link.mark)
        length = max(1e-9, math.hypot(link.x2 - link.x1, link.y2 - link.y1))
        ux, uy = (link.x2 - link.x1) / length, (link.y2 - link.y1) / length
        head = min(_ARROW_LENGTH, length)
        bx, by = link.x2 - head * ux, link.y2 - head * uy      # the shaft ends at the head
        half = _ARROW_WIDTH / 2
        colour = _colour(style.stroke)
        shaft = PathPatch(MplPath([(link.x1, link.y1), (bx, by)]), fill=False,
                          edgecolor=colour, linewidth=style.width * _PT,
                          linestyle=(0, (6, 4)) if style.dashed else "solid",
                          capstyle="butt")
        tip = Polygon([(link.x2, link.y2), (bx - half * uy, by + half * ux),
                       (bx + half * uy, by - half * ux)], closed=True, facecolor=colour,
                      edgecolor="none")
        return _group(_gid("edge", link.mark, link.panel, link.name),
                      [self.add(shaft), self.add(tip)])

    def node(self, box: NodeBox) -> "Artist":
        from matplotlib.patches import Ellipse, FancyBboxPatch, PathPatch, Rectangle
        from matplotlib.path import Path as MplPath

        node = box.node
        style = node_style(node)
        paint = {"facecolor": _colour(style.fill), "edgecolor": _colour(style.stroke),
                 "linewidth": style.width * _PT,
                 "linestyle": (0, (6, 4)) if style.dashed else "solid"}
        parts: list["Artist"] = []
        x0, y0, x1, y1 = box.x, box.y, box.x + box.w, box.y + box.h
        if node.level == PERCEPT:
            parts.append(Ellipse((box.cx, box.y + box.h / 2), box.w, box.h, **paint))
        elif node.level == DESCRIPTION:
            parts.append(FancyBboxPatch((x0, y0), box.w, box.h,
                                        boxstyle="round,pad=0,rounding_size=9", **paint))
        else:           # a sensor: a box with a second, offset edge (the box3d of the DOT output)
            parts.append(PathPatch(MplPath([(x0 + 4, y1 + 3), (x1 + 3, y1 + 3), (x1 + 3, y0 + 4)]),
                                   fill=False, edgecolor=paint["edgecolor"], linewidth=_PT))
            parts.append(Rectangle((x0, y0), box.w, box.h, **paint))
        if style.cross:
            parts.append(PathPatch(
                MplPath([(x0, y0), (x1, y1), (x1, y0), (x0, y1)],
                        [MplPath.MOVETO, MplPath.LINETO, MplPath.MOVETO, MplPath.LINETO]),
                fill=False, edgecolor=paint["edgecolor"], linewidth=1.2 * _PT, alpha=0.7))
        lines = node.box_lines()
        top = box.y + (box.h - len(lines) * self.scene.line_height(NODE_FONT)) / 2
        parts = [self.add(part) for part in parts]
        parts += self.text(TextBlock(box.cx, top, lines, NODE_FONT, style.text, True))
        return _group(_gid("node", node.mark, box.panel, node.id, node.level), parts)

    def draw(self) -> "Figure":
        """Frames, captions, edges, then nodes on top (artists draw in the order added)."""
        artists = [self.frame(frame) for frame in self.scene.frames]
        for block in self.scene.texts:
            artists += self.text(block)
        artists += [self.link(link) for link in self.scene.links]
        artists += [self.node(box) for box in self.scene.boxes]
        for artist in artists:
            self.figure.add_artist(artist)
        return self.figure


def _draw_picture(picture: Picture, fmt: str) -> bytes:
    """The picture as SVG or PNG bytes: one matplotlib figure, saved in either format.

    The figure is built with :class:`matplotlib.figure.Figure` and saved through its own canvas,
    never through pyplot: no window opens, no global backend is chosen, and matplotlib's
    settings are only read inside a context that restores them.  Two runs give identical bytes
    (no date in either format's metadata, a fixed SVG id salt).  That context and the capture of
    matplotlib's warnings are process-wide: do not draw pictures from several threads at once.
    """
    import io
    import warnings

    import matplotlib
    import matplotlib.style

    with (matplotlib.style.context("default"), matplotlib.rc_context(_RC),
          warnings.catch_warnings(record=True) as caught):
        warnings.simplefilter("always")
        scene = layout(picture, TextMetrics())          # refuses a picture too large first
        figure = _Drawing(scene).draw()
        buffer = io.BytesIO()
        metadata: dict[str, str | None] = {"Title": picture.title}
        if fmt == "svg":
            metadata["Date"] = None
        figure.savefig(buffer, format=fmt, dpi=_DPI, metadata=metadata)
    # A character the font lacks ("Glyph ... missing from font(s) ...", "... from current font"
    # before matplotlib 3.8): a viewer's own font draws it in the SVG, the PNG shows a box.
    # Anything else matplotlib says is for developers.
    for message, category in dict.fromkeys((str(w.message), w.category) for w in caught):
        shown = (fmt == "png" and issubclass(category, UserWarning)
                 and message.startswith("Glyph ") and " missing from " in message)
        (logger.warning if shown else logger.debug)("%s: %s", fmt.upper(), message)
    return buffer.getvalue()


def render_svg(picture: Picture) -> str:
    """A standalone SVG document; each node is a ``<g id="node.LEVEL[.MARK]:PANEL/NODE">``
    holding its shape and one ``<text>`` per line of its label."""
    return _draw_picture(picture, "svg").decode("utf-8")


def render_png(picture: Picture) -> bytes:
    """The same drawing as :func:`render_svg`, as PNG bytes at one pixel per layout unit."""
    return _draw_picture(picture, "png")


# --------------------------------------------------------------------------------------------
# Entry points for the CLI


def render(picture: Picture, fmt: str) -> str | bytes:
    """The picture in one of :data:`FORMATS`: text for text/dot/svg, bytes for png."""
    renderers: Mapping[str, Callable[[Picture], str | bytes]] = {
        "text": render_text, "dot": render_dot, "svg": render_svg, "png": render_png}
    if fmt not in renderers:
        raise InputError(f"unknown picture format {fmt!r} (formats: {', '.join(FORMATS)})")
    return renderers[fmt](picture)


__all__ = [
    "FORMATS",
    "Panel",
    "Picture",
    "PlanEdge",
    "PlanNode",
    "TextMetrics",
    "activation_notes",
    "layout",
    "open_knowledge",
    "plan_panel",
    "render",
    "render_dot",
    "render_png",
    "render_svg",
    "render_text",
    "repair_picture",
    "scenario_picture",
    "strategy_picture",
    "write_output",
]
