"""The one narrow boundary to the sensor modules in ``sensors/`` (other people's code).

Owns the contract a sensor module is written against (queries, findings, extractions,
injections), loading modules, checking what they return, calling them within budgets, and the
thread and process runners that isolate them.

May import: :mod:`sfxeh.common`, :mod:`sfxeh.fusion`.
"""
