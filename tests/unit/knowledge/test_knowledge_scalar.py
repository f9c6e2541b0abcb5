"""Scalar sensors (sensors.yaml ``data: scalar``) in a knowledge base: what loads, and each
mistake at its file and line (a misspelt kind with a did-you-mean, a range sensor's keys on a
scalar sensor, a function that reads another kind of data than the sensor sends)."""

from __future__ import annotations

from pathlib import Path

from test_knowledge import assert_at, copy_of, edit, only, write_module

from sfxeh.fusion.vocabulary import DataKind
from sfxeh.knowledge import DATA_KINDS, check_knowledge, load_knowledge
from sfxeh.knowledge.skeleton import create

REPO = Path(__file__).resolve().parents[3]
DOCK = REPO / "scenarios" / "data" / "loading_dock_kb"


def copy_dock(tmp_path: Path) -> Path:
    return copy_of(DOCK, tmp_path, "dock")


def test_the_data_kinds_are_the_vocabulary_s_words() -> None:
    assert DATA_KINDS == ("image", "ranges", "scalar", "none")
    assert DataKind.SCALAR == "scalar"


def test_the_loading_dock_s_plates_are_scalar_sensors() -> None:
    kb = load_knowledge(DOCK)
    assert kb.sensors["weight_plate"].data == DataKind.SCALAR
    assert kb.sensors["weight_plate"].history == 5
    assert kb.sensors["weight_plate"].topic.names == ("/dock/weight_plate/load",)


def test_a_misspelt_data_kind_is_an_error_at_its_line_with_a_did_you_mean(tmp_path: Path) -> None:
    root = copy_dock(tmp_path)
    edit(root, "sensors.yaml", "    data: scalar                  # one reading",
         "    data: scaler                  # one reading")
    problem = only(check_knowledge(root)[1])
    assert_at(problem, root, "sensors.yaml", "data: scaler",
              "sensor 'weight_plate': data must be one of image, ranges, scalar, none, got "
              "'scaler' (did you mean 'scalar'?)")


def test_a_range_on_a_scalar_sensor_is_an_error_at_its_line(tmp_path: Path) -> None:
    root = copy_dock(tmp_path)
    edit(root, "sensors.yaml", "    history: 5                    # earlier",
         "    range: [0, 2000]\n    history: 5                    # earlier")
    assert_at(only(check_knowledge(root)[1]), root, "sensors.yaml", "range: [0, 2000]",
              "range gives a range sensor's [min, max]; this sensor's data is scalar")


def test_a_scalar_sensor_with_an_image_extractor_is_an_error_at_its_extractor(
        tmp_path: Path) -> None:
    root = copy_dock(tmp_path)
    edit(root, "sensors.yaml", "extractor: {function: scalar:level, params: {low: 20.0, "
         "high: 150.0}}", "extractor: {function: camera:vertical_edges}")
    assert_at(only(check_knowledge(root)[1]), root, "sensors.yaml",
              "extractor: {function: camera:vertical_edges}",
              "sensor 'weight_plate' sends scalar data (query.values), but its extractor, "
              "camera:vertical_edges, reads query.frames (image data): it would get none")


def test_a_camera_whose_diagnostic_reads_values_is_an_error_at_the_diagnostic(
        tmp_path: Path) -> None:
    root = copy_dock(tmp_path)
    edit(root, "diagnostics.yaml", "    function: camera:diagnostic",
         "    function: scalar:diagnostic")
    edit(root, "diagnostics.yaml", "params: {min_std: 2.0, max_saturated: 0.5}", "params: {}")
    assert_at(only(check_knowledge(root)[1]), root, "diagnostics.yaml",
              "function: scalar:diagnostic\n    params: {}",
              "sensor 'dock_camera' sends image data (query.frames), but the diagnostic for its "
              "type 'bw_camera', scalar:diagnostic, reads query.values (scalar data)")


def test_a_helper_that_reads_the_query_s_data_is_followed(tmp_path: Path) -> None:
    """The function hands its query to a helper of its module, which reads query.frames."""
    root = copy_dock(tmp_path)
    write_module(root, "helped", "from sfxeh.sensing import Extraction\n"
                 "def _frame(q):\n    return q.frames.get(q.sensors[0])\n"
                 "def belief(query):\n    _frame(query)\n"
                 "    return Extraction((0.0, 0.0, 1.0))\n")
    edit(root, "sensors.yaml", "extractor: {function: scalar:level, params: {low: 20.0, "
         "high: 150.0}}", "extractor: {function: helped:belief}")
    problem = only(check_knowledge(root)[1])
    assert "helped:belief, reads query.frames" in problem.message


def test_a_function_that_reads_no_data_field_is_not_judged(tmp_path: Path) -> None:
    root = copy_dock(tmp_path)
    write_module(root, "blind", "from sfxeh.sensing import Extraction\n"
                 "def belief(query):\n    return Extraction((0.0, 0.0, 1.0))\n")
    edit(root, "sensors.yaml", "extractor: {function: scalar:level, params: {low: 20.0, "
         "high: 150.0}}", "extractor: {function: blind:belief}")
    assert [p for p in check_knowledge(root)[1] if p.severity == "error"] == []


def test_the_skeleton_s_scalar_sensor_checks_once_uncommented(tmp_path: Path) -> None:
    """`sfxeh new` writes a scalar sensor, commented out, and its extractor's stub: uncommented
    as its comment says, the knowledge base is valid and check warns at the stub."""
    written = create(tmp_path / "my_robot")
    sensors = written.knowledge / "sensors.yaml"
    text = sensors.read_text(encoding="utf-8")
    assert "  # - id: weight_plate\n" in text and "  #   data: scalar\n" in text
    text = text.replace("  # - id: weight_plate", "  - id: weight_plate").replace(
        "  #   ", "    ").replace("  outline: {label: Outline}",
                                  "  outline: {label: Outline}\n  load: {label: Load}")
    sensors.write_text(text, encoding="utf-8")
    kb, problems = check_knowledge(written.knowledge)
    assert kb is not None and kb.sensors["weight_plate"].data == "scalar"
    stub = [p for p in problems if "level_extractor is not written yet" in p.message]
    assert len(stub) == 1 and stub[0].severity == "warning"
