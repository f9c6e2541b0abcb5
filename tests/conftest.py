"""Shared paths for the test suite."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if importlib.util.find_spec("sfxeh") is None:  # a clone run without installing the package
    sys.path.insert(0, str(REPO))

# tests/unit mirrors the package, one folder per layer; a test module shares its helpers by
# module name (``from test_knowledge import copy_kb``), and campaign worker processes import
# ``campaign_fakes`` by name, so every folder of tests/unit is importable from any of them.
for _folder in sorted((REPO / "tests" / "unit").iterdir()):
    if _folder.is_dir() and not _folder.name.startswith((".", "_")) and str(_folder) not in sys.path:
        sys.path.append(str(_folder))
