"""The handler's invariants over random valid knowledge bases, random worlds and random beliefs.

``test_handler.py`` holds the invariants on the shipped knowledge base; here the knowledge base
itself is random.  :func:`knowledge_bases` draws one as plain data: descriptions, sensors of a few
types (like sensors in groups, self-tests, backups, some with a feature extractor), environmental
pre-conditions shared by random subsets of the sensors, a diagnostic for most sensor types, the
partial causal model, recovery cases with scheme lists (some with ``when`` conditions), and a
sensing strategy of several plans with activation conditions and thresholds.  It is written as a
knowledge-base folder with a ``sensors/`` folder beside the YAML files holding :data:`MODULE`:
deterministic sensor-module functions whose findings depend on the world data (the mean range of
a sensor's scans), some of them faulty on purpose (raising, returning the wrong type, implicating
a sensor the test was not about).  :func:`scenarios` then draws a world (range scans, self-tests,
known pre-condition states, the available sensors) and beliefs, written as a scenario file with
its CSV files, and loaded with :func:`~sfxeh.io.scenario.load_scenario` like any user's scenario.

For every example: the handler ends in one of the four statuses and raises nothing (the inputs
are valid, so not even a typed error); the plan in force afterwards is one the knowledge loader
would accept (a DAG from the percept, each sensor declared, available, under the description it
observes and in one body of evidence); the original plan is unchanged; and handling the same
input again, on the same handler (reset) and on a fresh one, gives the same trace.

Knowledge bases are written and loaded once per distinct draw (a cache keyed by their YAML), so
shrinking and the second handler cost little.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import textwrap
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sfxeh.common.errors import SfxehError
from sfxeh.handling.handler import STATUSES, ExceptionHandler
from sfxeh.knowledge import FAILURE_KINDS, SCHEMES, TERMINATIONS, check_knowledge, load_knowledge
from sfxeh.fusion.plan import find_cycle
from sfxeh.io.scenario import Scenario, load_scenario

PERCEPT = "target"
TYPES = ("alpha", "beta", "gamma")
CAUSES = ("environmental_change", "sensor_malfunction")
#: Range values the random scans are made of (the functions compare their mean with thresholds).
LEVELS = (0.5, 2.0, 4.0, 7.0, 9.5)

#: The sensor module beside every random knowledge base.
MODULE = textwrap.dedent('''\
    """Deterministic sensor-module functions of the world data: the mean range of the scans."""

    import numpy as np

    from sfxeh.sensing import Extraction, Finding


    def _mean(query, sensor):
        scans = query.scans.get(sensor)
        if scans is None or np.size(scans) == 0:
            return None
        return float(np.mean(scans))


    def _variant(query, count):
        total = sum(_mean(query, s) or 0.0 for s in query.sensors)
        return int(total * 10) % count


    def challenge(query):
        expected = query.params["expected"]
        for sensor in query.uses:  # a sensor used actively must have something to say
            if _mean(query, sensor) is None:
                return Finding("inconclusive", reason=f"no data from {sensor}, used actively")
        violated, unknown, evidence = [], [], {}
        for sensor in query.sensors:
            level = _mean(query, sensor)
            evidence[sensor] = level
            if level is None:
                unknown.append(sensor)
            elif level < expected[sensor]["min"]:
                violated.append(sensor)
        if violated:
            return Finding("confirmed", tuple(violated), tuple(unknown), evidence)
        if unknown and len(unknown) == len(query.sensors):
            return Finding("inconclusive", (), tuple(unknown), evidence, "no data")
        return Finding("denied", (), tuple(unknown), evidence)


    def diagnostic(query):
        sensor = query.sensors[0]
        if query.selftest.get(sensor) == "fail":
            return Finding("confirmed", (sensor,), evidence={"selftest": "fail"})
        level = _mean(query, sensor)
        if level is None:
            return Finding("error", reason="no scans")
        if level > query.params["limit"] or level < 1.0:  # out of range, or all but dead
            return Finding("confirmed", (sensor,), evidence={"mean": level})
        return Finding("denied", evidence={"mean": level})


    def challenge_faulty(query):
        return _faulty(query, challenge)


    def diagnostic_faulty(query):
        return _faulty(query, diagnostic)


    def _faulty(query, sound):
        variant = _variant(query, 5)
        if variant == 0:
            raise RuntimeError("sensor bus down")
        if variant == 1:
            return "confirmed"
        if variant == 2:
            return Finding("confirmed", ("no_such_sensor",), ("nor_this",), {"x": [1, 2]})
        return sound(query)


    def extract(query):
        level = _mean(query, query.sensors[0])
        scale = query.params.get("scale", 10.0)
        support = min(level / scale, 1.0) * 0.8
        return Extraction((support, 0.8 - support, 0.2), {"mean": level}, "ramp")


    def extract_faulty(query):
        variant = _variant(query, 4)
        if variant == 0:
            raise ValueError("no features")
        if variant == 1:
            return (1.0, 0.0, 0.0)
        if variant == 2:
            return Extraction((float("nan"), 0.0, 1.0))
        return Extraction((0.9, 0.9, 0.9), {"sum": 2.7})


    def extract_odd_result(query):  # not drawn by the generator: see test_an_extractor_...
        return Extraction((0.5, 0.5, 0.0), feature=5)
''')


# --------------------------------------------------------------------------------------------
# Random knowledge bases


def mostly(usual: Any, rare: Any, weight: int = 3) -> st.SearchStrategy[Any]:
    """``usual``, and now and then ``rare``.  Hypothesis draws the ends of a ``sampled_from``
    list more often than the middle, so the rare choice goes in the middle."""
    return st.sampled_from([usual] * weight + [rare] + [usual] * weight)


def _subset(draw: st.DrawFn, items: list[Any], min_size: int = 0,
            max_size: int | None = None) -> list[Any]:
    """A random sub-list of ``items``, in their order."""
    if not items:
        return []
    chosen = draw(st.sets(st.sampled_from(items), min_size=min(min_size, len(items)),
                          max_size=max_size))
    return [item for item in items if item in chosen]


@st.composite
def knowledge_bases(draw: st.DrawFn) -> dict[str, Any]:
    """A valid knowledge base as the six YAML documents (plain data), by file name."""
    descriptions = [f"d{i}" for i in range(draw(st.sampled_from([2, 3, 1])))]
    n_sensors = len(descriptions) + draw(st.sampled_from([2, 1, 3, 0, 4]))
    sensors: list[dict[str, Any]] = []
    for index in range(n_sensors):
        observes = descriptions[index] if index < len(descriptions) else draw(
            st.sampled_from(descriptions))
        sensors.append({"id": f"s{index}", "type": draw(st.sampled_from(TYPES)),
                        "observes": observes,
                        "data": draw(mostly("ranges", "none")),
                        "selftest": draw(st.booleans())})
    ids = [s["id"] for s in sensors]
    by_id = {s["id"]: s for s in sensors}
    for sensor in sensors:
        # like sensors share type and description; a group of them, sometimes
        like = [s for s in sensors if (s["type"], s["observes"]) == (sensor["type"], sensor["observes"])]
        if len(like) > 1 and draw(st.booleans()):
            sensor["group"] = f"g_{sensor['type']}_{sensor['observes']}"
        others = [i for i in ids if i != sensor["id"]]
        if others and draw(st.integers(0, 2)) == 0:
            sensor["backups"] = _subset(draw, others, 1, 2)
        if sensor["data"] == "ranges" and draw(st.integers(0, 3)) == 0:
            function = draw(mostly("world:extract", "world:extract_faulty", 1))
            sensor["extractor"] = {"function": function, "params": {"scale": 10.0}}
    types = sorted({s["type"] for s in sensors})

    preconditions = []
    for index in range(draw(st.sampled_from([1, 2, 0, 3, 1]))):
        dependent = _subset(draw, ids, 1)
        entry: dict[str, Any] = {
            "id": f"p{index}", "attribute": "mean range",
            "expected": {s: {"min": draw(st.sampled_from(LEVELS[1:4]))} for s in dependent},
            "challenge": draw(mostly("world:challenge", "world:challenge_faulty")),
            "budget": 5.0}
        uses = _subset(draw, [i for i in ids if i not in dependent], 0, 1)  # not its own
        if uses:
            entry["uses"] = uses
        preconditions.append(entry)
    pre_ids = [p["id"] for p in preconditions]

    diagnostics = [{"type": t, "function": draw(mostly("world:diagnostic", "world:diagnostic_faulty")),
                    "params": {"limit": draw(st.sampled_from(LEVELS[1:4]))}, "budget": 5.0}
                   for t in types if draw(mostly(True, False))]
    # What check requires of a sensor with data: none: a self-test where it is used actively or
    # diagnosed (its outcome is all the function can read), data where a challenge has nothing
    # else to measure its pre-condition on.
    diagnosed = {d["type"] for d in diagnostics}
    for entry in preconditions:
        if not any(by_id[u]["data"] != "none" for u in entry.get("uses", ())):
            for sensor in entry["expected"]:
                by_id[sensor]["data"] = "ranges"
    used = {u for entry in preconditions for u in entry.get("uses", ())}
    for sensor in sensors:
        if sensor["data"] == "none" and (sensor["id"] in used or sensor["type"] in diagnosed):
            sensor["selftest"] = True

    # the partial causal model: mostly both candidates, in either order (the knowledge engineer's)
    causal = st.sampled_from([list(CAUSES), list(reversed(CAUSES)), [CAUSES[0]], [],
                              [CAUSES[1]], list(CAUSES), list(CAUSES), list(reversed(CAUSES))])
    hypotheses = {kind: draw(causal) for kind in FAILURE_KINDS if draw(mostly(True, False, 5))}
    producible = sorted({c for causes in hypotheses.values() for c in causes}) + [
        "errant_expectation"]

    cases: list[dict[str, Any]] = []
    seen: set[tuple[Any, ...]] = set()
    # a general case per cause, mostly, then specific ones (a precondition, a type, a sensor)
    general = [c for c in producible if draw(mostly(True, False, 1))]
    for number in range(len(general) + draw(st.sampled_from([1, 2, 0, 3]))):
        case: dict[str, Any] = {"cause": general[number] if number < len(general)
                                else draw(st.sampled_from(producible))}
        specific = number >= len(general)
        if case["cause"] == "environmental_change" and pre_ids and specific and draw(st.booleans()):
            case["precondition"] = draw(st.sampled_from(pre_ids))
        if case["cause"] == "sensor_malfunction" and specific and draw(st.booleans()):
            sensor = draw(st.sampled_from(ids))
            case["sensor"] = sensor
            if draw(st.booleans()):
                case["sensor_type"] = by_id[sensor]["type"]
        elif case["cause"] != "errant_expectation" and specific and draw(st.booleans()):
            case["sensor_type"] = draw(st.sampled_from(types))
        key = (case["cause"], case.get("precondition"), case.get("sensor_type"), case.get("sensor"))
        if key in seen:
            continue
        seen.add(key)
        schemes: list[Any] = []
        kinds = st.sampled_from(["prune", "replace", "new_plan", "alert_planner", "new_plan",
                                 "prune", "replace"])
        if case["cause"] == "errant_expectation":
            kinds = st.sampled_from(["alert_planner", "new_plan"])
        for scheme in draw(st.lists(kinds, min_size=1, max_size=3, unique=True)):
            if draw(mostly(False, True)):
                when: dict[str, Any] = {"available": _subset(draw, ids, 1, 2)}
                if pre_ids and draw(st.booleans()):
                    when["environment"] = {draw(st.sampled_from(pre_ids)):
                                           draw(st.sampled_from(["ok", "violated"]))}
                schemes.append({"scheme": scheme, "when": when})
            else:
                schemes.append(scheme)
        if len(schemes) == 1 and isinstance(schemes[0], str) and draw(st.booleans()):
            case["scheme"] = schemes[0]
        else:
            case["schemes"] = schemes
        cases.append(case)

    def thresholds() -> dict[str, float]:
        missing = draw(st.sampled_from([1.0, 1.0, 0.95]))
        return {"missing_data": missing,
                "high_uncertainty": draw(st.sampled_from([0.5, 0.7, 0.9])),
                "high_conflict": draw(st.sampled_from([0.3, 0.5, 0.8, 0.99]))}

    def random_graph() -> dict[str, list[str]]:
        chosen = descriptions if draw(st.booleans()) else _subset(draw, descriptions, 1)
        graph: dict[str, list[str]] = {PERCEPT: chosen}
        for description in chosen:
            observing = [s for s in sensors if s["observes"] == description]
            kind = draw(st.sampled_from(sorted({s["type"] for s in observing})))
            graph[description] = _subset(draw, [s["id"] for s in observing if s["type"] == kind], 1)
        return graph

    def fallback(graph: dict[str, list[str]]) -> dict[str, list[str]]:
        """The first plan without one of its sensors (as the hallway door's fall-back plans)."""
        leave_out = draw(st.sampled_from(sorted(s for d in graph[PERCEPT] for s in graph[d])))
        kept = {d: [s for s in graph[d] if s != leave_out] for d in graph[PERCEPT]}
        kept = {d: children for d, children in kept.items() if children}
        return {PERCEPT: list(kept), **kept} if kept else random_graph()

    plans = []
    for index in range(draw(st.sampled_from([2, 3, 1, 4, 3, 2]))):
        graph = (fallback(plans[0]["graph"]) if plans and draw(mostly(True, False, 1))
                 else random_graph())
        used = [s for d in graph[PERCEPT] for s in graph[d]]
        plan: dict[str, Any] = {"id": f"plan{index}", "graph": graph}
        activation: dict[str, Any] = {}
        if draw(st.booleans()):  # every sensor the plan uses, and maybe more; now and then
            # fewer (a warning in check; see test_a_new_plan_never_brings_back_the_sensor_...)
            required = (_subset(draw, used, 1) if draw(mostly(False, True)) else used)
            activation["sensors"] = sorted(set(required) | set(_subset(draw, ids, 0, 1)))
        if pre_ids and draw(st.integers(0, 2)) == 0:
            activation["environment"] = {draw(st.sampled_from(pre_ids)): draw(
                st.sampled_from(["ok", "violated"]))}
        if activation:
            plan["activation"] = activation
        if draw(st.integers(0, 3)) == 0:
            plan["thresholds"] = thresholds()
        plans.append(plan)

    strategy: dict[str, Any] = {"percept": PERCEPT, "label": "Target",
                                "initial": draw(st.sampled_from([p["id"] for p in plans])),
                                "plans": plans}
    if draw(st.booleans()):
        strategy["thresholds"] = thresholds()
    recovery: dict[str, Any] = {"choose": draw(st.sampled_from(["certainty", "first"])),
                                "max_rounds": draw(st.integers(1, 4)), "deadline": 30.0,
                                "cases": cases}
    return {
        "sensors.yaml": {"descriptions": {d: {"label": d.upper()} for d in descriptions},
                         "sensors": sensors},
        "preconditions.yaml": {"preconditions": preconditions},
        "diagnostics.yaml": {"diagnostics": diagnostics},
        "hypotheses.yaml": {"hypotheses": hypotheses,
                            "termination": draw(st.sampled_from(TERMINATIONS))},
        "recovery.yaml": recovery,
        "strategy.yaml": strategy,
    }


# --------------------------------------------------------------------------------------------
# Writing and caching them


_ROOT: list[Path] = []
_KBS: dict[str, Path] = {}
_HANDLERS: dict[Path, ExceptionHandler] = {}


@pytest.fixture(scope="module", autouse=True)
def _workspace(tmp_path_factory: pytest.TempPathFactory):
    _ROOT.append(tmp_path_factory.mktemp("random_kbs"))
    yield
    _ROOT.clear()
    _KBS.clear()
    _HANDLERS.clear()


def write_kb(spec: dict[str, Any]) -> Path:
    """The knowledge-base folder for ``spec``, written once."""
    texts = {name: yaml.safe_dump(doc, sort_keys=False) for name, doc in spec.items()}
    key = hashlib.sha256(json.dumps(texts, sort_keys=True).encode()).hexdigest()[:16]
    folder = _KBS.get(key)
    if folder is None:
        folder = _ROOT[0] / f"kb_{key}"
        (folder / "sensors").mkdir(parents=True)
        (folder / "sensors" / "world.py").write_text(MODULE, encoding="utf-8")
        for name, text in texts.items():
            (folder / name).write_text(text, encoding="utf-8")
        _KBS[key] = folder
    return folder


def handler_for(scenario: Scenario) -> ExceptionHandler:
    """One handler per knowledge base (and termination/choice), reused like the CLI does."""
    key = scenario.kb.root
    handler = _HANDLERS.get(key)
    if handler is None or handler.kb is not scenario.kb:
        handler = _HANDLERS[key] = ExceptionHandler(scenario.kb)
    return handler


#: Beliefs of sensors that agree on the percept, and of the odd one out (missing data, high
#: uncertainty, conflict with the others).
AGREEING = ([0.8, 0.1, 0.1], [0.9, 0.0, 0.1], [0.7, 0.1, 0.2], [1.0, 0.0, 0.0])
ODD = ([0.0, 0.0, 1.0], [0.1, 0.1, 0.8], [0.0, 1.0, 0.0], [0.1, 0.9, 0.0])


@st.composite
def masses(draw: st.DrawFn) -> list[float]:
    corner = draw(st.sampled_from([None, None, (1, 0, 0), (0, 1, 0), (0, 0, 1)]))
    if corner is not None:
        return [float(v) for v in corner]
    low, high = sorted((draw(st.floats(0, 1)), draw(st.floats(0, 1))))
    return [low, high - low, 1.0 - high]


@st.composite
def scenarios(draw: st.DrawFn) -> tuple[Path, Path]:
    """A random knowledge base and a scenario on it (plan, world data, beliefs): their paths."""
    spec = draw(knowledge_bases())
    folder = write_kb(spec)
    sensors = spec["sensors.yaml"]["sensors"]
    plans = spec["strategy.yaml"]["plans"]
    plan = draw(st.sampled_from([*plans, plans[0], plans[0]]))  # the one the others fall back from
    in_plan = {s for d, children in plan["graph"].items() if d != PERCEPT for s in children}
    ids = [s["id"] for s in sensors]

    # Mostly one odd sensor among agreeing ones, the paper's situations, where a repair can
    # work: its belief stands out and so, usually, does its data (a low or a high mean range);
    # otherwise every belief and every scan at random.
    odd = draw(st.sampled_from([*sorted(in_plan), None, *sorted(in_plan)]))
    world: dict[str, Any] = {}
    ranges: dict[str, str] = {}
    files: dict[str, str] = {}
    for sensor in sensors:
        if sensor["data"] == "ranges" and draw(mostly(True, False, 4)):
            levels = (LEVELS if odd is None or draw(mostly(False, True)) else
                      (LEVELS[0], LEVELS[-1]) if sensor["id"] == odd else (LEVELS[2],))
            rows = draw(st.lists(st.lists(st.sampled_from(levels), min_size=3, max_size=3),
                                 min_size=1, max_size=3))
            files[f"{sensor['id']}.csv"] = "".join(",".join(map(str, r)) + "\n" for r in rows)
            ranges[sensor["id"]] = f"{sensor['id']}.csv"
    if ranges:
        world["ranges"] = ranges
    selftest = {s["id"]: draw(st.sampled_from(["pass", "fail"])) for s in sensors
                if s["selftest"] and draw(st.booleans())}
    if selftest:
        world["selftest"] = selftest
    environment = {p["id"]: draw(st.sampled_from(["ok", "violated"]))
                   for p in spec["preconditions.yaml"]["preconditions"] if draw(st.booleans())}
    if environment:
        world["environment"] = environment
    if draw(st.booleans()):  # the plan's sensors are available, others may not be
        world["available"] = sorted(in_plan | set(_subset(draw, ids)))

    extracted = {s["id"] for s in sensors if "extractor" in s and s["id"] in ranges}
    beliefs = {}
    for sensor in ids:
        needed = sensor in in_plan and sensor not in extracted
        if needed or draw(st.integers(0, 3)) > 0:
            if odd is None:
                beliefs[sensor] = draw(masses())
            elif sensor == odd:
                beliefs[sensor] = draw(st.sampled_from(ODD))
            else:
                beliefs[sensor] = draw(st.sampled_from(AGREEING))
    document: dict[str, Any] = {"name": "random", "knowledge": folder.name, "plan": plan["id"]}
    if beliefs:
        document["beliefs"] = beliefs
    if world:
        document["world"] = world
    key = hashlib.sha256(json.dumps([document, files], sort_keys=True).encode()).hexdigest()[:16]
    path = folder.parent / f"scenario_{key}.yaml"
    if not path.exists():
        data = folder.parent / f"data_{key}"
        data.mkdir(exist_ok=True)
        for name, text in files.items():
            (data / name).write_text(text, encoding="utf-8")
        if ranges:
            document["world"]["ranges"] = {s: f"data_{key}/{f}" for s, f in ranges.items()}
        path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return folder, path


# --------------------------------------------------------------------------------------------
# The invariants


def _without_timing(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_timing(v) for k, v in value.items() if k != "elapsed_ms"}
    if isinstance(value, list):
        return [_without_timing(v) for v in value]
    return value


def _trace(result: Any) -> str:
    return json.dumps(_without_timing(result.to_json()), sort_keys=True, default=str)


def assert_plan_is_valid(scenario: Scenario, plan: Any) -> None:
    """What the knowledge loader requires of a declared plan, and only available sensors."""
    kb = scenario.kb
    graph = dict(plan.graph)
    assert plan.percept == kb.strategy.percept
    assert find_cycle(plan.percept, graph) is None, graph
    assert plan.bodies, f"plan {plan.id} has no body of evidence"
    reachable, stack = set(), [plan.percept]
    while stack:
        node = stack.pop()
        if node not in reachable:
            reachable.add(node)
            stack.extend(graph.get(node, ()))
    assert set(graph) <= reachable, f"unreachable nodes in {graph}"
    available = set(scenario.world.available_sensors(kb.sensors))
    seen: list[str] = []
    for body in plan.bodies:
        assert body.description in kb.descriptions, body
        for sensor in body.sensors:
            assert sensor in kb.sensors, f"{sensor} is not declared"
            assert sensor in available, f"{sensor} is not available: {sorted(available)}"
            assert kb.sensors[sensor].observes == body.description, (sensor, body)
        assert len({kb.sensors[s].type for s in body.sensors}) == 1, f"{body} mixes types"
        seen.extend(body.sensors)
    assert len(seen) == len(set(seen)), f"a sensor in two bodies: {seen}"


#: ``SFXEH_RELIABILITY_EXAMPLES=2000`` runs longer, with fresh randomness.
_EXAMPLES = os.environ.get("SFXEH_RELIABILITY_EXAMPLES")
SETTINGS = settings(max_examples=int(_EXAMPLES or 40), deadline=None, derandomize=not _EXAMPLES,
                    database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])


