"""sfxeh.common.located: YAML read safely, with the line of every key and item (1-based)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from sfxeh.common import located as source
from sfxeh.common.located import Located, LocatedList, line_of, load_yaml, plain

DOC = """\
# a comment first
name: door            # line 2
sensors:              # line 3
  - id: ultrasonics   # line 4
    type: sonar       # line 5
  - id: bw_camera     # line 6
    type: bw_camera
flow: {a: 1, b: [x, y]}   # line 8

nested:               # line 10
  deeper:
    list:
      - one           # line 13
      -               # line 14: an empty item
      - three
"""


def load(tmp_path: Path, text: str, name: str = "doc.yaml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return load_yaml(path, name)


def test_lines_of_keys_and_items(tmp_path):
    data, problems = load(tmp_path, DOC)
    assert problems == []
    assert isinstance(data, Located)
    assert data.line == 2
    assert [data.line_of(k) for k in ("name", "sensors", "flow", "nested")] == [2, 3, 8, 10]
    sensors = data["sensors"]
    assert isinstance(sensors, LocatedList)
    assert sensors.line == 4
    assert [sensors.line_of(i) for i in range(2)] == [4, 6]
    assert sensors[0].line == 4 and sensors[0].line_of("type") == 5
    assert sensors[1].line_of("id") == 6
    items = data["nested"]["deeper"]["list"]
    assert [items.line_of(i) for i in range(3)] == [13, 14, 15]
    assert items[1] is None


def test_flow_collections_have_their_own_line(tmp_path):
    data, _ = load(tmp_path, DOC)
    flow = data["flow"]
    assert flow.line == 8 and flow.line_of("b") == 8
    assert flow["b"].line_of(1) == 8


def test_missing_keys_and_indexes_fall_back_to_the_container(tmp_path):
    data, _ = load(tmp_path, DOC)
    assert data["sensors"][0].line_of("label") == 4
    assert data["sensors"].line_of(5) == 4
    assert data["sensors"].line_of(-1) == 4
    assert line_of(data, "flow") == 8
    assert line_of(data["sensors"], 1) == 6
    assert line_of("a plain string", 0) is None


def test_values_are_plain_yaml_values(tmp_path):
    data, _ = load(tmp_path, "a: 1\nb: 2.5\nc: true\nd: null\ne: '07'\n1: int key\n")
    assert data == {"a": 1, "b": 2.5, "c": True, "d": None, "e": "07", "1": "int key"}


def test_duplicate_key_is_reported_with_both_lines(tmp_path):
    data, problems = load(tmp_path, "a: 1\nb:\n  c: 2\n  d: 3\n  c: 4\na: 5\n")
    assert [(p.file, p.line, p.message) for p in problems] == [
        ("doc.yaml", 5, "key 'c' is given twice (first on line 3)"),
        ("doc.yaml", 6, "key 'a' is given twice (first on line 1)"),
    ]
    assert all(p.severity == "error" for p in problems)
    assert data["a"] == 5  # the data is still returned; the caller decides


def test_duplicate_key_in_flow_mapping(tmp_path):
    _, problems = load(tmp_path, "x: {k: 1, k: 2}\n")
    assert [(p.line, p.message) for p in problems] == [
        (1, "key 'k' is given twice (first on line 1)")]


def test_merge_keys_may_be_overridden(tmp_path):
    text = "base: &base {type: sonar, data: ranges}\nleft:\n  <<: *base\n  type: laser\n"
    data, problems = load(tmp_path, text)
    assert problems == []
    assert dict(data["left"]) == {"type": "laser", "data": "ranges"}
    assert data["left"].line_of("type") == 4


def test_same_key_in_different_mappings_is_not_a_duplicate(tmp_path):
    _, problems = load(tmp_path, "- id: a\n- id: b\n")
    assert problems == []


@pytest.mark.parametrize("tag", [
    "!!python/object/apply:os.system ['touch {marker}']",
    "!!python/object/new:os.system ['touch {marker}']",
    "!!python/name:os.system",
    "!!python/module:os",
    "!!python/tuple [1, 2]",
])
def test_python_tags_are_refused(tmp_path, tag):
    marker = tmp_path / "RAN"
    data, problems = load(tmp_path, f"ok: 1\nbad: {tag.format(marker=marker)}\n")
    assert data is None
    (problem,) = problems
    assert problem.line == 2
    assert problem.message.startswith("YAML error: could not determine a constructor for the tag")
    assert "only plain YAML is accepted: no Python tags" in problem.message
    assert not marker.exists()


def test_unknown_local_tag_is_refused(tmp_path):
    data, problems = load(tmp_path, "a: !custom 3\n")
    assert data is None and problems[0].line == 1


@pytest.mark.parametrize("text,line,fragment", [
    ("a: 1\nb:\n  c: 2\n   d: 3\n", 4, "mapping values are not allowed here"),
    ("a:\n  - x\n - y\n", 3, "is the indentation right?"),
    ("a: 1\nb: [1, 2\nc: 3\n", 2, "flow sequence opened here is not closed"),
    ("a: {x: 1\n", 1, "flow mapping opened here is not closed"),
    ("a: 1\nb: 'text\n\n", 2, "quoted scalar opened here is not closed"),
    ("a: 1\n\tb: 2\n", 2, "found character '\\t' that cannot start any token"),
    ("a: 1\n---\nb: 2\n", 2, "but found another document"),
    ("a: *nowhere\n", 1, "found undefined alias 'nowhere'"),
    ("? [1, 2]\n: x\n", 1, "mapping key must be a scalar"),
])
def test_syntax_error_line(tmp_path, text, line, fragment):
    data, problems = load(tmp_path, text)
    assert data is None
    (problem,) = problems
    assert (problem.file, problem.line, problem.severity) == ("doc.yaml", line, "error")
    assert problem.message.startswith("YAML error: ")
    assert fragment in problem.message


def test_unclosed_bracket_also_names_where_it_was_noticed(tmp_path):
    _, problems = load(tmp_path, "a: [1, 2\nb: 3\n")
    assert problems[0].line == 1
    assert "on line 2" in problems[0].message


def test_missing_file(tmp_path):
    data, problems = load_yaml(tmp_path / "absent.yaml")
    assert data is None
    assert [(p.file, p.line, p.message) for p in problems] == [
        (str(tmp_path / "absent.yaml"), None, "file not found")]


def test_unreadable_file(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: caf\xe9\n".encode("latin-1"))
    data, problems = load_yaml(path, "latin1.yaml")
    assert data is None
    assert problems[0].message.startswith("cannot read:")


def test_empty_file_is_none_without_problems(tmp_path):
    assert load(tmp_path, "# only a comment\n") == (None, [])


def test_aliases_share_one_object(tmp_path):
    # A nest of aliases is not expanded into copies (no billion-laughs blow-up on load).
    text = "a: &a [1, 2]\nb: &b [*a, *a, *a]\nc: [*b, *b, *b]\n"
    data, problems = load(tmp_path, text)
    assert problems == []
    assert data["c"][0] is data["b"] and data["b"][0] is data["a"]


# -- every input bounded: what the file is, its size, its aliases -----------------------------------


def laughs(levels: int, width: int = 10, indent: str = "") -> str:
    """A 'billion laughs' mapping: ``width ** levels`` values from a few hundred bytes."""
    lines = [f"{indent}l0: &l0 [{', '.join(['lol'] * width)}]"]
    lines += [f"{indent}l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * width)}]"
              for i in range(1, levels + 1)]
    return "\n".join(lines) + "\n"


#: Loads a YAML file in a child with 1 GiB of address space and prints its problems: what the
#: loader did before the fix (block on a FIFO, fill memory from /dev/zero, expand a billion
#: laughs for 84 s) then fails the test by its timeout or its status, not the whole suite.
CHILD = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))
from pathlib import Path
from sfxeh.common.located import load_yaml
data, problems = load_yaml(Path(sys.argv[1]), "doc.yaml")
print("\\n".join(str(p) for p in problems))
"""


