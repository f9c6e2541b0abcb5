"""The ``sfxeh`` command line: the only place that prints, parses arguments or picks exit codes.

One module per command group, each registering its commands on the group :func:`main`
(:mod:`.app`): :mod:`.run` (``run``, ``demo``), :mod:`.workbench` (``check``, ``plan``, ``new``,
``try``), :mod:`.shell`, :mod:`.replay`, :mod:`.campaign` and :mod:`.cases`.  Each command parses
its options, calls the library (whose work a Python user can call the same way) and prints.

May import: every layer of sfxeh.
"""

from __future__ import annotations

from . import campaign, cases, replay, run, shell, workbench
from .app import EXIT_INPUT, EXIT_MISMATCH, EXIT_OK, exit_code_for, main

__all__ = ["EXIT_INPUT", "EXIT_MISMATCH", "EXIT_OK", "campaign", "cases", "exit_code_for", "main",
           "replay", "run", "shell", "workbench"]
