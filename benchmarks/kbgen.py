"""Generated knowledge bases and handling cases for the handler benchmark.

``generate(n, parent)`` writes a knowledge-base folder ``parent/gen_<n>/`` in sfxeh's YAML format:

* ``n`` bodies of evidence ``d000 .. d<n-1>``, each observed by one sensor ``s000 ..``, of the types
  ``tA tB tC tD`` in turn; ``tA``-``tC`` have a diagnostic, ``tD`` has none (so some suspects can
  never be diagnosed, as the loader warns);
* two helper sensors ``h0`` (type ``tA``) and ``h1`` (type ``tD``) that no plan uses and that
  pre-condition challenges use actively to corroborate: ``h0``'s diagnostic is inserted before
  them; ``h1`` has no diagnostic but an on-board self-test (``selftest: true``), whose outcome in
  the world checks it (``sfxeh check`` refuses a corroborator that can be checked neither way).
  The generated suites keep both kinds of corroborator, the second now checked as the method
  says instead of left out, and random cases give ``h1``'s self-test a pass (mostly), a fail or
  no outcome (the challenge it corroborates is then inconclusive);
* two like sensors ``l0`` and ``l1`` (type ``tA``, group ``like``) observing ``dlike``, only in
  plan ``like``, so pre-processing checks each one's reading and the conflict between them;
* pre-conditions shared by groups of sensors: ``g000 ..``, one per five consecutive sensors (every
  third one uses ``h0``, the next ``h1``), ``g_like`` for the like sensors, and ``amb_tA ..
  amb_tD``, one per type, shared by every sensor of that type (``h0`` too, so a backup's own
  challenge runs before it replaces), so each sensor depends on two pre-conditions;
* recovery cases of every specificity (a sensor, a type, a pre-condition, generic) and every
  scheme (prune, replace, new_plan, alert_planner), with no two of equal specificity that can match
  one cause; ``s001`` has the backups ``h1`` and ``h0`` for ``replace``;
* a sensing strategy with the plan ``all`` (every body) first and the fall-backs ``no_tC``
  (activated when ``amb_tC`` is violated), ``half`` and ``core``, and last ``like`` (every body
  and ``dlike``), which recovery never selects (the loader warns) but random cases put in force;
* ``sensors/instant.py`` beside the YAML files: sensor-module functions that do no work.  They read
  the answer each test should give from the world's self-test map, where a case writes ``|``-joined
  tokens per sensor: ``fail`` / ``error`` / ``unsure`` / ``raise`` for the sensor's diagnostic,
  ``violates:<pre>`` / ``unclear:<pre>`` / ``chalerr:<pre>`` / ``nobody:<pre>`` for the challenge of
  pre-condition ``<pre>`` (``h1``'s entry is its self-test outcome, ``pass`` or ``fail``).
  Nothing else: the handling cost is all the handler's.

``timed_cases(kb)`` gives the three cases the benchmark times (one per failure kind; ``h1``'s
self-test passes) and ``random_cases(kb, rng, count)`` random ones for the agreement checks.
``with_per_kind_hypotheses(kb)`` swaps in a partial causal model that differs by failure kind.
"""

from __future__ import annotations

import random
import shutil
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import yaml

from sfxeh.fusion.belief import Belief
from sfxeh.knowledge import KnowledgeBase
from sfxeh.fusion.plan import SensingPlan
from sfxeh.fusion.world import World

TYPES = ("tA", "tB", "tC", "tD")
DIAGNOSED = ("tA", "tB", "tC")
GROUP = 5
HELPERS = (("h0", "tA"), ("h1", "tD"))
SELFTESTED = "h1"  # the helper with no diagnostic for its type: its self-test outcome checks it
#: a set of like sensors (same type, same description), in plan ``like`` only
LIKE = ("l0", "l1")
LIKE_TYPE = "tA"

SLOW_BUDGET = 0.01

GOOD = Belief(0.9, 0.0, 0.1)
AGAINST = Belief(0.0, 0.9, 0.1)
MISSING = Belief(0.0, 0.0, 1.0)
UNCERTAIN = Belief(0.1, 0.1, 0.8)