def load_in_child(path: Path) -> str:
    done = subprocess.run([sys.executable, "-c", CHILD, str(path)], capture_output=True,
                          text=True, timeout=30)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_regression_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "doc.yaml")
    assert load_in_child(tmp_path / "doc.yaml") == \
        "doc.yaml: error: file is a FIFO (named pipe), not a regular file\n"


def test_regression_a_link_to_a_device_is_refused_unread(tmp_path: Path) -> None:
    (tmp_path / "doc.yaml").symlink_to("/dev/zero")
    assert load_in_child(tmp_path / "doc.yaml") == \
        "doc.yaml: error: file is a character device, not a regular file\n"


@pytest.mark.parametrize("make, words", [
    (lambda p: p.mkdir(), "file is a directory, not a regular file"),
    (lambda p: p.symlink_to(p.parent / "gone.yaml"),
     "file is a broken symbolic link (to '{folder}/gone.yaml', which does not exist)"),
    (lambda p: p.symlink_to(p), "file is a symbolic link loop"),
], ids=["directory", "broken link", "link loop"])
def test_the_problem_says_what_the_path_is(tmp_path: Path, make: Any, words: str) -> None:
    make(tmp_path / "doc.yaml")
    _, problems = load_yaml(tmp_path / "doc.yaml", "doc.yaml")
    assert len(problems) == 1 and problems[0].message.startswith(
        words.format(folder=tmp_path)), problems


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(source, "MAX_BYTES", 1024)
    data, problems = load(tmp_path, "- 1\n" * 400)
    assert data is None
    assert [p.message for p in problems] == [
        "file is 1.6 KiB, more than the limit of 1.0 KiB"]
    assert load(tmp_path, "- 1\n" * 250)[1] == []


