"""Pictures of sensing plans (sfxeh.render.picture): the model, and each renderer checked structurally.

The renderers are checked by parsing what they produce (a DOT tokenizer, xml.etree on the SVG
that matplotlib writes, cv2.imdecode for its PNG) rather than by comparing with stored output, so
layout tweaks and matplotlib versions do not break the tests while a missing node, label or
marking, a dangling edge or an unreadable image does.
"""

from __future__ import annotations

import logging
import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sfxeh.common.errors import InputError, KnowledgeError
from sfxeh.knowledge import KnowledgeBase
from sfxeh.render.picture import (
    ADDED,
    NODE_FONT,
    PRUNED,
    NodeBox,
    Panel,
    Picture,
    PlanNode,
    TextMetrics,
    layout,
    open_knowledge,
    plan_panel,
    render,
    render_dot,
    render_png,
    render_svg,
    render_text,
    repair_picture,
    scenario_picture,
    strategy_picture,
    write_output,
)
from sfxeh.fusion.plan import SensingPlan, prune_sensor
from sfxeh.common.resources import knowledge_root, scenarios_root
from sfxeh.io.scenario import load_scenario

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def kb() -> KnowledgeBase:
    return open_knowledge("hallway_door")


def scenario(name: str) -> Path:
    return scenarios_root() / name


def nested_plan() -> SensingPlan:
    """A DAG beyond the paper's flat plans: a nested description reached from two parents."""
    return SensingPlan("nested", "hallway_door", (
        ("hallway_door", ("cornerness", "color")),
        ("cornerness", ("vertical_edges", "ultrasonics")),
        ("vertical_edges", ("bw_camera",)),
        ("color", ("vertical_edges", "color_camera")),
    ))


def plan_edges(plan: SensingPlan) -> set[tuple[str, str]]:
    return {(parent, child) for parent, children in plan.graph for child in children}


def plan_nodes(plan: SensingPlan) -> set[str]:
    return {plan.percept} | {child for _, children in plan.graph for child in children}


# -- the model --------------------------------------------------------------------------------


def test_strategy_picture_has_one_panel_per_plan_with_its_nodes(kb: KnowledgeBase) -> None:
    picture = strategy_picture(kb)
    assert [p.key for p in picture.panels] == list(kb.strategy.plan_ids)
    for panel, entry in zip(picture.panels, kb.strategy.entries):
        assert {n.id for n in panel.nodes} == plan_nodes(entry.plan)
        assert {(e.parent, e.child) for e in panel.edges} == plan_edges(entry.plan)
        assert len(panel.nodes) == len({n.id for n in panel.nodes})
        assert not any(n.mark for n in panel.nodes)


def test_levels_and_labels_come_from_the_knowledge_base(kb: KnowledgeBase) -> None:
    panel = strategy_picture(kb, "door").panels[0]
    levels = {n.id: n.level for n in panel.nodes}
    assert levels["hallway_door"] == "percept"
    assert levels["vertical_edges"] == "description"
    assert levels["bw_camera"] == "sensor"
    camera = panel.node("bw_camera")
    assert (camera.label, camera.detail) == ("Black and White Camera", "bw_camera")
    assert panel.node("vertical_edges").label == "Edges"


def test_activation_notes_give_the_bitmask_in_hex_and_the_environment(kb: KnowledgeBase) -> None:
    vision = strategy_picture(kb, "door_vision").panels[0]
    assert "activation: sensors 0x6 (bw_camera, color_camera)" in vision.notes
    assert "environment: light_intensity ok" in vision.notes
    door = strategy_picture(kb, "door").panels[0]
    assert door.title.endswith("[initial]")
    assert "activation: sensors 0x7 (ultrasonics, bw_camera, color_camera)" in door.notes
    assert any(n.startswith("thresholds: missing data 1.00") for n in door.notes)


def test_unknown_plan_is_an_input_error_naming_it_and_the_plans(kb: KnowledgeBase) -> None:
    with pytest.raises(InputError, match=r"'no_such_plan'.*door_vision"):
        strategy_picture(kb, "no_such_plan")