INSTANT_MODULE = '''"""Sensor-module functions that do no work: each test's answer is written in the world.

The benchmark writes ``|``-joined tokens per sensor into the world's self-test map (see
benchmarks/kbgen.py); these functions only read them back.
"""

import time

from sfxeh.sensing import Finding, SensorQuery

SLOW = 0.05  # seconds; sensor s002's diagnostic budget is 0.01


def _tokens(query, sensor):
    value = query.selftest.get(sensor)
    return value.split("|") if value else ()


def diagnostic(query: SensorQuery) -> Finding:
    sensor = query.sensors[0]
    tokens = _tokens(query, sensor)
    if "raise" in tokens:
        raise RuntimeError("instant diagnostic told to raise")
    if "slow" in tokens:
        time.sleep(SLOW)
    if "fail" in tokens:
        return Finding("confirmed", (sensor,), reason=f"{sensor} told to fail")
    if "error" in tokens:
        return Finding("error", reason=f"{sensor} told to err")
    if "unsure" in tokens:
        return Finding("inconclusive", inconclusive=(sensor,), reason=f"{sensor} told to be unsure")
    return Finding("denied", reason=f"{sensor} works")


def challenge(query: SensorQuery) -> Finding:
    pre = query.params["precondition"]
    violated, unclear = [], []
    for sensor in query.sensors:
        tokens = _tokens(query, sensor)
        if "chalerr:" + pre in tokens:
            return Finding("error", reason=f"challenge of {pre} told to err")
        if "nobody:" + pre in tokens:
            return Finding("confirmed", ("nobody",), reason=f"{pre} confirmed for no sensor asked")
        if "violates:" + pre in tokens:
            violated.append(sensor)
        elif "unclear:" + pre in tokens:
            unclear.append(sensor)
    if violated:
        return Finding("confirmed", tuple(violated), tuple(unclear), {"n": len(violated)},
                       f"{pre} violated for {violated}")
    if unclear:
        return Finding("inconclusive", (), tuple(unclear), reason=f"{pre} unclear for {unclear}")
    return Finding("denied", reason=f"{pre} holds")
'''


def sensor_ids(n: int) -> list[str]:
    return [f"s{i:03d}" for i in range(n)]


def sensor_type(index: int) -> str:
    return TYPES[index % len(TYPES)]


def group_of(index: int) -> str:
    return f"g{index // GROUP:03d}"


def preconditions_of(index: int) -> tuple[str, str]:
    return group_of(index), f"amb_{sensor_type(index)}"


def preconditions_of_sensor(sensor: str) -> tuple[str, str]:
    """The group and ambient pre-conditions a plan sensor depends on."""
    if sensor in LIKE:
        return "g_like", f"amb_{LIKE_TYPE}"
    return preconditions_of(int(sensor[1:]))


def _graph(percept: str, indices: list[int]) -> dict[str, list[str]]:
    graph: dict[str, list[str]] = {percept: [f"d{i:03d}" for i in indices]}
    for i in indices:
        graph[f"d{i:03d}"] = [f"s{i:03d}"]
    return graph


