"""Regenerate the base worlds of the campaign fault models (faults.yaml, worlds/faults_heldout.yaml).

Each base world is a healthy data scenario of hallway_door: three video frames per camera (the
b&w camera and the colour camcorder) and six consecutive sonar-ring scans, from public data only:

- photographs bundled with scikit-image 0.26 (``skimage.data``, CC0 or public domain, as stated
  in its docstrings), and the hallway rendered by ``scenarios/data/make_data.py``;
- the MIT Killian Court laser log bundled with rtb-data, turned into the 24-transducer ring by
  ``sensors/ultrasonics.py:ring_from_laser`` (``make_data.killian_rings``).

A live camera never sends the same frame twice: each frame is the photograph with the sensor's
own noise (Gaussian read noise of ``READ_NOISE`` gray levels, new in every frame, and a
fixed-pattern column offset of ``FIXED_PATTERN`` levels, the same in every frame of one camera),
then JPEG-encoded at ``JPEG_QUALITY`` as the robot's compressed image topics are.  The noise is
what lets a diagnostic tell a live camera in the dark from a cut video line, and a frozen frame
grabber from a still scene.

The worlds are split before any diagnostic was tuned: ``base_*`` are the worlds of faults.yaml,
``heldout_*`` those of faults_heldout.yaml, which no diagnostic was tuned on.

Run ``python knowledge/hallway_door/worlds/make_worlds.py`` (after ``pip install .[data]``) to
rewrite the files; ``--check`` compares with the files on disk without writing.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
ROOT = HERE.parents[2]
#: Gray levels of read noise per frame, and of the fixed column pattern per camera.
READ_NOISE = 2.0
FIXED_PATTERN = 1.0
JPEG_QUALITY = 90
FRAMES = 3
#: Scans per ring window (as the shipped ring files).
WINDOW = 6


def _make_data() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_data", ROOT / "scenarios" / "data" / "make_data.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["make_data"] = module
    spec.loader.exec_module(module)
    return module


def _skimage(name: str, crop: tuple[slice, slice] | None = None) -> Callable[[], np.ndarray]:
    """An RGB (or gray) photograph of skimage.data, optionally cropped."""
    def load() -> np.ndarray:
        from skimage import data

        image = np.asarray(getattr(data, name)())
        if image.dtype == bool:  # horse: a binary silhouette
            image = image.astype(np.uint8) * 255
        if image.ndim == 3 and image.shape[2] == 4:
            image = image[..., :3]
        return image[crop] if crop is not None else image
    return load


#: name -> truth, b&w source, colour source, first Killian scan, whether the healthy world's
#: cameras disagree (the b&w camera sees verticals where there is no door: fusion fails and
#: the planner is rightly alerted), and what it shows.
#: A source is ("skimage", name, crop) or ("rendered", "hallway" | "lockers").
WORLDS: dict[str, dict[str, Any]] = {
    "base_hallway": {"truth": "present", "bw": ("rendered", "hallway"), "color": ("rendered", "hallway"),
                     "scan": 106, "about": "the rendered hallway door, lights on; Killian 106-111 (a corridor's end, corner ahead)"},
    "base_astronaut": {"truth": "present", "bw": ("skimage", "astronaut"), "color": ("skimage", "astronaut"),
                       "scan": 333, "about": "skimage astronaut (strong verticals, the red flag) for both cameras; Killian 333-338 (a corner)"},
    "base_cameraman": {"truth": "present", "bw": ("skimage", "camera"), "color": ("skimage", "coffee"),
                       "scan": 858, "about": "skimage camera (the tripod's verticals) and coffee (the red cup); Killian 858-863 (a corner)"},
    "base_lockers": {"truth": "absent", "bw": ("rendered", "lockers"), "color": ("rendered", "lockers"),
                     "scan": 361, "conflict": True, "about": "the rendered corridor of lockers, no door; Killian 361-366 (straight corridor)"},
    "base_gravel": {"truth": "absent", "bw": ("skimage", "gravel"), "color": ("skimage", "chelsea"),
                    "scan": 1521, "about": "skimage gravel (no strong verticals) and chelsea (no red); Killian 1521-1526 (straight)"},
    "base_brick": {"truth": "absent", "bw": ("skimage", "brick"), "color": ("skimage", "immunohistochemistry"),
                   "scan": 2133, "conflict": True, "about": "skimage brick (a wall of verticals, no door) and immunohistochemistry (no red); Killian 2133-2138 (straight)"},
    "heldout_horse": {"truth": "present", "bw": ("skimage", "horse"), "color": ("skimage", "coffee", (slice(0, 400), slice(150, 600))),
                      "scan": 2637, "about": "skimage horse (silhouette verticals) and the right of coffee; Killian 2637-2642 (a corner)"},
    "heldout_page": {"truth": "present", "bw": ("skimage", "page"), "color": ("skimage", "astronaut", (slice(0, 512), slice(160, 512))),
                     "scan": 3798, "about": "skimage page (text columns) and the right of astronaut; Killian 3798-3803 (a corner)"},
    "heldout_grass": {"truth": "absent", "bw": ("skimage", "grass"), "color": ("skimage", "clock"),
                      "scan": 3009, "about": "skimage grass and clock (no red); Killian 3009-3014 (straight)"},
}


def _photo(md: ModuleType, source: tuple[Any, ...], color: bool) -> np.ndarray:
    import cv2

    if source[0] == "rendered":
        images = md.hallway_images()
        return images[f"{source[1]}_{'color' if color else 'bw'}.png"]
    image = _skimage(*source[1:])()
    bgr = cv2.cvtColor(image, cv2.COLOR_RGB2BGR) if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    bgr = md.fit(np.ascontiguousarray(bgr))
    return bgr if color else cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)


def video(photo: np.ndarray, seed: int, frames: int = FRAMES) -> list[bytes]:
    """``frames`` JPEG frames of a still scene seen by a live camera (see the module)."""
    import cv2

    rng = np.random.default_rng(seed)
    width = photo.shape[1]
    pattern = rng.normal(0.0, FIXED_PATTERN, width)
    shape = photo.shape
    out = []
    for _ in range(frames):
        noise = rng.normal(0.0, READ_NOISE, shape)
        noise += pattern[None, :, None] if photo.ndim == 3 else pattern[None, :]
        frame = np.clip(np.rint(photo.astype(np.float64) + noise), 0, 255).astype(np.uint8)
        ok, encoded = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            raise ValueError("JPEG encoding failed")
        out.append(encoded.tobytes())
    return out


def scenario_text(name: str, world: dict[str, Any]) -> str:
    frames = {cam: [f"data/{name}_{cam}_{i}.jpg" for i in range(FRAMES)] for cam in ("bw_camera", "color_camera")}
    return (
        f"name: Base world {name} - {world['about']}\n"
        "description: >\n"
        "  A healthy world of the campaign fault models (knowledge/hallway_door/worlds/make_worlds.py):\n"
        "  three frames per camera, oldest first, six sonar-ring scans; no belief is entered.\n"
        "knowledge: hallway_door\n"
        "plan: door\n"
        "world:\n"
        "  images:\n"
        f"    bw_camera: [{', '.join(frames['bw_camera'])}]\n"
        f"    color_camera: [{', '.join(frames['color_camera'])}]\n"
        f"  ranges: {{ultrasonics: data/{name}_ring.csv}}\n"
        + ("expect:\n  status: planner_alerted\n  causes: [{type: errant_expectation}]\n"
           if world.get("conflict") else "expect:\n  status: no_failure\n")
    )


def build() -> dict[Path, bytes]:
    md = _make_data()
    rings = md.killian_rings(md.read_killian())
    files: dict[Path, bytes] = {}
    for number, (name, world) in enumerate(WORLDS.items()):
        for offset, (camera, key) in enumerate((("bw_camera", "bw"), ("color_camera", "color"))):
            photo = _photo(md, world[key], color=key == "color")
            for i, frame in enumerate(video(photo, seed=1000 * number + offset)):
                files[DATA / f"{name}_{camera}_{i}.jpg"] = frame
        start = world["scan"]
        files[DATA / f"{name}_ring.csv"] = md.csv_text(rings[start:start + WINDOW]).encode("ascii")
        files[HERE / f"{name}.yaml"] = scenario_text(name, world).encode("utf-8")
    return files


def main(argv: list[str] | None = None) -> int:
    return _make_data().regenerate(argv, __doc__ or "", build, HERE)


if __name__ == "__main__":
    sys.exit(main())