def test_unknown_knowledge_base_is_an_input_error_naming_it() -> None:
    with pytest.raises(InputError, match=r"'no_such_kb' not found.*hallway_door"):
        open_knowledge("no_such_kb")


def test_a_folder_that_is_no_knowledge_base_reports_its_problems(tmp_path: Path) -> None:
    with pytest.raises(KnowledgeError):
        open_knowledge(str(tmp_path))


def test_comparison_marks_what_the_other_plan_lacks(kb: KnowledgeBase) -> None:
    door, vision = kb.strategy.plan("door"), kb.strategy.plan("door_vision")
    before = plan_panel(door, kb, "before", "before", (), vision, PRUNED)
    after = plan_panel(vision, kb, "after", "after", (), door, ADDED)
    assert {n.id for n in before.nodes if n.mark == PRUNED} == {"cornerness", "ultrasonics"}
    assert {(e.parent, e.child) for e in before.edges if e.mark == PRUNED} == {
        ("hallway_door", "cornerness"), ("cornerness", "ultrasonics")}
    assert not any(n.mark for n in after.nodes)


# -- scenarios --------------------------------------------------------------------------------


def test_dim_lights_prunes_the_bw_camera_body(kb: KnowledgeBase) -> None:
    picture = scenario_picture(scenario("01_dim_lights.yaml"), kb)
    before, after = picture.panels
    assert {n.id for n in before.nodes if n.mark == PRUNED} == {"vertical_edges", "bw_camera"}
    assert "bw_camera" not in {n.id for n in after.nodes}
    assert not any(n.mark for n in after.nodes)
    assert any("round 1: prune, removed bw_camera" in note for note in picture.notes)


def test_new_plan_shows_the_added_sensors(kb: KnowledgeBase) -> None:
    picture = scenario_picture(scenario("08_new_plan.yaml"), kb)
    before, after = picture.panels
    assert before.title == "before: plan door_sonar" and after.title == "after: plan door_vision"
    added = {n.id for n in after.nodes if n.mark == ADDED}
    assert added == {"vertical_edges", "bw_camera", "color", "color_camera"}
    assert after.node("hallway_door").mark == ""
    assert {n.id for n in before.nodes if n.mark == PRUNED} == {"cornerness", "ultrasonics"}


def test_several_rounds_show_the_first_plan_before_and_the_final_plan_after(
        kb: KnowledgeBase) -> None:
    """A second round pruning the ultrasonics after the b&w camera (built from a real first
    round, so the test does not depend on which shipped scenario takes two rounds)."""
    first = load_scenario(scenario("01_dim_lights.yaml")).run()
    one = first.rounds[0]
    middle = one.recovery.plan_after
    assert middle is not None
    final = prune_sensor(middle, "ultrasonics")
    two = replace(one, index=2, plan=middle, recovery=replace(
        one.recovery, removed=("ultrasonics",), plan_before=middle, plan_after=final))
    result = replace(first, rounds=(one, two), final_plan=final)
    picture = repair_picture(kb, result, "two rounds")
    before, after = picture.panels
    assert {n.id for n in before.nodes if n.mark == PRUNED} == {
        "cornerness", "ultrasonics", "vertical_edges", "bw_camera"}
    assert {n.id for n in after.nodes if n.level == "sensor"} == {"color_camera"}
    rounds = [note for note in picture.notes if note.startswith("round ")]
    assert [r.split(" -> ")[0] for r in rounds] == ["round 1: prune, removed bw_camera",
                                                    "round 2: prune, removed ultrasonics"]


def test_alerted_planner_leaves_the_plan_unmarked_and_says_why(kb: KnowledgeBase) -> None:
    picture = scenario_picture(scenario("06_errant_expectation.yaml"), kb)
    assert not any(n.mark for panel in picture.panels for n in panel.nodes)
    assert any(note.startswith("planner alerted:") for note in picture.notes)


