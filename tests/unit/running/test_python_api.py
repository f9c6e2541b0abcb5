"""Every command's work callable from Python: replay and scenario batches give what the CLI
prints, from records (docs/reference/python-api.md)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from sfxeh.cli import main
from sfxeh.common.errors import InputError
from sfxeh.running.batch import run_scenarios
from sfxeh.running.replay import open_replay, replay
from test_cli_replay import KB, robot_log

REPO = Path(__file__).resolve().parents[3]


def test_replay_from_python_gives_the_records_the_cli_prints(tmp_path: Path) -> None:
    log = robot_log(tmp_path / "log")
    result = replay(log, KB)
    printed = CliRunner().invoke(main, ["replay", str(log), KB, "--json"], catch_exceptions=False)
    lines = [json.loads(line) for line in printed.stdout.splitlines()]
    cycles, summary = lines[:-1], lines[-1]["summary"]

    def stable(record: dict) -> dict:  # wall-clock timings differ run to run
        return {k: v for k, v in record.items() if not k.endswith("_ms")}

    assert [stable(r) for r in result.records] == [stable(c) for c in cycles]
    assert len(result.records) > 5
    assert any(r["failure"] for r in result.records)  # the ring's self-test fails at t=4..8
    ours = result.to_json()
    assert ours["cycles"] == summary["cycles"] and ours["failures"] == summary["failures"]


def test_an_opened_replay_yields_cycles_as_it_goes_and_draws_its_timeline(tmp_path: Path) -> None:
    log = robot_log(tmp_path / "log", seconds=6)
    opened = open_replay(log, KB, rate=2)
    first = next(opened.cycles())
    assert opened.records == [first] and opened.summary.cycles == 1
    assert opened.sensors and set(opened.sensors) <= set(opened.kb.sensors)
    assert opened.timeline()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_bad_replay_is_refused_before_anything_runs(tmp_path: Path) -> None:
    log = robot_log(tmp_path / "log", seconds=3)
    with pytest.raises(InputError, match="SENSOR=/topic"):
        open_replay(log, KB, topics={"bw_camera": " "})
    with pytest.raises(InputError):
        replay(tmp_path / "no such log", KB)


def test_scenarios_from_python_run_and_check_like_sfxeh_run() -> None:
    runs = list(run_scenarios([REPO / "scenarios" / "01_dim_lights.yaml",
                               REPO / "scenarios" / "02_ultrasonics_malfunction.yaml"], check=True))
    assert [r.verdict for r in runs] == ["ok", "ok"]
    assert runs[0].status == "recovered" and runs[0].data["causes"][0]["type"] == "environmental_change"
    printed = CliRunner().invoke(main, ["run", "--json", str(runs[0].path)], catch_exceptions=False)
    cli = json.loads(printed.stdout)
    assert cli["status"] == runs[0].status and cli["causes"] == runs[0].data["causes"]


def test_an_invalid_scenario_is_a_run_with_its_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nknowledge: no_such_kb\n")
    good = REPO / "scenarios" / "01_dim_lights.yaml"
    runs = list(run_scenarios([bad, good]))
    assert runs[0].data is None and isinstance(runs[0].error, InputError)
    assert "bad.yaml" in str(runs[0].error)
    assert runs[1].status == "recovered" and runs[1].verdict == ""
