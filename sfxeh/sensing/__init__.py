"""The one narrow boundary to the sensor modules in ``sensors/`` (other people's code).

Owns the contract a sensor module is written against (queries, findings, extractions,
injections), loading modules, checking what they return, calling them within budgets, and the
thread and process runners that isolate them.

May import: :mod:`sfxeh.common`, :mod:`sfxeh.fusion`.
"""

from __future__ import annotations

from .contract import (FINDINGS, Accepts, Extraction, ExtractorFunction, Finding, Injection, Key, NotWrittenYet, Reading, SensorFunction, SensorQuery, accepted, accepts, not_written_yet, ramp_belief, required, stub_note, unit_ramp)
from .loading import (UnresolvedReference, builtin_sensor_root, resolve, sensor_roots)
from .checking import (RESULTS, InvalidResult, checked, describe, from_fields)
from .calling import (Runner, call)
from .runners import (DEFAULT_ISOLATION, ISOLATIONS, ISOLATION_VARIABLE, isolation, new_runner, set_isolation)

__all__ = ["Accepts", "DEFAULT_ISOLATION", "Extraction", "ExtractorFunction", "FINDINGS", "Finding", "ISOLATIONS", "ISOLATION_VARIABLE", "Injection", "InvalidResult", "Key", "NotWrittenYet", "RESULTS", "Reading", "Runner", "SensorFunction", "SensorQuery", "UnresolvedReference", "accepted", "accepts", "builtin_sensor_root", "call", "checked", "describe", "from_fields", "isolation", "new_runner", "not_written_yet", "ramp_belief", "required", "resolve", "sensor_roots", "set_isolation", "stub_note", "unit_ramp"]

# The contract's types are named by this package, where sensor modules import them from
# (``from sfxeh.sensing import Finding, SensorQuery``): in signatures, errors and pickles.
for _type in (Extraction, Finding, Injection, Reading, SensorQuery):
    _type.__module__ = __name__
del _type
