"""Loading a knowledge base: the six files read and validated, each by its own module, then
the checks across files, into the immutable model (``sfxeh.knowledge.model``)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from .. import sensing
from ..common.errors import KnowledgeError, PathError, Problem
from ..common.files import describe, described, is_directory
from ..common.resources import builtin_knowledge
from ..common.located import read_yaml

from .sensors import SensorsFile
from .preconditions import PreconditionsFile
from .diagnostics import DiagnosticsFile
from .hypotheses import HypothesesFile
from .recovery import RecoveryFile
from .strategy import StrategyFile
from .lints import CrossFileLints
from .model import FAULTS_FILE, FILES, KnowledgeBase, _frozen


def resolve_knowledge_path(name_or_path: str | Path, base: Path | None = None) -> Path:
    """A shipped knowledge base by name, or a folder (relative to ``base`` when given)."""
    text = str(name_or_path)
    candidate = Path(text)
    # os.path.isdir, not Path.is_dir: a name too long for the file system is "not a folder"
    # there, where Path.is_dir raises OSError.
    if base is not None and not candidate.is_absolute():
        relative = (base / candidate)
        if os.path.isdir(relative):
            return relative
    if os.path.isdir(candidate):
        return candidate
    try:
        shipped = builtin_knowledge(text) if "/" not in text and "\\" not in text else None
    except (OSError, ValueError):
        shipped = None
    if shipped is not None:
        return shipped
    return (base / candidate) if base is not None and not candidate.is_absolute() else candidate


def knowledge_folder_problem(name: str, path: Path) -> str | None:
    """Why ``path`` (resolved from ``name``) is no knowledge base folder, or None if it is one."""
    if is_directory(path):
        return None
    what, missing = described(path)
    if missing:
        return (f"knowledge base {name!r} not found (neither shipped with sfxeh nor a folder at "
                f"{path})")
    return f"knowledge base {name!r}: {path} is {what}, not a folder"


_cache: dict[tuple[Path, str], KnowledgeBase] = {}


def _fingerprint(root: Path, contents: dict[str, bytes | PathError]) -> str:
    """What the model depends on: the six files' contents (read once, for this and for the
    parse) and the sensor modules' timestamps."""
    digest = hashlib.sha256()
    for name in FILES:
        content = contents[name]  # bounded, regular files only: the loader reports what else
        digest.update(content if isinstance(content, bytes) else b"\0" + content.problem.encode())
        digest.update(b"\0" + name.encode())
    roots, problem = _sensor_roots(root)
    digest.update(f"\0{problem}".encode())
    try:
        for folder in roots:
            for module in sorted(folder.glob("*.py")):
                stat = module.stat()
                digest.update(f"{module}:{stat.st_mtime_ns}:{stat.st_size}".encode())
    except OSError as exc:  # a module name too long, a module that vanished meanwhile...
        digest.update(f"\0{exc}".encode())
    return digest.hexdigest()


def _sensor_roots(root: Path) -> tuple[tuple[Path, ...], str | None]:
    """The sensor-module roots, and what is wrong with the base's ``sensors`` if it is there
    but no folder (a link loop, a broken link, a file): then only the shipped root."""
    local = root / "sensors"
    if os.path.lexists(local) and not is_directory(local):
        shipped = sensing.builtin_sensor_root()
        roots = (shipped.resolve(),) if is_directory(shipped) else ()
        return roots, f"this is {describe(local)}, not a folder of sensor modules"
    return sensing.sensor_roots(root), None


def load_knowledge(path: str | Path) -> KnowledgeBase:
    """Load and validate a knowledge base; raise KnowledgeError listing every problem."""
    root = Path(path).resolve()
    contents = {name: read_yaml(root / name) for name in FILES} if os.path.isdir(root) else None
    key = (root, _fingerprint(root, contents) if contents is not None else "")
    cached = _cache.get(key)
    if cached is not None:
        return cached
    kb, problems = _Loader(root, contents).load()
    if kb is None:
        raise KnowledgeError(problems, str(path))
    _cache[key] = kb
    return kb


