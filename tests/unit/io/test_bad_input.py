"""Bad input through ``sfxeh run``: exit status 2 and an error naming the file, the line and what.

Each test writes one scenario that is right but for one thing, runs it with the real command line
(``CliRunner``), and checks the one error line: ``error: FILE:LINE: message``.  The scenarios use
the shipped hallway_door knowledge base and the real data of ``scenarios/data`` by absolute path;
knowledge-base mistakes use a broken copy of hallway_door reached through a scenario.

Also here: the security checks of the issue that ``test_knowledge.py`` does not make (references
to functions a sensor module merely imports, extractor and diagnostic references outside the
sensor-module roots through ``sfxeh check``, Python tags in a scenario file).
"""

from __future__ import annotations

import json
import os
import re
import struct
import subprocess
import sys
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner, Result
from test_knowledge import copy_kb, edit, line_no, write_module

from sfxeh.cli import EXIT_INPUT, main

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "scenarios" / "data"

GOOD = {"ultrasonics": "[1.0, 0.0, 0.0]", "bw_camera": "[0.0, 1.0, 0.0]",
        "color_camera": "[1.0, 0.0, 0.0]"}


def scenario_text(beliefs: dict[str, str] | None = None, *, bw_image: str | None = None,
                  ring: str | None = None, knowledge: str = "hallway_door",
                  extra: str = "", world_extra: str = "") -> str:
    """A dim-lights scenario, one key per line, so that every value has its own line."""
    beliefs = GOOD if beliefs is None else beliefs
    lines = ["name: bad input", f"knowledge: {knowledge}", "plan: door", "beliefs:"]
    lines += [f"  {sensor}: {value}" for sensor, value in beliefs.items()]
    lines += ["world:", "  images:",
              f"    bw_camera: {bw_image or DATA / 'door_dark_bw.png'}",
              f"    color_camera: {DATA / 'door_dark_color.png'}",
              "  ranges:", f"    ultrasonics: {ring or DATA / 'ring.csv'}",
              "  selftest:", "    ultrasonics: pass"]
    lines += [line for line in world_extra.splitlines() if line]
    lines += [line for line in extra.splitlines() if line]
    return "\n".join(lines) + "\n"


def write(folder: Path, text: str, name: str = "scenario.yaml") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def run(*args: str) -> Result:
    return CliRunner().invoke(main, ["run", *args])


def line_starting(path: Path, start: str) -> int:
    """The line of ``path`` that begins (after indentation) with ``start``."""
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if line.lstrip().startswith(start):
            return number
    raise AssertionError(f"no line of {path} begins with {start!r}")


def errors(result: Result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.startswith("error: ")]


def assert_input_error(result: Result, file: Path, line: int | None, *fragments: str) -> str:
    """Exit 2, no account on stdout, and an error line at ``file:line`` with every fragment."""
    assert result.exit_code == EXIT_INPUT, result.output
    assert result.stdout == ""
    where = f"error: {file}:{line}: " if line else f"error: {file}: "
    found = [e for e in errors(result) if e.startswith(where)]
    assert found, f"no error at {where!r} in:\n{result.stderr}"
    for fragment in fragments:
        assert any(fragment in e for e in found), f"{fragment!r} not in {found}"
    assert "Traceback" not in result.output
    return found[0]


