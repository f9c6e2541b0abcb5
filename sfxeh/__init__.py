"""sfxeh: SFX-EH, exception handling for sensor fusion (Chavez & Murphy)."""

from __future__ import annotations

from .belief import Belief, Combination, combine
from .errors import (
    BeliefError,
    CaseLibraryError,
    InputError,
    KnowledgeError,
    PlanError,
    Problem,
    ScenarioError,
    SfxehError,
)
from .plan import Body, SensingPlan, Thresholds, attach, prune_body, prune_sensor
from .sensormodule import Finding, SensorQuery
from .strategy import Activation, SensingStrategy

__version__ = "0.1.0"

__all__ = [
    "Activation",
    "Belief",
    "BeliefError",
    "Body",
    "CaseLibraryError",
    "Combination",
    "Finding",
    "InputError",
    "KnowledgeError",
    "PlanError",
    "Problem",
    "ScenarioError",
    "SensingPlan",
    "SensingStrategy",
    "SensorQuery",
    "SfxehError",
    "Thresholds",
    "__version__",
    "attach",
    "combine",
    "prune_body",
    "prune_sensor",
]
