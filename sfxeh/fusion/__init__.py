"""SFX itself: the model of sensor fusion that the exception handler repairs.

Owns belief functions and Dempster's rule (:mod:`.belief`), sensing plans and their pure
repair operations (:mod:`.plan`), the sensing strategy (:mod:`.strategy`), the world the
sensors last saw (:mod:`.world`), SFX execution with failure detection (:mod:`.execution`) and
the vocabulary every layer shares (:mod:`.vocabulary`).

May import: :mod:`sfxeh.common`.
"""
