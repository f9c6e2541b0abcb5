"""A robot log with a weight plate's std_msgs/msg/Float64 topic, replayed with the loading dock's
knowledge base: the plate's readings reach its functions as sent (NaN kept), and a plate stuck at
empty while a pallet stands on it is found stuck and replaced by the spare plate."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag2 import Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from sfxeh.io import rosbag  # noqa: E402
from sfxeh.io.rosmsg import FLOAT32, FLOAT64, TYPES_FOR, Unusable, scalar_reading  # noqa: E402
from sfxeh.knowledge import load_knowledge  # noqa: E402
from sfxeh.running.replay import replay  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
DOCK = REPO / "scenarios" / "data" / "loading_dock_kb"
STORE = get_typestore(Stores.LATEST)
T = STORE.types


def write_bag(path: Path, messages: list[tuple[str, float, Any]]) -> Path:
    with Writer(path, version=9) as writer:
        conns: dict[str, Any] = {}
        for topic, stamp, msg in sorted(messages, key=lambda m: m[1]):
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msg.__msgtype__, typestore=STORE)
            writer.write(conns[topic], int(round(stamp * 1e9)),
                         STORE.serialize_cdr(msg, msg.__msgtype__))
    return path


def frame_msg(stamp: float, rng: np.random.Generator) -> Any:
    """The dock camera's frame, with a live camera's sensor noise (identical frames are a
    frozen camera to its diagnostic)."""
    frame = cv2.imread(str(REPO / "scenarios" / "data" / "door_bw.png"), cv2.IMREAD_GRAYSCALE)
    noisy = np.clip(frame.astype(np.int16) + rng.integers(-2, 3, frame.shape), 0, 255)
    ok, encoded = cv2.imencode(".png", noisy.astype(np.uint8))
    assert ok
    ns = int(round(stamp * 1e9))
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
        sec=ns // 10**9, nanosec=ns % 10**9), frame_id="camera")
    return T["sensor_msgs/msg/CompressedImage"](header=header, format="png",
                                                 data=encoded.reshape(-1))


def load(value: float) -> Any:
    return T["std_msgs/msg/Float64"](data=value)


def test_a_scalar_sensor_reads_std_msgs_float64_and_float32() -> None:
    assert TYPES_FOR["scalar"] == (FLOAT64, FLOAT32)
    assert scalar_reading(load(412.5)) == 412.5
    assert math.isnan(scalar_reading(load(math.nan)))  # REP 117: no reading, kept as sent
    assert scalar_reading(T["std_msgs/msg/Float32"](data=np.float32(1.5))) == 1.5
    with pytest.raises(Unusable):
        scalar_reading(T["std_msgs/msg/String"](data="412"))


def test_the_plate_s_readings_are_its_samples_nan_kept(tmp_path: Path) -> None:
    kb = load_knowledge(DOCK)
    bag = write_bag(tmp_path / "b", [("/dock/weight_plate/load", 0.1, load(412.0)),
                                     ("/dock/weight_plate/load", 0.2, load(math.nan))])
    mapped = {sid: t for sid, t in rosbag.topic_map(kb, {}).items() if sid == "weight_plate"}
    samples = list(rosbag.BagSource(bag, kb, mapped))
    assert [s.kind for s in samples] == ["scalar", "scalar"]
    assert samples[0].data.tolist() == [412.0] and math.isnan(samples[1].data[0])


def dock_log(path: Path, seconds: int = 3, lag: float = 0.0) -> Path:
    """A loading dock's log at 10 Hz: a pallet on the bay, the plate stuck at 0.0 kg from 1 s;
    the plates' readings ``lag`` seconds after the camera's frames but the first."""
    rng = np.random.default_rng(0)
    messages = []
    for k in range(10 * seconds):
        stamp = 0.05 + k / 10
        plates = stamp + (lag if k else 0.0)
        live = 412.0 + float(rng.normal(0.0, 0.3))
        stuck = k >= 10
        messages += [("/dock/weight_plate/load", plates, load(0.0 if stuck else live)),
                     ("/dock/spare_plate/load", plates, load(412.0 + float(rng.normal(0, 0.3)))),
                     ("/dock/camera/image_raw/compressed", stamp, frame_msg(stamp, rng))]
    return write_bag(path, messages)


def test_a_plate_stuck_at_empty_under_a_pallet_is_replaced_by_the_spare(tmp_path: Path) -> None:
    result = replay(dock_log(tmp_path / "dock"), DOCK)
    statuses = [r["status"] for r in result.records]
    assert statuses[:10] == ["no_failure"] * 10
    replaced = [r for r in result.records if r["recovery"] and r["recovery"]["action"] ==
                "replace"]
    assert replaced, statuses
    assert replaced[0]["recovery"]["removed"] == ["weight_plate"]
    assert replaced[0]["recovery"]["added"] == ["spare_plate"]
    assert [c["type"] for c in replaced[0]["causes"]] == ["sensor_malfunction"]
    assert result.records[-1]["plan_after"]["sensors"] == ["spare_plate", "dock_camera"]
