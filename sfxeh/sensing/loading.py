"""Loading sensor modules: ``module:function`` references resolved in the sensor-module roots.

The module is a file ``module.py`` found in a sensor-module root: the knowledge base's own
``sensors/`` folder (``<knowledge base>/sensors/``, next to its YAML files) first, then the
project's ``sensors/``.  Nothing else resolves: no dotted paths, no packages, so a knowledge base
cannot make us import ``os`` or ``builtins``.  A module may import its siblings
(``from . import helper``); it is imported again when it or a sibling changes.
"""

from __future__ import annotations

import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import inspect
import os
import re
import sys
import threading
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Sequence


from .contract import SensorFunction

class UnresolvedReference(Exception):
    """A function reference does not resolve; the knowledge loader turns it into a Problem."""


_REFERENCE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):([A-Za-z_][A-Za-z0-9_]*)$")

_modules: dict[Path, ModuleType] = {}
#: Per package of sensor modules: the stamp of its folders when its modules were imported, and
#: its hash (what a worker-process request carries, :func:`module_stamp`).
_stamps: dict[str, Any] = {}
_stamp_hashes: dict[str, int] = {}
_lock = threading.RLock()  # re-entrant: a module's import of a shipped sibling loads that one

#: Every sensor module is imported as ``<package>.<stem>``, the package standing for its folder.
MODULE_PREFIX = "sfxeh_sensors_"


def builtin_sensor_root() -> Path:
    from ..common.resources import builtin_root

    return builtin_root() / "sensors"


def sensor_roots(knowledge_dir: Path) -> tuple[Path, ...]:
    """The sensor-module roots for a knowledge base: its own ``sensors/`` then the project's."""
    roots = []
    local = (knowledge_dir / "sensors").resolve()
    if local.is_dir():
        roots.append(local)
    builtin = builtin_sensor_root().resolve()
    if builtin not in roots and builtin.is_dir():
        roots.append(builtin)
    return tuple(roots)


# -- sensor modules as packages of their folder: ``from . import helper`` -----------------------


def _package_name(folder: Path) -> str:
    digest = hashlib.sha256(str(folder).encode("utf-8", "surrogateescape")).hexdigest()[:16]
    return f"{MODULE_PREFIX}{digest}"


def _package_folders(folder: Path) -> tuple[Path, ...]:
    """Where ``from . import NAME`` in a module of ``folder`` looks: the folder itself, then the
    project's ``sensors/`` (the order references resolve in; a local module shadows a shipped
    one).  A module of the project's ``sensors/`` sees only its own folder."""
    builtin = builtin_sensor_root().resolve()
    return (folder,) if folder == builtin or not builtin.is_dir() else (folder, builtin)


def _package(folder: Path) -> ModuleType:
    """The package standing for a folder of sensor modules (registered in ``sys.modules``).

    Its ``__path__`` is empty, so Python's own path finder finds nothing in it: only
    :class:`_SiblingFinder` answers for its submodules, and only with a ``NAME.py`` of its
    folders, never a subfolder, an extension module or anything on ``sys.path``."""
    name = _package_name(folder)
    package = sys.modules.get(name)
    if package is None or getattr(package, "_sfxeh_folders", None) is None:
        package = ModuleType(name, f"the sensor modules of {folder}")
        package.__path__ = []  # a package, searched by nobody but _SiblingFinder
        package.__package__ = name
        package._sfxeh_folders = _package_folders(folder)  # type: ignore[attr-defined]
        sys.modules[name] = package
    return package


def _stamp(folders: Sequence[Path]) -> tuple[tuple[str, int, int], ...]:
    """The ``*.py`` files of the folders with their times and sizes: a module is imported again
    when it or any sibling it may have imported changed on disk."""
    entries = []
    for folder in folders:
        try:
            with os.scandir(folder) as found:
                for entry in found:
                    if entry.name.endswith(".py"):
                        info = entry.stat()
                        entries.append((entry.path, info.st_mtime_ns, info.st_size))
        except OSError:
            entries.append((str(folder), -1, -1))
    return tuple(sorted(entries))


class _AliasLoader(importlib.abc.Loader):
    """Gives a shipped sibling imported from a knowledge base's module as that shipped module
    itself, not a second copy of it."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        return load_module(self.path)

    def exec_module(self, module: ModuleType) -> None:
        """Already run by :func:`load_module`."""


class _SiblingFinder(importlib.abc.MetaPathFinder):
    """Finds ``<package>.NAME`` for the packages of :func:`_package`: ``NAME.py`` in its folders."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if not fullname.startswith(MODULE_PREFIX) or "." not in fullname:
            return None
        package_name, _, stem = fullname.partition(".")
        package = sys.modules.get(package_name)
        folders = getattr(package, "_sfxeh_folders", None)
        if folders is None:
            return None
        if "." in stem or not stem.isidentifier():
            raise ImportError(f"sensor modules import only sibling modules (from . import "
                              f"NAME), not {stem!r}", name=fullname)
        for folder in folders:
            candidate = folder / f"{stem}.py"
            if candidate.is_file():
                if folder != folders[0]:  # a shipped module: the one the project's package holds
                    return importlib.util.spec_from_loader(fullname, _AliasLoader(candidate))
                return importlib.util.spec_from_file_location(fullname, candidate)
        raise ImportError(f"no sensor module {stem}.py in {', '.join(map(str, folders))} (a "
                          "sensor module imports only its siblings there: from . import NAME)",
                          name=fullname)


