"""A threshold sweep: one knowledge-base number set to each of several values, a variant of the
knowledge base per value, so that a campaign can measure accuracy and false alarms per value.

The key (``--sweep KEY=V1,V2,...``) is a dotted path that starts at a top-level key of one of
the knowledge base's files and walks down its mappings by key and its lists by an item's
``id`` (or a position, from 0), to a number:

* ``preconditions.light_intensity.expected.bw_camera.min`` -- the b&w camera's minimum mean
  pixel value (preconditions.yaml);
* ``thresholds.high_conflict`` -- the sensing strategy's conflict threshold (strategy.yaml);
* ``diagnostics.ultrasonics.params.max_stuck`` -- a diagnostic's parameter, if it has one.

A variant is a copy of the knowledge-base folder in which only that number's text is replaced
(the rest of the file, comments and all, is left as it is), loaded and validated like any
knowledge base before a case runs.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..common.errors import InputError, KnowledgeError
from ..knowledge.model import FILES


@dataclass(frozen=True)
class Sweep:
    key: str
    values: tuple[str, ...]

    @property
    def text(self) -> str:
        return f"{self.key}={','.join(self.values)}"


def _number(text: str) -> int | float | None:
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return None
    return value if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def parse(text: str) -> Sweep:
    """``KEY=V1,V2,...``; InputError saying what is wrong."""
    key, sep, rest = text.partition("=")
    key = key.strip()
    values = tuple(v.strip() for v in rest.split(",")) if rest.strip() else ()
    if not sep or not key or not values or any(not v for v in values):
        raise InputError(f"--sweep {text!r}: give KEY=V1,V2,... (for example --sweep "
                         "preconditions.light_intensity.expected.bw_camera.min=90,110,130)")
    if any(not part for part in key.split(".")):
        raise InputError(f"--sweep {text!r}: KEY {key!r} has an empty part")
    for value in values:
        if _number(value) is None:
            raise InputError(f"--sweep {text!r}: value {value!r} is not a number")
    if len(set(values)) != len(values):
        raise InputError(f"--sweep {text!r}: a value is given twice")
    return Sweep(key, values)


def _find(root: Path, key: str) -> tuple[Path, Any]:
    """The file and YAML node the key names (InputError naming the first part not found)."""
    parts = key.split(".")
    matches = []
    for name in FILES:
        path = root / name
        if not path.is_file():
            continue
        node = yaml.compose(path.read_text("utf-8"))
        if isinstance(node, yaml.MappingNode) and any(k.value == parts[0] for k, _ in node.value):
            matches.append((path, node))
    if not matches:
        raise InputError(f"--sweep {key}: no file of knowledge base {root.name} has a top-level "
                         f"key {parts[0]!r}")
    path, node = matches[0]
    walked: list[str] = []
    for part in parts:
        child = None
        if isinstance(node, yaml.MappingNode):
            child = next((v for k, v in node.value if k.value == part), None)
        elif isinstance(node, yaml.SequenceNode):
            for item in node.value:
                if isinstance(item, yaml.MappingNode) and any(
                        k.value == "id" and v.value == part for k, v in item.value):
                    child = item
                    break
            if child is None and part.isdigit() and int(part) < len(node.value):
                child = node.value[int(part)]
        if child is None:
            where = ".".join(walked) or "the top level"
            raise InputError(f"--sweep {key}: {path.name}:{node.start_mark.line + 1}: "
                             f"{where} has no {part!r}")
        walked.append(part)
        node = child
    if not isinstance(node, yaml.ScalarNode) or _number(node.value) is None:
        raise InputError(f"--sweep {key}: {path.name}:{node.start_mark.line + 1}: the value "
                         f"there is not a number")
    return path, node


def current(root: Path, key: str) -> str:
    """The key's value in the knowledge base at ``root``, as written."""
    return str(_find(root, key)[1].value)


def variant(root: Path, sweep: Sweep, value: str, folder: Path) -> Path:
    """A copy of the knowledge base at ``root`` in ``folder`` (kept if it is there already)
    with the key set to ``value``; validated.  The copy's path."""
    from ..knowledge import load_knowledge

    target = folder / root.name
    if not target.exists():
        source, node = _find(root, sweep.key)
        folder.mkdir(parents=True, exist_ok=True)
        partial = folder / f".{root.name}.partial"
        shutil.rmtree(partial, ignore_errors=True)
        shutil.copytree(root, partial, ignore=shutil.ignore_patterns("__pycache__"))
        text = source.read_text("utf-8")
        edited = text[:node.start_mark.index] + value + text[node.end_mark.index:]
        (partial / source.name).write_text(edited, "utf-8")
        partial.rename(target)
    try:
        load_knowledge(target)
    except KnowledgeError as error:
        raise InputError(f"--sweep {sweep.key}={value}: the knowledge base with this value is "
                         f"invalid: {error}") from None
    return target


__all__ = ["Sweep", "current", "parse", "variant"]
