"""Sensing plans as DAGs and their pure repairs (paper section 3.1)."""

from __future__ import annotations

import copy

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sfxeh.common.errors import PlanError
from sfxeh.fusion.plan import (
    Body,
    SensingPlan,
    Thresholds,
    attach,
    build_plan,
    find_cycle,
    prune_body,
    prune_sensor,
    replace_sensor,
)


def door_plan() -> SensingPlan:
    """The paper's hallway-door plan, with the ultrasonics as a set of three like sensors."""
    return build_plan(
        "door-3",
        "hallway-door",
        [
            Body("cornerness", ("sonar-0", "sonar-1", "sonar-2")),
            Body("edges", ("bw-camera",)),
            Body("color", ("color-camera",)),
        ],
    )


def nested_plan() -> SensingPlan:
    """percept → shape → {cornerness, edges}; percept → color; edges also under 'texture'."""
    return SensingPlan(
        "nested",
        "door",
        (
            ("door", ("shape", "color", "texture")),
            ("shape", ("cornerness", "edges")),
            ("texture", ("edges",)),
            ("cornerness", ("sonar-0", "sonar-1")),
            ("edges", ("bw-camera",)),
            ("color", ("color-camera",)),
        ),
    )


def check_well_formed(plan: SensingPlan) -> None:
    """Every inner node but the percept has children, and every node is reachable."""
    graph = dict(plan.graph)
    assert plan.percept in graph
    assert len(graph) == len(plan.graph), "a node appears twice in the graph"
    for node, children in graph.items():
        if node != plan.percept:
            assert children, f"inner node {node!r} left without children"
    reachable = {plan.percept}
    stack = [plan.percept]
    while stack:
        for child in graph.get(stack.pop(), ()):
            if child in graph and child not in reachable:
                reachable.add(child)
                stack.append(child)
    assert reachable == set(graph), f"orphan nodes {set(graph) - reachable}"
    assert find_cycle(plan.percept, graph) is None


# --------------------------------------------------------------------------------------------
# Construction and queries
# --------------------------------------------------------------------------------------------


def test_build_plan_graph_bodies_and_sensors():
    plan = door_plan()
    assert plan.graph == (
        ("hallway-door", ("cornerness", "edges", "color")),
        ("cornerness", ("sonar-0", "sonar-1", "sonar-2")),
        ("edges", ("bw-camera",)),
        ("color", ("color-camera",)),
    )
    assert plan.bodies == (
        Body("cornerness", ("sonar-0", "sonar-1", "sonar-2")),
        Body("edges", ("bw-camera",)),
        Body("color", ("color-camera",)),
    )
    assert plan.sensors == ("sonar-0", "sonar-1", "sonar-2", "bw-camera", "color-camera")
    assert plan.children("hallway-door") == ("cornerness", "edges", "color")
    assert plan.children("bw-camera") == ()
    assert plan.body_of("sonar-1") == Body("cornerness", ("sonar-0", "sonar-1", "sonar-2"))
    assert plan.body_of("laser") is None
    assert plan.thresholds == Thresholds(1.0, 0.7, 0.5)
    check_well_formed(plan)


def test_build_plan_accepts_thresholds_and_generators():
    plan = build_plan("p", "door", (b for b in [Body("d", ("s",))]), Thresholds(0.9, 0.6, 0.4))
    assert plan.thresholds.high_conflict == 0.4
    assert plan.bodies == (Body("d", ("s",)),)


def test_with_id_changes_only_the_id():
    plan = door_plan()
    renamed = plan.with_id("door-2")
    assert renamed.id == "door-2"
    assert (renamed.percept, renamed.graph, renamed.thresholds) == (
        plan.percept, plan.graph, plan.thresholds)
    assert plan.id == "door-3"


def test_nested_plan_bodies_in_depth_first_order_once_each():
    plan = nested_plan()
    assert plan.bodies == (
        Body("cornerness", ("sonar-0", "sonar-1")),
        Body("edges", ("bw-camera",)),
        Body("color", ("color-camera",)),
    )
    assert plan.sensors == ("sonar-0", "sonar-1", "bw-camera", "color-camera")
    check_well_formed(plan)


