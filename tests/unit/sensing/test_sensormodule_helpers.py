"""Sensor modules of one knowledge base share helper modules (``from . import helper``).

Each test writes a copy of hallway_door whose light-intensity challenge lives in a module of the
knowledge base's own ``sensors/`` that imports a sibling; the call runs through the same
boundary the handler uses, in thread and in process isolation (the worker process must load the
siblings the same way).
"""

from __future__ import annotations

import os
import shutil
import sys
import textwrap
import time
from pathlib import Path
from typing import Iterator

import pytest

from sfxeh import sensing as sensormodule
from sfxeh.knowledge import check_knowledge, load_knowledge
from sfxeh.sensing import Finding, SensorQuery, new_runner

REPO = Path(__file__).resolve().parents[3]
HALLWAY = REPO / "knowledge" / "hallway_door"

MAIN = """\
from sfxeh.sensing import Finding, SensorQuery
from . import shared
from .shared import OUTCOME


def challenge(query: SensorQuery) -> Finding:
    return Finding(OUTCOME, sensors=query.sensors, evidence={"limit": shared.limit(query)})
"""


def _kb(tmp_path: Path, main: str = MAIN, shared: str | None = None) -> Path:
    kb = tmp_path / "kb"
    shutil.copytree(HALLWAY, kb)
    (kb / "sensors").mkdir()
    (kb / "sensors" / "mine.py").write_text(main)
    (kb / "sensors" / "shared.py").write_text(shared if shared is not None else textwrap.dedent("""\
        OUTCOME = "confirmed"


        def limit(query):
            return query.params["expected"]["bw_camera"]["min"]
        """))
    pre = (kb / "preconditions.yaml").read_text()
    (kb / "preconditions.yaml").write_text(
        pre.replace("challenge: camera:intensity_challenge", "challenge: mine:challenge"))
    return kb


@pytest.fixture(params=["thread", "process"])
def runner(request: pytest.FixtureRequest) -> Iterator[object]:
    made = new_runner(request.param)
    yield made
    made.close()


def _challenge(kb_path: Path, runner: object) -> Finding:
    kb = load_knowledge(kb_path)
    query = SensorQuery(sensors=("bw_camera",), params={"expected": {"bw_camera": {"min": 110}}})
    finding, timed_out = runner.run(kb.preconditions["light_intensity"].function, query, 30.0)
    assert not timed_out
    return finding


def test_a_module_imports_its_sibling_in_both_isolations(tmp_path: Path, runner: object):
    finding = _challenge(_kb(tmp_path), runner)
    assert (finding.outcome, finding.sensors, dict(finding.evidence)) == (
        "confirmed", ("bw_camera",), {"limit": 110})


def test_a_changed_sibling_is_imported_again(tmp_path: Path, runner: object):
    kb = _kb(tmp_path)
    assert _challenge(kb, runner).outcome == "confirmed"
    shared = kb / "sensors" / "shared.py"
    shared.write_text(shared.read_text().replace('"confirmed"', '"denied"'))
    later = time.time() + 5  # a new modification time even on a coarse clock
    os.utime(shared, (later, later))
    assert _challenge(kb, runner).outcome == "denied"


def test_a_shipped_sibling_is_the_shipped_module_itself(tmp_path: Path, runner: object):
    main = MAIN.replace("from . import shared\n", "from . import shared, camera\n").replace(
        '"limit": shared.limit(query)}',
        '"limit": shared.limit(query), "camera": camera.__name__}')
    kb = _kb(tmp_path, main)
    finding = _challenge(kb, runner)
    shipped = load_knowledge(HALLWAY).preconditions["light_intensity"].function
    assert finding.evidence["camera"] == shipped.__module__  # one module, not a second copy
    assert sys.modules[shipped.__module__].__file__ == str((REPO / "sensors" / "camera.py")
                                                           .resolve())


@pytest.mark.parametrize("line, message", [
    ("from . import nowhere", "no sensor module nowhere.py in"),
    ("from .shared.deeper import x", "no sensor module shared.py"),
    ("import shared", "No module named 'shared'"),
])
def test_only_siblings_import(tmp_path: Path, line: str, message: str):
    """Nothing new is importable: no module on sys.path by a sibling's name, no subfolders."""
    kb = _kb(tmp_path, MAIN.replace("from . import shared\n", line + "\n"))
    if "deeper" in line:
        (kb / "sensors" / "shared.py").unlink()
        (kb / "sensors" / "shared").mkdir()
        (kb / "sensors" / "shared" / "__init__.py").write_text("")
    model, problems = check_knowledge(kb)
    assert model is None
    text = "\n".join(p.message for p in problems)
    assert "sensor module" in text and "failed to import" in text and message in text, text


def test_a_shipped_module_sees_only_the_shipped_folder(tmp_path: Path):
    """A module of the project's sensors/ importing a sibling never finds a knowledge base's."""
    kb = _kb(tmp_path)
    load_knowledge(kb)
    camera = sys.modules[load_knowledge(HALLWAY).preconditions["light_intensity"]
                         .function.__module__]
    package = sys.modules[camera.__package__]
    assert package._sfxeh_folders == ((REPO / "sensors").resolve(),)
    mine = sys.modules[load_knowledge(kb).preconditions["light_intensity"].function.__module__]
    assert sys.modules[mine.__package__]._sfxeh_folders == (
        (kb / "sensors").resolve(), (REPO / "sensors").resolve())