def test_no_failure_says_nothing_was_repaired(kb: KnowledgeBase, tmp_path: Path) -> None:
    path = tmp_path / "agree.yaml"
    path.write_text("knowledge: hallway_door\nplan: door\nbeliefs:\n"
                    "  ultrasonics: [0.9, 0.0, 0.1]\n  bw_camera: [0.8, 0.1, 0.1]\n"
                    "  color_camera: [0.9, 0.0, 0.1]\n", encoding="utf-8")
    picture = scenario_picture(path, kb)
    assert "status: no_failure" in picture.notes
    assert any("not repaired" in note for note in picture.notes)
    assert not any(n.mark for panel in picture.panels for n in panel.nodes)


def test_scenario_of_another_knowledge_base_is_refused(tmp_path: Path) -> None:
    other = tmp_path / "other_kb"
    shutil.copytree(knowledge_root() / "hallway_door", other)
    with pytest.raises(InputError, match="uses knowledge base 'hallway_door'"):
        scenario_picture(scenario("01_dim_lights.yaml"), open_knowledge(str(other)))


# -- text -------------------------------------------------------------------------------------


def test_text_tree_contains_every_plan_description_and_sensor(kb: KnowledgeBase) -> None:
    text = render_text(strategy_picture(kb))
    blocks = text.split("\n\n")[1:]
    assert len(blocks) == len(kb.strategy.entries)
    for block, entry in zip(blocks, kb.strategy.entries):
        assert block.startswith(f"plan {entry.plan.id}")
        for body in entry.plan.bodies:
            assert f"{body.description} ({kb.description_label(body.description)})" in block
            for sensor in body.sensors:
                spec = kb.sensors[sensor]
                assert f"{sensor} ({spec.label}, {spec.type})" in block
    assert "plan door [initial]" in text
    assert "initial plan: door" in text


def test_text_tree_indents_by_depth(kb: KnowledgeBase) -> None:
    lines = render_text(strategy_picture(kb, "door")).splitlines()
    percept = next(line for line in lines if "hallway_door (percept)" in line)
    description = next(line for line in lines if "cornerness (Cornerness)" in line)
    sensor = next(line for line in lines if "ultrasonics (Ultrasonics, sonar)" in line)
    column = [line.index(x) for line, x in
              ((percept, "hallway_door"), (description, "cornerness"), (sensor, "ultrasonics"))]
    assert column[0] < column[1] < column[2]


def test_text_tree_of_a_dag_expands_a_shared_node_once(kb: KnowledgeBase) -> None:
    panel = plan_panel(nested_plan(), kb, "nested", "plan nested")
    text = render_text(Picture("t", (), (panel,), 1))
    assert text.count("vertical_edges (Edges)") == 2
    assert text.count("bw_camera (") == 1
    assert "vertical_edges (Edges)  (shown above)" in text


def test_text_marks_pruned_and_added_bodies(kb: KnowledgeBase) -> None:
    pruned = render_text(scenario_picture(scenario("01_dim_lights.yaml"), kb))
    assert "bw_camera (Black and White Camera, bw_camera)  [pruned]" in pruned
    assert "vertical_edges (Edges)  [pruned]" in pruned
    assert "ultrasonics (Ultrasonics, sonar)  [" not in pruned
    added = render_text(scenario_picture(scenario("08_new_plan.yaml"), kb))
    assert "bw_camera (Black and White Camera, bw_camera)  [added]" in added
    assert "color_camera (Color Camera, color_camera)  [added]" in added


# -- DOT --------------------------------------------------------------------------------------

