"""The project's exception hierarchy.

Every error sfxeh raises on purpose is an :class:`SfxehError`; the CLI maps the classes to exit codes
in one place (``sfxeh.cli``), so library code never chooses an exit status.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input, located as precisely as the input allows."""

    file: str
    line: int | None
    message: str
    severity: str = "error"  # "error" or "warning"

    def location(self) -> str:
        return f"{self.file}:{self.line}" if self.line else self.file

    def __str__(self) -> str:
        return f"{self.location()}: {self.severity}: {self.message}"


class Problems:
    """The problems found in one file (or one input), collected with their lines."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.items: list[Problem] = []

    def add(self, line: int | None, message: str) -> None:
        self.items.append(Problem(self.label, line, message))


class SfxehError(Exception):
    """Base of every error sfxeh raises deliberately."""

    exit_code = 1


class InputError(SfxehError):
    """Input from a user (a scenario, beliefs, world data, a knowledge base) is invalid."""

    exit_code = 2


class PathError(InputError):
    """A path given as input or output is not what it must be (a FIFO, a device, a folder...)."""

    def __init__(self, path: str, problem: str, doing: str = "", missing: bool = False) -> None:
        self.path = path
        #: What is wrong, to follow the path: "is a FIFO (named pipe), not a regular file".
        self.problem = problem
        #: The path names nothing at all ("is not found"): callers decide on this, not the words.
        self.missing = missing
        #: ``doing`` is what could not be done: "cannot write output file" gives "cannot write
        #: output file 'x': it is a FIFO (named pipe)..."; without it, "x is a FIFO...".
        super().__init__(f"{doing} {path!r}: it {problem}" if doing else f"{path} {problem}")


class BeliefError(InputError):
    """A belief is not a mass function on the binary frame."""


class KnowledgeError(InputError):
    """A knowledge base failed validation; carries every problem found, not only the first."""

    def __init__(self, problems: Sequence[Problem], root: str = "") -> None:
        self.problems = tuple(problems)
        self.root = root
        errors = [p for p in self.problems if p.severity == "error"]
        head = f"knowledge base {root!r} is invalid" if root else "knowledge base is invalid"
        lines = "\n".join(str(p) for p in errors)
        super().__init__(f"{head} ({len(errors)} error(s)):\n{lines}")


class FaultModelError(KnowledgeError):
    """A knowledge base's fault model (faults.yaml, or ``--faults FILE``) failed validation."""

    def __init__(self, problems: Sequence[Problem], path: str = "") -> None:
        super().__init__(problems, path)
        errors = [p for p in self.problems if p.severity == "error"]
        lines = "\n".join(str(p) for p in errors)
        self.args = (f"fault model {path!r} is invalid ({len(errors)} error(s)):\n{lines}",)


class ScenarioError(InputError):
    """A scenario file is invalid (bad key, unknown sensor, missing data file...)."""

    def __init__(self, problems: Sequence[Problem]) -> None:
        self.problems = tuple(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class PlanError(SfxehError):
    """A repair operation was asked to do something the plan cannot support."""


class CaseLibraryError(SfxehError):
    """The case library file is unusable (corrupt, foreign, unwritable)."""
