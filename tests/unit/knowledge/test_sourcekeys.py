"""The keys ``check`` reads from a sensor module's source when its functions declare none
(sfxeh.knowledge.sourcekeys), and the warning naming a function whose keys it cannot follow."""

from __future__ import annotations

from pathlib import Path

from test_knowledge import assert_at, copy_kb, copy_of, edit, only, write_module

from sfxeh.knowledge import check_knowledge
from sfxeh.knowledge.sourcekeys import source_keys
from sfxeh import sensing as sensormodule

REPO = Path(__file__).resolve().parents[3]
ROVER = REPO / "tests" / "data" / "outdoor_rover"


def rover_copy(tmp_path: Path) -> Path:
    """The held-out outdoor rover knowledge base: its functions declare nothing."""
    return copy_of(ROVER, tmp_path, "rover")


def keys_of(tmp_path: Path, source: str, challenge: bool = True):
    folder = tmp_path / "mods"
    folder.mkdir(exist_ok=True)
    (folder / "probe.py").write_text(source, encoding="utf-8")
    function = sensormodule.resolve("probe:f", (folder,), None)
    return source_keys(function, challenge)


def test_a_misspelt_expected_key_of_a_held_out_base_is_an_error_with_did_you_mean(tmp_path):
    """The rover's rain_challenge reads expected[sensor]["max"] and declares nothing: a typo in
    preconditions.yaml is caught at check, at its line, not as a KeyError during a run."""
    root = rover_copy(tmp_path)
    edit(root, "preconditions.yaml", "lidar: {max: 2.0}", "lidar: {maxx: 2.0}")
    kb, problems = check_knowledge(root)
    assert kb is None
    assert_at(only(problems), root, "preconditions.yaml", "expected: {lidar",
              "pre-condition 'rain' expected.lidar (read by rover:rain_challenge, as its source "
              "reads them): unknown key 'maxx' (did you mean 'max'?)")


def test_a_required_key_the_source_subscripts_is_missing(tmp_path):
    root = rover_copy(tmp_path)
    edit(root, "preconditions.yaml", "expected: {gps: {min: 5}}", "expected: {gps: {}}")
    problem = only(check_knowledge(root)[1])
    assert "expected.gps (read by rover:satellite_challenge, as its source reads them): " \
        "missing required key 'min'" in problem.message


def test_a_diagnostic_reading_no_params_is_given_one(tmp_path):
    root = rover_copy(tmp_path)
    edit(root, "diagnostics.yaml", "{type: gps, function: rover:flatline_diagnostic}",
         "{type: gps, function: rover:flatline_diagnostic, params: {max_neer: 3}}")
    problem = only(check_knowledge(root)[1], "warning")
    assert problem.line == 2 and "'max_neer' is never read: the source of " \
        "rover:flatline_diagnostic reads no key here" in problem.message


def test_a_misspelt_params_key_of_a_function_without_accepts_is_an_error(tmp_path):
    """The issue's case: max_near misspelt as max_neer became a KeyError, an ERROR and an
    errant expectation; now check refuses it at its line."""
    root = rover_copy(tmp_path)
    module = root / "sensors" / "rover.py"
    text = module.read_text(encoding="utf-8")
    anchor = "    sensor = query.sensors[0]\n    rows = query.scans.get(sensor)\n    if rows is None or len(rows) < 2:"
    assert anchor in text
    module.write_text(text.replace(anchor, '    near = query.params["max_near"]\n' + anchor),
                      encoding="utf-8")
    edit(root, "diagnostics.yaml", "{type: gps, function: rover:flatline_diagnostic}",
         "{type: gps, function: rover:flatline_diagnostic, params: {max_neer: 3}}")
    kb, problems = check_knowledge(root)
    errors = [p for p in problems if p.severity == "error"]
    assert kb is None
    assert [p.line for p in errors] == [2, 3, 4]
    assert "unknown key 'max_neer' (did you mean 'max_near'?)" in errors[0].message
    assert all("missing required key 'max_near'" in p.message for p in errors[1:])


def test_a_skeleton_like_stub_without_accepts_is_read_through_its_helpers(tmp_path):
    """``.get`` with a default is optional; a constant key passed to a helper of the module is
    followed; ``in`` guards make a subscript optional."""
    found = keys_of(tmp_path, """
def _number(params, name, default):
    value = params.get(name, default)
    return float(value)

def f(query):
    p = query.params if isinstance(query.params, dict) else {}
    near = _number(p, "max_near", 1.0)
    far = p["max_far"]
    if "slack" in p:
        slack = p["slack"]
    for camera, entry in p["expected"].items():
        low = entry["min"]
        high = entry.get("max")
    return None
""")
    params = found.accepts.params
    assert {k: v.required for k, v in params.items()} == {
        "max_near": False, "max_far": True, "slack": False}
    assert {k: v.required for k, v in found.accepts.expected.items()} == {
        "min": True, "max": False}
    assert found.params_unknown == () and found.expected_unknown == ()


def test_keys_read_in_ways_that_cannot_be_followed_are_named_with_their_line(tmp_path):
    found = keys_of(tmp_path, """
import json

def f(query):
    name = query.sensors[0]
    level = query.params[name]
    json.dumps(query.params)
    for key in query.params:
        pass
""")
    assert found.accepts.params is None
    assert sorted(found.params_unknown) == [
        "probe.py:6: reads query.params[...] with a key that is not a constant string",
        "probe.py:7: passes query.params to json.dumps(), which check cannot follow",
        "probe.py:8: uses query.params as a whole (for)"]


def test_an_expected_entry_used_as_one_value_takes_any_value(tmp_path):
    found = keys_of(tmp_path, """
def f(query):
    expected = query.params["expected"]
    return [s for s in query.sensors if float(expected[s]) > 2]
""")
    assert isinstance(found.accepts.expected, sensormodule.Key)
    assert found.accepts.expected.fits(5) and found.accepts.expected.fits({"a": 1})


def test_a_function_whose_keys_cannot_be_read_is_named_in_one_warning(tmp_path):
    """The warning names the function and why, once, at the first place it is named."""
    root = copy_kb(tmp_path)
    write_module(root, "opaque", "from sfxeh.sensing import Finding\n"
                 "def diagnostic(query):\n"
                 "    settings = dict(query.params)\n"
                 "    return Finding('denied')\n")
    edit(root, "diagnostics.yaml", "    function: camera:diagnostic\n    params: {min_std: 2.0, "
         "max_saturated: 0.5}\n  - type: color_camera", "    function: opaque:diagnostic\n"
         "    params: {min_std: 2.0}\n  - type: color_camera")
    edit(root, "diagnostics.yaml", "function: camera:diagnostic", "function: opaque:diagnostic")
    kb, problems = check_knowledge(root)
    assert kb is not None
    assert_at(only(problems, "warning"), root, "diagnostics.yaml", "function: opaque:diagnostic",
              "the params keys opaque:diagnostic reads are not checked: it declares none "
              "(@accepts) and its source cannot be followed (opaque.py:3: passes query.params "
              "to dict(), which check cannot follow); declare them with @accepts")


def test_the_shipped_and_held_out_bases_stay_clean():
    for root in (REPO / "knowledge" / "hallway_door", ROVER):
        assert check_knowledge(root)[1] == []
