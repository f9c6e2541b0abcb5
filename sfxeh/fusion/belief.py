"""Belief on the binary frame {percept present, percept absent} and Dempster's rule of combination.

A body of evidence's belief is a mass function with three focal elements: ``support`` (mass on
{present}), ``against`` (mass on {absent}) and ``dontknow`` (mass on the whole frame).  Combining
any number of such functions has a closed form on this frame, which lets numpy do it in one pass:

    m({present}) ∝ Π(s_i + d_i) − Π d_i,   m({absent}) ∝ Π(a_i + d_i) − Π d_i,   m(Θ) ∝ Π d_i

and the normaliser ``1 − K`` is ``Π(s_i + d_i) + Π(a_i + d_i) − Π d_i``.  The products are taken as
sums of logarithms, so a thousand bodies neither underflow nor lose the conflict, and total conflict
(``K = 1``) comes out as an infinite weight of conflict instead of a division by zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from ..common.errors import BeliefError

#: Tolerance on ``support + against + dontknow == 1``.
SUM_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Belief:
    """A validated mass function (support, against, dontknow)."""

    support: float
    against: float
    dontknow: float

    def __post_init__(self) -> None:
        problem = _mass_problem(self.support, self.against, self.dontknow)
        if problem:
            raise BeliefError(
                f"belief ({self.support!r}, {self.against!r}, {self.dontknow!r}) is not a mass "
                f"function: {problem}"
            )

    @classmethod
    def of(cls, values: object, name: str = "belief") -> "Belief":
        """Build a belief from user input, naming the body of evidence in any error."""
        if isinstance(values, Belief):
            return values
        if isinstance(values, (str, bytes)) or not isinstance(values, (Sequence, np.ndarray)):
            raise BeliefError(
                f"belief for {name} must be three numbers [support, against, dontknow], "
                f"got {values!r}"
            )
        items = list(values)
        if len(items) != 3:
            raise BeliefError(
                f"belief for {name} must have 3 values [support, against, dontknow], "
                f"got {len(items)}: {items!r}"
            )
        for label, item in zip(("support", "against", "dontknow"), items):
            if isinstance(item, bool) or not isinstance(item, (int, float, np.floating, np.integer)):
                raise BeliefError(f"belief for {name}: {label} must be a number, got {item!r}")
        # Checked before float(): an integer too large for a float is out of range, not a crash.
        problem = _mass_problem(*items)
        if problem:
            raise BeliefError(f"belief for {name} {tuple(items)} is not a mass function: {problem}")
        return cls(*(float(item) for item in items))

    @classmethod
    def _combined(cls, support: float, against: float, dontknow: float) -> "Belief":
        """A belief as Dempster's rule leaves it: finite, non-negative and normalised by the
        construction in ``_from_logs``, so not checked again (a handling combines several times;
        the property tests check every combination independently)."""
        belief = object.__new__(cls)
        belief.__dict__.update(support=support, against=against, dontknow=dontknow)
        return belief

    @classmethod
    def vacuous(cls) -> "Belief":
        """Total ignorance, the identity of Dempster's rule."""
        return cls(0.0, 0.0, 1.0)

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.support, self.against, self.dontknow)

    def __str__(self) -> str:
        return f"(s={self.support:.2f}, a={self.against:.2f}, d={self.dontknow:.2f})"


def _mass_problem(support: float, against: float, dontknow: float) -> str:
    for label, value in (("support", support), ("against", against), ("dontknow", dontknow)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            return f"{label} must be a number, got {value!r}"
        if isinstance(value, (float, np.floating)) and not math.isfinite(value):
            return f"{label} is {value!r}, not a finite number"
        if value < 0.0 or value > 1.0:
            return f"{label} is {value!r}, outside [0, 1]"
    total = float(support) + float(against) + float(dontknow)
    if abs(total - 1.0) > SUM_TOLERANCE:
        return f"the three values sum to {round(total, 10)!r}, not 1"  # 0.9, not 0.8999999999999999
    return ""


@dataclass(frozen=True)
class Combination:
    """The result of Dempster's rule over some bodies of evidence.

    ``belief`` is ``None`` exactly when the bodies are in total conflict (``conflict == 1``).
    """

    belief: Belief | None
    conflict: float
    weight_of_conflict: float

    @property
    def total_conflict(self) -> bool:
        return self.belief is None


def combine(beliefs: Iterable[Belief]) -> Combination:
    """Dempster's rule for any number of beliefs (none gives the vacuous belief)."""
    given = beliefs if isinstance(beliefs, (list, tuple)) else list(beliefs)
    if not given:
        return Combination(Belief.vacuous(), 0.0, 0.0)
    if len(given) == 1:  # one body (the usual single-sensor one): nothing to combine
        return Combination(given[0], 0.0, 0.0)
    return combine_rows([b.as_tuple() for b in given])


#: Up to this many bodies the sums of logarithms are taken in Python: numpy's fixed cost per
#: call (about 13 µs for the five calls here) is more than a loop over a few rows costs, and a
#: handling combines three or more times (benchmarks/README.md, Dempster combination).
SMALL = 32


def _log(x: float) -> float:
    return math.log(x) if x > 0.0 else -math.inf


def combine_rows(rows: Sequence[tuple[float, float, float]]) -> Combination:
    """Dempster's rule over validated (support, against, dontknow) rows, any number of them."""
    if len(rows) > SMALL:
        return combine_array(np.asarray(rows, dtype=float))
    log_sd = math.fsum(_log(s + d) for s, _, d in rows)
    log_ad = math.fsum(_log(a + d) for _, a, d in rows)
    log_d = math.fsum(_log(d) for _, _, d in rows)
    return _from_logs(log_sd, log_ad, log_d)


def combine_array(masses: np.ndarray) -> Combination:
    """Dempster's rule over an ``(n, 3)`` array of validated (support, against, dontknow) rows."""
    s, a, d = masses[:, 0], masses[:, 1], masses[:, 2]
    with np.errstate(divide="ignore"):
        log_sd = float(np.sum(np.log(s + d)))
        log_ad = float(np.sum(np.log(a + d)))
        log_d = float(np.sum(np.log(d)))
    return _from_logs(log_sd, log_ad, log_d)


def _from_logs(log_sd: float, log_ad: float, log_d: float) -> Combination:
    """The combination from the sums of log(s + d), log(a + d) and log(d) over the bodies."""
    top = max(log_sd, log_ad)
    if top == -math.inf:
        return Combination(None, 1.0, math.inf)
    e_sd = math.exp(log_sd - top)
    e_ad = math.exp(log_ad - top)
    e_d = math.exp(log_d - top) if log_d > -math.inf else 0.0
    norm = e_sd + e_ad - e_d  # (1 - K) / exp(top)
    if norm <= 0.0:
        return Combination(None, 1.0, math.inf)
    weight = -(top + math.log(norm))
    weight = weight if weight > 0.0 else 0.0  # rounding can give -0.0 or -1e-17
    conflict = -math.expm1(-weight)
    support = max((e_sd - e_d) / norm, 0.0)
    against = max((e_ad - e_d) / norm, 0.0)
    dontknow = max(e_d / norm, 0.0)
    total = support + against + dontknow
    return Combination(
        Belief._combined(support / total, against / total, dontknow / total), conflict, weight
    )


def weight_of_conflict(conflict: float) -> float:
    """log(1 / (1 - K)); infinite for total conflict."""
    if conflict >= 1.0:
        return math.inf
    return -math.log1p(-conflict)


__all__ = ["Belief", "Combination", "combine", "combine_array", "combine_rows", "weight_of_conflict", "SUM_TOLERANCE"]