@SETTINGS
@given(scenarios())
def test_random_knowledge_bases_are_valid_and_the_handler_keeps_its_invariants(
        drawn: tuple[Path, Path]) -> None:
    folder, path = drawn
    kb, problems = check_knowledge(folder)
    assert kb is not None, "the generator wrote an invalid knowledge base:\n" + "\n".join(
        map(str, problems))
    scenario = load_scenario(path)  # valid input: loads without error
    before = copy.deepcopy(scenario.plan)
    handler = handler_for(scenario)

    result = handler.handle(scenario.plan, scenario.beliefs, scenario.world)
    again = handler.handle(scenario.plan, scenario.beliefs, scenario.world)
    fresh = ExceptionHandler(scenario.kb).handle(scenario.plan, scenario.beliefs, scenario.world)

    assert result.status in STATUSES
    assert scenario.plan == before, "the original plan was changed"
    assert_plan_is_valid(scenario, result.final_plan)
    assert len(result.rounds) <= scenario.kb.max_rounds
    if result.status == "no_failure":
        assert result.rounds == () and result.final_plan == scenario.plan
    else:
        assert result.rounds
    if result.status == "planner_alerted":
        assert result.alert
    for rnd in result.rounds:
        for test in rnd.classification.tests:
            assert test.outcome in ("confirmed", "denied", "inconclusive", "error", "timeout",
                                    "skipped")
            if test.outcome != "confirmed":
                assert not test.implicated, test
            assert set(test.implicated) <= set(scenario.kb.sensors), test
        if rnd.recovery.plan_after is not None:
            assert_plan_is_valid(scenario, rnd.recovery.plan_after)
            # a sensor the round put out of service is not in the plan it repaired into
            assert not set(rnd.recovery.plan_after.sensors) & set(rnd.recovery.unavailable)
        for cause in rnd.classification.causes:
            assert set(cause.sensors) <= set(scenario.kb.sensors), cause
    assert _trace(result) == _trace(again) == _trace(fresh)


