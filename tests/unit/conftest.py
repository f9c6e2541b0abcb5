"""A stand-in for ``sfxeh.stream`` (the perceptual process's Sample), used only until the real
module is on main: the rosbag tests then run against the real one unchanged."""

from __future__ import annotations

import importlib.util
import sys
import types
from dataclasses import dataclass
from typing import Any, Iterable

if importlib.util.find_spec("sfxeh.stream") is None:

    @dataclass(frozen=True)
    class Sample:
        stamp: float
        sensor: str
        kind: str
        data: Any

    _stream = types.ModuleType("sfxeh.stream")
    _stream.Sample = Sample  # type: ignore[attr-defined]
    _stream.Source = Iterable[Sample]  # type: ignore[attr-defined]
    sys.modules["sfxeh.stream"] = _stream