def more_cases(n: int) -> list[dict[str, str]]:
    """The recovery cases ``generate(..., extra_cases=k)`` appends (its first ``k``), each a rule
    of the engine more, for the benchmark of the cost per rule (benchmarks/bench_rules.py):

    1. a malfunction of one plan sensor (specificity 2), then of one plan sensor and its type (3),
       each ``prune`` (the generic malfunction case's scheme), ``s001`` left out (its own case);
    2. an environmental change of one pre-condition (1), ``prune`` (the generic one's scheme),
       ``amb_tB`` and ``amb_tC`` left out (their own cases);
    3. an environmental change of one pre-condition and one sensor type, then of one
       pre-condition and one sensor: a cause of an environmental change names neither, so these
       never match (rules whose patterns no fact can match).

    No two of them, nor one of them and a case of ``generate``, can match one cause at equal
    specificity (sfxeh and the CLIPS reference break such ties differently).
    """
    ids = [s for s in sensor_ids(n) if s != "s001"]
    pres = [f"g{g:03d}" for g in range((n + GROUP - 1) // GROUP)] + ["g_like"] + [
        f"amb_{t}" for t in TYPES]
    out: list[dict[str, str]] = []
    out += [{"cause": "sensor_malfunction", "sensor": s, "scheme": "prune"} for s in ids]
    out += [{"cause": "sensor_malfunction", "sensor": s, "sensor_type": sensor_type(int(s[1:])),
             "scheme": "prune"} for s in ids]
    out += [{"cause": "environmental_change", "precondition": p, "scheme": "prune"}
            for p in pres if p not in ("amb_tB", "amb_tC")]
    out += [{"cause": "environmental_change", "precondition": p, "sensor_type": t,
             "scheme": "prune"} for p in pres for t in TYPES]
    out += [{"cause": "environmental_change", "precondition": p, "sensor": s, "scheme": "prune"}
            for p in pres for s in sensor_ids(n)]
    return out


def generate(n: int, parent: Path, extra_cases: int = 0) -> Path:
    """Write the knowledge base with ``n`` bodies of evidence; return its folder.

    ``extra_cases``: that many recovery cases more (the first of ``more_cases(n)``), in a folder
    ``gen_<n>_c<extra_cases>``."""
    if n < 3:
        raise ValueError("a generated knowledge base needs at least 3 bodies of evidence")
    more = more_cases(n)
    if extra_cases > len(more):
        raise ValueError(f"{n} bodies give at most {len(more)} extra recovery cases")
    root = Path(parent) / (f"gen_{n}_c{extra_cases}" if extra_cases else f"gen_{n}")
    if root.exists():
        shutil.rmtree(root)
    (root / "sensors").mkdir(parents=True)
    ids = sensor_ids(n)
    descriptions = {f"d{i:03d}": {"label": f"Feature {i}"} for i in range(n)}
    descriptions["aux"] = {"label": "Seen only by the helper sensors"}
    sensors = [{"id": s, "type": sensor_type(i), "observes": f"d{i:03d}", "data": "ranges"}
               for i, s in enumerate(ids)]
    sensors[2]["budget"] = SLOW_BUDGET  # the one test that can time out ("slow")
    sensors[1]["backups"] = ["h1", "h0"]  # replace: h1 cannot be diagnosed, h0 can
    sensors += [{"id": h, "type": t, "observes": "aux", "data": "ranges"} for h, t in HELPERS]
    sensors[-1]["selftest"] = True  # h1 has no diagnostic: its on-board self-test checks it
    descriptions["dlike"] = {"label": "Seen by a set of like sensors"}
    sensors += [{"id": s, "type": LIKE_TYPE, "observes": "dlike", "data": "ranges", "group": "like"}
                for s in LIKE]

    preconditions = []
    for g in range(0, (n + GROUP - 1) // GROUP):
        members = ids[g * GROUP:(g + 1) * GROUP]
        uses = [HELPERS[0][0]] if g % 3 == 0 else [HELPERS[1][0]] if g % 3 == 1 else []
        preconditions.append({
            "id": f"g{g:03d}", "attribute": f"condition shared by group {g}",
            "expected": {s: {"min": 1} for s in members}, "challenge": "instant:challenge",
            "uses": uses, "params": {"precondition": f"g{g:03d}"}})
    preconditions.append({
        "id": "g_like", "attribute": "condition shared by the like sensors",
        "expected": {s: {"min": 1} for s in LIKE}, "challenge": "instant:challenge",
        "uses": [], "params": {"precondition": "g_like"}})
    for t in TYPES:
        members = [s for i, s in enumerate(ids) if sensor_type(i) == t]
        members += list(LIKE) if t == LIKE_TYPE else []
        # h0 depends on its type's ambient condition too: a backup is challenged on it first
        members += [h for h, ht in HELPERS if ht == t and h != SELFTESTED]
        preconditions.append({
            "id": f"amb_{t}", "attribute": f"ambient condition for type {t}",
            "expected": {s: {"min": 1} for s in members}, "challenge": "instant:challenge",
            "uses": [], "params": {"precondition": f"amb_{t}"}})

    diagnostics = [{"type": t, "function": "instant:diagnostic", "params": {}} for t in DIAGNOSED]
    hypotheses = {"hypotheses": {k: ["environmental_change", "sensor_malfunction"]
                                 for k in ("missing_data", "high_uncertainty", "high_conflict")},
                  "termination": "explain_suspects"}
    recovery = {"max_rounds": 3, "deadline": 60.0, "cases": [
        {"cause": "environmental_change", "precondition": "amb_tC", "scheme": "new_plan"},
        {"cause": "environmental_change", "precondition": "amb_tB", "scheme": "alert_planner"},
        {"cause": "environmental_change", "scheme": "prune"},
        {"cause": "sensor_malfunction", "sensor": "s001", "schemes": ["replace", "prune"]},
        {"cause": "sensor_malfunction", "sensor_type": "tB", "scheme": "prune"},
        {"cause": "sensor_malfunction", "scheme": "prune"},
        {"cause": "errant_expectation", "scheme": "alert_planner"},
    ] + more[:extra_cases]}
    everything = list(range(n))
    no_tc = [i for i in everything if sensor_type(i) != "tC"]
    half = everything[: max(3, n // 2)]
    core = everything[:3]
    like_graph = _graph("target", everything)  # every body, and one of two like sensors
    like_graph["target"].append("dlike")
    like_graph["dlike"] = list(LIKE)
    plans = [
        {"id": "all", "activation": {"sensors": [ids[i] for i in everything]},
         "graph": _graph("target", everything)},
        {"id": "no_tC", "activation": {"sensors": [ids[i] for i in no_tc],
                                       "environment": {"amb_tC": "violated"}},
         "graph": _graph("target", no_tc)},
        {"id": "half", "activation": {"sensors": [ids[i] for i in half]},
         "graph": _graph("target", half)},
        {"id": "core", "activation": {"sensors": [ids[i] for i in core]},
         "graph": _graph("target", core)},
        {"id": "like", "activation": {"sensors": [ids[i] for i in everything] + list(LIKE)},
         "graph": like_graph},
    ]
    strategy = {"percept": "target", "label": "Generated target", "initial": "all",
                "thresholds": {"missing_data": 1.0, "high_uncertainty": 0.7, "high_conflict": 0.5},
                "plans": plans}

    def dump(name: str, data: object) -> None:
        (root / name).write_text(yaml.safe_dump(data, sort_keys=False, width=200))

    dump("sensors.yaml", {"descriptions": descriptions, "sensors": sensors})
    dump("preconditions.yaml", {"preconditions": preconditions})
    dump("diagnostics.yaml", {"diagnostics": diagnostics})
    dump("hypotheses.yaml", hypotheses)
    dump("recovery.yaml", recovery)
    dump("strategy.yaml", strategy)
    (root / "sensors" / "instant.py").write_text(INSTANT_MODULE)
    return root


#: A partial causal model that differs by failure kind (the generated one lists both causes for
#: every kind): missing data suspects a malfunction only, high uncertainty either cause, high
#: conflict an environmental change only, so a suspect's hypotheses depend on its own kinds.
PER_KIND_HYPOTHESES = {"missing_data": ("sensor_malfunction",),
                       "high_uncertainty": ("environmental_change", "sensor_malfunction"),
                       "high_conflict": ("environmental_change",)}


def with_per_kind_hypotheses(kb: KnowledgeBase) -> KnowledgeBase:
    """The same knowledge base with ``PER_KIND_HYPOTHESES`` as its partial causal model."""
    return replace(kb, hypotheses=MappingProxyType(dict(PER_KIND_HYPOTHESES)))


@dataclass(frozen=True)
class Case:
    """One exception to handle: the plan in force, the beliefs at hand, the world."""

    name: str
    kind: str
    plan: SensingPlan
    beliefs: Mapping[str, Belief]
    world: World


def _world(tokens: Mapping[str, list[str]], available: frozenset[str] | None = None) -> World:
    selftest = {s: "|".join(t) for s, t in tokens.items() if t}
    return World(selftest=MappingProxyType(selftest), available=available)


def timed_cases(kb: KnowledgeBase) -> dict[str, Case]:
    """One case per failure kind on plan ``all``, each ending ``recovered`` after one round.

    missing_data: the middle sensor reports nothing and its diagnostic confirms a malfunction.
    high_uncertainty: the middle sensor is uncertain and its group pre-condition is violated.
    high_conflict: two sensors contradict the rest; one violates its group pre-condition, the other
    malfunctions, so every challenge and every diagnostic runs (all bodies are suspect).
    """
    plan = kb.strategy.plan("all")
    ids = list(plan.sensors)
    n = len(ids)
    mid = n // 2
    while sensor_type(mid) != "tA":  # diagnosable, generic recovery cases
        mid += 1
    other = next(i for i in range(mid + GROUP, mid + 3 * GROUP) if sensor_type(i % n) == "tA") % n
    base = {s: GOOD for s in ids}

    def case(kind: str, beliefs: dict[str, Belief], tokens: dict[str, list[str]]) -> Case:
        tokens = {**tokens, SELFTESTED: ["pass"]}
        return Case(f"{kb.name}/{kind}", kind, plan, MappingProxyType(beliefs), _world(tokens))

    return {
        "missing_data": case("missing_data", {**base, ids[mid]: MISSING}, {ids[mid]: ["fail"]}),
        "high_uncertainty": case("high_uncertainty", {**base, ids[mid]: UNCERTAIN},
                                 {ids[mid]: [f"violates:{group_of(mid)}"]}),
        "high_conflict": case("high_conflict", {**base, ids[mid]: AGAINST, ids[other]: AGAINST},
                              {ids[mid]: [f"violates:{group_of(mid)}"], ids[other]: ["fail"]}),
    }


def random_cases(kb: KnowledgeBase, rng: random.Random, count: int) -> list[Case]:
    """Random exceptions on the generated knowledge base, for the agreement checks.

    Culprits get a random truth (malfunction, violated pre-condition, an erring or unsure test,
    nothing at all), innocent sensors and helpers occasionally misbehave too, and the plan in
    force and the sensors available vary, so that every rule path runs: skipped and inconclusive
    tests, corroboration failures, a return to step 1, several handling rounds, new plans and
    planner alerts.
    """
    out = []
    plan_ids = ("all", "all", "all", "half", "no_tC", "like")
    helpers = [h for h, _ in HELPERS]
    for k in range(count):
        plan = kb.strategy.plan(rng.choice(plan_ids))
        ids = list(plan.sensors)
        kind = rng.choice(("missing_data", "high_uncertainty", "high_conflict", "mixed"))
        culprits = rng.sample(ids, min(len(ids) - 1, rng.choice((1, 1, 2, 3))))
        if plan.id == "like" and rng.random() < 0.7:  # mostly one of the like sensors, too
            like = rng.choice(LIKE)
            culprits = [like] + [s for s in culprits if s != like]
        beliefs = {s: GOOD for s in ids}
        for j, s in enumerate(culprits):
            if kind == "high_conflict":
                beliefs[s] = AGAINST
            elif kind == "mixed":
                beliefs[s] = MISSING if j % 2 == 0 else UNCERTAIN
            else:
                beliefs[s] = MISSING if kind == "missing_data" else UNCERTAIN
        tokens: dict[str, list[str]] = {}

        def add(sensor: str, token: str) -> None:
            tokens.setdefault(sensor, []).append(token)

        for s in culprits:
            group, ambient = preconditions_of_sensor(s)
            truth = rng.choice(("fail", "fail", "violates", "violates", "violates_amb", "error",
                                "unsure", "raise", "unclear", "chalerr", "nobody", "none"))
            if truth in ("fail", "error", "unsure", "raise"):
                add(s, truth)
            elif truth == "violates":
                add(s, f"violates:{group}")
            elif truth == "violates_amb":
                add(s, f"violates:{ambient}")
            elif truth in ("unclear", "chalerr", "nobody"):
                add(s, f"{truth}:{rng.choice((group, ambient))}")
            if rng.random() < 0.2:
                add(s, rng.choice(("fail", f"violates:{group}")))
        for s in ids:
            if s not in culprits and rng.random() < 0.03:
                group, ambient = preconditions_of_sensor(s)
                add(s, rng.choice(("fail", f"violates:{group}", f"violates:{ambient}", "error")))
        if "s002" in ids and rng.random() < 0.1:
            add("s002", "slow")
        if rng.random() < 0.15:
            add(HELPERS[0][0], rng.choice(("fail", "error", "unsure")))
        if rng.random() < 0.15:  # h0 as a backup: its own data violates or blurs amb_tA
            add(HELPERS[0][0], rng.choice(("violates:amb_tA", "unclear:amb_tA")))
        selftest = rng.random()  # h1's on-board self-test: mostly passed, else failed or silent
        if selftest < 0.8:
            add(SELFTESTED, "pass")
        elif selftest < 0.9:
            add(SELFTESTED, "fail")
        for h in helpers:  # evidence at hand for a backup (s001's), now and then
            if rng.random() < 0.5:
                beliefs[h] = GOOD
        available = None
        if rng.random() < 0.2:
            declared = list(kb.sensors)
            available = frozenset(s for s in declared if rng.random() > 0.1)
        out.append(Case(f"{kb.name}/random{k}", kind, plan, MappingProxyType(beliefs),
                        _world(tokens, available)))
    return out


__all__ = ["Case", "PER_KIND_HYPOTHESES", "generate", "more_cases", "random_cases", "timed_cases",
           "with_per_kind_hypotheses"]
