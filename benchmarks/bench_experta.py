"""experta's floor costs on this machine, with sfxeh's engine setup.

A plain script, not a test:  python benchmarks/bench_experta.py [--quick] [--out DIR] [--sfxeh PATH]

Every engine here is built as ``sfxeh.handling.engine`` builds its own: a subclass of
``FastEngineMixin, KnowledgeEngine`` (from ``sfxeh.handling.adapter and sfxeh.handling.fastrete``) with ``PlainDepthStrategy`` and
``TypedReteMatcher``; the rules are made for the measurement, not sfxeh's.  It measures

a. ``reset()`` against the number of Rete nodes (engines of 1, 10, 30 and 100 one-pattern rules,
   each on a literal of its own), and the engine's build (instantiation) beside it;
b. one ``declare()`` (outside ``run()``, so it includes the Rete propagation, the conflict-set
   nodes and the agenda update that a declaration in a rule body pays at the next firing) when
   0, 1, 5 or 20 rules have a one-pattern condition that the fact matches, and, as a control,
   when those rules are on another fact class;
c. one rule firing in a chain (the rule fires and declares the next fact), alone in its engine
   and beside 30 idle rules (``run()`` asks every conflict-set node for its changes each firing);
d. one ``modify()`` (a retract and a declare) of a fact that 0, 1 or 5 rules match;
e. one ``declare()`` into a two-pattern join rule as the opposite memory holds 1, 10 or 100 facts
   (experta joins by nested loops over that memory), in both directions.

Medians of many repetitions, garbage collection on; fresh ``reset()`` between batches so that the
agenda and the memories stay small.  Prints Markdown tables and writes ``DIR/experta.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
if "--sfxeh" in sys.argv:  # must take effect before sfxeh is first imported
    sys.path.insert(0, str(Path(sys.argv[sys.argv.index("--sfxeh") + 1]).resolve()))
else:
    sys.path.insert(0, str(HERE.parent))

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from typing import Any, Callable  # noqa: E402

from sfxeh.handling.adapter import (  # noqa: E402
    EXPERTA_VERSION, MATCH, Fact, KnowledgeEngine, PlainDepthStrategy, Rule,
)
from sfxeh.handling.fastrete import FastEngineMixin, TypedReteMatcher  # noqa: E402


class Item(Fact):
    """The fact class the measured rules are on."""


class Other(Fact):
    """A fact class no measured fact belongs to (the control of part b)."""


class Step(Fact):
    """A link of the firing chain (part c)."""


class Left(Fact):
    """One side of the join (part e)."""


class Right(Fact):
    """The other side of the join (part e)."""


def _body(name: str) -> Callable[..., None]:
    """A rule body doing nothing, a new function each time: experta keeps one of several rules
    with equal patterns and the same function (its ruleset is a set)."""
    def body(self: Any, **_: Any) -> None:
        return None
    body.__name__ = body.__qualname__ = name
    return body


def engine_class(rules: dict[str, Any], name: str = "Bench") -> type:
    """A knowledge engine set up as sfxeh's ``_Base``, with ``rules`` (name to ``Rule``)."""
    return type(name, (FastEngineMixin, KnowledgeEngine),
                {"__strategy__": PlainDepthStrategy, "__matcher__": TypedReteMatcher, **rules})


def literal_rules(n: int) -> dict[str, Any]:
    """``n`` one-pattern rules, each on a value of its own of ``Item``'s field ``kind``."""
    return {f"r{i}": Rule(Item(kind=i))(_body(f"r{i}")) for i in range(n)}


def matching_rules(n: int, cls: type = Item) -> dict[str, Any]:
    """``n`` one-pattern rules that every fact of ``cls`` matches (each binds its field ``n``)."""
    return {f"m{i}": Rule(cls(n=MATCH.n))(_body(f"m{i}")) for i in range(n)}


def count_nodes(engine: Any) -> int:
    seen: set[int] = set()
    stack = [engine.matcher.root_node]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        stack.extend(child.node for child in node.children)
    return len(seen)


def us(samples: list[float]) -> float:
    return round(statistics.median(samples), 2)


Op = tuple[Any, Callable[[], Any], Callable[[Any, int], Any]]  # engine, prepare, op


