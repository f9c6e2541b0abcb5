"""A sensor-module function's promise that its answer depends on its query alone.

A perceptual process calls the same test again and again on the same data: a restore test
every interval while no new scan came, a diagnostic of the same suspect in the next cycle's
exception on the same frames.  When the function's author promises that its answer is a
function of its :class:`~sfxeh.sensing.contract.SensorQuery` alone (no clock, no random
numbers, no state kept between calls, no files or devices read), the process may answer such a
repeated call with the first call's answer instead of running it again
(:class:`sfxeh.sensing.cache.FindingsCache`).  The promise is the author's, in the module,
beside the function::

    from sfxeh.sensing.purity import inputs_only

    @inputs_only
    @accepts(params={"min_std": float})
    def diagnostic(query): ...

A function without it is always called.  Only its author can know (a diagnostic that reads a
device's status register does not depend on the query alone), so nothing here guesses: no
knowledge-base setting and no inspection of the code turns the cache on.
"""

from __future__ import annotations

from typing import Any, Callable, TypeVar

#: The attribute the promise sets on the function.
ATTRIBUTE = "__sfxeh_inputs_only__"

Function = TypeVar("Function", bound=Callable[..., Any])


def inputs_only(function: Function) -> Function:
    """Mark ``function`` as depending on its query alone (see the module); it is returned
    as it is, only marked."""
    try:
        setattr(function, ATTRIBUTE, True)
    except (AttributeError, TypeError):  # a builtin or a C function: nothing can be marked
        raise TypeError(f"@inputs_only: {function!r} cannot be marked (not a Python "
                        "function)") from None
    return function


def depends_on_inputs_only(function: object) -> bool:
    """Whether ``function``'s author marked it with :func:`inputs_only`."""
    try:
        return getattr(function, ATTRIBUTE, False) is True
    except Exception:  # a hostile __getattr__: no promise
        return False


__all__ = ["ATTRIBUTE", "depends_on_inputs_only", "inputs_only"]
