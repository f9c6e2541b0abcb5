"""The fact schemas of the exception-handling engine, in one place.

The EHKS frame (``sfxeh.handling.ehks``) is asserted as these facts; the rule sets (``sfxeh.handling.engine``) derive
the rest.  experta's cost is per fact operation and per Rete node a fact passes, and it joins by
nested loops, so facts carry what a rule needs in one pattern (multi-valued slots such as a body's
pre-conditions) rather than being joined with other facts, and rules bind whole facts.
"""

from __future__ import annotations

from .adapter import Fact, Field

# -- the EHKS ---------------------------------------------------------------------------------


class FailureStep(Fact):
    """EHKS slot *failure step*."""

    step = Field(str, mandatory=True)


class FailureKind(Fact):
    """EHKS slot *errors*: a kind of state failure that occurred."""

    kind = Field(str, mandatory=True)


class Error(Fact):
    """EHKS slot *errors*: a body's sensor that reported missing or uncertain data."""

    kind = Field(str, mandatory=True)
    sensor = Field(str, mandatory=True)


class BodyOfEvidence(Fact):
    """EHKS slot *bodies of evidence*: one sensor of the plan in force, with its data."""

    sensor = Field(str, mandatory=True)
    type = Field(str, mandatory=True)
    description = Field(str, mandatory=True)
    index = Field(int, mandatory=True)
    has_diagnostic = Field(bool, mandatory=True)
    status = Field(str, mandatory=True)        # "ok", or the failure its data showed
    #: the pre-conditions this sensor depends on, in the EHKS's order (a multi-valued slot, so
    #: that generating challenges for a suspect needs no join with the pre-condition facts:
    #: experta joins by nested loops, and Suspect x Dependency grew with the square of the plan)
    preconditions = Field(tuple, mandatory=True)
    #: the failure kinds of the errors that involve this body (every body for a fusion-step
    #: conflict; () for a body no error names): its hypotheses are those of its own kinds
    kinds = Field(tuple, mandatory=True)


class Precondition(Fact):
    """EHKS slot *environmental pre-conditions*: one pre-condition the plan's sensors share."""

    id = Field(str, mandatory=True)
    index = Field(int, mandatory=True)         # its place in the EHKS: the challenges' order
    attribute = Field(str, mandatory=True)
    sensors = Field(tuple, mandatory=True)     # the plan's sensors that depend on it
    uses = Field(tuple, mandatory=True)        # sensors its challenge uses actively


class ActiveUse(Fact):
    """A pre-condition's challenge uses ``sensor`` actively to corroborate."""

    precondition = Field(str, mandatory=True)
    sensor = Field(str, mandatory=True)
    index = Field(int, mandatory=True)
    has_diagnostic = Field(bool, mandatory=True)
    #: the sensor's on-board self-test outcome in the world ("pass", "fail"), "" without one
    selftest = Field(str, mandatory=True)


class PastTest(Fact):
    """EHKS slot *history*: a test already run in this exception (an earlier round)."""

    name = Field(str, mandatory=True)
    outcome = Field(str, mandatory=True)


# -- derived ------------------------------------------------------------------------------------


class Round(Fact):
    """Control: a round of generate-and-test has begun (1, and 2 after a return to step 1).

    The steps themselves need no control fact: each rule set has its own salience band
    (``sfxeh.handling.engine``), so a step's rules fire only once no rule of an earlier step can.
    """

    number = Field(int, mandatory=True)


class Suspect(Fact):
    """A suspect body of evidence, with what generating its hypotheses needs."""

    sensor = Field(str, mandatory=True)
    round = Field(int, mandatory=True)
    index = Field(int, mandatory=True)
    has_diagnostic = Field(bool, mandatory=True)
    preconditions = Field(tuple, mandatory=True)
    #: its pre-conditions that no earlier suspect of this exception depends on: the challenges
    #: it brings (suspects share pre-conditions, and a challenge is generated once)
    unchallenged = Field(tuple, mandatory=True)
    kinds = Field(tuple, mandatory=True)       # the failure kinds it is suspected under


class Hypothesis(Fact):
    """A candidate hypothesis with its test; ``rank`` orders the test list."""

    name = Field(str, mandatory=True)
    kind = Field(str, mandatory=True)          # "environment" or "diagnostic"
    target = Field(str, mandatory=True)        # the pre-condition or the sensor
    rank = Field(tuple, mandatory=True)
    why = Field(str, mandatory=True)
    gates = Field(str, default="")             # the challenge this diagnostic must pass before
    round = Field(int, mandatory=True)         # the generate-and-test round that generated it


class Planned(Fact):
    """A test of the ordered list that has no outcome yet (retracted once it has one)."""

    index = Field(int, mandatory=True)
    name = Field(str, mandatory=True)
    kind = Field(str, mandatory=True)          # "environment" or "diagnostic"
    target = Field(str, mandatory=True)


class Blocked(Fact):
    """The test ``name`` is not to run: it gets ``outcome`` for ``reason`` instead."""

    name = Field(str, mandatory=True)
    outcome = Field(str, mandatory=True)       # "skipped" or "inconclusive"
    sensors = Field(tuple, mandatory=True)     # the sensors its record names ((): the default)
    reason = Field(str, mandatory=True)
    code = Field(str, mandatory=True)          # why, as a code (``sfxeh.handling.engine.NOT_RUN``)
    by = Field(str, default="")                # the corroborating sensor that blocks it


class Tested(Fact):
    """Control: the test list of round ``round`` has ended (run through, or stopped)."""

    round = Field(int, mandatory=True)


#: Why a sensor whose diagnostic had this outcome is not fit to corroborate, in words: one source
#: for the engine's ``Faulty`` facts and the EHKS history's (a failed diagnostic of an earlier
#: handling round).
DIAGNOSTIC_FAILED = {"confirmed": "its diagnostic confirmed a malfunction",
                     "error": "its diagnostic ended in an error",
                     "timeout": "its diagnostic timed out"}


class Faulty(Fact):
    """A diagnostic confirmed, errored or timed out on ``sensor``, or its on-board self-test
    failed: not fit to corroborate."""

    sensor = Field(str, mandatory=True)
    reason = Field(str, mandatory=True)        # why, in words ("its diagnostic timed out")


class Explained(Fact):
    """A confirmed environmental change explains the suspect ``sensor``."""

    sensor = Field(str, mandatory=True)


class Cause(Fact):
    """A classified cause; ``key`` identifies it for recovery case selection."""

    key = Field(str, mandatory=True)
    type = Field(str, mandatory=True)
    precondition = Field(str, mandatory=True)  # "" when not an environmental change
    sensor = Field(str, mandatory=True)        # "" unless a malfunction (one fact per sensor)
    sensor_type = Field(str, mandatory=True)


class Chosen(Fact):
    """The recovery case chosen for a cause."""

    key = Field(str, mandatory=True)
    case = Field(int, mandatory=True)


class DeadlineReached(Fact):
    """The handling deadline passed: decide with what has been confirmed so far."""


__all__ = [
    "ActiveUse",
    "Blocked",
    "BodyOfEvidence",
    "Cause",
    "Chosen",
    "DeadlineReached",
    "Error",
    "Explained",
    "FailureKind",
    "FailureStep",
    "Faulty",
    "Hypothesis",
    "PastTest",
    "Planned",
    "Precondition",
    "Round",
    "Suspect",
    "Tested",
]
