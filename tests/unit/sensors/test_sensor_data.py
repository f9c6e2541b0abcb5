"""The shipped scenario data: what each file is, and that make_data.py regenerates it exactly."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

IMAGES = ("door_bw.png", "door_color.png", "door_dark_bw.png", "door_dark_color.png", "door_blank_bw.png")
RANGES = ("ring.csv", "ring_stuck.csv", "ring_dead.csv", "ring_left.csv", "ring_right.csv", "ring_left_stuck.csv")


def gray_mean(image: np.ndarray) -> float:
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    return float(cv2.mean(gray)[0])


def test_every_file_is_there_small_and_documented(data_dir):
    readme = (data_dir / "README.md").read_text()
    total = 0
    for name in IMAGES + RANGES + ("make_data.py",):
        assert (data_dir / name).is_file(), name
        assert f"`{name}`" in readme, f"README.md does not describe {name}"
        total += (data_dir / name).stat().st_size
    assert total < 1.5e6


@pytest.mark.parametrize("name", IMAGES)
def test_images_fit_640_by_480(scenario_image, name):
    image = scenario_image(name)
    assert image.dtype == np.uint8
    assert image.shape[0] <= 480 and image.shape[1] <= 640


def test_image_means(scenario_image):
    assert scenario_image("door_bw.png").ndim == 2
    assert scenario_image("door_color.png").shape[2] == 3
    assert gray_mean(scenario_image("door_bw.png")) > 120  # well above 110
    assert gray_mean(scenario_image("door_color.png")) > 110  # above 100
    assert gray_mean(scenario_image("door_dark_bw.png")) == pytest.approx(72.09, abs=1.0)  # the paper's
    assert gray_mean(scenario_image("door_dark_color.png")) == pytest.approx(113.09, abs=0.5)  # the paper's
    blank = scenario_image("door_blank_bw.png")
    assert blank.shape == scenario_image("door_bw.png").shape and blank.min() == blank.max()


def test_dark_images_are_the_lit_ones_darkened(camera, scenario_image):
    assert np.array_equal(camera.darken(scenario_image("door_bw.png")), scenario_image("door_dark_bw.png"))
    dark = camera.darken(scenario_image("door_color.png"))
    gained = scenario_image("door_dark_color.png").astype(float)
    # auto-gain is one global gain: a pixel's ratio to the darkened one is the same everywhere
    unclipped = (dark > 20) & (gained < 250)
    ratio = gained[unclipped] / dark[unclipped]
    assert ratio.std() < 0.02 and 1.5 < ratio.mean() < 2.0


def test_range_files(scenario_scans):
    ring = scenario_scans("ring.csv")
    assert ring.shape == (6, 24)
    assert ring.min() >= 0.15 and ring.max() == 10.0
    assert np.array_equal(scenario_scans("ring_right.csv"), ring[:, :12])
    assert np.array_equal(scenario_scans("ring_left.csv"), ring[:, 12:])
    stuck = scenario_scans("ring_stuck.csv")
    assert np.array_equal(np.delete(stuck, 15, axis=1), np.delete(ring, 15, axis=1))
    assert np.all(stuck[:, 15] == ring[0, 15]) and not np.all(ring[:, 15] == ring[0, 15])
    assert np.array_equal(scenario_scans("ring_left_stuck.csv"), stuck[:, 12:])
    dead = scenario_scans("ring_dead.csv")
    assert dead.shape == ring.shape and np.all(dead == 10.0)


def test_make_data_regenerates_the_images(make_data, photos, scenario_image):
    for name, image in make_data.photographs().items():
        assert np.array_equal(image, scenario_image(name)), name


def test_make_data_regenerates_the_range_files(make_data, killian, data_dir):
    files, start = make_data.ranges()
    assert start == 0
    for name, scans in files.items():
        assert make_data.csv_text(scans) == (data_dir / name).read_text(), name