_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|->|[{}\[\];=,]|[^\s{}\[\];=,"]+')


def dot_statements(text: str) -> tuple[dict[str, dict[str, str]], list[tuple[str, str]], int]:
    """A small DOT reader: node statements, edges, and the brace depth at the end.

    It tokenizes quoted strings with their escapes, so a brace or quote inside a label cannot
    fool the balance check.
    """
    tokens = _TOKEN.findall(text)
    assert not _TOKEN.sub("", text).strip(), "text the tokenizer does not know"
    depth, lowest = 0, 0
    nodes: dict[str, dict[str, str]] = {}
    edges: list[tuple[str, str]] = []
    statement: list[str] = []
    for token in tokens:
        if token == "{":
            depth += 1
            statement = []
        elif token == "}":
            depth -= 1
            lowest = min(lowest, depth)
            statement = []
        elif token == ";":
            _statement(statement, nodes, edges)
            statement = []
        else:
            statement.append(token)
    assert lowest >= 0, "a closing brace without its opening one"
    return nodes, edges, depth


def _unquote(token: str) -> str:
    return re.sub(r"\\(.)", r"\1", token[1:-1]) if token.startswith('"') else token


def _statement(tokens: list[str], nodes: dict[str, dict[str, str]],
               edges: list[tuple[str, str]]) -> None:
    if len(tokens) >= 3 and tokens[1] == "->":
        edges.append((_unquote(tokens[0]), _unquote(tokens[2])))
    elif tokens and tokens[0].startswith('"') and (len(tokens) == 1 or tokens[1] == "["):
        name = _unquote(tokens[0])
        assert name not in nodes, f"node {name} declared twice"
        attrs = {}
        inner = tokens[2:-1]
        for i in range(0, len(inner) - 2, 4):
            attrs[inner[i]] = _unquote(inner[i + 2])
        nodes[name] = attrs


def test_dot_is_balanced_with_one_node_per_id_and_the_plans_edges(kb: KnowledgeBase) -> None:
    text = render_dot(strategy_picture(kb))
    nodes, edges, depth = dot_statements(text)
    assert depth == 0
    assert text.startswith("digraph ")
    expected_nodes = {f"{e.plan.id}/{n}" for e in kb.strategy.entries for n in plan_nodes(e.plan)}
    expected_edges = {(f"{e.plan.id}/{p}", f"{e.plan.id}/{c}")
                      for e in kb.strategy.entries for p, c in plan_edges(e.plan)}
    assert set(nodes) == expected_nodes
    assert len(edges) == len(set(edges)) and set(edges) == expected_edges
    assert text.count("subgraph ") == len(kb.strategy.entries)


def test_dot_shapes_per_level_and_labels_from_the_knowledge_base(kb: KnowledgeBase) -> None:
    nodes, _, _ = dot_statements(render_dot(strategy_picture(kb, "door")))
    shapes = {name.split("/")[1]: attrs["shape"] for name, attrs in nodes.items()}
    assert shapes["hallway_door"] == "ellipse"
    assert shapes["cornerness"] == "box" and "rounded" in nodes["door/cornerness"]["style"]
    assert shapes["ultrasonics"] == "box3d"
    assert nodes["door/bw_camera"]["label"].startswith("Black and White Camera")
    assert nodes["door/vertical_edges"]["label"].startswith("Edges")


def test_dot_repair_draws_pruned_dashed_red_and_added_green(kb: KnowledgeBase) -> None:
    picture = scenario_picture(scenario("08_new_plan.yaml"), kb)
    nodes, edges, depth = dot_statements(render_dot(picture))
    assert depth == 0
    pruned = nodes["before/ultrasonics"]
    assert "dashed" in pruned["style"] and pruned["color"] == "#c62828"
    assert "[pruned]" in pruned["label"]
    added = nodes["after/bw_camera"]
    assert added["color"] == "#2e7d32" and "[added]" in added["label"]
    assert "dashed" not in nodes["before/hallway_door"]["style"]
    assert ("before/hallway_door", "before/cornerness") in edges


def test_dot_escapes_quotes_and_backslashes_in_labels() -> None:
    node = PlanNode("odd", "sensor", 'say "hi" \\ {now}', "t")
    panel = Panel("p", 'plan "odd"', (), "odd", (node,), ())
    nodes, _, depth = dot_statements(render_dot(Picture('a "quoted" title', (), (panel,), 1)))
    assert depth == 0
    assert nodes["p/odd"]["label"].startswith('say "hi" \\ {now}')


# -- SVG and PNG: one matplotlib drawing ------------------------------------------------------


def svg_root(text: str) -> ET.Element:
    root = ET.fromstring(text.encode("utf-8"))
    assert root.tag == f"{SVG}svg"
    return root


def svg_groups(text: str, kind: str) -> dict[tuple[str, str], tuple[list[str], ET.Element]]:
    """The ``node`` or ``edge`` groups of an SVG by (panel, name): their classes and element.

    A group's id is ``KIND.CLASS...:PANEL/NAME`` (sfxeh.render.picture._gid).
    """
    found: dict[tuple[str, str], tuple[list[str], ET.Element]] = {}
    for group in svg_root(text).iter(f"{SVG}g"):
        classes, _, name = group.get("id", "").partition(":")
        if classes.split(".")[0] == kind and name:
            panel, _, item = name.partition("/")
            assert (panel, item) not in found, f"{kind} {name} drawn twice"
            found[(panel, item)] = (classes.split(".")[1:], group)
    return found


def svg_lines(group: ET.Element) -> list[str]:
    return ["".join(text.itertext()) for text in group.iter(f"{SVG}text")]


def svg_styles(group: ET.Element) -> list[dict[str, str]]:
    """The style of each path drawn in the group (matplotlib writes ``style="k: v; ..."``)."""
    return [dict(part.strip().split(": ", 1) for part in path.get("style", "").split(";")
                 if part.strip())
            for path in group.iter(f"{SVG}path")]


def test_svg_has_every_node_with_its_label_lines_and_level(kb: KnowledgeBase) -> None:
    picture = strategy_picture(kb)
    nodes = svg_groups(render_svg(picture), "node")
    assert len(nodes) == sum(len(p.nodes) for p in picture.panels)
    for panel in picture.panels:
        for node in panel.nodes:
            classes, group = nodes[(panel.key, node.id)]
            assert classes == [node.level]
            assert svg_lines(group) == list(node.box_lines())
    door = nodes[("door", "bw_camera")][1]
    assert svg_lines(door) == ["Black and White Camera", "bw_camera: bw_camera"]


def test_svg_has_every_edge_and_the_captions(kb: KnowledgeBase) -> None:
    picture = strategy_picture(kb)
    text = render_svg(picture)
    edges = svg_groups(text, "edge")
    assert set(edges) == {(p.key, f"{e.parent}>{e.child}") for p in picture.panels
                          for e in p.edges}
    assert all(len(svg_styles(group)) == 2 for _, group in edges.values())   # shaft and head
    captions = ["".join(t.itertext()) for t in svg_root(text).iter(f"{SVG}text")]
    for line in (picture.title, *picture.notes):
        assert line in captions
    for panel in picture.panels:
        assert panel.title in captions and all(note in captions for note in panel.notes)
    assert svg_root(text).find(f"{SVG}title").text == picture.title  # type: ignore[union-attr]


def test_svg_repair_marks_pruned_red_dashed_crossed_out_and_added_green(
        kb: KnowledgeBase) -> None:
    pruned_svg = render_svg(scenario_picture(scenario("01_dim_lights.yaml"), kb))
    nodes = svg_groups(pruned_svg, "node")
    pruned = {key for key, (classes, _) in nodes.items() if "pruned" in classes}
    assert pruned == {("before", "vertical_edges"), ("before", "bw_camera")}
    for key in pruned:
        group = nodes[key][1]
        assert svg_lines(group)[-1] == "[pruned]"
        outlines = [s for s in svg_styles(group) if s.get("stroke") == "#c62828"]
        assert any("stroke-dasharray" in s for s in outlines)           # the dashed outline
        paths = [p.get("d", "") for p in group.iter(f"{SVG}path")]
        assert any(d.count("M") == 2 for d in paths)                    # the cross
    assert not any("pruned" in c or "added" in c for (p, _), (c, _) in nodes.items()
                   if p == "after")
    edges = svg_groups(pruned_svg, "edge")
    assert {key for key, (c, _) in edges.items() if c == ["pruned"]} == {
        ("before", "hallway_door>vertical_edges"), ("before", "vertical_edges>bw_camera")}
    assert all("stroke-dasharray" in svg_styles(edges[key][1])[0]
               for key, (c, _) in edges.items() if c == ["pruned"])

    added_svg = render_svg(scenario_picture(scenario("08_new_plan.yaml"), kb))
    nodes = svg_groups(added_svg, "node")
    added = {key for key, (classes, _) in nodes.items() if "added" in classes}
    assert added == {("after", n) for n in ("vertical_edges", "bw_camera", "color",
                                            "color_camera")}
    for key in added:
        assert svg_lines(nodes[key][1])[-1] == "[added]"
        assert any(s.get("stroke") == "#2e7d32" for s in svg_styles(nodes[key][1]))
    assert "percept" in nodes[("after", "hallway_door")][0]
    assert nodes[("after", "hallway_door")][0] == ["percept"]


def test_svg_keeps_markup_and_dollar_signs_as_plain_text() -> None:
    """Labels are user text: no XML injection, and matplotlib's mathtext is off ($x^2$)."""
    node = PlanNode("a&b", "sensor", "<b&w> camera $x^2$", "t")
    panel = Panel("p", "plan <x>", ("note & more",), "a&b", (node,), ())
    nodes = svg_groups(render_svg(Picture("title & <more>", (), (panel,), 1)), "node")
    assert svg_lines(nodes[("p", "a&b")][1]) == ["<b&w> camera $x^2$", "a&b: t"]


@settings(max_examples=15, deadline=None)
@given(st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc", "Zl", "Zp")),
               min_size=1, max_size=20).filter(lambda s: s.strip() == s))