def test_the_template_itself_runs() -> None:
    """The scenarios below differ from this one in one thing only."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        result = run("--json", str(write(Path(folder), scenario_text())))
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["status"] == "recovered"


# --------------------------------------------------------------------------------------------
# Beliefs


@pytest.mark.parametrize("value, fragments", [
    ("[.nan, 0.0, 1.0]", ["support is nan, not a finite number"]),
    ("[0.0, .inf, 0.0]", ["against is inf, not a finite number"]),
    ("[-0.5, 1.0, 0.5]", ["support is -0.5, outside [0, 1]"]),
    ("[0.0, 1.5, -0.5]", ["against is 1.5, outside [0, 1]"]),
    (f"[{10 ** 30}, 0, 0]", ["outside [0, 1]"]),
    ("[0.5, 0.2, 0.2]", ["sum to 0.9, not 1"]),
    ("[0.6, 0.6, 0.0]", ["sum to 1.2"]),
    ("'1 0 0'", ["must be three numbers", "'1 0 0'"]),
    ("1.0", ["must be three numbers"]),
    ("[true, false, false]", ["support must be a number, got True"]),
    ("[1.0, '0', 0.0]", ["against must be a number, got '0'"]),
    ("[1.0, 0.0, null]", ["dontknow must be a number, got None"]),
    ("{support: 1.0, against: 0.0, maybe: 0.0}", ["unknown key(s) ['maybe']"]),
    ("{support: 1.0, against: 0.0}", ["dontknow must be a number, got None"]),
    ("[1.0, 0.0]", ["must have 3 values", "got 2"]),
    ("[1.0, 0.0, 0.0, 0.0]", ["must have 3 values", "got 4"]),
    ("[]", ["must have 3 values", "got 0"]),
])
def test_a_bad_belief_names_the_sensor_and_its_line(tmp_path: Path, value: str,
                                                    fragments: list[str]) -> None:
    path = write(tmp_path, scenario_text({**GOOD, "bw_camera": value}))
    result = run(str(path))
    message = assert_input_error(result, path, line_starting(path, "bw_camera:"), *fragments)
    assert "bw_camera" in message
    assert len(errors(result)) == 1, result.stderr


def test_a_belief_for_an_undeclared_sensor(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text({**GOOD, "sonar_front": "[1.0, 0.0, 0.0]"}))
    assert_input_error(run(str(path)), path, line_starting(path, "sonar_front:"),
                       "sensor 'sonar_front' in beliefs is not declared", "sensors.yaml")


def test_no_belief_for_a_body_of_the_plan(tmp_path: Path) -> None:
    """No belief and no image to extract one from (whether or not the camera has an extractor)."""
    beliefs = {k: v for k, v in GOOD.items() if k != "color_camera"}
    text = "".join(line for line in scenario_text(beliefs).splitlines(keepends=True)
                   if not line.lstrip().startswith("color_camera:"))
    path = write(tmp_path, text)
    assert_input_error(run(str(path)), path, line_starting(path, "beliefs:"),
                       "no belief for sensor(s) color_camera of plan 'door'")


def test_beliefs_that_are_not_a_mapping(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text({}).replace("beliefs:\n", "beliefs: [1, 0, 0]\n"))
    assert_input_error(run(str(path)), path, line_starting(path, "beliefs:"),
                       "beliefs must map sensor ids to [support, against, dontknow]")


def test_every_bad_belief_is_reported_in_one_run(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text({"ultrasonics": "[.nan, 0, 1]", "bw_camera": "[2, 0, 0]",
                                          "color_camera": "'x'"}))
    result = run(str(path))
    assert result.exit_code == EXIT_INPUT
    lines = {int(re.match(rf"error: {re.escape(str(path))}:(\d+):", e).group(1))
             for e in errors(result)}
    assert lines == {line_starting(path, f"{s}:") for s in GOOD}


# --------------------------------------------------------------------------------------------
# Images


def _png(width: int, height: int, color_type: int, depth: int, value: int) -> bytes:
    """A minimal PNG written by hand (OpenCV cannot write gray+alpha or choose the depth)."""
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[color_type]
    row = b"\x00" + bytes([value]) * (width * channels * depth // 8)

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(
            ">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, depth, color_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(row * height)) + chunk(b"IEND", b""))


def _image_error(tmp_path: Path, image: Path, *fragments: str) -> None:
    path = write(tmp_path, scenario_text(bw_image=str(image)))
    result = run(str(path))
    assert_input_error(result, path, line_starting(path, "bw_camera: /"), "image file for bw_camera",
                       str(image), *fragments)
    assert len(errors(result)) == 1, result.stderr


def test_image_file_missing(tmp_path: Path) -> None:
    _image_error(tmp_path, tmp_path / "no_such.png", "not found")


def test_image_file_truncated(tmp_path: Path) -> None:
    whole = (DATA / "door_dark_bw.png").read_bytes()
    image = tmp_path / "half.png"
    image.write_bytes(whole[: len(whole) // 2])
    _image_error(tmp_path, image, "not a readable image", "truncated")


@pytest.mark.parametrize("content", [b"hello, I am not a picture\n", b"", b"\x89PNG\r\n\x1a\n"],
                         ids=["text", "empty", "signature-only"])
def test_image_file_that_is_not_an_image(tmp_path: Path, content: bytes) -> None:
    image = tmp_path / "fake.png"
    image.write_bytes(content)
    _image_error(tmp_path, image, "not a readable image")


def test_image_that_is_a_folder(tmp_path: Path) -> None:
    image = tmp_path / "frames.png"
    image.mkdir()
    _image_error(tmp_path, image, "is a directory, not a regular file")


def test_16_bit_image(tmp_path: Path) -> None:
    image = tmp_path / "deep.png"
    image.write_bytes(_png(32, 32, 0, 16, 120))
    _image_error(tmp_path, image, "is uint16, expected 8-bit")


@pytest.mark.parametrize("width, height", [(4, 4), (64, 7), (1, 200)])
def test_image_too_small_for_a_camera_frame(tmp_path: Path, width: int, height: int) -> None:
    image = tmp_path / "tiny.png"
    image.write_bytes(_png(width, height, 0, 8, 120))
    _image_error(tmp_path, image, f"is {width}x{height}, too small")


def test_a_bad_frame_in_a_list_of_frames_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "bad.png"
    bad.write_text("not an image")
    path = write(tmp_path, scenario_text(bw_image=f"[{DATA / 'door_dark_bw.png'}, {bad}]"))
    assert_input_error(run(str(path)), path, line_starting(path, "bw_camera: [/"), str(bad),
                       "not a readable image")


def test_image_for_a_sensor_that_reads_ranges(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text().replace(
        "  images:\n", f"  images:\n    ultrasonics: {DATA / 'door_bw.png'}\n"))
    assert_input_error(run(str(path)), path, line_starting(path, "ultrasonics: /"),
                       "sensor 'ultrasonics' does not read images (its data is 'ranges')")


@pytest.mark.parametrize("color_type, channels", [(4, "gray+alpha"), (6, "RGBA")])
def test_an_alpha_channel_is_dropped_not_an_error(tmp_path: Path, color_type: int,
                                                  channels: str) -> None:
    """OpenCV decodes gray+alpha (2 channels) and RGBA PNGs to BGRA; the alpha is dropped, so the
    frame keeps its light: a 120-gray frame with alpha measures 120, above the threshold 110, and
    the light challenge does not confirm a change for the b&w camera."""
    image = tmp_path / "alpha.png"
    image.write_bytes(_png(64, 64, color_type, 8, 120))
    path = write(tmp_path, scenario_text(bw_image=str(image)))
    result = run("--json", str(path))
    assert result.exit_code == 0, result.output
    challenge = json.loads(result.stdout)["tests"][0]
    assert challenge["name"] == "challenge:light_intensity", channels
    assert challenge["evidence"]["mean"]["bw_camera"] == pytest.approx(120.0)


def _bomb(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height gray pixels, with a few bytes of data."""
    png = _png(16, 16, 0, 8, 0)
    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    ihdr = b"IHDR" + header
    return png[:8] + struct.pack(">I", 13) + ihdr + struct.pack(
        ">I", zlib.crc32(ihdr) & 0xFFFFFFFF) + png[33:]


