"""SFX-EH proper: one failure report in, a classification, a recovery and resumed fusion out.

Owns the fact schemas (:mod:`.facts`), the experta adapter (:mod:`.adapter`) and the faster Rete network sfxeh's engine is built
from (:mod:`.fastrete`), the EHKS
(:mod:`.ehks`), the engine's generate-and-test rules (:mod:`.engine`), error recovery
(:mod:`.recovery`), the handler (:mod:`.handler`), its result (:mod:`.result`, and its JSON
record in :mod:`.record`) and the case library (:mod:`.caselibrary`).

May import: :mod:`sfxeh.common`, :mod:`sfxeh.fusion`, :mod:`sfxeh.sensing`,
:mod:`sfxeh.knowledge`.  Only :mod:`.adapter` imports experta; only :mod:`.engine` builds rules.
"""