def test_svg_shows_any_label_as_written(label: str) -> None:
    node = PlanNode("s", "description", label)
    panel = Panel("p", "plan", (), "s", (node,), ())
    nodes = svg_groups(render_svg(Picture("t", (), (panel,), 1)), "node")
    assert svg_lines(nodes[("p", "s")][1])[0] == label


def test_layout_is_layered_and_boxes_in_a_layer_do_not_overlap(kb: KnowledgeBase) -> None:
    panels = (plan_panel(nested_plan(), kb, "nested", "plan nested"),
              *strategy_picture(kb).panels)
    scene = layout(Picture("t", (), panels, 3))
    for key in {p.key for p in panels}:
        boxes = {b.node.id: b for b in scene.boxes if b.panel == key}
        percept = next(b for b in boxes.values() if b.node.level == "percept")
        for box in boxes.values():
            if box.node.level != "percept":
                assert box.y > percept.y + percept.h
            if box.node.level == "sensor":
                assert all(box.y >= other.y + other.h for other in boxes.values()
                           if other.node.level == "description")
        rows: dict[float, list[NodeBox]] = {}
        for box in boxes.values():
            rows.setdefault(round(box.y + box.h / 2, 3), []).append(box)
        for row in rows.values():
            row.sort(key=lambda b: b.x)
            for left, right in zip(row, row[1:]):
                assert left.x + left.w <= right.x
    assert all(b.x >= 0 and b.x + b.w <= scene.width and b.y + b.h <= scene.height
               for b in scene.boxes)


