"""Fuzzing the scenario loader and the knowledge loader (hypothesis, bounded).

Both loaders read text a user wrote; whatever that text is, they must answer with a model or with
the project's typed input errors (:class:`~sfxeh.common.errors.SfxehError`), never with a stray
``TypeError``, ``OverflowError`` or ``RecursionError``.  The inputs are random YAML-ish text, and
random mutations of the shipped files: textual (cut, duplicate, insert a YAML-significant
snippet) and structural (one value of the parsed document replaced by a random YAML value, then
dumped again), which reach the validation code behind the parser.

Each example writes one file into a working copy made once per session (hypothesis and
function-scoped ``tmp_path`` do not mix), then restores it.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any, Iterator

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sfxeh.common.errors import Problem, SfxehError
from sfxeh.knowledge import FILES, check_knowledge, load_knowledge
from sfxeh.io.scenario import load_scenario

REPO = Path(__file__).resolve().parents[3]
HALLWAY = REPO / "knowledge" / "hallway_door"
SCENARIOS = REPO / "scenarios"
SHIPPED_SCENARIOS = sorted(p.name for p in SCENARIOS.glob("*.yaml"))

#: ``SFXEH_FUZZ_EXAMPLES=20000`` fuzzes longer (and with fresh randomness) than the default suite.
_EXAMPLES = int(os.environ.get("SFXEH_FUZZ_EXAMPLES", "150"))
FUZZ = settings(max_examples=_EXAMPLES, deadline=None, derandomize="SFXEH_FUZZ_EXAMPLES" not in os.environ,
                database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# --------------------------------------------------------------------------------------------
# Random YAML-ish text and random YAML values

#: Pieces that mean something to YAML or to our loaders, to make the text parse more often.
_TOKENS = ["\n", "  ", " ", "- ", ": ", ":", "[", "]", "{", "}", ",", "#", "&a ", "*a", "<<: *a",
           "!!str ", "!!int ", "!!python/name:os.system", "!tag ", "|", ">", "'", '"', "%YAML 1.1",
           "---", "...", "? ", "~", "null", "true", "no", ".nan", ".inf", "-.inf", "1e999",
           "9" * 400, "-1", "0", "0.5", "1.0", "0x1f", "0o17", "2001-12-14", "\t", "\\", "\x00",
           "\u2028", "é", "id", "type", "sensors", "beliefs", "world", "plan", "knowledge",
           "images", "ranges", "function", "camera:diagnostic", "os:system", "schemes",
           "graph", "expected", "hallway_door", "bw_camera", "ultrasonics", "door"]

yaml_text = st.lists(st.one_of(st.sampled_from(_TOKENS), st.text(max_size=6)),
                     max_size=60).map("".join)

_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 3), st.integers(), st.just(10 ** 400),
    st.just(-(10 ** 400)), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.sampled_from(["camera:diagnostic", "os:system", "builtins:eval",
                                           "a.b:c", "hallway_door", "door", "bw_camera",
                                           "ultrasonics", "environmental_change", "prune",
                                           "data/ring.csv", "data/door_bw.png", "/", "", " ",
                                           "ok", "violated", "pass", "fail", "image",
                                           "ranges", "none", "../..", "\x00"]))
yaml_values = st.recursive(
    _scalars,
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.dictionaries(st.one_of(st.text(max_size=8), st.integers(-2, 2),
                                                         st.sampled_from(["id", "type", "beliefs",
                                                                          "world", "expected",
                                                                          "schemes", "when"])),
                                               children, max_size=4)),
    max_leaves=12)


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Every place in a parsed document: keys of mappings and indices of lists."""
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, prefix + (key,))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, prefix + (index,))


