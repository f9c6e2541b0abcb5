"""The package's layers: imports run one way, with no cycle, and ``import sfxeh`` stays cheap.

Every import in sfxeh/ is read with ast, function-level ones included (``if TYPE_CHECKING:``
blocks aside: annotations only), and resolved to the sfxeh module it loads.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import sfxeh

PACKAGE = Path(sfxeh.__file__).resolve().parent
REPO = PACKAGE.parent

#: The layers from the bottom up: a module may import its own layer and the layers below.
LAYERS = ("common", "fusion", "sensing", "knowledge", "handling", "io", "render", "running",
          "shell", "cli")
RANK = {layer: rank for rank, layer in enumerate(LAYERS)}
#: Modules that may sit loose in sfxeh/ (the issue of the layout allows at most 8).
LOOSE = {"sfxeh", "sfxeh.shell"}


def _modules() -> dict[str, Path]:
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _imports(name: str) -> list[tuple[int, str]]:
    """(line, sfxeh module) for every import ``name`` makes at run time."""
    tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
    base = name.split(".") if _is_package(name) else name.split(".")[:-1]
    out: list[tuple[int, str]] = []

    def resolve(module: str, names: list[str]) -> None:
        for alias in names:
            candidate = f"{module}.{alias}" if module else alias
            out.append((node.lineno, candidate if candidate in MODULES else module))

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "sfxeh")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parent = base[:len(base) - node.level + 1]
                module = ".".join(parent + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] == "sfxeh":
                resolve(module, [a.name for a in node.names])
        for child in ast.iter_child_nodes(node):
            visit(child)

    for node in ast.iter_child_nodes(tree):
        visit(node)
    return out


GRAPH = {name: _imports(name) for name in MODULES}


def layer_of(name: str) -> str:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else "sfxeh"


def test_every_module_sits_in_a_layer_and_few_are_loose() -> None:
    loose = {name for name in MODULES if name.count(".") == 1 and not _is_package(name)}
    assert loose <= LOOSE - {"sfxeh"}, f"modules loose in sfxeh/: {sorted(loose - LOOSE)}"
    assert len(loose) + 1 <= 8
    for name in MODULES:
        if name != "sfxeh":
            assert layer_of(name) in RANK, f"{name} is in no layer of {LAYERS}"


def test_every_subpackage_says_what_it_owns_and_may_import() -> None:
    for layer in LAYERS:
        name = f"sfxeh.{layer}"
        if name not in MODULES or not _is_package(name):
            continue
        doc = ast.get_docstring(ast.parse(MODULES[name].read_text(encoding="utf-8"))) or ""
        assert "May import" in doc and len(doc) > 200, f"{name}'s docstring"


def test_imports_run_one_way() -> None:
    wrong = []
    for name, imports in GRAPH.items():
        if name == "sfxeh":
            continue
        for line, target in imports:
            if target == "sfxeh":
                wrong.append(f"{MODULES[name]}:{line}: imports the package sfxeh itself")
            elif RANK[layer_of(target)] > RANK[layer_of(name)]:
                wrong.append(f"{MODULES[name]}:{line}: {layer_of(name)} imports {target}, "
                             f"a module of the higher layer {layer_of(target)}")
    assert not wrong, "\n".join(wrong)


def test_no_import_cycle() -> None:
    # Tarjan's strongly connected components over the module graph (a package's own
    # ``__init__`` importing its submodules is an edge like any other).
    edges = {n: sorted({t for _, t in GRAPH[n] if t in MODULES and t != n}) for n in MODULES}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in edges:
        if v not in index:
            strong(v)
    # A package importing a submodule that imports a sibling through the package is not a
    # cycle at run time only if nothing in it runs at import; the rule is simpler: none at all.
    assert not cycles, f"import cycles: {cycles}"


def test_the_layer_check_sees_a_violation_and_a_cycle() -> None:
    """The checks above can fail: an upward import and a cycle, made up, are caught."""
    global GRAPH
    saved = GRAPH
    try:
        GRAPH = dict(saved)
        GRAPH["sfxeh.common.errors"] = saved["sfxeh.common.errors"] + [(1, "sfxeh.running.process")]
        with pytest.raises(AssertionError, match="higher layer running"):
            test_imports_run_one_way()
        GRAPH = dict(saved)
        GRAPH["sfxeh.fusion.belief"] = saved["sfxeh.fusion.belief"] + [(1, "sfxeh.fusion.plan")]
        GRAPH["sfxeh.fusion.plan"] = saved["sfxeh.fusion.plan"] + [(1, "sfxeh.fusion.belief")]
        with pytest.raises(AssertionError, match="import cycles"):
            test_no_import_cycle()
    finally:
        GRAPH = saved


def _loaded_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint('\\n'.join(sys.modules))"],
                         capture_output=True, text=True, timeout=120, cwd=REPO, check=True)
    return set(out.stdout.split())


HEAVY = ("experta", "cv2", "matplotlib", "rosbags", "dask", "distributed")


def _heavy(modules: set[str]) -> set[str]:
    return {m for m in modules if m.split(".")[0] in HEAVY}


def test_import_sfxeh_loads_nothing_heavy() -> None:
    loaded = _loaded_after("import sfxeh")
    assert not _heavy(loaded)
    assert not {m for m in loaded if m.startswith("sfxeh.")} - {"sfxeh.common", "sfxeh.common.version"}
    # a name resolves on first use
    loaded = _loaded_after("import sfxeh\nsfxeh.Belief")
    assert "sfxeh.fusion.belief" in loaded and not _heavy(loaded)


@pytest.mark.parametrize("args", [["--help"], ["check", "hallway_door"], ["plan", "hallway_door"]])
def test_commands_that_handle_no_exception_do_not_import_experta(args: list[str]) -> None:
    code = ("import sys\nfrom sfxeh.cli import main\n"
            f"sys.argv = ['sfxeh'] + {args!r}\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\n"
            "assert 'experta' not in sys.modules, 'experta was imported'\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, cwd=REPO)
    assert done.returncode == 0, done.stderr


def test_old_module_paths_are_the_new_modules() -> None:
    import importlib

    for old, new in sfxeh.MOVED.items():
        assert importlib.import_module(old) is importlib.import_module(new), old
    from sfxeh.injection import CaseRunner
    from sfxeh.running.injection import CaseRunner as moved

    assert CaseRunner is moved
