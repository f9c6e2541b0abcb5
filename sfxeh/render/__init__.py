"""Renderers: records in, text and pictures out.  They read fields, never parse text.

Owns the account of a handling (:mod:`.account`), the paper's transcript (:mod:`.transcript`),
pictures of plans (:mod:`.picture`), the replay timeline (:mod:`.timeline`) and campaign
scorecards (:mod:`.scorecard`).

May import: every layer below it (:mod:`sfxeh.common` to :mod:`sfxeh.io`); not the drivers of
:mod:`sfxeh.running` and not the command line.
"""