def test_leaves_directly_under_the_percept_are_not_bodies():
    plan = SensingPlan("p", "door", (("door", ("d", "stray")), ("d", ("s",))))
    assert plan.bodies == (Body("d", ("s",)),)


# --------------------------------------------------------------------------------------------
# Pruning
# --------------------------------------------------------------------------------------------


def test_prune_body():
    plan = door_plan()
    pruned = prune_body(plan, "edges")
    assert [b.description for b in pruned.bodies] == ["cornerness", "color"]
    assert "bw-camera" not in pruned.sensors
    assert pruned.children("hallway-door") == ("cornerness", "color")
    assert "edges" not in dict(pruned.graph)
    assert (pruned.id, pruned.percept, pruned.thresholds) == (plan.id, plan.percept, plan.thresholds)
    check_well_formed(pruned)


def test_prune_sensor_from_like_sensors_keeps_the_others():
    plan = door_plan()
    pruned = prune_sensor(plan, "sonar-1")
    assert pruned.body_of("sonar-0") == Body("cornerness", ("sonar-0", "sonar-2"))
    assert pruned.sensors == ("sonar-0", "sonar-2", "bw-camera", "color-camera")
    assert len(pruned.bodies) == 3
    check_well_formed(pruned)


def test_prune_last_sensor_removes_the_body():
    plan = door_plan()
    pruned = prune_sensor(plan, "bw-camera")
    assert pruned == prune_body(plan, "edges")
    once = prune_sensor(prune_sensor(plan, "sonar-0"), "sonar-2")
    assert once.body_of("sonar-1") == Body("cornerness", ("sonar-1",))
    gone = prune_sensor(once, "sonar-1")
    assert [b.description for b in gone.bodies] == ["edges", "color"]
    assert "cornerness" not in dict(gone.graph)
    check_well_formed(gone)


@pytest.mark.parametrize(
    "prune, name",
    [
        (prune_body, "lidar-scan"),
        (prune_body, "hallway-door"),  # the percept is no body
        (prune_body, "bw-camera"),  # a sensor is no body
        (prune_sensor, "laser"),
        (prune_sensor, "edges"),  # a description is no sensor
        (prune_sensor, "hallway-door"),
    ],
)
def test_prune_unknown_raises_naming_it_and_the_plan(prune, name):
    with pytest.raises(PlanError, match=f"'{name}'.*'door-3'|'door-3'.*'{name}'"):
        prune(door_plan(), name)


def test_pruning_every_body_leaves_an_empty_plan():
    plan = door_plan()
    for description in ("cornerness", "edges", "color"):
        plan = prune_body(plan, description)
    assert plan.bodies == ()
    assert plan.sensors == ()
    assert plan.graph == (("hallway-door", ()),)
    check_well_formed(plan)
    with pytest.raises(PlanError):
        prune_body(plan, "edges")


def test_pruning_a_nested_body_removes_emptied_ancestors():
    plan = nested_plan()
    # 'texture' has only 'edges': pruning edges empties it, and it must go too.
    pruned = prune_body(plan, "edges")
    graph = dict(pruned.graph)
    assert "edges" not in graph and "texture" not in graph
    assert graph["door"] == ("shape", "color")
    assert graph["shape"] == ("cornerness",)
    check_well_formed(pruned)
    # Then pruning cornerness empties 'shape'.
    last = prune_body(pruned, "cornerness")
    assert dict(last.graph) == {"door": ("color",), "color": ("color-camera",)}
    check_well_formed(last)


def test_prune_sensor_shared_by_two_bodies_leaves_it_nowhere():
    plan = build_plan("p", "door", [Body("edges", ("camera",)), Body("color", ("camera", "cam-2"))])
    pruned = prune_sensor(plan, "camera")
    assert "camera" not in pruned.sensors
    assert pruned.bodies == (Body("color", ("cam-2",)),)
    check_well_formed(pruned)


# --------------------------------------------------------------------------------------------
# Attaching
# --------------------------------------------------------------------------------------------