def _replace(node: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    head, rest = path[0], path[1:]
    copy = dict(node) if isinstance(node, dict) else list(node)
    copy[head] = _replace(node[head], rest, value)
    return copy


def _dump(document: Any) -> str:
    try:
        return yaml.safe_dump(document, sort_keys=False, allow_unicode=True)
    except (yaml.YAMLError, ValueError):  # a value safe_dump cannot represent: keep it textual
        return repr(document)


@st.composite
def mutated(draw: st.DrawFn, original: str) -> str:
    """The original text with one random textual or structural mutation."""
    how = draw(st.sampled_from(["structure", "structure", "cut", "insert", "duplicate", "swap",
                                "truncate", "indent"]))
    lines = original.splitlines(keepends=True)
    if how == "structure":
        document = yaml.safe_load(original)
        places = list(_paths(document))
        place = draw(st.sampled_from(places))
        if draw(st.booleans()) and place and isinstance(place[-1], str):
            # rename the key instead of replacing its value
            holder = document
            for step in place[:-1]:
                holder = holder[step]
            renamed = {(draw(st.text(max_size=8)) if k == place[-1] else k): v
                       for k, v in holder.items()}
            return _dump(_replace(document, place[:-1], renamed))
        return _dump(_replace(document, place, draw(yaml_values)))
    if how == "truncate":
        return original[:draw(st.integers(0, len(original)))]
    if not lines:
        return draw(yaml_text)
    i = draw(st.integers(0, len(lines) - 1))
    j = draw(st.integers(i, len(lines)))
    if how == "cut":
        return "".join(lines[:i] + lines[j:])
    if how == "insert":
        column = draw(st.integers(0, len(lines[i])))
        line = lines[i]
        lines[i] = line[:column] + draw(yaml_text) + line[column:]
        return "".join(lines)
    if how == "duplicate":
        return "".join(lines[:j] + lines[i:j] + lines[j:])
    if how == "swap":
        k = draw(st.integers(0, len(lines) - 1))
        lines[i], lines[k] = lines[k], lines[i]
        return "".join(lines)
    lines[i] = draw(st.sampled_from(["", " ", "  ", "\t", "    "])) + lines[i].lstrip()
    return "".join(lines)


# --------------------------------------------------------------------------------------------
# The working copies


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the scenarios (with their data) and of hallway_door beside them."""
    root = tmp_path_factory.mktemp("fuzz")
    shutil.copytree(SCENARIOS, root / "scenarios")
    shutil.copytree(HALLWAY, root / "kb")
    return root


def _typed_only(call: Any) -> Any:
    """Run ``call``; an exception that is not one of ours is a loader bug and fails the test."""
    try:
        return call()
    except SfxehError as error:
        text = str(error)
        assert text.strip(), f"{type(error).__name__} with no message"
        return error


def _assert_problems_located(problems: list[Problem], folder: Path) -> None:
    for problem in problems:
        assert problem.message.strip()
        assert problem.severity in ("error", "warning")
        assert problem.line is None or problem.line >= 1, str(problem)
        assert str(folder) in problem.file, str(problem)


# --------------------------------------------------------------------------------------------
# The knowledge loader


def _check_kb(folder: Path, name: str, text: str) -> None:
    target = folder / name
    original = target.read_bytes()
    try:
        target.write_text(text, encoding="utf-8", errors="surrogatepass")
        kb, problems = check_knowledge(folder)  # must never raise
        _assert_problems_located(problems, folder)
        if kb is None:
            assert any(p.severity == "error" for p in problems)
        else:
            assert not any(p.severity == "error" for p in problems)
        _typed_only(lambda: load_knowledge(folder))
    finally:
        target.write_bytes(original)


@FUZZ
@given(name=st.sampled_from(FILES), data=st.data())
def test_knowledge_loader_survives_mutated_shipped_files(workspace: Path, name: str,
                                                         data: st.DataObject) -> None:
    original = (HALLWAY / name).read_text(encoding="utf-8")
    _check_kb(workspace / "kb", name, data.draw(mutated(original), label="text"))


@FUZZ
@given(name=st.sampled_from(FILES), text=yaml_text)
def test_knowledge_loader_survives_random_text(workspace: Path, name: str, text: str) -> None:
    _check_kb(workspace / "kb", name, text)


# --------------------------------------------------------------------------------------------
# The scenario loader


def _check_scenario(folder: Path, text: str) -> None:
    target = folder / "fuzzed.yaml"
    target.write_text(text, encoding="utf-8", errors="surrogatepass")
    outcome = _typed_only(lambda: load_scenario(target))
    if isinstance(outcome, SfxehError):
        for problem in getattr(outcome, "problems", ()):
            assert problem.message.strip()
            assert problem.line is None or problem.line >= 1, str(problem)


@FUZZ
@given(name=st.sampled_from(SHIPPED_SCENARIOS), data=st.data())
def test_scenario_loader_survives_mutated_shipped_scenarios(workspace: Path, name: str,
                                                            data: st.DataObject) -> None:
    original = (SCENARIOS / name).read_text(encoding="utf-8")
    _check_scenario(workspace / "scenarios", data.draw(mutated(original), label="text"))


@FUZZ
@given(text=yaml_text)
def test_scenario_loader_survives_random_text(workspace: Path, text: str) -> None:
    _check_scenario(workspace / "scenarios", text)


def test_the_mutations_reach_past_the_parser() -> None:
    """Most mutations still parse as YAML, so the validation code behind the parser is fuzzed."""
    original = (SCENARIOS / "01_dim_lights.yaml").read_text(encoding="utf-8")
    outcomes: list[bool] = []

    @settings(max_examples=60, deadline=None, derandomize=True, database=None)
    @given(mutated(original))
    def parse(text: str) -> None:
        try:
            yaml.safe_load(text)
            outcomes.append(True)
        except yaml.YAMLError:
            outcomes.append(False)

    parse()
    assert len(outcomes) >= 50 and sum(outcomes) >= len(outcomes) // 2, outcomes


# --------------------------------------------------------------------------------------------
# What the fuzzing found, pinned down: each crashed a loader with a non-sfxeh error, except the
# nesting limit, which keeps documents away from the recursive code behind the parser

LONG_NAME = "x" * 300  # longer than a file name may be (ENAMETOOLONG from Path.is_dir)


@pytest.mark.parametrize("value, line, fragment", [
    ("\x1f", 3, "unprintable character U+001F"),            # yaml ReaderError at construction
    ("!!int", 3, "'' is not a valid !!int value"),          # IndexError inside PyYAML
    ("!!int camera", 3, "'camera' is not a valid !!int value"),  # ValueError
    ("!!bool maybe", 3, "'maybe' is not a valid !!bool value"),  # KeyError
    ("!!timestamp noon", 3, "'noon' is not a valid !!timestamp value"),  # AttributeError
    ("!!float x", 3, "'x' is not a valid !!float value"),
    ("&a [*a]", 3, "nested more than 64 levels deep"),     # an alias inside itself (was a
    ("[" * 70 + "]" * 70, 3, "nested more than 64 levels deep"),  # ConstructorError / no error)
    ("[" * 3000 + "]" * 3000, None, "nested too deeply"),    # RecursionError in the composer
])
def test_yaml_that_crashed_the_reader_is_a_located_yaml_error(workspace: Path, value: str,
                                                              line: int | None,
                                                              fragment: str) -> None:
    path = workspace / "scenarios" / "regression.yaml"
    path.write_text(f"name: x\nknowledge: hallway_door\nplan: {value}\n", encoding="utf-8")
    with pytest.raises(SfxehError) as caught:
        load_scenario(path)
    (problem,) = caught.value.problems
    assert (problem.file, problem.line) == (str(path), line), str(problem)
    assert "YAML error" in problem.message and fragment in problem.message, str(problem)


def test_an_alias_used_twice_is_not_too_deep(workspace: Path) -> None:
    path = workspace / "scenarios" / "aliases.yaml"
    path.write_text("name: x\nknowledge: hallway_door\nbeliefs:\n"
                    "  ultrasonics: &same [1.0, 0.0, 0.0]\n  bw_camera: *same\n"
                    "  color_camera: *same\n", encoding="utf-8")
    assert load_scenario(path).beliefs["bw_camera"].support == 1.0


def _scenario_error(path: Path) -> Problem:
    with pytest.raises(SfxehError) as caught:
        load_scenario(path)
    problems = [p for p in caught.value.problems if p.severity == "error"]
    assert len(problems) == 1, "\n".join(map(str, problems))
    return problems[0]


def test_an_integer_too_large_for_a_float_is_a_belief_outside_the_range(workspace: Path) -> None:
    path = workspace / "scenarios" / "huge.yaml"
    path.write_text("knowledge: hallway_door\nbeliefs:\n  ultrasonics: [1.0, 0.0, 0.0]\n"
                    f"  bw_camera: [{10 ** 400}, 0, 0]\n  color_camera: [1.0, 0.0, 0.0]\n",
                    encoding="utf-8")
    problem = _scenario_error(path)
    assert problem.line == 4 and "support is 1000" in problem.message
    assert "outside [0, 1]" in problem.message


def test_a_knowledge_name_too_long_for_a_file_name_says_so(workspace: Path) -> None:
    path = workspace / "scenarios" / "long.yaml"
    path.write_text(f"knowledge: {LONG_NAME}\nbeliefs: {{}}\n", encoding="utf-8")
    problem = _scenario_error(path)
    assert problem.line == 1
    assert "is a name too long for the file system, not a folder" in problem.message


def test_an_image_path_too_long_for_a_file_name_says_so(workspace: Path) -> None:
    path = workspace / "scenarios" / "long_image.yaml"
    path.write_text("knowledge: hallway_door\nbeliefs:\n  ultrasonics: [1.0, 0.0, 0.0]\n"
                    "  bw_camera: [1.0, 0.0, 0.0]\n  color_camera: [1.0, 0.0, 0.0]\n"
                    f"world:\n  images: {{bw_camera: {LONG_NAME}.png}}\n"
                    f"  ranges: {{ultrasonics: {LONG_NAME}.csv}}\n", encoding="utf-8")
    with pytest.raises(SfxehError) as caught:
        load_scenario(path)
    messages = sorted((p.line, p.message.split(":")[0]) for p in caught.value.problems)
    assert messages == [(7, "image file for bw_camera is a name too long for the file system"),
                        (8, "range file for ultrasonics is a name too long for the file system")]


def test_an_integer_too_large_for_a_float_in_expect_is_a_mismatch_not_a_crash() -> None:
    from sfxeh.io.expectation import compare

    assert compare({"fused": {"support": 10 ** 400}}, {"fused": {"support": 1.0}}) == [
        f"fused.support: expected {10 ** 400}, got 1.0"]
    assert compare({"n": 10 ** 400}, {"n": 10 ** 400}) == []


@pytest.mark.parametrize("file, old, new, fragment", [
    ("recovery.yaml", "deadline: 2.0", f"deadline: {10 ** 400}", "outside [0, 3600]"),
    ("diagnostics.yaml", "function: ultrasonics:diagnostic", f"function: {LONG_NAME}:diagnostic",
     "cannot look for its module"),
])
def test_knowledge_values_that_crashed_the_loader_are_located_errors(
        workspace: Path, file: str, old: str, new: str, fragment: str) -> None:
    folder = workspace / "kb"
    target = folder / file
    original = target.read_text(encoding="utf-8")
    try:
        target.write_text(original.replace(old, new, 1), encoding="utf-8")
        kb, problems = check_knowledge(folder)
    finally:
        target.write_text(original, encoding="utf-8")
    assert kb is None
    (problem,) = [p for p in problems if p.severity == "error"]
    line = original[:original.index(old)].count("\n") + 1
    assert (problem.file, problem.line) == (str(target), line), str(problem)
    assert fragment in problem.message, str(problem)
