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
    assert image is not None and image.shape[0] > 300 and image.shape[1] == 1200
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


# --------------------------------------------------------------------------------------------
# What a robotics engineer reads off it: the truth's events, marks labelled once, nothing
# overlapping, clipped or covering data


from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.colors import to_hex  # noqa: E402

from sfxeh.io.groundtruth import Event, GroundTruth  # noqa: E402
from sfxeh.render.timeline import AGAINST, FAILURE, figure  # noqa: E402

T0 = 10.0
TRUTH = GroundTruth(T0, (Event("dim", 2.0, 3.0, "environmental_change", "cam"),
                         Event("dead_sonar", 4.0, 5.5, "sensor_malfunction", "sonar")))


def many_alerts(n: int = 60) -> list[dict]:
    """A long replay with an errant expectation every other cycle (each one a planner alert)."""
    return [{"stamp": T0 + 0.1 * k, "fused": None if k % 2 else [0.1, 0.8, 0.1],
             "plan": {"sensors": ["cam", "sonar"]},
             "failure": {"errors": [{"kind": "high_uncertainty"}]} if k % 2 else None,
             "causes": [{"type": "errant_expectation", "sensors": []}] if k % 2 else [],
             "recovery": {"action": "alert_planner"} if k % 2 else None,
             "restored": []} for k in range(n)]


def rendered(*args, **kwargs):
    picture = figure(*args, **kwargs)
    canvas = FigureCanvasAgg(picture)
    canvas.draw()
    return picture, canvas.get_renderer()


def legend_labels(picture) -> list[str]:
    return [t.get_text() for legend in picture.legends for t in legend.get_texts()]


def test_the_truths_events_are_drawn_and_a_missed_one_says_so() -> None:
    """The camera's dimming is classified at 2.0 s; nothing names the sonar during its event."""
    picture, _ = rendered(RECORDS, ["cam", "sonar"], "Door", TRUTH)
    texts = [t.get_text().strip() for ax in picture.axes for t in ax.texts]
    assert texts == ["dim", "dead_sonar: missed"]
    labels = legend_labels(picture)
    assert {"truth: environmental change", "truth: sensor malfunction",
            "truth event missed"} <= set(labels)


def test_each_kind_of_mark_is_labelled_once_however_many_there_are() -> None:
    picture, _ = rendered(many_alerts(), ["cam", "sonar"], "Door")
    labels = legend_labels(picture)
    assert len(labels) == len(set(labels))
    assert labels.count("planner alerted") == 1 and labels.count("failure detected (SFX)") == 1
    assert all(not ax.texts for ax in picture.axes)  # no label per alert


def test_failure_shading_is_not_the_red_of_against() -> None:
    picture, _ = rendered(RECORDS, ["cam", "sonar"], "Door")
    colours = {to_hex(h.get_facecolor()) for legend in picture.legends
               for h, t in zip(legend.legend_handles, legend.get_texts())
               if t.get_text() == "failure detected (SFX)"}
    assert colours == {FAILURE} and FAILURE != AGAINST


def test_lanes_of_sensors_never_in_a_plan_are_dropped() -> None:
    picture, _ = rendered(RECORDS, ["cam", "idle_laser", "sonar"], "Door")
    lanes = [t.get_text() for t in picture.axes[-1].get_yticklabels()]
    assert lanes == ["cam", "sonar"]


def test_a_lane_stays_for_a_sensor_the_truth_names() -> None:
    truth = GroundTruth(T0, (Event("x", 1.0, 2.0, "sensor_malfunction", "idle_laser"),))
    picture, _ = rendered(RECORDS, ["cam", "idle_laser", "sonar"], "Door", truth)
    assert [t.get_text() for t in picture.axes[-1].get_yticklabels()] == [
        "cam", "idle_laser", "sonar"]


def _within(ax, label) -> bool:
    """Whether a tick label is drawn: its tick lies within the axis' view (matplotlib keeps
    ticks beyond the limits, never drawn)."""
    x, y = label.get_position()
    low, high = sorted(ax.get_xlim())
    return label in ax.get_yticklabels() or low <= x <= high


def test_the_legend_is_outside_the_data_and_no_label_is_clipped_or_overlaps() -> None:
    picture, renderer = rendered(many_alerts(), ["a_rather_long_sensor_name", "cam", "sonar"],
                                 "Door", TRUTH)
    whole = picture.bbox
    legend = picture.legends[0].get_window_extent(renderer)
    for ax in picture.axes:
        assert not legend.overlaps(ax.get_window_extent(renderer))
    labels = [t for ax in picture.axes for t in (*ax.get_yticklabels(), *ax.get_xticklabels())
              if t.get_text() and t.get_visible() and _within(ax, t)]
    labels += list(picture.legends[0].get_texts())
    boxes = [t.get_window_extent(renderer) for t in labels]
    for box in boxes:
        assert whole.x0 <= box.x0 and box.x1 <= whole.x1 and whole.y0 <= box.y0 \
            and box.y1 <= whole.y1, "a label is clipped"
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b) or a.width == 0 or b.width == 0, "labels overlap"