def test_attach_new_description_under_the_percept():
    plan = door_plan()
    grown = attach(plan, "range", ["laser-0", "laser-1"])
    assert grown.bodies[-1] == Body("range", ("laser-0", "laser-1"))
    assert grown.children("hallway-door") == ("cornerness", "edges", "color", "range")
    check_well_formed(grown)


def test_attach_under_a_parent():
    plan = nested_plan()
    grown = attach(plan, "depth", iter(["stereo"]), parent="shape")
    assert grown.children("shape") == ("cornerness", "edges", "depth")
    assert Body("depth", ("stereo",)) in grown.bodies
    check_well_formed(grown)


def test_attach_to_an_existing_body_adds_like_sensors():
    plan = door_plan()
    grown = attach(plan, "edges", ["bw-camera-2"])
    assert grown.body_of("bw-camera-2") == Body("edges", ("bw-camera", "bw-camera-2"))
    assert len(grown.bodies) == 3
    assert grown.children("hallway-door") == plan.children("hallway-door")


@pytest.mark.parametrize(
    "description, sensors, parent, mentions",
    [
        ("range", [], None, "no sensors"),
        ("range", ["bw-camera"], None, "bw-camera"),  # sensor already in the plan
        ("edges", ["sonar-0"], None, "sonar-0"),
        ("range", ["laser", "laser"], None, "laser"),  # the same sensor twice
        ("range", ["laser"], "nowhere", "nowhere"),  # no such parent
        ("range", ["edges"], None, "edges"),  # a description as a sensor
        ("range", ["hallway-door"], None, "hallway-door"),  # would make a cycle
        ("hallway-door", ["laser"], None, "hallway-door"),  # the percept as a description
        ("bw-camera", ["laser"], None, "bw-camera"),  # a sensor as a description
    ],
)
def test_attach_clashes_raise(description, sensors, parent, mentions):
    plan = door_plan()
    with pytest.raises(PlanError, match=mentions):
        attach(plan, description, sensors, parent=parent)
    assert plan == door_plan()


# --------------------------------------------------------------------------------------------
# Replacing
# --------------------------------------------------------------------------------------------


def test_a_backup_of_the_same_description_takes_the_sensors_place():
    """Guards the replace scheme's plan shape: the backup sits where the failed sensor was (it
    used to be re-attached at the end of the percept's descriptions)."""
    plan = door_plan()
    replaced = replace_sensor(plan, "bw-camera", "ir-camera", "edges")
    assert replaced.children("hallway-door") == plan.children("hallway-door")
    assert [b.description for b in replaced.bodies] == [b.description for b in plan.bodies]
    assert replaced.body_of("ir-camera") == Body("edges", ("ir-camera",))
    assert "bw-camera" not in replaced.sensors
    check_well_formed(replaced)


def test_a_backup_replaces_one_of_a_set_of_like_sensors_in_its_place():
    replaced = replace_sensor(door_plan(), "sonar-1", "laser", "cornerness")
    assert replaced.body_of("laser") == Body("cornerness", ("sonar-0", "laser", "sonar-2"))


def test_a_replaced_sensor_keeps_a_nested_plans_shape():
    plan = nested_plan()
    replaced = replace_sensor(plan, "bw-camera", "ir-camera", "edges")
    graph = dict(replaced.graph)
    assert graph["shape"] == ("cornerness", "edges") and graph["texture"] == ("edges",)
    assert graph["edges"] == ("ir-camera",)
    check_well_formed(replaced)


def test_a_backup_of_another_description_is_attached_after_the_sensor_is_pruned():
    replaced = replace_sensor(door_plan(), "bw-camera", "laser", "range")
    assert replaced.children("hallway-door") == ("cornerness", "color", "range")
    assert replaced.body_of("laser") == Body("range", ("laser",))
    check_well_formed(replaced)


