"""The declarative knowledge base: loaded and validated once, handed out as an immutable model.

A knowledge base is a folder ``knowledge/<domain>/`` of YAML files:

``sensors.yaml``        descriptions (features) and the robot's sensors
``preconditions.yaml``  environmental pre-conditions and the challenges that test them
``diagnostics.yaml``    a diagnostic per sensor type
``hypotheses.yaml``     candidate hypotheses per failure kind (the partial causal model), the
                        termination rule and the method (the paper's SFX-EH, or sfxeh's)
``recovery.yaml``       the cache of recovery cases
``strategy.yaml``       the sensing strategy: percept, thresholds, plans, activation conditions,
                        initial plan; over time, the perceptual process's ``rate`` and ``history``

A seventh file is optional: ``faults.yaml``, the fault model of fault-injection campaigns
(``sfxeh.running.faults``, ``sfxeh.running.injection``); the handler never reads it.

Over time (``sfxeh.running.process``) sensors.yaml's ``stale_after`` and recovery.yaml's ``restore`` and
``proven_after`` apply too; a single handling ignores them.

Validation collects every problem (each with ``file:line``) before deciding; a knowledge base with
any error raises :class:`~sfxeh.common.errors.KnowledgeError` and never reaches the engine.  Nothing
downstream re-checks or mutates the model.

One mistake gives one message: a declaration that is itself reported as wrong (a sensor without a
type, a pre-condition whose ``expected`` is not a mapping) is not reported again everywhere it is
referenced, and a file that cannot be read at all (missing, not YAML, an unknown top-level key that
may hide declarations) is not the subject of "is not declared" errors from the other files.

May import: :mod:`sfxeh.common`, :mod:`sfxeh.fusion` and :mod:`sfxeh.sensing` (the
contract, to resolve and check the functions a knowledge base names); nothing above.
"""

from __future__ import annotations

from .loader import (check_knowledge, knowledge_folder_problem, load_knowledge,
                     resolve_knowledge_path)
from .model import (CAUSES, CHOICES, DATA_KINDS, DEFAULT_BUDGET, FAILURE_KINDS, FAULTS_FILE, FILES,
                    METHODS, SCHEMES, TERMINATIONS, BaseWorld, Description, Diagnostic, Draw,
                    FaultModel, FaultSpec, KnowledgeBase, Precondition, RecoveryCase,
                    SchemeCondition, SensorSpec, Topic, with_choice, with_method, with_termination)

__all__ = ["CAUSES", "CHOICES", "DATA_KINDS", "DEFAULT_BUDGET", "FAILURE_KINDS", "FAULTS_FILE",
           "FILES", "METHODS", "SCHEMES", "TERMINATIONS", "BaseWorld", "Description",
           "Diagnostic", "Draw", "FaultModel", "FaultSpec", "KnowledgeBase", "Precondition",
           "RecoveryCase", "SchemeCondition", "SensorSpec", "Topic",
           "check_knowledge", "knowledge_folder_problem", "load_knowledge",
           "resolve_knowledge_path", "with_choice", "with_method", "with_termination"]
