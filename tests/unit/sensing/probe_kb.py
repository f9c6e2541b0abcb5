"""A copy of the hallway knowledge base whose extractors report what they were given.

The probe is a sensor module like any other (a file in the knowledge base's own ``sensors/``),
so what it reports is what every sensor module sees through the boundary: the newest ranges and
their validity codes, the newest frame's dtype and shape, and the sensor's history.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
KB = REPO / "knowledge" / "hallway_door"

PROBE = '''
import numpy as np

from sfxeh.sensing import Extraction, SensorQuery


def _words(values):
    return [str(float(v)) for v in np.asarray(values, dtype=np.float64).reshape(-1)]


def seen(query: SensorQuery) -> Extraction:
    """What the query holds for its one sensor, as the extraction's feature."""
    (sensor,) = query.sensors
    feature = {}
    if sensor in query.scans:
        feature["ranges"] = _words(query.scans[sensor][-1])
        feature["validity"] = [int(c) for c in query.validity[sensor][-1]]
        feature["scans"] = int(query.scans[sensor].shape[0])
    if sensor in query.frames:
        frame = query.frames[sensor][-1]
        feature.update(dtype=str(frame.dtype), shape=list(frame.shape), max=int(frame.max()))
    past = query.history.get(sensor)
    feature["history"] = 0 if past is None else len(past)
    if past is not None:
        feature["ages"] = [round(a, 6) for a in past.ages]
        if past.scans is not None:
            feature["history_first"] = _words(past.scans[:, 0])
            feature["history_validity"] = [int(c) for c in past.validity[:, 0]]
        else:
            feature["history_max"] = [int(f.max()) for f in past.frames]
    return Extraction((0.9, 0.0, 0.1), feature, "probe: what the query holds")
'''


def probe_kb(tmp_path: Path, history: dict[str, int] | None = None,
             probed: tuple[str, ...] = ("ultrasonics", "bw_camera")) -> Path:
    """The hallway knowledge base in ``tmp_path/kb`` with ``probed`` sensors' extractors the
    probe and ``history`` declared per sensor (none by default)."""
    root = tmp_path / "kb"
    shutil.copytree(KB, root)
    (root / "sensors").mkdir(exist_ok=True)
    (root / "sensors" / "probe.py").write_text(PROBE)
    text = (root / "sensors.yaml").read_text()
    for sensor in probed:
        text, n = re.subn(rf"(  - id: {sensor}\n(?:    .*\n)*?)    extractor: .*\n",
                          r"\1    extractor: {function: probe:seen}\n", text, count=1)
        assert n == 1, sensor
    for sensor, count in (history or {}).items():
        text = text.replace(f"  - id: {sensor}\n", f"  - id: {sensor}\n    history: {count}\n", 1)
    (root / "sensors.yaml").write_text(text)
    return root
