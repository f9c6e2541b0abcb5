"""Where the shipped knowledge bases, sensor modules and scenarios are.

In a wheel they travel inside the package as ``sfxeh/_data/``; in a clone or an editable install
they are the top-level folders beside ``sfxeh/``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent.parent  # sfxeh/, above common/


def builtin_root() -> Path:
    bundled = _PACKAGE / "_data"
    if bundled.is_dir():
        return bundled
    return _PACKAGE.parent


def knowledge_root() -> Path:
    return builtin_root() / "knowledge"


def scenarios_root() -> Path:
    return builtin_root() / "scenarios"


def builtin_knowledge(name: str) -> Path | None:
    """The shipped knowledge base called ``name``, if there is one."""
    path = knowledge_root() / name
    try:
        return path if path.is_dir() else None
    except (OSError, ValueError):  # a name too long for the file system, a NUL character
        return None


__all__ = ["builtin_knowledge", "builtin_root", "knowledge_root", "scenarios_root"]
