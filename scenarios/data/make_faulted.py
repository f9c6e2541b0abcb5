"""Regenerate the faulted frames and scans of scenarios 60-69 from the campaign's base world
``knowledge/hallway_door/worlds/base_hallway.yaml`` (the rendered hallway door, lights on, three
noisy frames per camera; Killian scans 106-111), with the sensor modules' own fault injectors, so
each scenario shows one fault as the sensor's driver reports it and the diagnostic that names it.

Frames the fault does not reach stay the world's JPEG files; faulted frames are written as PNG,
losslessly (a dead patch's exact values must survive).  Run
``python scenarios/data/make_faulted.py`` (after ``pip install .[data]``); ``--check`` compares with
the files on disk without writing.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
WORLD = ROOT / "knowledge" / "hallway_door" / "worlds" / "data"
BASE = "base_hallway"


def _make_data() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_data", HERE / "make_data.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["make_data"] = module
    spec.loader.exec_module(module)
    return module


def _frames(camera: str) -> list[np.ndarray]:
    import cv2

    return [cv2.imread(str(WORLD / f"{BASE}_{camera}_{i}.jpg"), cv2.IMREAD_UNCHANGED) for i in range(3)]


def _inject(function: Any, sensor: str, **data: Any) -> Any:
    from sfxeh.sensing import SensorQuery

    params = data.pop("params", {})
    return function(SensorQuery(sensors=(sensor,), params=params, **data))


#: file name -> (sensor module, injector, sensor, params): the newest frame(s) or the scans.
FRAMES: dict[str, tuple[str, str, str, dict[str, Any]]] = {
    "faulted_blurred_bw": ("camera", "blur", "bw_camera", {"sigma": 4.0, "seed": 60, "frames": 1}),
    "faulted_noisy_color": ("camera", "video_noise", "color_camera", {"sigma": 30.0, "seed": 61, "frames": 1}),
    "faulted_cast_color": ("camera", "colour_cast", "color_camera", {"channel": 2, "gain": 0.2, "frames": 1}),
    "faulted_blackout_bw": ("camera", "partial_blackout", "bw_camera", {"fraction": 0.5, "side": "bottom", "level": 0, "frames": 1}),
    "faulted_flicker_bw": ("camera", "flicker", "bw_camera", {"amplitude": 0.4, "frames": 2}),
    "faulted_night_bw": ("camera", "dim_lights", "bw_camera", {"compressions": 12, "noise": 2.0, "seed": 65, "frames": 1}),
    "faulted_night_color": ("camera", "dim_lights", "color_camera", {"compressions": 12, "noise": 2.0, "seed": 66, "frames": 1, "auto_gain": ["color_camera"]}),
}
SCANS: dict[str, tuple[str, dict[str, Any]]] = {
    "faulted_ring_dead_arc.csv": ("dead_transducers", {"first": 5, "count": 4, "reading": "max", "scans": 1}),
    "faulted_ring_noisy.csv": ("noisy_ranges", {"sigma": 0.8, "seed": 67}),
    "faulted_ring_dropouts.csv": ("dropouts", {"first": 8, "count": 2, "rate": 0.5, "seed": 68}),
}


def build() -> dict[Path, bytes]:
    md = _make_data()
    camera, ultrasonics = md.load_sensor_module("camera"), md.load_sensor_module("ultrasonics")
    files: dict[Path, bytes] = {}
    for stem, (module, injector, sensor, params) in FRAMES.items():
        function = getattr(camera if module == "camera" else ultrasonics, injector)
        originals = _frames(sensor)
        out = _inject(function, sensor, frames={sensor: originals}, params=params).frames[sensor]
        for i, (before, after) in enumerate(zip(originals, out)):
            if not np.array_equal(before, after):
                files[HERE / f"{stem}_{i}.png"] = md._png(np.asarray(after))
    ring = np.loadtxt(WORLD / f"{BASE}_ring.csv", delimiter=",", ndmin=2)
    for name, (injector, params) in SCANS.items():
        scans = _inject(getattr(ultrasonics, injector), "ultrasonics", scans={"ultrasonics": ring},
                        params=params).scans["ultrasonics"]
        files[HERE / name] = md.csv_text(scans).encode("ascii")
    return files


def main(argv: list[str] | None = None) -> int:
    return _make_data().regenerate(argv, __doc__ or "", build, HERE)


if __name__ == "__main__":
    sys.exit(main())