@pytest.mark.parametrize("sensor, backup, description, mentions", [
    ("lidar", "laser", "edges", "lidar"),               # not in the plan
    ("bw-camera", "color-camera", "edges", "color-camera"),  # the backup is in the plan already
    ("bw-camera", "edges", "edges", "edges"),           # a description as the backup
])
def test_replace_clashes_raise(sensor, backup, description, mentions):
    plan = door_plan()
    with pytest.raises(PlanError, match=mentions):
        replace_sensor(plan, sensor, backup, description)
    assert plan == door_plan()


# --------------------------------------------------------------------------------------------
# Purity
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "repair",
    [
        lambda p: prune_body(p, "cornerness"),
        lambda p: prune_sensor(p, "sonar-2"),
        lambda p: prune_sensor(p, "color-camera"),
        lambda p: attach(p, "range", ["laser"]),
        lambda p: attach(p, "edges", ["bw-camera-2"]),
        lambda p: replace_sensor(p, "bw-camera", "ir-camera", "edges"),
        lambda p: replace_sensor(p, "bw-camera", "laser", "range"),
        lambda p: p.with_id("other"),
    ],
)
def test_repairs_never_change_the_original(repair):
    for plan in (door_plan(), nested_plan()):
        try:
            before = copy.deepcopy(plan)
            result = repair(plan)
        except PlanError:
            continue  # not every repair applies to both plans
        assert plan == before
        assert plan.graph == before.graph and plan.bodies == before.bodies
        assert result != plan


def test_plans_are_frozen_and_hashable():
    plan = door_plan()
    with pytest.raises(AttributeError):
        plan.graph = ()  # type: ignore[misc]
    assert hash(plan) == hash(copy.deepcopy(plan))


def test_regression_a_kept_pruned_copy_is_served_for_its_own_plan_and_sensor_only():
    """prune_sensor keeps each pruned copy on the plan it pruned: the same plan and sensor get
    it again, another sensor of the plan, an equal plan built apart or another plan with the
    same sensor get their own, each what pruning it afresh gives."""
    from sfxeh.fusion.plan import _drop

    def fresh(plan: SensingPlan, sensor: str) -> SensingPlan:
        return _drop(plan, {b.description: {sensor} for b in plan.bodies if sensor in b.sensors})

    plan, twin, other = door_plan(), door_plan(), nested_plan()
    first = prune_sensor(plan, "bw-camera")
    assert prune_sensor(plan, "bw-camera") is first
    assert first == fresh(plan, "bw-camera")
    sonar = prune_sensor(plan, "sonar-1")
    assert sonar is not first and sonar == fresh(plan, "sonar-1")
    assert prune_sensor(twin, "bw-camera") is not first
    assert prune_sensor(twin, "bw-camera") == first
    in_other = prune_sensor(other, "bw-camera")
    assert in_other == fresh(other, "bw-camera") and in_other != first
    # the kept copies are no part of the plan: equality, hashing and a deep copy see fields
    assert plan == twin and hash(plan) == hash(twin)
    assert copy.deepcopy(plan) == plan
    with pytest.raises(PlanError):
        prune_sensor(plan, "no-such-sensor")  # an error is not kept
    with pytest.raises(PlanError):
        prune_sensor(plan, "no-such-sensor")


def test_regression_a_plan_keeps_at_most_pruned_kept_copies():
    """A plan pruned of more sensors than PRUNED_KEPT keeps that many copies, and prunes the
    others afresh, as before."""
    from sfxeh.fusion import plan as plan_module

    sensors = [f"s{i}" for i in range(plan_module.PRUNED_KEPT + 5)]
    wide = build_plan("wide", "p", [Body("d", tuple(sensors))])
    for sensor in sensors:
        assert sensor not in prune_sensor(wide, sensor).sensors
    assert len(wide.__dict__["_pruned"]) == plan_module.PRUNED_KEPT
    late = sensors[-1]
    assert prune_sensor(wide, late) is not prune_sensor(wide, late)
    assert prune_sensor(wide, late) == prune_sensor(wide, late)


# --------------------------------------------------------------------------------------------
# find_cycle
# --------------------------------------------------------------------------------------------


def _is_cycle(path: list[str], graph: dict[str, list[str]]) -> bool:
    return (
        len(path) >= 2
        and path[0] == path[-1]
        and all(b in graph.get(a, ()) for a, b in zip(path, path[1:]))
    )