def check_knowledge(path: str | Path) -> tuple[KnowledgeBase | None, list[Problem]]:
    """Validate without raising: the model (None on any error) and every problem found.

    Problems come file by file (in the order of ``FILES``, then any other file), by line.
    """
    return _Loader(Path(path)).load()


class _Loader(SensorsFile, PreconditionsFile, DiagnosticsFile, HypothesesFile, RecoveryFile, StrategyFile, CrossFileLints):
    """The loader of one knowledge base: a mixin per file (their checks) and the checks across them."""

    def load(self) -> tuple[KnowledgeBase | None, list[Problem]]:
        if not is_directory(self.root):
            what, missing = described(self.root)
            self.problems.append(Problem(str(self.root), None, "knowledge base folder not found"
                                         if missing else
                                         f"is {what}, not a knowledge base folder"))
            return None, self.problems
        for name in sorted(p.name for p in self.root.glob("*.yaml")):
            if name not in FILES and name != FAULTS_FILE:  # faults.yaml: sfxeh.running.injection's
                self.warn(name, None, f"file is not part of a knowledge base (expected: "
                          f"{', '.join(FILES)})")
        for name in FILES:
            self.docs[name] = self.read(name)
        self.roots, problem = _sensor_roots(self.root)
        if problem is not None:
            self.error("sensors", None, problem)

        descriptions = self.load_descriptions()
        sensors = self.load_sensors(descriptions)
        preconditions = self.load_preconditions(sensors)
        diagnostics = self.load_diagnostics(sensors)
        hypotheses, termination, method = self.load_hypotheses()
        cases, max_rounds, deadline = self.load_recovery(sensors, preconditions, hypotheses)
        stale_after = self.load_staleness(sensors)
        interval, passes, proven_after = self.load_restore()
        rate, history = self.load_process()
        choose = self.load_choice()
        recovery_doc = self.doc("recovery.yaml")
        if method == "paper" and recovery_doc is not None and "choose" in recovery_doc:
            self.warn("recovery.yaml", recovery_doc.line_of("choose"),
                      f"choose {choose} does not apply under method paper (hypotheses.yaml), "
                      "which applies each case's first scheme as written")
        strategy, percept_label = self.load_strategy(descriptions, sensors, preconditions)
        self.undiagnosed(sensors, diagnostics)
        self.unchecked_uses(sensors, preconditions, diagnostics)
        self.without_data(sensors, preconditions, diagnostics)
        self.misread_data(sensors, diagnostics)
        self.self_corroboration(preconditions)
        plans_complete = strategy is not None and not any(
            p.severity == "error" and p.file == self.rel("strategy.yaml") for p in self.problems)
        self.unlike_backups(descriptions, sensors, strategy if plans_complete else None)
        self.unplanned_preconditions(sensors, preconditions,
                                     strategy if plans_complete else None)
        self.unusable_schemes(sensors, preconditions, strategy if plans_complete else None,
                              cases, method)
        self.declared_keys(sensors, preconditions, diagnostics)
        order = {name: index for index, name in enumerate(FILES)}
        self.problems.sort(key=lambda p: (order.get(Path(p.file).name, len(FILES)), p.file,
                                          p.line or 0))
        if self.errors() or strategy is None:
            if not self.errors():  # pragma: no cover - every path to None reports why
                self.error("strategy.yaml", None, "the sensing strategy could not be built")
            return None, self.problems
        kb = KnowledgeBase(
            name=self.root.name,
            root=self.root,
            descriptions=_frozen(descriptions),
            sensors=_frozen(sensors),
            preconditions=_frozen(preconditions),
            diagnostics=_frozen(diagnostics),
            hypotheses=_frozen(hypotheses),
            termination=termination,
            cases=tuple(cases),
            max_rounds=max_rounds,
            strategy=strategy,
            deadline=deadline,
            percept_label=percept_label,
            choose=choose,
            warnings=tuple(p for p in self.problems if p.severity == "warning"),
            method=method,
            rate=rate,
            history=history,
            stale_after=_frozen(stale_after),
            restore_interval=interval,
            restore_passes=passes,
            proven_after=proven_after,
        )
        return kb, self.problems
