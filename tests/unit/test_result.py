"""The result types have a module of their own, so that the imports run one way:
handler -> result -> report, never back (report names the result types for annotations only)."""

from __future__ import annotations

import ast
from pathlib import Path

import sfxeh

PACKAGE = Path(sfxeh.__file__).resolve().parent


def _runtime_imports(module: str) -> set[str]:
    """The sfxeh modules ``module`` imports when it runs (``if TYPE_CHECKING:`` left out),
    at the top level or inside functions."""
    tree = ast.parse((PACKAGE / f"{module}.py").read_text(encoding="utf-8"))
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            return
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
            found.add(node.module.split(".")[0])
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def test_regression_handler_and_report_do_not_import_each_other() -> None:
    assert "report" not in _runtime_imports("handler")
    assert "handler" not in _runtime_imports("report")
    assert not {"handler", "result"} & _runtime_imports("report")
    assert "result" in _runtime_imports("handler")


def test_the_handler_still_exports_the_result_types() -> None:
    from sfxeh import handler, result

    assert handler.Result is result.Result is sfxeh.Result
    assert handler.STATUSES == result.STATUSES
