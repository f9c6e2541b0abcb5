"""The result types have a module of their own (the import direction is tests/unit/test_layers.py's)."""

from __future__ import annotations

import sfxeh

def test_the_handler_still_exports_the_result_types() -> None:
    from sfxeh.handling import handler, result

    assert handler.Result is result.Result is sfxeh.Result
    assert handler.STATUSES == result.STATUSES