def test_boxes_fit_their_text_as_matplotlib_measures_it(kb: KnowledgeBase) -> None:
    metrics = TextMetrics()
    scene = layout(strategy_picture(kb), metrics)
    for box in scene.boxes:
        widest = max(metrics.width(line, NODE_FONT) for line in box.node.box_lines())
        assert widest < box.w
    assert metrics.width("Black and White Camera", NODE_FONT) > metrics.width("Color", NODE_FONT)


def settings_now() -> dict[str, object]:
    """matplotlib's settings but the backend (reading that one resolves it, importing pyplot)."""
    import matplotlib

    return {key: matplotlib.rcParams[key] for key in matplotlib.rcParams if key != "backend"}


def test_the_same_picture_gives_identical_bytes_whatever_the_user_settings(
        kb: KnowledgeBase) -> None:
    """No date in the metadata, a fixed SVG id salt, and the user's matplotlibrc ignored
    (``savefig.bbox: tight`` would crop, ``svg.fonttype: path`` would hide the text,
    ``text.usetex`` would need LaTeX)."""
    import matplotlib

    picture = scenario_picture(scenario("01_dim_lights.yaml"), kb)
    first = (render_svg(picture), render_png(picture))
    assert (render_svg(picture), render_png(picture)) == first
    assert "<dc:date>" not in first[0]
    settings_before = settings_now()
    with matplotlib.rc_context({"savefig.bbox": "tight", "svg.fonttype": "path",
                                "font.size": 30, "lines.linewidth": 9, "text.usetex": True,
                                "svg.hashsalt": None, "figure.facecolor": "black"}):
        assert (render_svg(picture), render_png(picture)) == first
    assert settings_now() == settings_before


