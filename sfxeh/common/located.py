"""YAML read safely, with the line of every key and item, so errors can say ``file:line``.

Only YAML's safe tags are accepted (no ``!!python/...``: loading a knowledge base or a scenario must
not run code), and a key given twice in one mapping is reported instead of silently overriding.

Every input is bounded before it is built: only regular files of at most :data:`MAX_BYTES` are
read (:func:`sfxeh.common.files.read_input`), nesting stops at :data:`MAX_DEPTH`, and a document whose
aliases would expand it beyond :data:`MAX_VALUES` values (a "billion laughs") is refused, so that
whatever later copies or walks the values (the JSON result, a test's parameters) stays bounded.
"""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import yaml

from .errors import PathError, Problem
from .files import read_input


class Located(dict):  # type: ignore[type-arg]
    """A mapping that remembers the line of itself and of each key (1-based)."""

    line: int = 0
    key_lines: dict[str, int]

    def line_of(self, key: str) -> int:
        return self.key_lines.get(key, self.line)


class LocatedList(list):  # type: ignore[type-arg]
    """A sequence that remembers the line of itself and of each item."""

    line: int = 0
    item_lines: list[int]

    def line_of(self, index: int) -> int:
        return self.item_lines[index] if 0 <= index < len(self.item_lines) else self.line


class _Loader(yaml.SafeLoader):
    """SafeLoader building Located containers and recording duplicate keys."""

    #: (key, line, line of the earlier occurrence) for every key given twice in one mapping.
    duplicates: list[tuple[str, int, int]]

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        # PyYAML's safe constructors fail with plain exceptions on some explicitly tagged scalars
        # (``!!int`` with no value is an IndexError, ``!!bool x`` a KeyError): make them YAML
        # errors at the node's line.
        try:
            return super().construct_object(node, deep=deep)
        except yaml.YAMLError:
            raise
        except (ValueError, TypeError, KeyError, IndexError, AttributeError, OverflowError):
            tag = node.tag.replace("tag:yaml.org,2002:", "!!")
            raise yaml.constructor.ConstructorError(
                None, None, f"{node.value!r} is not a valid {tag} value", node.start_mark,
            ) from None


#: Deeper nesting than this is refused before it is built (nothing we read nests beyond ~6).
MAX_DEPTH = 64
#: A larger scenario or knowledge-base file is refused unread (the shipped ones are < 10 KiB).
MAX_BYTES = 16 << 20
#: Values (scalars and containers) a document may hold with its aliases expanded.
MAX_VALUES = 1_000_000


def _expanded_size(root: yaml.Node, limit: int) -> tuple[int, yaml.Node]:
    """How many values the document holds with its aliases expanded, counting each shared node
    once per use, and the node where the count passed ``limit`` (the count stops there).

    Only for acyclic node graphs (:func:`_too_deep` refuses cycles first)."""
    sizes: dict[int, int] = {}
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        if id(node) in sizes:
            continue
        if isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        elif isinstance(node, yaml.MappingNode):
            children = [child for pair in node.value for child in pair]
        else:
            sizes[id(node)] = 1
            continue
        if children_done:
            sizes[id(node)] = total = 1 + sum(sizes[id(child)] for child in children)
            if total > limit:
                return total, node
        else:
            stack.append((node, True))
            stack.extend((child, False) for child in children if id(child) not in sizes)
    return sizes[id(root)], root


