"""The common floor: what every layer may use and that knows nothing of sensor fusion.

Owns the exception hierarchy (:mod:`.errors`), what a path is and bounded reads
(:mod:`.files`), atomic writes (:mod:`.atomic`), YAML read with the line of every value
(:mod:`.located`), where the shipped resources are (:mod:`.resources`) and JSON safety
(:mod:`.jsonsafe`).

May import: the standard library and PyYAML only.
"""