def per_op(configs: dict[Any, Op], batch: int, batches: int) -> dict[Any, list[float]]:
    """Microseconds of single calls ``op(state, i)``, ``batch`` after each fresh ``reset()`` and
    ``state = prepare()`` (neither timed), per configuration; the configurations take turns batch
    by batch, so that a burst of load on the machine falls on all of them alike.  The first
    batch of each is a warm-up."""
    clock = time.perf_counter
    samples: dict[Any, list[float]] = {key: [] for key in configs}
    gc.collect()
    for b in range(batches + 1):
        for key, (engine, prepare, op) in configs.items():
            engine.reset()
            state = prepare()
            out = samples[key]
            for i in range(batch):
                started = clock()
                op(state, i)
                elapsed = (clock() - started) * 1e6
                if b:
                    out.append(elapsed)
    return samples


def per_call(configs: dict[Any, Callable[[], float]], reps: int) -> dict[Any, list[float]]:
    """``reps`` samples of each ``fn()`` (it returns its own microseconds), in turns; one
    warm-up call each."""
    samples: dict[Any, list[float]] = {key: [] for key in configs}
    for fn in configs.values():
        fn()
    gc.collect()
    for _ in range(reps):
        for key, fn in configs.items():
            samples[key].append(fn())
    return samples


def fit(points: list[tuple[float, float]]) -> tuple[float, float]:
    """Least-squares line through (x, y): (intercept, slope)."""
    n = len(points)
    mx = sum(x for x, _ in points) / n
    my = sum(y for _, y in points) / n
    sxx = sum((x - mx) ** 2 for x, _ in points)
    slope = sum((x - mx) * (y - my) for x, y in points) / sxx if sxx else 0.0
    return my - slope * mx, slope


# ---------------------------------------------------------------------------------------------