def test_the_generator_reaches_every_status_and_every_kind_of_test_outcome() -> None:
    """The random knowledge bases are not all alike: the four statuses and the faulty sensor
    modules' error outcomes all occur within a few dozen draws."""
    statuses: set[str] = set()
    outcomes: set[str] = set()
    schemes: set[str] = set()

    @settings(max_examples=100, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(scenarios())
    def collect(drawn: tuple[Path, Path]) -> None:
        try:
            scenario = load_scenario(drawn[1])
        except SfxehError:  # the invariants test reports it
            return
        result = handler_for(scenario).handle(scenario.plan, scenario.beliefs, scenario.world)
        statuses.add(result.status)
        outcomes.update(t.outcome for r in result.rounds for t in r.classification.tests)
        schemes.update(r.recovery.action for r in result.rounds)

    collect()
    # ``replanned`` needs a new plan as the only repair that would not fail again, with every
    # sensor it brings in passing its pre-condition challenges and its diagnostic on the random
    # data (issue 13, departure 8): rare in 100 draws, so the hand-made knowledge bases below
    # reach it deterministically.
    assert statuses >= set(STATUSES) - {"replanned"}, statuses
    assert {"confirmed", "denied", "error"} <= outcomes, outcomes
    assert {"prune", "alert_planner"} <= schemes, schemes


def test_the_sensor_module_functions_depend_on_the_world_data(tmp_path: Path) -> None:
    """The module beside the random knowledge bases: the same query gives the same finding, and
    different scans give different findings."""
    import importlib.util

    import numpy as np

    from sfxeh.sensing import SensorQuery, call

    (tmp_path / "world.py").write_text(MODULE, encoding="utf-8")
    spec = importlib.util.spec_from_file_location("random_kb_world", tmp_path / "world.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)

    def query(level: float, **extra: Any) -> SensorQuery:
        return SensorQuery(("s0",), scans={"s0": np.full((2, 3), level)}, **extra)

    limit = {"limit": 4.0}
    assert module.diagnostic(query(7.0, params=limit)).outcome == "confirmed"
    assert module.diagnostic(query(2.0, params=limit)).outcome == "denied"
    expected = {"expected": {"s0": {"min": 4.0}}}
    assert module.challenge(query(2.0, params=expected)).sensors == ("s0",)
    assert module.challenge(query(7.0, params=expected)).outcome == "denied"
    faulty = {call(module.diagnostic_faulty, query(level, params=limit)).reason or
              call(module.diagnostic_faulty, query(level, params=limit)).outcome
              for level in (0.0, 0.1, 0.2, 0.3, 0.4)}
    assert len(faulty) >= 3, faulty
    assert module.extract(query(5.0, params={"scale": 10.0})).belief == pytest.approx((0.4, 0.4, 0.2))
    for level in (0.0, 0.1, 0.2, 0.3, 0.4):
        first = call(module.diagnostic_faulty, query(level, params=limit))
        assert call(module.diagnostic_faulty, query(level, params=limit)) == first


def hand_made(sensors: list[dict[str, Any]], plans: list[dict[str, Any]],
              cases: list[dict[str, Any]], levels: dict[str, float],
              beliefs: dict[str, list[float]], *, choose: str = "certainty", max_rounds: int = 2,
              preconditions: list[dict[str, Any]] | None = None) -> Scenario:
    """A knowledge base in the generator's shape, written by hand, and a scenario on it: every
    sensor reads ``ranges`` (one scan at ``levels[sensor]``), every type has the diagnostic with
    limit 7, every failure kind has both candidate causes."""
    spec = {
        "sensors.yaml": {"descriptions": {s["observes"]: None for s in sensors},
                         "sensors": [{"data": "ranges", **s} for s in sensors]},
        "preconditions.yaml": {"preconditions": preconditions or []},
        "diagnostics.yaml": {"diagnostics": [
            {"type": t, "function": "world:diagnostic", "params": {"limit": 7.0}}
            for t in sorted({s["type"] for s in sensors})]},
        "hypotheses.yaml": {"hypotheses": {kind: list(CAUSES) for kind in FAILURE_KINDS}},
        "recovery.yaml": {"choose": choose, "max_rounds": max_rounds, "cases": cases},
        "strategy.yaml": {"percept": PERCEPT, "plans": plans},
    }
    folder = write_kb(spec)
    kb, problems = check_knowledge(folder)
    assert kb is not None, "\n".join(map(str, problems))
    key = hashlib.sha256(json.dumps([levels, beliefs]).encode()).hexdigest()[:12]
    for sensor, level in levels.items():
        (folder / f"{key}_{sensor}.csv").write_text(f"{level},{level},{level}\n", encoding="utf-8")
    path = folder / f"hand_{key}.yaml"
    path.write_text(yaml.safe_dump({
        "knowledge": ".", "beliefs": beliefs,
        "world": {"ranges": {s: f"{key}_{s}.csv" for s in levels}}}), encoding="utf-8")
    return load_scenario(path)


def _handle(scenario: Scenario) -> Any:
    return ExceptionHandler(scenario.kb).handle(scenario.plan, scenario.beliefs, scenario.world)


def test_a_hand_made_knowledge_base_in_the_generators_shape_recovers() -> None:
    """Missing data from s0, whose mean range is low (2 < 4): an environmental change; its backup
    s1 passes its diagnostic (5 <= 7) and replaces it."""
    scenario = hand_made(
        [{"id": "s0", "type": "alpha", "observes": "d0", "backups": ["s1"]},
         {"id": "s1", "type": "beta", "observes": "d0"}],
        [{"id": "plan0", "graph": {PERCEPT: ["d0"], "d0": ["s0"]}}],
        [{"cause": "environmental_change", "schemes": ["replace"]}],
        {"s0": 2.0, "s1": 5.0}, {"s0": [0, 0, 1], "s1": [0.9, 0, 0.1]},
        preconditions=[{"id": "p0", "expected": {"s0": {"min": 4.0}},
                        "challenge": "world:challenge"}])
    result = _handle(scenario)
    assert [t.name for t in result.rounds[0].classification.tests][0] == "challenge:p0"
    assert result.status == "recovered"
    assert result.final_plan.sensors == ("s1",)
    assert_plan_is_valid(scenario, result.final_plan)


# Regression tests for two ways a valid knowledge base used to make the handler repair into a
# plan the knowledge loader would refuse (found by the random knowledge bases above; fixed in
# sfxeh/handling/recovery.py and sfxeh/fusion/strategy.py).


def test_replacing_one_of_a_set_of_like_sensors_keeps_the_body_of_one_type() -> None:
    """s0 and s1 are like sensors (type alpha) of d0; s0's backup s2 observes d0 but is of type
    beta.  ``replace`` used to prune s0 and attach s2 to d0's body, mixing alpha and beta; the
    backup is now refused with the reason, and no scheme being left the planner is alerted."""
    scenario = hand_made(
        [{"id": "s0", "type": "alpha", "observes": "d0", "group": "g", "backups": ["s2"]},
         {"id": "s1", "type": "alpha", "observes": "d0", "group": "g"},
         {"id": "s2", "type": "beta", "observes": "d0"},
         {"id": "s3", "type": "beta", "observes": "d1"}],
        [{"id": "plan0", "graph": {PERCEPT: ["d0", "d1"], "d0": ["s0", "s1"], "d1": ["s3"]}}],
        [{"cause": "sensor_malfunction", "schemes": ["replace"]}],
        {"s0": 9.5, "s1": 4.0, "s2": 4.0, "s3": 4.0},
        {"s0": [0, 1, 0], "s1": [0.8, 0.1, 0.1], "s2": [0.8, 0.1, 0.1], "s3": [0.8, 0.1, 0.1]})
    result = _handle(scenario)
    recovery = result.rounds[0].recovery
    assert recovery.action != "replace"
    replace_candidate = next(c for c in recovery.candidates
                             if dict(c.schemes).get("sensor_malfunction:s0") == "replace")
    assert not replace_candidate.applicable and "another type" in replace_candidate.why
    assert_plan_is_valid(scenario, result.final_plan)


def _replanning(levels: dict[str, float]) -> Scenario:
    """s0 alone in plan p fails (missing data, a malfunction: 9.5 > 7); pruning it would leave no
    body of evidence, so the strategy's next plans are asked: q brings in s1, r brings in s2."""
    return hand_made(
        [{"id": "s0", "type": "alpha", "observes": "d0"},
         {"id": "s1", "type": "beta", "observes": "d0"},
         {"id": "s2", "type": "beta", "observes": "d0"}],
        [{"id": "p", "graph": {PERCEPT: ["d0"], "d0": ["s0"]}},
         {"id": "q", "graph": {PERCEPT: ["d0"], "d0": ["s1"]}},
         {"id": "r", "graph": {PERCEPT: ["d0"], "d0": ["s2"]}}],
        [{"cause": "sensor_malfunction", "schemes": ["prune"]}],
        levels, {"s0": [0, 0, 1], "s1": [0.8, 0.1, 0.1], "s2": [0.7, 0.1, 0.2]})


def test_a_hand_made_knowledge_base_replans_when_removal_would_empty_the_plan() -> None:
    """The paper's fallback with a sensor that passes its diagnostic: replanned onto q."""
    result = _handle(_replanning({"s0": 9.5, "s1": 4.0, "s2": 4.0}))
    assert result.status == "replanned"
    assert result.final_plan.id == "q"
    assert "diagnostic of new plan's sensor s1: denied" in "\n".join(
        result.rounds[0].recovery.steps)


def test_regression_a_new_plans_sensor_that_fails_its_diagnostic_refuses_that_plan() -> None:
    """s1 reads 9.5 (> 7): its diagnostic confirms a malfunction, so q is refused with the
    reason, s1 goes out of service and the strategy offers r, whose s2 passes.  q used to be
    recommended without s1's diagnostic."""
    result = _handle(_replanning({"s0": 9.5, "s1": 9.5, "s2": 4.0}))
    assert result.status == "replanned"
    assert result.final_plan.id == "r"
    recovery = result.rounds[0].recovery
    refused = [c for c in recovery.candidates if c.plan is not None and c.plan.id == "q"]
    assert refused and not refused[0].applicable
    assert "s1 did not pass its diagnostic (confirmed" in refused[0].why
    assert "s1" in recovery.unavailable


def test_a_new_plan_never_brings_back_the_sensor_that_failed() -> None:
    """Plan q uses s0 but its activation requires only s2 (a warning in check).  s0 is diagnosed
    as malfunctioning and put out of service; plan selection used to pick q anyway (it compared
    only the activation mask with the available sensors).  q is now refused for using s0."""
    scenario = hand_made(
        [{"id": "s0", "type": "alpha", "observes": "d0"},
         {"id": "s1", "type": "beta", "observes": "d1"},
         {"id": "s2", "type": "beta", "observes": "d1"}],
        [{"id": "p", "graph": {PERCEPT: ["d0", "d1"], "d0": ["s0"], "d1": ["s1"]}},
         {"id": "q", "activation": {"sensors": ["s2"]},
          "graph": {PERCEPT: ["d0", "d1"], "d0": ["s0"], "d1": ["s2"]}}],
        [{"cause": "sensor_malfunction", "schemes": ["new_plan"]}],
        {"s0": 9.5, "s1": 4.0, "s2": 4.0},
        {"s0": [0, 1, 0], "s1": [0.8, 0.1, 0.1], "s2": [0.8, 0.1, 0.1]},
        choose="first", max_rounds=1)
    result = _handle(scenario)
    (rnd,) = result.rounds
    assert "s0" in rnd.recovery.unavailable
    assert rnd.recovery.action == "alert_planner" and rnd.recovery.plan_after is None
    assert "q: uses out-of-service s0" in (result.alert or ""), result.alert


def test_an_extractor_returning_an_odd_extraction_gives_total_ignorance_not_a_crash() -> None:
    """An extractor's ``Extraction`` whose ``feature`` is not a mapping (here 5) made
    ``extraction._belief_of`` raise TypeError, outside its guard, and the scenario load crash
    (found by these tests, fixed in sfxeh/io/extraction.py): a faulty extractor gives total
    ignorance with the reason, as a raising one does."""
    scenario = hand_made(
        [{"id": "s0", "type": "alpha", "observes": "d0",
          "extractor": {"function": "world:extract_odd_result"}}],
        [{"id": "plan0", "graph": {PERCEPT: ["d0"], "d0": ["s0"]}}],
        [{"cause": "sensor_malfunction", "scheme": "prune"}], {"s0": 4.0}, {})
    assert scenario.beliefs["s0"].dontknow == 1.0
