"""``python -m sfxeh.cli``: the command line, as the ``sfxeh`` script runs it."""

from . import main

main()
