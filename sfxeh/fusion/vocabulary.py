"""The vocabulary every layer shares, defined once: the paper's words as types.

Each word is a :class:`~enum.StrEnum`, so a value compares equal to the string it stands for: the
JSON records, the knowledge-base files and experta's facts hold the plain string (the tuples of
allowed words elsewhere are of ``.value``s, which any YAML writer takes), and code that reads
them compares with the member (``status == Status.RECOVERED``), never with a literal.  A
test's identity is a record, :class:`TestName` (what kind of hypothesis it tests, and its target),
with one string form, ``challenge:<pre-condition>`` or ``diagnostic:<sensor>``; renderers read the
record's fields (or the JSON record's ``kind`` and ``target``), never split the string.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class FailureKind(StrEnum):
    """How SFX detects a sensing failure (section 4.1): per body of evidence, or in fusion."""

    MISSING_DATA = "missing_data"
    HIGH_UNCERTAINTY = "high_uncertainty"
    HIGH_CONFLICT = "high_conflict"


class CauseType(StrEnum):
    """What caused a sensing failure (assumption 1 of section 3.2)."""

    ENVIRONMENTAL_CHANGE = "environmental_change"
    SENSOR_MALFUNCTION = "sensor_malfunction"
    ERRANT_EXPECTATION = "errant_expectation"


class Scheme(StrEnum):
    """A recovery scheme (section 3.2.2): repair the plan, replace it, or alert the planner."""

    PRUNE = "prune"
    REPLACE = "replace"
    NEW_PLAN = "new_plan"
    ALERT_PLANNER = "alert_planner"


class Method(StrEnum):
    """Whose exception handler runs: the paper's SFX-EH exactly, or sfxeh's extensions."""

    SFXEH = "sfxeh"
    PAPER = "paper"


class Termination(StrEnum):
    """When test execution stops: at a confirmed environmental change (the paper's), or once
    every suspect is explained (sfxeh's)."""

    EXPLAIN_SUSPECTS = "explain_suspects"
    PAPER = "paper"


class Choice(StrEnum):
    """How a recovery scheme is chosen among a case's: the one predicted to keep the most
    certainty, or the first that applies (the paper's)."""

    CERTAINTY = "certainty"
    FIRST = "first"


class DataKind(StrEnum):
    """What a sensor sends (sensors.yaml ``data``): camera frames, range readings, one number
    per reading (a weight plate's load, a thermometer's temperature), or nothing the sensor
    modules read (a sensor whose belief is entered)."""

    IMAGE = "image"
    RANGES = "ranges"
    SCALAR = "scalar"
    NONE = "none"


class Status(StrEnum):
    """How one handling ended."""

    NO_FAILURE = "no_failure"
    RECOVERED = "recovered"
    REPLANNED = "replanned"
    PLANNER_ALERTED = "planner_alerted"


class Outcome(StrEnum):
    """What a test established.  The first four are what a sensor-module function may return;
    ``timeout`` is the boundary's (the call overran its budget), ``skipped`` the engine's (a
    diagnostic gated by a challenge that did not run)."""

    CONFIRMED = "confirmed"
    DENIED = "denied"
    INCONCLUSIVE = "inconclusive"
    ERROR = "error"
    TIMEOUT = "timeout"
    SKIPPED = "skipped"


#: The outcomes a sensor-module function may return itself.
FINDINGS = tuple(o.value for o in (Outcome.CONFIRMED, Outcome.DENIED, Outcome.INCONCLUSIVE,
                                   Outcome.ERROR))


class HypothesisKind(StrEnum):
    """What a candidate hypothesis (a test) is about: an environmental pre-condition, challenged,
    or a sensor, diagnosed."""

    ENVIRONMENT = "environment"
    DIAGNOSTIC = "diagnostic"


class NotRun(StrEnum):
    """Why a listed test was not run (renderers read these codes, never the reason's words)."""

    STOPPED_AT_CHANGE = "stopped_at_change"            # the paper's termination
    EVERY_SUSPECT_EXPLAINED = "every_suspect_explained"  # sfxeh's termination
    EXPLAINED = "explained"                            # a confirmed change explains the suspect
    DEADLINE = "deadline"                              # the handling deadline was reached
    UNFIT_CORROBORATOR = "unfit_corroborator"          # a corroborating sensor is not fit
    UNCHECKED_CORROBORATOR = "unchecked_corroborator"  # one that nothing can check


#: The prefix of a test's string form, per kind.
_PREFIX = {HypothesisKind.ENVIRONMENT: "challenge", HypothesisKind.DIAGNOSTIC: "diagnostic"}
_KIND_OF_PREFIX = {prefix: kind for kind, prefix in _PREFIX.items()}


@dataclass(frozen=True, order=True)
class TestName:
    """A test's identity: the challenge of a pre-condition, or the diagnostic of a sensor."""

    __test__ = False  # not a pytest test class, despite its name

    kind: HypothesisKind
    target: str

    @classmethod
    def challenge(cls, precondition: str) -> TestName:
        return cls(HypothesisKind.ENVIRONMENT, precondition)

    @classmethod
    def diagnostic(cls, sensor: str) -> TestName:
        return cls(HypothesisKind.DIAGNOSTIC, sensor)

    @classmethod
    def parse(cls, text: str) -> TestName:
        """The record of a string form, for names stored in files (a case library, a campaign's
        records); raises ValueError for anything else."""
        prefix, colon, target = str(text).partition(":")
        if not colon or not target or prefix not in _KIND_OF_PREFIX:
            raise ValueError(f"not a test name: {text!r} (challenge:<pre-condition> or "
                             "diagnostic:<sensor>)")
        return cls(_KIND_OF_PREFIX[prefix], target)

    @property
    def is_challenge(self) -> bool:
        return self.kind is HypothesisKind.ENVIRONMENT

    def __str__(self) -> str:
        return f"{_PREFIX[self.kind]}:{self.target}"


def challenge_name(precondition: str) -> str:
    """The string form of the challenge of ``precondition``."""
    return str(TestName.challenge(precondition))


def diagnostic_name(sensor: str) -> str:
    """The string form of the diagnostic of ``sensor``."""
    return str(TestName.diagnostic(sensor))


__all__ = ["FINDINGS", "CauseType", "Choice", "DataKind", "FailureKind", "HypothesisKind", "Method", "NotRun",
           "Outcome", "Scheme", "Status", "TestName", "Termination", "challenge_name",
           "diagnostic_name"]
