"""Fixtures for the sensor-module tests: the modules loaded by path, real photographs, real scans.

Photographs come from scikit-image (CC0 / public domain), range data from the MIT Killian Court
laser log in rtb-data, made into sonar rings by ``ultrasonics.ring_from_laser``.  Tests that need
either package skip with a reason when it is missing.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

import cv2
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[3]
if importlib.util.find_spec("sfxeh") is None:  # a clone run without installing the package
    sys.path.insert(0, str(REPO))

from sfxeh.sensing import SensorQuery

SENSORS = REPO / "sensors"
DATA = REPO / "scenarios" / "data"

#: The paper's hallway-door values (Figure 5b) and the robot's availability bits.
EXPECTED = {"bw_camera": {"min": 110}, "color_camera": {"min": 100}}
BITS = {"ultrasonics": 1, "bw_camera": 2, "color_camera": 4}


def _load(path: Path, name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # as the handler does; dataclasses need their module registered
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def camera() -> ModuleType:
    return _load(SENSORS / "camera.py", "test_sensors_camera")


@pytest.fixture(scope="session")
def scalar() -> ModuleType:
    return _load(SENSORS / "scalar.py", "test_sensors_scalar")


@pytest.fixture(scope="session")
def ultrasonics() -> ModuleType:
    return _load(SENSORS / "ultrasonics.py", "test_sensors_ultrasonics")


@pytest.fixture(scope="session")
def make_data() -> ModuleType:
    return _load(DATA / "make_data.py", "test_sensors_make_data")


def read_image(name: str) -> np.ndarray:
    """A scenario image as the handler reads it (gray 2-D or BGR)."""
    image = cv2.imread(str(DATA / name), cv2.IMREAD_UNCHANGED)
    assert image is not None, f"cannot read {name}"
    return image


def read_scans(name: str) -> np.ndarray:
    return np.loadtxt(DATA / name, delimiter=",", ndmin=2)


@pytest.fixture(scope="session")
def photos() -> dict[str, np.ndarray]:
    """Real photographs: ``bw`` (the gray "camera" photograph, 512 x 512) and ``color`` (Chelsea
    the cat, BGR, 300 x 451)."""
    data = pytest.importorskip(
        "skimage.data", reason="scikit-image provides the real photographs (pip install .[test])"
    )
    return {"bw": data.camera(), "color": cv2.cvtColor(data.chelsea(), cv2.COLOR_RGB2BGR)}


#: The scikit-image photographs the extractor tests use, and what the camera is given of each.
GRAY_PHOTOGRAPHS = ("brick", "camera", "grass", "gravel", "moon")
COLOR_PHOTOGRAPHS = ("coffee", "motorcycle_left", "chelsea", "astronaut", "rocket")


@pytest.fixture(scope="session")
def gallery() -> dict[str, np.ndarray]:
    """Real photographs by name, as the cameras give them: the gray ones 2-D (b&w camera), the
    colour ones BGR (the colour camcorder), all at their own size (512 x 512 gray; coffee
    400 x 600, motorcycle_left 500 x 741, chelsea 300 x 451, astronaut 512 x 512, rocket 427 x 640)."""
    data = pytest.importorskip(
        "skimage.data", reason="scikit-image provides the real photographs (pip install .[test])"
    )
    images = {name: getattr(data, name)() for name in GRAY_PHOTOGRAPHS}
    for name in COLOR_PHOTOGRAPHS:
        rgb = data.stereo_motorcycle()[0] if name == "motorcycle_left" else getattr(data, name)()
        images[name] = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    return images


@pytest.fixture(scope="session")
def killian(make_data: ModuleType) -> Any:
    """The Killian Court laser log (3873 ROBOTLASER1 scans of 180 beams)."""
    pytest.importorskip("rtbdata", reason="rtb-data provides the Killian Court laser log (pip install .[data])")
    return make_data.read_killian()


@pytest.fixture(scope="session")
def rings(make_data: ModuleType, killian: Any) -> np.ndarray:
    """Every Killian scan as a 24-transducer sonar ring, (3873, 24), metres, max 10."""
    return make_data.killian_rings(killian)


@pytest.fixture
def query() -> Callable[..., SensorQuery]:
    """Build a SensorQuery with the paper's bits and expected thresholds as defaults."""

    def build(sensors: tuple[str, ...] | str, **fields: Any) -> SensorQuery:
        if isinstance(sensors, str):
            sensors = (sensors,)
        fields.setdefault("bits", BITS)
        return SensorQuery(sensors=tuple(sensors), **fields)

    return build


@pytest.fixture(scope="session")
def scenario_image() -> Callable[[str], np.ndarray]:
    """Read a file of scenarios/data as the handler would (``cv2.IMREAD_UNCHANGED``)."""
    return read_image


@pytest.fixture(scope="session")
def scenario_scans() -> Callable[[str], np.ndarray]:
    """Read a range CSV of scenarios/data as an (n_scans, n_transducers) array."""
    return read_scans


@pytest.fixture(scope="session")
def video() -> dict[str, tuple[np.ndarray, ...]]:
    """Three frames of a still scene per camera as a live camera sends them: the rendered
    hallway door with read noise of 2 gray levels, so no two frames are alike."""
    rng = np.random.default_rng(7)
    frames = {}
    for camera, name in (("bw_camera", "hallway_bw.png"), ("color_camera", "hallway_color.png")):
        still = read_image(name).astype(np.float64)
        frames[camera] = tuple(np.clip(np.rint(still + rng.normal(0, 2.0, still.shape)), 0, 255)
                               .astype(np.uint8) for _ in range(3))
    return frames


@pytest.fixture(scope="session")
def expected() -> dict[str, dict[str, int]]:
    return {camera: dict(entry) for camera, entry in EXPECTED.items()}


@pytest.fixture(scope="session")
def sensors_root() -> Path:
    """The project's sensor-module root (``sensors/``)."""
    return SENSORS


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """``scenarios/data``."""
    return DATA