def _too_deep(root: yaml.Node) -> yaml.Node | None:
    """The first node nested deeper than MAX_DEPTH, if any (aliases followed, cycles bounded)."""
    deepest: dict[int, int] = {}
    stack: list[tuple[yaml.Node, int]] = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            return node
        if deepest.get(id(node), 0) >= depth:
            continue
        deepest[id(node)] = depth
        if isinstance(node, yaml.SequenceNode):
            stack.extend((child, depth + 1) for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                stack.extend(((key, depth + 1), (value, depth + 1)))
    return None


def _construct_mapping(loader: _Loader, node: yaml.MappingNode) -> Located:
    result = Located()
    result.line = node.start_mark.line + 1
    result.key_lines = {}
    # Keys brought in by a merge (``<<: *base``) may be overridden by the mapping's own keys; only
    # a key written twice in the mapping itself is a duplicate.
    own = {id(key_node) for key_node, _ in node.value if key_node.tag != "tag:yaml.org,2002:merge"}
    written: set[str] = set()
    loader.flatten_mapping(node)
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if not isinstance(key, (str, int, float, bool)):
            raise yaml.constructor.ConstructorError(
                None, None, f"mapping key must be a scalar, got {type(key).__name__}",
                key_node.start_mark,
            )
        key = str(key)
        line = key_node.start_mark.line + 1
        if id(key_node) in own:
            if key in written:
                loader.duplicates.append((key, line, result.key_lines[key]))
            written.add(key)
        result[key] = loader.construct_object(value_node, deep=True)
        result.key_lines[key] = line
    return result


def _construct_sequence(loader: _Loader, node: yaml.SequenceNode) -> LocatedList:
    result = LocatedList(loader.construct_object(child, deep=True) for child in node.value)
    result.line = node.start_mark.line + 1
    result.item_lines = [child.start_mark.line + 1 for child in node.value]
    return result


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def load_yaml(path: Path, label: str | None = None) -> tuple[Any, list[Problem]]:
    """Parse one YAML file; problems (syntax, unsafe tags, duplicate keys) come back as a list."""
    return parse_yaml(read_yaml(path), label or str(path))


def read_yaml(path: Path) -> bytes | PathError:
    """The bytes of a YAML input (bounded, regular files only), or why it cannot be read: for a
    caller that uses the bytes for more than parsing (the knowledge base's cache fingerprint)."""
    try:
        return read_input(path, MAX_BYTES)
    except PathError as exc:
        return exc


def parse_yaml(content: bytes | PathError, label: str) -> tuple[Any, list[Problem]]:
    """:func:`load_yaml` on what :func:`read_yaml` gave."""
    if isinstance(content, PathError):
        what = "file not found" if content.missing else f"file {content.problem}"
        return None, [Problem(label, None, what)]
    try:
        text = content.decode("utf-8")
    except UnicodeDecodeError as exc:
        return None, [Problem(label, None, f"cannot read: {exc}")]
    try:
        # The reader checks the whole text for unprintable characters as it is constructed.
        loader = _Loader(text)
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, max(exc.position, 0)) + 1
        return None, [Problem(label, line, f"YAML error: unprintable character "
                                           f"U+{exc.character:04X} is not allowed in YAML")]
    loader.duplicates = []
    try:
        node = loader.get_single_node()
        deep = _too_deep(node) if node is not None else None
        if deep is not None:
            return None, [Problem(label, deep.start_mark.line + 1,
                                  f"YAML error: nested more than {MAX_DEPTH} levels deep")]
        size, where = _expanded_size(node, MAX_VALUES) if node is not None else (0, None)
        if size > MAX_VALUES and where is not None:
            return None, [Problem(label, where.start_mark.line + 1,
                                  f"YAML error: aliases expand this to more than {MAX_VALUES:,} "
                                  "values (write the values out, or use fewer aliases)")]
        data = loader.construct_document(node) if node is not None else None
    except RecursionError:
        return None, [Problem(label, None, "YAML error: nested too deeply")]
    except yaml.MarkedYAMLError as exc:
        line, what = _syntax_error(exc)
        return None, [Problem(label, line, f"YAML error: {what}")]
    except yaml.YAMLError as exc:
        return None, [Problem(label, None, f"YAML error: {exc}")]
    finally:
        loader.dispose()
    problems = [Problem(label, line, f"key {key!r} is given twice (first on line {first})")
                for key, line, first in loader.duplicates]
    return data, problems


#: Contexts that start where something was opened and never closed: the opening line is the one
#: to fix, so it is the line reported.
_OPENED = ("while parsing a flow", "while scanning a quoted scalar",
           "while scanning a double-quoted", "while scanning a single-quoted")


def _syntax_error(exc: yaml.MarkedYAMLError) -> tuple[int | None, str]:
    """The line to report and what is wrong, from PyYAML's problem and context marks."""
    problem = exc.problem_mark
    context = exc.context_mark
    what = exc.problem or str(exc)
    if isinstance(exc, yaml.constructor.ConstructorError) and "tag" in what:
        what = f"{what} (only plain YAML is accepted: no Python tags)"
    if context is not None and exc.context and exc.context.startswith(_OPENED):
        opened = exc.context[len("while "):].replace("parsing ", "").replace("scanning ", "")
        noticed = f" on line {problem.line + 1}" if problem is not None else ""
        return context.line + 1, f"{what}{noticed} ({opened} opened here is not closed)"
    if "expected <block end>" in what:
        what = f"{what} (is the indentation right?)"
    mark = problem or context
    return (mark.line + 1 if mark else None), what


def plain(value: Any, frozen: bool = False, memo: dict[int, Any] | None = None) -> Any:
    """Located containers (and any mappings and sequences) as plain dicts and lists, or, when
    ``frozen``, as read-only mappings and tuples (for the immutable knowledge-base model).

    A container shared through YAML aliases is copied once and shared in the copy, so copying
    costs what the file holds, not what its aliases expand to.
    """
    if not isinstance(value, (Mapping, list, tuple)) or isinstance(value, str):
        return value
    memo = {} if memo is None else memo
    done = memo.get(id(value))
    if done is not None:
        return done
    if isinstance(value, Mapping):
        items = {str(k): plain(v, frozen, memo) for k, v in value.items()}
        out: Any = MappingProxyType(items) if frozen else items
    else:
        out = (tuple if frozen else list)(plain(v, frozen, memo) for v in value)
    memo[id(value)] = out
    return out


def line_of(container: Any, key: Any) -> int | None:
    """The line of ``container[key]`` if the container knows it."""
    if isinstance(container, Located):
        return container.line_of(str(key))
    if isinstance(container, LocatedList) and isinstance(key, int):
        return container.line_of(key)
    return getattr(container, "line", None)


__all__ = ["Located", "LocatedList", "MAX_BYTES", "MAX_VALUES", "line_of", "load_yaml", "plain"]
