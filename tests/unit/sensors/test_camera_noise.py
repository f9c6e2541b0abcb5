"""The camera's noise estimate (Immerkaer's operator with a median) reads its median off a
histogram on 8-bit frames; it must give exactly what the sort-based median gives, on real
photographs and on any frame and mask."""

from __future__ import annotations

from types import ModuleType

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp


def _sorted_median_sigma(gray: np.ndarray,
                         skip: np.ndarray | None = None) -> float:
    """The estimate written out independently of the camera module: Immerkaer's 3 x 3 kernel
    [[1, -2, 1], [-2, 4, -2], [1, -2, 1]] applied by array slicing on the interior (the pixels
    the estimate keeps), and np.median's sort."""
    if gray.shape[0] < 3 or gray.shape[1] < 3:
        return 0.0
    g = gray.astype(np.int64)
    weights = ((1, -2, 1), (-2, 4, -2), (1, -2, 1))
    rows, cols = g.shape[0] - 2, g.shape[1] - 2
    response = np.abs(sum(w * g[i:i + rows, j:j + cols]
                          for i, row in enumerate(weights) for j, w in enumerate(row)))
    if skip is not None:
        response = response[~skip[1:-1, 1:-1]]
    if response.size == 0:
        return 0.0
    return float(np.median(response)) / (0.6745 * 6.0)


def test_regression_histogram_median_noise_equals_the_sorted_median_on_real_photographs(
        camera: ModuleType, gallery: dict[str, np.ndarray]) -> None:
    rng = np.random.default_rng(24)
    for name, image in gallery.items():
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        for frame in (gray, camera.darken(gray, 2), camera.darken(gray, 12), gray[::3, 1::2]):
            skip = rng.random(frame.shape) < 0.3
            for mask in (None, skip, camera._dead_patches(frame, 40)):
                assert camera._noise_sigma(frame, mask) == _sorted_median_sigma(frame, mask), name


@settings(max_examples=300, deadline=None)
@given(frame=hnp.arrays(np.uint8, hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=24)),
       data=st.data())
def test_histogram_median_noise_equals_the_sorted_median_on_any_frame_and_mask(
        camera: ModuleType, frame: np.ndarray, data: st.DataObject) -> None:
    mask = data.draw(st.none() | hnp.arrays(np.bool_, frame.shape))
    assert camera._noise_sigma(frame, mask) == _sorted_median_sigma(frame, mask)


def test_a_16_bit_frame_keeps_the_sorted_median(camera: ModuleType) -> None:
    frame = (np.arange(64 * 48, dtype=np.uint16).reshape(64, 48) * 37) % 65535
    assert camera._noise_sigma(frame) == _sorted_median_sigma(frame)


def test_regression_read_noise_is_the_rounded_clipped_sum_of_frame_and_seeded_draw(
        camera: ModuleType, photos: dict[str, np.ndarray]) -> None:
    """The in-place arithmetic of ``_read_noise`` gives the frame plus the seeded normal draw,
    rounded and clipped, exactly as the plain expression does."""
    for frame in (photos["bw"], photos["color"], photos["color"][::2, ::3]):
        for sigma in (0.5, 2.0, 44.0, 200.0):
            draw = np.random.default_rng(5).normal(0.0, sigma, frame.shape)
            expected = np.clip(np.rint(frame.astype(np.float64) + draw), 0, 255).astype(np.uint8)
            got = camera._read_noise(frame, sigma, np.random.default_rng(5))
            assert got.dtype == np.uint8 and np.array_equal(got, expected)
    assert camera._read_noise(photos["bw"], 0.0, np.random.default_rng(5)) is photos["bw"]
