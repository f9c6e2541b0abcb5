"""Shared paths for the test suite."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if importlib.util.find_spec("sfxeh") is None:  # a clone run without installing the package
    sys.path.insert(0, str(REPO))