def test_regression_drawing_neither_imports_pyplot_nor_changes_settings() -> None:
    """A library call must not open a window or pick a backend for the user's program."""
    code = ("import sys, matplotlib\n"
            "def settings_now():  # all but the backend: reading it resolves it\n"
            "    return {k: matplotlib.rcParams[k] for k in matplotlib.rcParams\n"
            "            if k != 'backend'}\n"
            "before = settings_now()\n"
            "from sfxeh.render.picture import open_knowledge, render, strategy_picture\n"
            "picture = strategy_picture(open_knowledge('hallway_door'), 'door')\n"
            "render(picture, 'svg'); render(picture, 'png')\n"
            "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
            "assert settings_now() == before, 'settings changed'\n"
            "print('ok')\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120,
                          env={k: v for k, v in os.environ.items() if k != "MPLBACKEND"})
    assert done.returncode == 0 and done.stdout == "ok\n", done.stderr


def decode(data: bytes) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    assert image is not None
    return image


def test_png_is_the_laid_out_size_and_not_blank(kb: KnowledgeBase, tmp_path: Path) -> None:
    picture = strategy_picture(kb)
    path = tmp_path / "strategy.png"
    write_output(path, render_png(picture))
    image = cv2.imread(str(path))
    assert image is not None
    scene = layout(picture)
    assert image.shape[:2] == (math.ceil(scene.height), math.ceil(scene.width))
    assert image.std() > 10
    assert (image == 255).all(axis=2).mean() > 0.5          # mostly white paper
    assert (image < 80).all(axis=2).sum() > 2000            # black text


def near(image: np.ndarray, bgr: tuple[int, int, int]) -> int:
    return int((np.abs(image.astype(int) - np.array(bgr)).sum(axis=2) < 40).sum())


def test_png_repair_paints_pruned_red_and_added_green(kb: KnowledgeBase) -> None:
    red, green = (40, 40, 198), (50, 125, 46)
    pruned = decode(render_png(scenario_picture(scenario("01_dim_lights.yaml"), kb)))
    assert near(pruned, red) > 200 and near(pruned, green) == 0
    added = decode(render_png(scenario_picture(scenario("08_new_plan.yaml"), kb)))
    assert near(added, green) > 200 and near(added, red) > 100


def test_png_draws_labels_outside_ascii_and_names_missing_glyphs(
        caplog: pytest.LogCaptureFixture) -> None:
    node = PlanNode("s", "sensor", "Kamera für Türen", "t")
    panel = Panel("p", "plan ü", (), "s", (node,), ())
    with caplog.at_level(logging.WARNING, logger="sfxeh.render.picture"):
        assert decode(render_png(Picture("Türen", (), (panel,), 1))).size > 0
    assert not caplog.records                       # DejaVu Sans has the umlauts
    cjk = Panel("p", "plan", (), "s", (replace(node, label="カメラ"),), ())
    with caplog.at_level(logging.WARNING, logger="sfxeh.render.picture"):
        assert decode(render_png(Picture("t", (), (cjk,), 1))).size > 0
    assert any("KATAKANA" in r.getMessage() and r.getMessage().startswith("PNG: ")
               for r in caplog.records)


# -- render and write -------------------------------------------------------------------------