def _when_decoding(monkeypatch: pytest.MonkeyPatch, content: bytes, error: BaseException) -> None:
    """``cv2.imdecode`` raises ``error`` for that file's content and decodes every other."""
    import cv2

    real = cv2.imdecode

    def decode(buffer: Any, flags: int) -> Any:
        if bytes(buffer) == content:
            raise error
        return real(buffer, flags)

    monkeypatch.setattr(cv2, "imdecode", decode)


def test_regression_a_decompression_bomb_is_refused_from_its_header(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A PNG of a few hundred bytes claiming 30000x30000 pixels decoded to 900 MB."""
    image = tmp_path / "bomb.png"
    image.write_bytes(_bomb(30000, 30000))
    assert image.stat().st_size < 200
    _when_decoding(monkeypatch, image.read_bytes(), AssertionError("the bomb was decoded"))
    _image_error(tmp_path, image, "is 30000x30000 (900,000,000 pixels), more than the limit of "
                 "50,000,000 pixels (set SFXEH_MAX_IMAGE_PIXELS")


def test_the_pixel_limit_is_set_by_the_environment(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    image = DATA / "door_dark_bw.png"  # 480x480, the colour frame is smaller
    path = write(tmp_path, scenario_text(bw_image=str(image)))
    monkeypatch.setenv("SFXEH_MAX_IMAGE_PIXELS", "230400")
    assert run(str(path)).exit_code == 0
    monkeypatch.setenv("SFXEH_MAX_IMAGE_PIXELS", "230_399")
    _image_error(tmp_path, image, "is 480x480 (230,400 pixels), more than the limit of 230,399 "
                 "pixels")
    monkeypatch.setenv("SFXEH_MAX_IMAGE_PIXELS", "lots")
    result = run(str(path))
    assert result.exit_code == EXIT_INPUT
    assert "SFXEH_MAX_IMAGE_PIXELS must be a positive whole number of pixels, got 'lots'" \
        in result.stderr


def test_regression_out_of_memory_while_decoding_is_reported_as_such(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _when_decoding(monkeypatch, (DATA / "door_dark_bw.png").read_bytes(), MemoryError())
    _image_error(tmp_path, DATA / "door_dark_bw.png",
                 "could not be decoded: out of memory for its 480x480 pixels (PNG)")


def test_regression_a_frame_listed_many_times_is_decoded_once(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import cv2

    from sfxeh.io.scenario import load_scenario

    calls: list[int] = []
    real = cv2.imdecode

    def counting(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(cv2, "imdecode", counting)
    frame = DATA / "door_dark_bw.png"
    alias = tmp_path / "same.png"
    alias.symlink_to(frame)
    path = write(tmp_path, scenario_text(bw_image=f"[{frame}, {frame}, {alias}, {frame}]"))
    frames = load_scenario(path).world.frames["bw_camera"]
    assert len(frames) == 4 and all(f is frames[0] for f in frames)
    assert len(calls) == 2  # the b&w frame once, the colour frame once


# --------------------------------------------------------------------------------------------
# Range files


def _ranges(tmp_path: Path, text: str) -> tuple[Path, Result]:
    ring = tmp_path / "ring.csv"
    ring.write_text(text, encoding="utf-8")
    path = write(tmp_path, scenario_text(ring=str(ring)))
    return ring, run(str(path))


def test_range_scan_with_a_missing_column_names_the_csv_line(tmp_path: Path) -> None:
    ring, result = _ranges(tmp_path, "# two scans\n1.0,2.0,3.0\n1.0,2.0\n")
    assert_input_error(result, ring, 3, "range scan for ultrasonics has 2 columns, expected 3")


def test_range_scan_with_an_extra_column(tmp_path: Path) -> None:
    ring, result = _ranges(tmp_path, "1.0,2.0\n1.0,2.0\n1.0,2.0,3.0\n")
    assert_input_error(result, ring, 3, "has 3 columns, expected 2")


@pytest.mark.parametrize("row, fragment", [("1.0,abc,3.0", "not numbers"),
                                           ("1.0,,3.0", "not numbers"),
                                           ("1.0;2.0;3.0", "not numbers"),
                                           ("1.0,inf,3.0", "infinite range")])
def test_range_scan_that_is_not_numbers(tmp_path: Path, row: str, fragment: str) -> None:
    ring, result = _ranges(tmp_path, f"1.0,2.0,3.0\n{row}\n")
    assert_input_error(result, ring, 2, "range scan for ultrasonics", fragment)


@pytest.mark.parametrize("text", ["", "# only a comment\n\n   \n"], ids=["empty", "comments"])
def test_range_file_with_no_scan(tmp_path: Path, text: str) -> None:
    ring, result = _ranges(tmp_path, text)
    path = tmp_path / "scenario.yaml"
    assert_input_error(result, path, line_starting(path, "ultrasonics: /"),
                       "range file for ultrasonics holds no scan", str(ring))


def test_range_file_missing_or_not_text(tmp_path: Path) -> None:
    ring = tmp_path / "ring.csv"
    ring.write_bytes(b"1.0, 2.0\n\xff\xfe\x00binary")
    path = write(tmp_path, scenario_text(ring=str(ring)))
    assert_input_error(run(str(path)), ring, 2, "range scan for ultrasonics: not UTF-8 text")
    path = write(tmp_path, scenario_text(ring=str(tmp_path / "gone.csv")))
    assert_input_error(run(str(path)), path, line_starting(path, "ultrasonics: /"),
                       "range file for ultrasonics not found")


@pytest.mark.parametrize("make, what", [
    (os.mkfifo, "is a FIFO (named pipe), not a regular file"),
    (lambda p: p.symlink_to("/dev/zero"), "is a character device, not a regular file"),
    (lambda p: p.mkdir(), "is a directory, not a regular file"),
], ids=["fifo", "device", "directory"])
def test_regression_a_range_file_that_is_not_a_regular_file_is_refused_unread(
        tmp_path: Path, make: Any, what: str) -> None:
    ring = tmp_path / "ring.csv"
    make(ring)
    path = write(tmp_path, scenario_text(ring=str(ring)))
    assert_input_error(run(str(path)), path, line_starting(path, "ultrasonics: /"),
                       f"range file for ultrasonics {what}: {ring}")


def test_a_range_file_over_the_size_limit_is_refused_unread(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from sfxeh.io import worlddata

    monkeypatch.setattr(worlddata, "MAX_RANGE_BYTES", 4096)
    ring = tmp_path / "ring.csv"
    ring.write_text("1.5, 2.5, 3.5\n" * 400)
    path = write(tmp_path, scenario_text(ring=str(ring)))
    assert_input_error(run(str(path)), path, line_starting(path, "ultrasonics: /"),
                       "range file for ultrasonics is 5.5 KiB, more than the limit of 4.0 KiB")


def test_regression_a_range_line_over_the_length_limit_names_its_line(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from sfxeh.io import worlddata

    scans = (DATA / "ring.csv").read_text().splitlines()
    longest = max(len(scan) for scan in scans) + 1  # with its newline
    monkeypatch.setattr(worlddata, "MAX_RANGE_LINE", longest)
    ring = tmp_path / "ring.csv"
    ring.write_text("\n".join(scans) + "\n")
    path = write(tmp_path, scenario_text(ring=str(ring)))
    assert run(str(path)).exit_code == 0
    ring.write_text("# a comment\n" + scans[0] + "\n" + scans[1] + ",1.0\n")
    assert_input_error(run(str(path)), ring, 3, "range scan for ultrasonics: line longer than "
                       f"{longest} bytes")


def test_range_memory_is_in_proportion_to_the_data(tmp_path: Path) -> None:
    """Peak memory while reading was 14 to 27 times the file (a list of Python floats per
    line, the whole text and its lines); now the values take 8 bytes each, about 1.3 times
    this file, and the peak stays under 3 times it (the flat array grows by copying)."""
    import tracemalloc

    from sfxeh.common.errors import Problems
    from sfxeh.io.worlddata import read_ranges

    rng = np.random.default_rng(7)
    ring = tmp_path / "ring.csv"
    scans = rng.uniform(0.2, 9.9, size=(400, 180)).round(3)
    ring.write_text("\n".join(", ".join(f"{v:.3f}" for v in row) for row in scans) + "\n")
    size = ring.stat().st_size
    tracemalloc.start()
    try:
        read = read_ranges(Problems("s"), ring, None, "ultrasonics")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert read is not None and np.array_equal(read, scans)
    assert peak < 3 * size, f"peak {peak} bytes for a file of {size} bytes"


# --------------------------------------------------------------------------------------------
# Unknown keys and values


@pytest.mark.parametrize("extra, start, fragments", [
    ("plans: door_arcs", "plans:", ["unknown key 'plans'", "allowed: name, description"]),
    ("expected: {status: recovered}", "expected:", ["unknown key 'expected'"]),
    ("termination: first_change", "termination:", ["termination must be one of"]),
    ("choose: best", "choose:", ["choose must be one of certainty, first"]),
    ("expect: recovered", "expect:", ["expect must be a mapping"]),
])
def test_unknown_or_bad_top_level_keys(tmp_path: Path, extra: str, start: str,
                                       fragments: list[str]) -> None:
    path = write(tmp_path, scenario_text(extra=extra))
    assert_input_error(run(str(path)), path, line_starting(path, start), *fragments)


@pytest.mark.parametrize("world_extra, start, fragments", [
    ("  image: {bw_camera: x.png}", "image:", ["world: unknown key 'image'",
                                               "allowed: images, ranges"]),
    ("  environment: {lights: ok}", "environment:", ["pre-condition 'lights' in "
                                                     "world.environment is not declared"]),
    ("  environment: {light_intensity: dark}", "environment:",
     ["world.environment.light_intensity: must be ok or violated, got 'dark'"]),
    ("  available: [ultrasonics, sonar_front]", "available:",
     ["sensor 'sonar_front' in world.available is not declared"]),
    ("  available: ultrasonics", "available:", ["world.available must be a list"]),
])
def test_unknown_or_bad_world_keys(tmp_path: Path, world_extra: str, start: str,
                                   fragments: list[str]) -> None:
    path = write(tmp_path, scenario_text(world_extra=world_extra))
    assert_input_error(run(str(path)), path, line_starting(path, start), *fragments)


def test_bad_self_test_outcome_and_unknown_sensor_in_world(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text().replace("    ultrasonics: pass",
                                                   "    ultrasonics: ok\n    sonar_x: pass"))
    result = run(str(path))
    assert_input_error(result, path, line_starting(path, "ultrasonics: ok"),
                       "world.selftest.ultrasonics: must be pass or fail, got 'ok'")
    assert_input_error(result, path, line_starting(path, "sonar_x:"),
                       "sensor 'sonar_x' in world.selftest is not declared")


def test_unknown_plan_and_missing_required_keys(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text().replace("plan: door", "plan: doors"))
    assert_input_error(run(str(path)), path, line_starting(path, "plan:"),
                       "plan 'doors' is not in the sensing strategy", "plans: door, door_arcs")
    path = write(tmp_path, "name: nothing else\n", "bare.yaml")
    result = run(str(path))
    assert_input_error(result, path, 1, "missing required key 'knowledge'")
    assert len(errors(result)) == 1, result.stderr


def test_a_scenario_that_is_not_a_mapping_or_is_empty(tmp_path: Path) -> None:
    assert_input_error(run(str(write(tmp_path, "- a\n- b\n", "list.yaml"))),
                       tmp_path / "list.yaml", None, "a scenario must be a mapping")
    assert_input_error(run(str(write(tmp_path, "# nothing\n", "empty.yaml"))),
                       tmp_path / "empty.yaml", None, "empty scenario file")


# --------------------------------------------------------------------------------------------
# A batch: the bad scenario is reported, the others still run


def test_in_a_batch_one_bad_scenario_does_not_stop_the_others(tmp_path: Path) -> None:
    write(tmp_path, scenario_text(), "a_good.yaml")
    bad = write(tmp_path, scenario_text({**GOOD, "bw_camera": "[0.5, 0.2, 0.2]"}), "b_bad.yaml")
    write(tmp_path, scenario_text({**GOOD, "ultrasonics": "[0.0, 1.0, 0.0]"}), "c_good.yaml")
    result = run("--json", str(tmp_path))
    assert result.exit_code == EXIT_INPUT
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert [Path(d["scenario"]).name for d in lines] == ["a_good.yaml", "c_good.yaml"]
    assert all(d["status"] in ("recovered", "replanned", "planner_alerted") for d in lines)
    assert errors(result) == [e for e in errors(result) if e.startswith(f"error: {bad}:")]
    assert len(errors(result)) == 1 and "sum to" in errors(result)[0]


def test_in_a_text_batch_the_summary_marks_the_bad_scenario(tmp_path: Path) -> None:
    write(tmp_path, scenario_text(), "a_good.yaml")
    write(tmp_path, scenario_text(bw_image=str(tmp_path / "nowhere.png")), "b_bad.yaml")
    result = run(str(tmp_path))
    assert result.exit_code == EXIT_INPUT
    summary = {line.split()[0]: line.split()[1:] for line in result.stdout.splitlines()
               if line.startswith(str(tmp_path))}
    assert summary[str(tmp_path / "a_good.yaml")][0] == "recovered"
    assert summary[str(tmp_path / "b_bad.yaml")] == ["invalid", "input"]
    assert "Status: recovered" in result.stdout


# --------------------------------------------------------------------------------------------
# Knowledge-base mistakes, reached through a scenario


def _broken_kb_run(tmp_path: Path, file: str, old: str, new: str) -> tuple[Path, Path, Result]:
    root = copy_kb(tmp_path)
    edit(root, file, old, new)
    path = write(tmp_path, scenario_text(knowledge=root.name))
    return root, path, run(str(path))


@pytest.mark.parametrize("file, old, new, at, fragments", [
    ("sensors.yaml", "    selftest: true\n", "    selftest: [true\n", "selftest:",
     ["YAML error", "not closed"]),
    ("sensors.yaml", "    selftest: true\n", "    selftest: maybe\n", "selftest:",
     ["selftest must be true or false, got str 'maybe'"]),
    ("sensors.yaml", "    selftest: true\n", "    selftest: true\n    colour: red\n", "colour:",
     ["unknown key 'colour'"]),
    ("recovery.yaml", "max_rounds: 3", "max_rounds: three", "max_rounds:",
     ["max_rounds must be an integer"]),
    ("strategy.yaml", "  high_conflict: 0.5", "  high_conflict: 5", "high_conflict:",
     ["high_conflict is 5, outside [0, 1]"]),
    ("preconditions.yaml", "challenge: camera:intensity_challenge",
     "challenge: camera:no_such_challenge", "challenge:", ["defines no function 'no_such_challenge'"]),
    ("diagnostics.yaml", "function: ultrasonics:diagnostic", "function: sonar_ring:diagnostic",
     "function: sonar_ring", ["no sensor module sonar_ring.py"]),
    ("diagnostics.yaml", "function: ultrasonics:diagnostic", "function: os:system",
     "function: os:system", ["no sensor module os.py"]),
])
def test_a_broken_knowledge_base_fails_the_scenario_with_its_own_file_and_line(
        tmp_path: Path, file: str, old: str, new: str, at: str, fragments: list[str]) -> None:
    root, path, result = _broken_kb_run(tmp_path, file, old, new)
    assert_input_error(result, path, line_starting(path, "knowledge:"),
                       f"knowledge base '{root.name}' fails check")
    assert_input_error(result, root / file, line_no(root, file, at), *fragments)


# --------------------------------------------------------------------------------------------
# Security: what test_knowledge.py does not already cover


def _kb_with_module(tmp_path: Path, source: str) -> Path:
    root = copy_kb(tmp_path)
    (root / "sensors").mkdir()
    (root / "sensors" / "sneaky.py").write_text(source, encoding="utf-8")
    return root


@pytest.mark.parametrize("name", ["system", "rmtree", "evil", "loads", "Finding", "np"])
def test_only_functions_a_sensor_module_defines_resolve_not_what_it_imports(
        tmp_path: Path, name: str) -> None:
    """``sneaky:system`` names a file in a sensor-module root, but ``os.system`` is not a function
    the module defines: a reference cannot reach arbitrary callables through an import."""
    root = _kb_with_module(tmp_path, "from os import system\nfrom shutil import rmtree\n"
                           "from json import loads\nimport numpy as np\n"
                           "from sfxeh.sensing import Finding\nevil = eval\n\n"
                           "def diagnostic(query):\n    return Finding('denied')\n")
    edit(root, "diagnostics.yaml", "function: ultrasonics:diagnostic", f"function: sneaky:{name}")
    result = CliRunner().invoke(main, ["check", str(root)])
    assert result.exit_code == EXIT_INPUT
    line = line_no(root, "diagnostics.yaml", "function: sneaky:")
    assert f"error: {root / 'diagnostics.yaml'}:{line}: " in result.stdout
    assert f"defines no function {name!r}" in result.stdout


@pytest.mark.parametrize("reference, fragment", [
    ("os:system", "no sensor module os.py"),
    ("builtins:eval", "no sensor module builtins.py"),
    ("os.path:join", "is not 'module:function'"),
    ("camera:np.load", "is not 'module:function'"),
    ("/etc/passwd:x", "is not 'module:function'"),
    ("__builtins__:eval", "no sensor module __builtins__.py"),
])
def test_extractor_references_outside_the_roots_are_check_errors(
        tmp_path: Path, reference: str, fragment: str) -> None:
    root = copy_kb(tmp_path)
    edit(root, "sensors.yaml", "    extractor: {function: camera:vertical_edges}    #",
         f"    extractor: {{function: '{reference}'}}    #")
    result = CliRunner().invoke(main, ["check", str(root)])
    assert result.exit_code == EXIT_INPUT
    line = line_no(root, "sensors.yaml", f"    extractor: {{function: '{reference}'}}")
    assert f"error: {root / 'sensors.yaml'}:{line}: " in result.stdout, result.stdout
    assert fragment in result.stdout


def test_a_python_tag_in_a_scenario_runs_nothing(tmp_path: Path) -> None:
    marker = tmp_path / "PWNED"
    path = write(tmp_path, scenario_text().replace(
        "name: bad input", f"name: !!python/object/apply:os.system ['touch {marker}']"))
    assert_input_error(run(str(path)), path, 1, "YAML error", "no Python tags")
    assert not marker.exists()


def test_a_missing_belief_is_reported_beside_other_mistakes(tmp_path: Path) -> None:
    """A misspelt sensor used to hide the missing belief of the sensor it was meant to be."""
    path = tmp_path / "typo.yaml"
    path.write_text("knowledge: hallway_door\nbeliefs:\n  ultrasonics: [1, 0, 0]\n"
                    "  bw_camara: [0, 1, 0]\n  color_camera: [1, 0, 0]\n")
    result = CliRunner().invoke(main, ["run", str(path)])
    assert result.exit_code == EXIT_INPUT
    assert f"error: {path}:4: sensor 'bw_camara' in beliefs is not declared" in result.output
    assert f"error: {path}:2: no belief for sensor(s) bw_camera of plan 'door'" in result.output


# --------------------------------------------------------------------------------------------
# Every input bounded: YAML aliases, files that are not regular files


def _laughs_flow(levels: int) -> str:
    """A flow mapping holding ``10 ** (levels + 1)`` values through nested aliases."""
    items = ["x0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    items += [f"x{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 10)}]" for i in range(1, levels + 1)]
    return "{" + ", ".join(items) + "}"


def test_regression_billion_laughs_in_a_preconditions_expected_fail_check(tmp_path: Path) -> None:
    """It passed ``check`` and then hung every run, expanded into each EHKS's JSON."""
    root = copy_kb(tmp_path)
    edit(root, "preconditions.yaml", "bw_camera: {min: 110}",
         f"bw_camera: {{min: 110, note: {_laughs_flow(8)}}}")
    checked = CliRunner().invoke(main, ["check", str(root)])
    assert checked.exit_code == EXIT_INPUT
    where = f"{root / 'preconditions.yaml'}:{line_no(root, 'preconditions.yaml', 'bw_camera:')}"
    assert f"error: {where}: YAML error: aliases expand this to more than 1,000,000 values" \
        in checked.stdout
    path = write(tmp_path, scenario_text(knowledge=root.name))
    assert_input_error(run(str(path)), path, line_starting(path, "knowledge:"), "fails check")


def test_billion_laughs_in_a_scenario_are_refused_at_their_line(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text(extra=f"description: {_laughs_flow(9)}"))
    assert_input_error(run(str(path)), path, line_starting(path, "description:"),
                       "aliases expand this to more than 1,000,000 values")


def test_aliases_within_the_limit_run(tmp_path: Path) -> None:
    root = copy_kb(tmp_path)
    # camera:intensity_challenge declares the keys it reads (no "note"): a challenge that
    # declares nothing takes the aliased value
    write_module(root, "notes", "from sfxeh.sensing import Finding\n"
                 "def challenge(query):\n    return Finding('denied', reason='noted')\n")
    edit(root, "preconditions.yaml", "challenge: camera:intensity_challenge",
         "challenge: notes:challenge")
    edit(root, "preconditions.yaml", "bw_camera: {min: 110}",
         f"bw_camera: {{min: 110, note: {_laughs_flow(3)}}}")
    path = write(tmp_path, scenario_text(knowledge=root.name, extra=f"description: "
                                         f"{_laughs_flow(4)}"))
    result = run("--json", str(path))
    assert result.exit_code == 0, result.output
    (pre,) = json.loads(result.stdout)["trace"]["ehks"]["environmental_preconditions"]
    assert len(pre["expected"]["bw_camera"]["note"]["x3"]) == 10


@pytest.mark.parametrize("make, what", [
    (os.mkfifo, "is a FIFO (named pipe), not a regular file"),
    (lambda p: p.symlink_to("/dev/zero"), "is a character device, not a regular file"),
], ids=["fifo", "device"])
def test_a_scenario_that_is_not_a_regular_file_is_named_for_what_it_is(
        tmp_path: Path, make: Any, what: str) -> None:
    path = tmp_path / "odd.yaml"
    make(path)
    result = run(str(path))
    assert result.exit_code == EXIT_INPUT
    assert f"error: {path}: file {what}" in result.stderr


@pytest.mark.parametrize("file", ["sensors.yaml", "strategy.yaml"])
def test_regression_a_knowledge_base_file_linked_to_dev_zero_is_refused(tmp_path: Path,
                                                                        file: str) -> None:
    root = copy_kb(tmp_path)
    (root / file).unlink()
    (root / file).symlink_to("/dev/zero")
    checked = CliRunner().invoke(main, ["check", str(root)])
    assert checked.exit_code == EXIT_INPUT
    assert f"error: {root / file}: file is a character device, not a regular file" \
        in checked.stdout
    path = write(tmp_path, scenario_text(knowledge=root.name))  # run reads it as well
    assert_input_error(run(str(path)), root / file, None, "is a character device")


@pytest.mark.parametrize("link, what", [("sensors", "a symbolic link loop"),
                                        ("/nowhere", "a broken symbolic link (to '/nowhere'")])
def test_regression_a_sensors_folder_that_is_a_bad_link_is_an_error_not_a_crash(
        tmp_path: Path, link: str, what: str) -> None:
    root = copy_kb(tmp_path)
    (root / "sensors").symlink_to(link)
    checked = CliRunner().invoke(main, ["check", str(root)])
    assert checked.exit_code == EXIT_INPUT, checked.output
    assert f"error: {root / 'sensors'}: this is {what}" in checked.stdout
    path = write(tmp_path, scenario_text(knowledge=root.name))
    assert_input_error(run(str(path)), root / "sensors", None, what)


# --------------------------------------------------------------------------------------------
# Command-line paths: what the path is, never a traceback

LONG = "x" * 300  # longer than the file-name limit (255 bytes on Linux file systems)


@pytest.mark.parametrize("args", [
    ["run", f"{LONG}.yaml"], ["run", LONG], ["run", f"/tmp/{LONG}/s.yaml"], ["check", LONG],
    ["plan", LONG], ["plan", "hallway_door", "--scenario", f"{LONG}.yaml"],
    ["shell", "--knowledge", LONG], ["shell", "--scenario", f"{LONG}.yaml"],
    ["cases", "list", "--library", LONG], ["plan", "hallway_door", "-o", LONG],
], ids=lambda args: " ".join(a if len(a) < 20 else "LONG" for a in args))
def test_regression_a_path_longer_than_the_file_name_limit_exits_2_saying_so(
        args: list[str]) -> None:
    result = CliRunner().invoke(main, args, input="")
    assert result.exit_code == EXIT_INPUT, (result.output, result.exception)
    assert "a name too long for the file system" in result.output
    assert "Traceback" not in result.output


@pytest.mark.parametrize("make, what", [
    (lambda p: p.write_text("not a folder"), "is a regular file, not a knowledge base folder"),
    (os.mkfifo, "is a FIFO (named pipe), not a knowledge base folder"),
    (lambda p: p.symlink_to(p), "is a symbolic link loop"),
], ids=["file", "fifo", "link loop"])
def test_check_says_what_the_knowledge_path_is(tmp_path: Path, make: Any, what: str) -> None:
    odd = tmp_path / "kb"
    make(odd)
    result = CliRunner().invoke(main, ["check", str(odd)])
    assert result.exit_code == EXIT_INPUT
    assert f"error: {odd}: {what}" in result.stdout
    planned = CliRunner().invoke(main, ["plan", str(odd)])
    assert planned.exit_code == EXIT_INPUT and what.split(",")[0] in planned.stderr


def test_regression_a_plan_nested_1200_deep_checks_runs_and_is_drawn(tmp_path: Path) -> None:
    """It ended in RecursionError in check, run and plan."""
    root = copy_kb(tmp_path)
    depth = 1200
    edit(root, "sensors.yaml", "descriptions:\n", "descriptions:\n" + "".join(
        f"  n{i}: {{label: N{i}}}\n" for i in range(depth)))
    edit(root, "strategy.yaml", "      hallway_door: [cornerness, vertical_edges, color]\n",
         "      hallway_door: [n0, vertical_edges, color]\n"
         + "".join(f"      n{i}: [n{i + 1}]\n" for i in range(depth - 1))
         + f"      n{depth - 1}: [cornerness]\n")
    checked = CliRunner().invoke(main, ["check", str(root)])
    assert checked.exit_code == 0, checked.output
    path = write(tmp_path, scenario_text(knowledge=root.name))
    ran = run("--json", str(path))
    assert ran.exit_code == 0, ran.output
    assert json.loads(ran.stdout)["status"] == "recovered"
    tree = CliRunner().invoke(main, ["plan", str(root), "--plan", "door"])
    assert tree.exit_code == 0 and f"n{depth - 1} (N{depth - 1})" in tree.stdout
    drawn = CliRunner().invoke(main, ["plan", str(root), "--plan", "door", "--format", "svg"])
    assert drawn.exit_code == EXIT_INPUT and "pixels a side" in drawn.stderr


# --------------------------------------------------------------------------------------------
# Text output survives any string


def _sfxeh(*args: str, cwd: Path) -> "subprocess.CompletedProcess[bytes]":
    """The real command with a strict UTF-8 stdout and stderr (what a UTF-8 terminal gives)."""
    env = {**os.environ, "PYTHONIOENCODING": "utf-8:strict", "LC_ALL": "C.UTF-8"}
    return subprocess.run([sys.executable, "-m", "sfxeh.cli", *args], capture_output=True,
                          cwd=cwd, env=env, timeout=120)


def test_regression_a_lone_surrogate_in_a_scenario_name_is_printed_escaped(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text(extra='description: x').replace(
        "name: bad input", 'name: "lone \\ud800 surrogate"'))
    done = _sfxeh("run", str(path), cwd=tmp_path)
    assert done.returncode == 0, done.stderr.decode(errors="replace")
    assert done.stdout.decode("utf-8").startswith("== lone \\ud800 surrogate")


def test_regression_a_file_name_that_is_not_utf8_is_printed_escaped(tmp_path: Path) -> None:
    folder = tmp_path / "batch"
    folder.mkdir()
    odd = os.fsdecode(b"\xff\xfe.yaml")
    write(folder, scenario_text(), odd)
    write(folder, scenario_text(), "plain.yaml")
    done = _sfxeh("run", "batch", cwd=tmp_path)
    assert done.returncode == 0, done.stderr.decode(errors="replace")
    out, err = done.stdout.decode("utf-8"), done.stderr.decode("utf-8")
    assert "batch/\\udcff\\udcfe.yaml" in out and "batch/\\udcff\\udcfe.yaml" in err
