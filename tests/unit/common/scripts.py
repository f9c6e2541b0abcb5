"""The repository's scripts (benchmarks/, docs/, scenarios/data/) as modules, for the tests that
check them: loaded by path under a name of the test's own, and registered in ``sys.modules``
(dataclasses and pickling look a module up there)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

REPO = Path(__file__).resolve().parents[3]


def script(relative: str, name: str) -> ModuleType:
    """The script at ``REPO / relative``, loaded once as the module ``name``."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, REPO / relative)
    assert spec is not None and spec.loader is not None, relative
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
