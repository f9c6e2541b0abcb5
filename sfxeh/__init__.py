"""sfxeh: SFX-EH, exception handling for sensor fusion (Chavez & Murphy)."""

from __future__ import annotations

from .belief import Belief, Combination, combine
from .errors import (
    BeliefError,
    CaseLibraryError,
    InputError,
    KnowledgeError,
    PathError,
    PlanError,
    Problem,
    ScenarioError,
    SfxehError,
)
from .caselibrary import CaseLibrary
from .campaign import Campaign, CampaignSpec
from .execution import Execution, FailureReport, execute
from .handler import ExceptionHandler, Result
from .injection import CaseRunner
from .knowledge import KnowledgeBase, check_knowledge, load_knowledge
from .knowledge.faults import load_faults
from .process import CycleRecord, PerceptualProcess
from .rosbag import BagSource, LogProblem, read_diagnostics, write_diagnostics
from .plan import Body, SensingPlan, Thresholds, attach, prune_body, prune_sensor, replace_sensor
from .scenario import Scenario, load_replay_scenario, load_scenario
from .sensormodule import Finding, Injection, SensorQuery, accepts, required
from .strategy import Activation, SensingStrategy
from .stream import Sample, Source
from .trial import query_for
from .tally import Tally
from .world import World

__version__ = "0.1.0"

__all__ = [
    "Activation",
    "BagSource",
    "Belief",
    "BeliefError",
    "Body",
    "Campaign",
    "CampaignSpec",
    "CaseLibrary",
    "CaseLibraryError",
    "CaseRunner",
    "Combination",
    "CycleRecord",
    "ExceptionHandler",
    "Execution",
    "FailureReport",
    "Finding",
    "InputError",
    "Injection",
    "KnowledgeBase",
    "KnowledgeError",
    "LogProblem",
    "PathError",
    "PerceptualProcess",
    "PlanError",
    "Problem",
    "Result",
    "Sample",
    "Scenario",
    "ScenarioError",
    "SensingPlan",
    "SensingStrategy",
    "SensorQuery",
    "SfxehError",
    "Source",
    "Tally",
    "Thresholds",
    "World",
    "__version__",
    "accepts",
    "attach",
    "check_knowledge",
    "combine",
    "execute",
    "load_faults",
    "load_knowledge",
    "load_replay_scenario",
    "load_scenario",
    "prune_body",
    "prune_sensor",
    "query_for",
    "read_diagnostics",
    "replace_sensor",
    "required",
    "write_diagnostics",
]
