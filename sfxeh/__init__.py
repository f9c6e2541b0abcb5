"""sfxeh: SFX-EH, exception handling for sensor fusion (Chavez & Murphy).

The package is layered; each subpackage's docstring says what it owns and what it may import,
and ``tests/unit/test_layers.py`` enforces the direction:

======================  ==========================================================================
``sfxeh.common``        errors, files and atomic writes, located YAML values, resources, JSON safety
``sfxeh.fusion``        belief, sensing plans and strategies, the world, SFX execution, vocabulary
``sfxeh.sensing``       the sensor-module contract, loading, result checks, budgets, runners
``sfxeh.knowledge``     the knowledge-base loaders, the immutable model, lints, the skeleton
``sfxeh.handling``      facts, the experta adapter, EHKS, engine, recovery, handler, case library
``sfxeh.io``            scenario files, world data, images, extraction, streams, ROS logs, truth
``sfxeh.render``        the account, the paper's transcript, pictures, timelines, scorecards
``sfxeh.running``       the perceptual process, fault injection, campaigns, tallies, sweeps, trials
``sfxeh.cli``           the command line (the only place that prints or picks exit codes)
======================  ==========================================================================

``import sfxeh`` is cheap: the names below are resolved on first use (PEP 562), so importing
the package loads neither experta nor OpenCV, matplotlib, rosbags or dask.  Module paths of
earlier releases (``sfxeh.sensormodule``, ``sfxeh.injection``, ...) remain importable: each
is the same module object as its new home, registered under the old name on first import.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
from typing import TYPE_CHECKING, Any

from .common.version import __version__

#: Public name -> the module that defines it.
_EXPORTS: dict[str, str] = {
    "Activation": "sfxeh.fusion.strategy",
    "BagSource": "sfxeh.io.rosbag",
    "Belief": "sfxeh.fusion.belief",
    "BeliefError": "sfxeh.common.errors",
    "Body": "sfxeh.fusion.plan",
    "Campaign": "sfxeh.running.campaign",
    "CampaignSpec": "sfxeh.running.campaign",
    "CaseLibrary": "sfxeh.handling.caselibrary",
    "CaseLibraryError": "sfxeh.common.errors",
    "CaseRunner": "sfxeh.running.injection",
    "Combination": "sfxeh.fusion.belief",
    "CycleRecord": "sfxeh.running.process",
    "ExceptionHandler": "sfxeh.handling.handler",
    "Execution": "sfxeh.fusion.execution",
    "FailureReport": "sfxeh.fusion.execution",
    "Finding": "sfxeh.sensing",
    "InputError": "sfxeh.common.errors",
    "Injection": "sfxeh.sensing",
    "KnowledgeBase": "sfxeh.knowledge",
    "KnowledgeError": "sfxeh.common.errors",
    "LogProblem": "sfxeh.io.rosbag",
    "PathError": "sfxeh.common.errors",
    "PerceptualProcess": "sfxeh.running.process",
    "PlanError": "sfxeh.common.errors",
    "Problem": "sfxeh.common.errors",
    "Result": "sfxeh.handling.handler",
    "Sample": "sfxeh.io.stream",
    "Scenario": "sfxeh.io.scenario",
    "ScenarioError": "sfxeh.common.errors",
    "SensingPlan": "sfxeh.fusion.plan",
    "SensingStrategy": "sfxeh.fusion.strategy",
    "SensorQuery": "sfxeh.sensing",
    "SfxehError": "sfxeh.common.errors",
    "Source": "sfxeh.io.stream",
    "Tally": "sfxeh.running.tally",
    "Thresholds": "sfxeh.fusion.plan",
    "World": "sfxeh.fusion.world",
    "accepts": "sfxeh.sensing",
    "attach": "sfxeh.fusion.plan",
    "check_knowledge": "sfxeh.knowledge",
    "combine": "sfxeh.fusion.belief",
    "execute": "sfxeh.fusion.execution",
    "load_faults": "sfxeh.running.faults",
    "load_knowledge": "sfxeh.knowledge",
    "load_replay_scenario": "sfxeh.io.scenario",
    "load_scenario": "sfxeh.io.scenario",
    "prune_body": "sfxeh.fusion.plan",
    "prune_sensor": "sfxeh.fusion.plan",
    "query_for": "sfxeh.running.trial",
    "read_diagnostics": "sfxeh.io.rosbag",
    "replace_sensor": "sfxeh.fusion.plan",
    "required": "sfxeh.sensing",
    "write_diagnostics": "sfxeh.io.rosbag",
}

__all__ = sorted([*_EXPORTS, "__version__"])

#: Module paths of earlier releases -> where each module lives now.  Files on disk name some of
#: them (a campaign folder's ``campaign.json`` names its case runner; sensor modules written
#: against earlier releases import ``sfxeh.sensormodule``).
MOVED: dict[str, str] = {
    "sfxeh.atomic": "sfxeh.common.atomic",
    "sfxeh.belief": "sfxeh.fusion.belief",
    "sfxeh.campaign": "sfxeh.running.campaign",
    "sfxeh.caselibrary": "sfxeh.handling.caselibrary",
    "sfxeh.compat": "sfxeh.handling.adapter",
    "sfxeh.coverage": "sfxeh.io.coverage",
    "sfxeh.ehks": "sfxeh.handling.ehks",
    "sfxeh.engine": "sfxeh.handling.engine",
    "sfxeh.errors": "sfxeh.common.errors",
    "sfxeh.execution": "sfxeh.fusion.execution",
    "sfxeh.extraction": "sfxeh.io.extraction",
    "sfxeh.facts": "sfxeh.handling.facts",
    "sfxeh.files": "sfxeh.common.files",
    "sfxeh.groundtruth": "sfxeh.io.groundtruth",
    "sfxeh.handler": "sfxeh.handling.handler",
    "sfxeh.imagedecoder": "sfxeh.io.imagedecoder",
    "sfxeh.imageheader": "sfxeh.io.imageheader",
    "sfxeh.injection": "sfxeh.running.injection",
    "sfxeh.knowledge.faults": "sfxeh.running.faults",
    "sfxeh.picture": "sfxeh.render.picture",
    "sfxeh.plan": "sfxeh.fusion.plan",
    "sfxeh.process": "sfxeh.running.process",
    "sfxeh.recovery": "sfxeh.handling.recovery",
    "sfxeh.replay": "sfxeh.io.cyclerecord",
    "sfxeh.report": "sfxeh.render.account",
    "sfxeh.resources": "sfxeh.common.resources",
    "sfxeh.result": "sfxeh.handling.result",
    "sfxeh.rosbag": "sfxeh.io.rosbag",
    "sfxeh.scenario": "sfxeh.io.scenario",
    "sfxeh.scorecard": "sfxeh.render.scorecard",
    "sfxeh.sensormodule": "sfxeh.sensing",
    "sfxeh.skeleton": "sfxeh.knowledge.skeleton",
    "sfxeh.source": "sfxeh.common.located",
    "sfxeh.strategy": "sfxeh.fusion.strategy",
    "sfxeh.stream": "sfxeh.io.stream",
    "sfxeh.sweep": "sfxeh.running.sweep",
    "sfxeh.tally": "sfxeh.running.tally",
    "sfxeh.timeline": "sfxeh.render.timeline",
    "sfxeh.transcript": "sfxeh.render.transcript",
    "sfxeh.trial": "sfxeh.running.trial",
    "sfxeh.worker": "sfxeh.sensing.worker",
    "sfxeh.world": "sfxeh.fusion.world",
}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports an old module path as the very module object of its new home."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Any:
        if fullname in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec: Any) -> Any:
        module = importlib.import_module(MOVED[spec.name])
        sys.modules[spec.name] = module
        return module

    def exec_module(self, module: Any) -> None:
        """Nothing to run: the module ran once, under its new name."""


_FINDER = _MovedModules()
if not any(isinstance(finder, _MovedModules) for finder in sys.meta_path):
    sys.meta_path.append(_FINDER)


def __getattr__(name: str) -> Any:
    home = _EXPORTS.get(name)
    if home is None:
        moved = MOVED.get(f"{__name__}.{name}")
        if moved is not None:
            return importlib.import_module(f"{__name__}.{name}")
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})


if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from .common.errors import (BeliefError, CaseLibraryError, InputError, KnowledgeError,
                                PathError, PlanError, Problem, ScenarioError, SfxehError)
    from .fusion.belief import Belief, Combination, combine
    from .fusion.execution import Execution, FailureReport, execute
    from .fusion.plan import (Body, SensingPlan, Thresholds, attach, prune_body, prune_sensor,
                              replace_sensor)
    from .fusion.strategy import Activation, SensingStrategy
    from .fusion.world import World
    from .handling.caselibrary import CaseLibrary
    from .handling.handler import ExceptionHandler, Result
    from .io.rosbag import BagSource, LogProblem, read_diagnostics, write_diagnostics
    from .io.scenario import Scenario, load_replay_scenario, load_scenario
    from .io.stream import Sample, Source
    from .knowledge import KnowledgeBase, check_knowledge, load_knowledge
    from .running.campaign import Campaign, CampaignSpec
    from .running.faults import load_faults
    from .running.injection import CaseRunner
    from .running.process import CycleRecord, PerceptualProcess
    from .running.tally import Tally
    from .running.trial import query_for
    from .sensing import Finding, Injection, SensorQuery, accepts, required