def reset_cost(sizes: tuple[int, ...], reps: int) -> dict[str, Any]:
    engines, build = {}, {}
    for n in sizes:
        cls = engine_class(literal_rules(n), f"Reset{n}")
        times = []
        for _ in range(max(3, reps // 50)):
            started = time.perf_counter()
            engines[n] = cls()
            times.append((time.perf_counter() - started) * 1e3)
        build[n] = times
        engines[n].reset()

    def timed(engine: Any) -> Callable[[], float]:
        def fn() -> float:
            started = time.perf_counter()
            engine.reset()
            return (time.perf_counter() - started) * 1e6
        return fn

    samples = per_call({n: timed(e) for n, e in engines.items()}, reps)
    rows = []
    for n, engine in engines.items():
        nodes = count_nodes(engine)
        median = us(samples[n])
        rows.append({"rules": n, "rete_nodes": nodes, "build_ms": round(statistics.median(build[n]), 3),
                     "reset_us": median, "reset_us_per_node": round(median / nodes, 3),
                     "n": len(samples[n])})
    intercept, slope = fit([(r["rete_nodes"], r["reset_us"]) for r in rows])
    return {"rows": rows, "fit_us": round(intercept, 2), "fit_us_per_node": round(slope, 3)}


def declare_cost(counts: tuple[int, ...], batch: int, batches: int) -> dict[str, Any]:
    configs: dict[Any, Op] = {}
    for k in counts:
        for label, cls in (("matching", Item), ("other_class", Other)):
            engine = engine_class(matching_rules(k, cls), f"Declare{k}{label}")()
            configs[(k, label)] = (engine, lambda: None,
                                   lambda _s, i, engine=engine: engine.declare(Item(n=i)))
    samples = per_op(configs, batch, batches)
    rows = [{"rules": k, "declare_us_matching": us(samples[(k, "matching")]),
             "declare_us_other_class": us(samples[(k, "other_class")]),
             "n": len(samples[(k, "matching")])} for k in counts]
    intercept, slope = fit([(r["rules"], r["declare_us_matching"]) for r in rows])
    return {"rows": rows, "fit_us": round(intercept, 2), "fit_us_per_matching_rule": round(slope, 3)}


def firing_cost(length: int, idle: tuple[int, ...], reps: int) -> list[dict[str, Any]]:
    def step(self: Any, n: int) -> None:
        if n < length:
            self.declare(Step(n=n + 1))

    def timed(engine: Any) -> Callable[[], float]:
        def fn() -> float:
            engine.reset()
            engine.declare(Step(n=0))
            started = time.perf_counter()
            engine.run()
            elapsed = (time.perf_counter() - started) * 1e6
            assert len(engine.facts) == length + 2, len(engine.facts)  # InitialFact and the chain
            return elapsed / (length + 1)
        return fn

    engines = {}
    for extra in idle:
        rules = {"step": Rule(Step(n=MATCH.n))(step), **literal_rules(extra)}
        engines[extra] = engine_class(rules, f"Chain{extra}")()
    samples = per_call({extra: timed(e) for extra, e in engines.items()}, reps)
    return [{"idle_rules": extra, "rules": 1 + extra, "firings_per_run": length + 1,
             "firing_us": us(samples[extra]), "n": len(samples[extra])} for extra in idle]


def modify_cost(counts: tuple[int, ...], batch: int, batches: int) -> list[dict[str, Any]]:
    configs: dict[Any, Op] = {}
    for k in counts:
        engine = engine_class(matching_rules(k), f"Modify{k}")()
        held: list[Any] = [None]

        def prepare(engine: Any = engine, held: list[Any] = held) -> None:
            held[0] = engine.declare(Item(n=-1))

        def op(_state: Any, i: int, engine: Any = engine, held: list[Any] = held) -> None:
            held[0] = engine.modify(held[0], n=i)

        configs[(k, "modify")] = (engine, prepare, op)
        configs[(k, "retract")] = (
            engine, lambda engine=engine: [engine.declare(Item(n=i)) for i in range(batch)],
            lambda facts, i, engine=engine: engine.retract(facts[i]))
    samples = per_op(configs, batch, batches)
    return [{"rules": k, "modify_us": us(samples[(k, "modify")]),
             "retract_us": us(samples[(k, "retract")]), "n": len(samples[(k, "modify")])}
            for k in counts]


def join_cost(sizes: tuple[int, ...], batch: int, batches: int) -> dict[str, Any]:
    rules = {"join": Rule(Left(k=MATCH.k), Right(k=MATCH.k))(_body("join"))}
    configs: dict[Any, Op] = {}
    for m in sizes:
        for label, new, held in (("left", Left, Right), ("right", Right, Left)):
            engine = engine_class(rules, f"Join{m}{label}")()
            configs[(m, label)] = (
                engine, lambda engine=engine, held=held, m=m: [engine.declare(held(k=j))
                                                               for j in range(m)],
                lambda _s, i, engine=engine, new=new: engine.declare(new(k=0, i=i)))
    samples = per_op(configs, batch, batches)
    rows = [{"opposite_facts": m, "declare_left_us": us(samples[(m, "left")]),
             "declare_right_us": us(samples[(m, "right")]), "n": len(samples[(m, "left")])}
            for m in sizes]
    out: dict[str, Any] = {"rows": rows}
    for label in ("left", "right"):
        intercept, slope = fit([(r["opposite_facts"], r[f"declare_{label}_us"]) for r in rows])
        out[f"fit_us_{label}"] = round(intercept, 2)
        out[f"fit_us_per_opposite_fact_{label}"] = round(slope, 3)
    return out


# ---------------------------------------------------------------------------------------------


def table(title: str, columns: list[str], rows: list[list[Any]]) -> list[str]:
    """A Markdown table under its title: the first column left-aligned, the others right."""
    return ["", title, "", "| " + " | ".join(columns) + " |",
            "|" + "|".join(["---"] + ["---:"] * (len(columns) - 1)) + "|",
            *("| " + " | ".join(str(c) for c in row) + " |" for row in rows)]


def markdown(results: dict[str, Any]) -> str:
    m = results["machine"]
    reset, declare, join = results["reset"], results["declare"], results["join"]
    lines = [f"experta {m['experta']}, Python {m['python']}, nproc {m['nproc']}, load average "
             f"{m['load_average_1min']:.1f}; mode {results['mode']}; medians, µs unless marked."]
    lines += table("(a) reset() against Rete nodes (one-pattern rules on a literal each):",
                   ["rules", "Rete nodes", "build ms", "reset µs", "reset µs per node"],
                   [[r["rules"], r["rete_nodes"], f"{r['build_ms']:.2f}", f"{r['reset_us']:.1f}",
                     f"{r['reset_us_per_node']:.2f}"] for r in reset["rows"]])
    lines += ["", f"Fit: reset ≈ {reset['fit_us']:.1f} µs + {reset['fit_us_per_node']:.2f} µs "
              "per Rete node."]
    lines += table("(b) one declare() (Rete, conflict-set nodes and agenda included) when k "
                   "rules have a one-pattern condition:",
                   ["k rules", "on the fact's class (all match)", "on another class"],
                   [[r["rules"], f"{r['declare_us_matching']:.1f}",
                     f"{r['declare_us_other_class']:.1f}"] for r in declare["rows"]])
    lines += ["", f"Fit: declare ≈ {declare['fit_us']:.1f} µs + "
              f"{declare['fit_us_per_matching_rule']:.2f} µs per rule it activates."]
    lines += table("(c) one rule firing in a chain (it declares the next fact):",
                   ["rules in the engine", "firings per run",
                    "µs per firing (its declare included)"],
                   [[f"{r['rules']} (1 + {r['idle_rules']} idle)", r["firings_per_run"],
                     f"{r['firing_us']:.1f}"] for r in results["firing"]])
    lines += table("(d) modify() (retract + declare) and retract() of a fact k rules match:",
                   ["k rules", "modify µs", "retract µs"],
                   [[r["rules"], f"{r['modify_us']:.1f}", f"{r['retract_us']:.1f}"]
                    for r in results["modify"]])
    lines += table("(e) one declare() into a two-pattern join (Left(k), Right(k)), one match, "
                   "against the opposite memory:",
                   ["facts in the opposite memory", "declare Left µs", "declare Right µs"],
                   [[r["opposite_facts"], f"{r['declare_left_us']:.1f}",
                     f"{r['declare_right_us']:.1f}"] for r in join["rows"]])
    lines += ["", f"Fit: {join['fit_us_left']:.1f} µs + {join['fit_us_per_opposite_fact_left']:.2f}"
              f" µs per fact of the opposite memory (declaring Left), {join['fit_us_right']:.1f} µs"
              f" + {join['fit_us_per_opposite_fact_right']:.2f} µs (declaring Right)."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a few seconds)")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--sfxeh", type=Path, help="import sfxeh from this folder (a patched copy)")
    args = parser.parse_args(argv)
    quick = args.quick
    started = time.perf_counter()
    batches = 10 if quick else 60
    results: dict[str, Any] = {
        "mode": "quick" if quick else "full",
        "machine": {"experta": EXPERTA_VERSION, "python": platform.python_version(),
                    "nproc": os.cpu_count(), "date": time.strftime("%Y-%m-%d"),
                    "load_average_1min": os.getloadavg()[0],
                    "sfxeh": str(Path(sys.modules["sfxeh"].__file__).parent)},
        "setup": "FastEngineMixin, KnowledgeEngine; PlainDepthStrategy; TypedReteMatcher "
                 "(sfxeh.handling.adapter and sfxeh.handling.fastrete)",
    }
    log = lambda text: print(text, file=sys.stderr, flush=True)  # noqa: E731
    log("experta floor costs: reset ...")
    results["reset"] = reset_cost((1, 10, 30, 100), 300 if quick else 2000)
    log("  declare ...")
    results["declare"] = declare_cost((0, 1, 5, 20), 50, batches)
    log("  firing ...")
    results["firing"] = firing_cost(100, (0, 30), 20 if quick else 150)
    log("  modify ...")
    results["modify"] = modify_cost((0, 1, 5), 50, batches)
    log("  join ...")
    results["join"] = join_cost((1, 10, 100), 50, batches)
    results["seconds"] = round(time.perf_counter() - started, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "experta.json").write_text(json.dumps(results, indent=1))
    print(markdown(results))
    log(f"done in {results['seconds']} s; results in {args.out / 'experta.json'}")
    return results


if __name__ == "__main__":
    main()