def test_regression_billion_laughs_are_refused_at_load(tmp_path: Path) -> None:
    path = tmp_path / "doc.yaml"
    path.write_text("laughs:\n" + laughs(9, indent="  "), encoding="utf-8")  # 10 ** 10 values
    assert load_in_child(path) == (
        "doc.yaml:7: error: YAML error: aliases expand this to more than 1,000,000 values "
        "(write the values out, or use fewer aliases)\n")


def test_aliases_within_the_limit_load_and_plain_copies_them_once(tmp_path: Path) -> None:
    data, problems = load(tmp_path, laughs(4))  # 10 ** 5 values: accepted
    assert problems == []
    copied = plain(data)
    assert copied["l4"][0] is copied["l3"] and copied["l3"][0] is copied["l2"]
    assert type(copied) is dict and type(copied["l4"]) is list
    assert json.loads(json.dumps(copied))["l1"] == [["lol"] * 10] * 10


def test_regression_a_missing_file_is_known_by_a_field_not_by_its_words(tmp_path: Path) -> None:
    """Callers once compared ``PathError.problem`` with "is not found": a reworded message would
    have turned every missing file into "file is not found".  ``missing`` is set only for a path
    that names nothing (a broken link or a folder is something else)."""
    from sfxeh.common.errors import PathError
    from sfxeh.common.files import read_input

    def error(path: Path) -> PathError:
        with pytest.raises(PathError) as caught:
            read_input(path, 1 << 20)
        return caught.value

    assert error(tmp_path / "absent.yaml").missing
    link = tmp_path / "link.yaml"
    link.symlink_to(tmp_path / "gone.yaml")
    assert not error(link).missing
    assert not error(tmp_path).missing
    assert load_yaml(tmp_path / "absent.yaml")[1][0].message == "file not found"
