"""sfxeh.render.timeline: the replay's timeline picture."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np

from sfxeh.render.timeline import draw

RECORDS = [
    {"stamp": 10.0 + k, "fused": {"support": 0.9, "against": 0.0, "dontknow": 0.1},
     "plan": {"id": "door", "sensors": ["cam", "sonar"] if k < 2 or k > 3 else ["sonar"]},
     "failure": {"errors": [{"kind": "high_conflict"}]} if k == 2 else None,
     "causes": [{"type": "environmental_change", "sensors": ["cam"]}] if k == 2 else [],
     "restored": [{"sensor": "cam"}] if k == 4 else []}
    for k in range(6)]


def test_the_timeline_is_a_picture_with_a_lane_per_sensor() -> None:
    image = cv2.imdecode(np.frombuffer(draw(RECORDS, ["cam", "sonar"], "Door"), np.uint8),
                         cv2.IMREAD_COLOR)
    assert image is not None and image.shape[0] > 300 and image.shape[1] == 1100
    assert float(image.std()) > 20


def test_regression_drawing_a_timeline_leaves_the_users_matplotlib_alone() -> None:
    """It used to call matplotlib.use("Agg"), which chose the user's global backend; nor may
    the user's settings restyle it, nor pyplot be imported."""
    code = (
        "import sys, matplotlib\n"
        "before = dict.__getitem__(matplotlib.rcParams, 'backend')\n"
        "matplotlib.rcParams['lines.linewidth'] = 9\n"
        "from sfxeh.render.timeline import draw\n"
        "png = draw([{'stamp': 0.0, 'fused': [0.5, 0.2, 0.3], 'plan': {'sensors': ['a']}}], ['a'])\n"
        "assert png[:4] == b'\\x89PNG'\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n"
        "after = dict.__getitem__(matplotlib.rcParams, 'backend')\n"
        "assert after is before or after == before, (before, after)\n"
        "assert matplotlib.rcParams['lines.linewidth'] == 9\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