_finder = _SiblingFinder()
if not any(isinstance(f, _SiblingFinder) for f in sys.meta_path):
    sys.meta_path.insert(0, _finder)


def load_module(path: Path) -> ModuleType:
    """Import a sensor module from its file as ``<package of its folder>.<stem>``, so that it can
    import its siblings (``from . import helper``); imported again when it or a sibling changes
    on disk (each file is then run again, helpers included)."""
    path = Path(path)
    folder = path.parent
    with _lock:
        package = _package(folder)
        prefix = package.__name__ + "."
        stamp = _stamp(package._sfxeh_folders)  # type: ignore[attr-defined]
        if _stamps.get(package.__name__) != stamp:  # a module of it changed: all run again
            for name in [n for n in sys.modules if n.startswith(prefix)]:
                del sys.modules[name]
            for known in [p for p in _modules if p.parent == folder]:
                del _modules[known]
            _stamps[package.__name__] = stamp
            _stamp_hashes[package.__name__] = hash(stamp)
        cached = _modules.get(path)
        if cached is not None:
            return cached
        name = prefix + path.stem
        try:
            module = importlib.import_module(name)
        except (Exception, SystemExit) as exc:  # a module calling sys.exit() must not stop us
            sys.modules.pop(name, None)
            raise UnresolvedReference(
                f"sensor module {path} failed to import: {type(exc).__name__}: {exc}"
            ) from exc
        _modules[path] = module
        return module


_NO_STAMP = hash(None)


def module_stamp(module: ModuleType) -> Any:
    """The stamp of the folders a sensor module was imported from (it changes when the module or
    a sibling changes on disk); a worker process keys what it has loaded by it."""
    # short: it travels with every request; hashed once per import, not per request
    return _stamp_hashes.get(module.__package__ or "", _NO_STAMP)


def resolve(reference: object, roots: Sequence[Path], expected: type | None = None
            ) -> SensorFunction:
    """The function a ``module:function`` reference names, checked for the one-argument signature
    and, when ``expected`` is given and the function annotates its return type with one of the
    two result classes (``Finding``, ``Extraction``), for returning the right one: an extractor
    named where a diagnostic belongs would otherwise only show as an error at run time."""
    if not isinstance(reference, str):
        raise UnresolvedReference(f"function reference must be a string 'module:function', got {reference!r}")
    match = _REFERENCE.match(reference)
    if not match:
        raise UnresolvedReference(
            f"function reference {reference!r} is not 'module:function' naming a module in a "
            "sensor-module root (dotted paths and packages are not allowed)"
        )
    module_name, function_name = match.groups()
    if function_name.startswith("_"):
        raise UnresolvedReference(
            f"function reference {reference!r} names a private helper; only public functions "
            "of a sensor module can be referenced")
    for root in roots:
        path = root / f"{module_name}.py"
        if path.is_file():
            break
    else:
        where = ", ".join(str(r) for r in roots) or "(no sensor-module root)"
        raise UnresolvedReference(
            f"function reference {reference!r}: no sensor module {module_name}.py in {where}"
        )
    module = load_module(path.resolve())
    function = getattr(module, function_name, None)
    if function is None or not inspect.isfunction(function) or function.__module__ != module.__name__:
        raise UnresolvedReference(
            f"function reference {reference!r}: {path} defines no function {function_name!r}"
        )
    try:
        signature = inspect.signature(function)
        signature.bind(object())
    except TypeError:
        raise UnresolvedReference(
            f"function reference {reference!r}: {function_name}{inspect.signature(function)} must "
            "take exactly one argument (a SensorQuery)"
        ) from None
    if expected is not None:
        declared = _declared_result(function)
        if declared is not None and declared != expected.__name__:
            role = {"Extraction": "a feature extractor", "Injection": "a fault injector"}.get(
                expected.__name__, "a test")
            raise UnresolvedReference(
                f"function reference {reference!r}: {function_name} is declared to return "
                f"{declared}, but {role} must return a{'n' if expected.__name__[0] in 'AEIOU' else ''} "
                f"{expected.__name__}")
    return function


def _declared_result(function: Callable[..., Any]) -> str | None:
    """``"Finding"`` or ``"Extraction"`` if that is the function's return annotation, else None
    (the annotation is read as written, not evaluated: a module may postpone annotations)."""
    annotation = getattr(function, "__annotations__", {}).get("return")
    name = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", None)
    if not isinstance(name, str):
        return None
    name = name.rsplit(".", 1)[-1].strip()
    return name if name in ("Finding", "Extraction", "Injection") else None