def test_find_cycle_on_cyclic_graph():
    graph = {"door": ["shape"], "shape": ["edges"], "edges": ["texture", "cam"], "texture": ["shape"]}
    path = find_cycle("door", graph)
    assert path == ["shape", "edges", "texture", "shape"]
    assert _is_cycle(path, graph)


def test_find_cycle_self_loop_and_unreachable_cycle():
    assert find_cycle("a", {"a": ["a"]}) == ["a", "a"]
    graph = {"door": ["d"], "d": ["s"], "x": ["y"], "y": ["x"]}
    path = find_cycle("door", graph)
    assert path is not None and _is_cycle(path, graph)


def test_find_cycle_on_dags():
    assert find_cycle("door", {"door": ["a", "b"], "a": ["c"], "b": ["c"], "c": ["s"]}) is None
    assert find_cycle("door", dict(nested_plan().graph)) is None
    assert find_cycle("door", {}) is None


# --------------------------------------------------------------------------------------------
# Properties: random prune sequences
# --------------------------------------------------------------------------------------------


@st.composite
def plans(draw) -> SensingPlan:
    """Random plans: up to two nested group nodes, 1-5 bodies of 1-3 sensors, sometimes a
    description under two parents and a sensor observing two descriptions."""
    groups = [f"g{i}" for i in range(draw(st.integers(0, 2)))]
    parents = ["door", *groups]
    children: dict[str, list[str]] = {p: [] for p in parents}
    graph_rest: list[tuple[str, tuple[str, ...]]] = []
    n = draw(st.integers(1, 5))
    for i in range(n):
        sensors = [f"s{i}.{j}" for j in range(draw(st.integers(1, 3)))]
        if i > 0 and draw(st.booleans()):
            sensors.append("s0.0")  # shared with the first body
        description = f"d{i}"
        for parent in draw(st.lists(st.sampled_from(parents), min_size=1, max_size=2, unique=True)):
            children[parent].append(description)
        graph_rest.append((description, tuple(sensors)))
    for g in groups:
        if children[g]:
            children["door"].append(g)
    graph = [("door", tuple(children["door"]))]
    graph += [(g, tuple(children[g])) for g in groups if children[g]]
    graph += graph_rest
    # Keep only what the percept reaches (a group unused by any body was dropped above).
    plan = SensingPlan("random", "door", tuple(graph))
    check_well_formed(plan)
    return plan


@given(plans(), st.lists(st.tuples(st.sampled_from(["body", "sensor", "bogus"]), st.integers(0, 99)),
                         max_size=12))
def test_random_prunes_keep_plan_well_formed_and_input_untouched(plan, ops):
    original = copy.deepcopy(plan)
    history = [plan]
    for kind, index in ops:
        current = history[-1]
        snapshot = copy.deepcopy(current)
        if kind == "bogus" or not current.bodies:
            with pytest.raises(PlanError):
                if index % 2:
                    prune_sensor(current, f"nope-{index}")
                else:
                    prune_body(current, f"nope-{index}")
            assert current == snapshot
            continue
        if kind == "body":
            body = current.bodies[index % len(current.bodies)]
            nxt = prune_body(current, body.description)
            assert body.description not in [b.description for b in nxt.bodies]
            others = {s for b in current.bodies if b != body for s in b.sensors}
            assert set(nxt.sensors) == others
        else:
            sensor = current.sensors[index % len(current.sensors)]
            nxt = prune_sensor(current, sensor)
            assert set(nxt.sensors) == set(current.sensors) - {sensor}
        assert current == snapshot, "a repair mutated its input"
        assert (nxt.id, nxt.percept, nxt.thresholds) == (current.id, current.percept, current.thresholds)
        check_well_formed(nxt)
        assert len(nxt.bodies) <= len(current.bodies)
        history.append(nxt)
    assert plan == original
    for earlier in history:
        check_well_formed(earlier)