def test_render_dispatches_every_format(kb: KnowledgeBase) -> None:
    picture = strategy_picture(kb, "door_sonar")
    text, dot, svg = (render(picture, fmt) for fmt in ("text", "dot", "svg"))
    assert isinstance(text, str) and isinstance(dot, str) and isinstance(svg, str)
    assert dot.startswith("digraph") and svg.startswith("<?xml")
    assert render(picture, "png")[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(InputError, match="'gif'"):
        render(picture, "gif")


def test_unwritable_output_is_an_input_error_naming_the_file(tmp_path: Path) -> None:
    target = tmp_path / "no_such_folder" / "plan.svg"
    with pytest.raises(InputError, match="no_such_folder"):
        write_output(target, "<svg/>")
    with pytest.raises(InputError, match="cannot write"):
        write_output(tmp_path, b"\x89PNG")


# -- bounded: deep plans, huge plans ----------------------------------------------------------


def deep_plan(depth: int) -> SensingPlan:
    """A chain of ``depth`` nested descriptions above one body: deeper than Python's recursion
    limit (1000) for the depths used here."""
    graph = [("hallway_door", ("n0", "color"))]
    graph += [(f"n{i}", (f"n{i + 1}",)) for i in range(depth - 1)]
    graph += [(f"n{depth - 1}", ("ultrasonics",)), ("color", ("color_camera",))]
    return SensingPlan("deep", "hallway_door", tuple(graph))


def test_regression_a_plan_nested_deeper_than_the_recursion_limit_is_drawn(
        kb: KnowledgeBase) -> None:
    plan = deep_plan(1500)
    panel = plan_panel(plan, kb, "deep", "deep", (), prune_sensor(plan, "color_camera"), ADDED)
    assert len(panel.nodes) == 1504 and panel.node("color_camera").mark == ADDED
    picture = Picture("deep", (), (panel,), 1)
    text = render_text(picture)
    assert text.count("\n") == 3 + 1504 and "n1499 (n1499)" in text
    assert "ultrasonics" in text.splitlines()[-3]  # the bottom of the chain, then color
    nodes, edges, _ = dot_statements(render_dot(picture))
    assert len(nodes) == 1504 and len(edges) == 1503
    with pytest.raises(InputError, match="pixels a side"):  # 1500 layers: too tall to draw
        render_svg(picture)


def test_a_deep_plan_within_the_size_limit_is_laid_out_without_recursion(
        kb: KnowledgeBase) -> None:
    import sys

    plan = deep_plan(300)
    picture = Picture("deep", (), (plan_panel(plan, kb, "deep", "deep"),), 1)
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(250)  # below the depth: a recursive walk would fail
    try:
        svg = render_svg(picture)
    finally:
        sys.setrecursionlimit(limit)
    assert len(svg_groups(svg, "node")) == 304


def test_regression_a_picture_too_large_is_refused_before_anything_is_allocated(
        kb: KnowledgeBase, monkeypatch: pytest.MonkeyPatch) -> None:
    """A 4,000-sensor plan tried to allocate a 19 GiB image: no figure is made."""
    graph = [("hallway_door", tuple(f"d{i}" for i in range(4000)))]
    graph += [(f"d{i}", (f"s{i}",)) for i in range(4000)]
    plan = SensingPlan("wide", "hallway_door", tuple(graph))
    picture = Picture("wide", (), (plan_panel(plan, kb, "wide", "wide"),), 1)

    def forbidden(*args: object, **kwargs: object) -> None:
        raise AssertionError("an image was allocated")

    import matplotlib.figure

    monkeypatch.setattr(matplotlib.figure, "Figure", forbidden)
    for fmt in ("png", "svg"):
        with pytest.raises(InputError) as refused:
            render(picture, fmt)
        message = str(refused.value)
        assert re.search(r"the picture would be \d+ x \d+ pixels, more than the limit of 50 "
                         r"megapixels", message) and "--plan ID" in message
    assert render(picture, "text").count("\n") > 8000  # text and DOT are not limited