@given(plans())
def test_pruning_all_sensors_empties_any_plan(plan):
    original = copy.deepcopy(plan)
    current = plan
    while current.sensors:
        current = prune_sensor(current, current.sensors[-1])
    assert current.bodies == ()
    assert current.graph == (("door", ()),)
    assert plan == original


def _drop_by_fixpoint(plan: SensingPlan, remove: dict[str, set[str]]) -> SensingPlan:
    """The plain definition: remove the edges, then remove empty inner nodes until none is left."""
    graph = {n: [c for c in ch if c not in remove.get(n, set())] for n, ch in plan.graph}
    while True:
        empty = {n for n, ch in graph.items() if not ch and n != plan.percept}
        if not empty:
            break
        graph = {n: [c for c in ch if c not in empty] for n, ch in graph.items() if n not in empty}
    return SensingPlan(plan.id, plan.percept, tuple((n, tuple(ch)) for n, ch in graph.items()),
                       plan.thresholds)


@given(plans(), st.data())
def test_pruning_follows_emptied_nodes_like_the_fixpoint_definition(plan, data):
    """prune_sensor / prune_body walk up from emptied nodes only; same plan as the fixpoint."""
    sensor = data.draw(st.sampled_from(plan.sensors))
    bodies = [b for b in plan.bodies if sensor in b.sensors]
    assert prune_sensor(plan, sensor) == _drop_by_fixpoint(
        plan, {b.description: {sensor} for b in bodies})
    body = data.draw(st.sampled_from(plan.bodies))
    assert prune_body(plan, body.description) == _drop_by_fixpoint(
        plan, {body.description: set(body.sensors)})


def _bodies_recursive(plan: SensingPlan) -> list[tuple[str, tuple[str, ...]]]:
    graph = dict(plan.graph)
    out: list[tuple[str, tuple[str, ...]]] = []
    seen: set[str] = set()

    def visit(node: str) -> None:
        if node in seen:
            return
        seen.add(node)
        leaves = tuple(c for c in graph.get(node, ()) if c not in graph)
        if leaves and node != plan.percept:
            out.append((node, leaves))
        for child in graph.get(node, ()):
            if child in graph:
                visit(child)

    visit(plan.percept)
    return out


@given(plans())
def test_bodies_come_in_depth_first_order_of_first_visits(plan):
    assert [(b.description, b.sensors) for b in plan.bodies] == _bodies_recursive(plan)


@given(plans(), st.data())
def test_pruning_leaves_no_body_exactly_when_every_sensor_is_pruned(plan, data):
    """What recovery's check for the paper's new-plan fallback relies on (it builds no copies)."""
    chosen = data.draw(st.lists(st.sampled_from(plan.sensors), unique=True))
    repaired = plan
    for sensor in chosen:
        repaired = prune_sensor(repaired, sensor)
    assert (not repaired.bodies) == set(plan.sensors).issubset(chosen)


def test_regression_find_cycle_walks_a_chain_deeper_than_the_recursion_limit() -> None:
    """A plan nested 1,200 deep ended in RecursionError in check, run and plan."""
    chain = {f"n{i}": [f"n{i + 1}"] for i in range(5000)}
    assert find_cycle("n0", chain) is None
    chain["n5000"] = ["n4990"]
    assert find_cycle("n0", chain) == [f"n{i}" for i in range(4990, 5001)] + ["n4990"]


@given(st.dictionaries(st.integers(0, 12), st.lists(st.integers(0, 12), max_size=4), max_size=13))
def test_find_cycle_finds_what_a_recursive_search_finds(raw: dict[int, list[int]]) -> None:
    graph = {f"n{k}": [f"n{c}" for c in v] for k, v in raw.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:  # the recursive search find_cycle replaced
        state[node] = 1
        stack.append(node)
        for child in graph.get(node, ()):
            if state.get(child) == 1:
                return stack[stack.index(child):] + [child]
            if state.get(child) is None:
                found = visit(child)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    expected = None
    for start in ["n0", *graph]:
        if state.get(start) is None:
            expected = visit(start)
            if expected:
                break
    assert find_cycle("n0", graph) == (expected or None)
