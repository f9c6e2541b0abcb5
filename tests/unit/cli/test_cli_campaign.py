"""`sfxeh campaign` on hallway_door's real closed loop: the same report serially, on local
processes and on a Dask LocalCluster of 2 worker processes; a sweep; bad input exits 2."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from sfxeh.cli import main
from sfxeh.render.scorecard import TIMINGS_HEADING

SMALL = ["--cases", "12", "--seed", "3", "--batch-size", "3", "--quiet"]


@pytest.fixture(autouse=True)
def _allocator_left_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    """`--workers 1` runs the campaign serially in the CLI's process, here the test process: the
    allocator setting (sfxeh.common.allocator, 256 MiB of freed heap kept) is not applied there,
    or the test process would keep its peak memory, which the bounded children of later tests
    inherit (tests/unit/common/bounded.py; tests/unit/running/conftest.py does the same)."""
    from sfxeh.running import campaign as campaign_module

    monkeypatch.setattr(campaign_module, "keep_freed_memory", lambda: True)


def campaign(*args: str) -> Any:
    return CliRunner().invoke(main, ["campaign", "hallway_door", *args], catch_exceptions=False)


def comparable(out: Path) -> tuple[dict[str, Any], str]:
    """The report without its timings: the JSON less ``timings``, the text up to its heading."""
    data = json.loads((out / "report.json").read_text())
    data.pop("timings")
    text = (out / "report.md").read_text()
    assert TIMINGS_HEADING in text
    return data, text.split(TIMINGS_HEADING)[0]


def test_serial_local_processes_and_a_dask_cluster_give_the_same_report(tmp_path: Path) -> None:
    serial = campaign(*SMALL, "--workers", "1", "--out", str(tmp_path / "serial"))
    assert serial.exit_code == 0, serial.output
    assert "exact diagnoses" in serial.output
    processes = campaign(*SMALL, "--workers", "2", "--out", str(tmp_path / "processes"))
    assert processes.exit_code == 0, processes.output
    expected = comparable(tmp_path / "serial")
    assert comparable(tmp_path / "processes") == expected
    for picture in ("confusion.png", "accuracy.png"):
        assert (tmp_path / "processes" / picture).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = expected[0]
    assert report["complete"] and report["methods"]["sfxeh"]["cases"] == 12
    assert set(report["methods"]) == {"paper", "sfxeh"}
    distributed = pytest.importorskip(
        "distributed", reason="the Dask cluster test needs the cluster extra "
                              "(pip install 'sfxeh[cluster]'); .ci/run installs it")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask = campaign(*SMALL, "--scheduler", cluster.scheduler_address,
                        "--out", str(tmp_path / "dask"))
    assert dask.exit_code == 0, dask.output
    assert comparable(tmp_path / "dask") == expected
    timings = json.loads((tmp_path / "dask" / "report.json").read_text())["timings"]
    assert timings["run"]["executor"] == "dask"


def test_resume_with_other_parameters_exits_2_naming_them(tmp_path: Path) -> None:
    out = str(tmp_path / "out")
    first = campaign("--cases", "2", "--workers", "1", "--method", "sfxeh", "--quiet",
                     "--out", out)
    assert first.exit_code == 0, first.output
    again = campaign("--cases", "2", "--workers", "1", "--method", "sfxeh", "--out", out)
    assert again.exit_code == 2 and "already holds a campaign" in again.output
    other = campaign("--cases", "3", "--workers", "1", "--method", "sfxeh", "--out", out,
                     "--resume")
    assert other.exit_code == 2
    assert "other parameters: cases 2 (now 3)" in other.output
    same = campaign("--cases", "2", "--workers", "1", "--method", "sfxeh", "--out", out,
                    "--resume")
    assert same.exit_code == 0 and "2 cases resumed from disk" in same.output


@pytest.mark.parametrize("args, message", [
    (["--sweep", "nonsense"], "give KEY=V1,V2,..."),
    (["--sweep", "preconditions.light_intensity.expected.bw_camera.min=90,lots"],
     "value 'lots' is not a number"),
    (["--sweep", "preconditions.no_such.expected=1,2"],
     "preconditions.yaml:3: preconditions has no 'no_such'"),
    (["--sweep", "preconditions.light_intensity.attribute=1,2"], "is not a number"),
    (["--sweep", "thresholds.high_conflict=0.4,7"], "the knowledge base with this value is "
                                                   "invalid"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "do not combine"),
    (["--faults", "no_such_faults.yaml"], "not a fault model file"),
    (["--resume"], "holds no campaign to resume"),
])
def test_bad_input_exits_2_with_a_clear_message_and_writes_nothing(
        tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["campaign", "hallway_door", "--cases", "2",
                                       "--out", str(out), *args])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not out.exists()


def test_an_unknown_knowledge_base_exits_2(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["campaign", str(tmp_path / "nowhere"), "--out",
                                       str(tmp_path / "out")])
    assert result.exit_code == 2 and "not found" in result.output


def test_without_the_cluster_extra_the_scheduler_option_names_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    result = CliRunner().invoke(main, ["campaign", "hallway_door", "--cases", "2",
                                       "--scheduler", "tcp://127.0.0.1:1",
                                       "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert "pip install 'sfxeh[cluster]'" in result.output


def test_a_sweep_reports_accuracy_and_false_alarms_per_value(tmp_path: Path) -> None:
    out = tmp_path / "out"
    key = "preconditions.light_intensity.expected.bw_camera.min"
    result = campaign("--cases", "6", "--workers", "1", "--method", "paper", "--quiet",
                      "--sweep", f"{key}=60,160", "--out", str(out))
    assert result.exit_code == 0, result.output
    sweep = json.loads((out / "report.json").read_text())["sweep"]
    assert sweep["key"] == key and sweep["current"] == "110"
    assert [p["value"] for p in sweep["values"]] == ["60", "110", "160"]
    assert [p.get("current", False) for p in sweep["values"]] == [False, True, False]
    for point in sweep["values"]:
        assert point["methods"]["paper"]["exact"]["cases"] >= 0
    variant = out / "sweep" / "knowledge" / "01_160" / "hallway_door" / "preconditions.yaml"
    assert "bw_camera: {min: 160}" in variant.read_text()
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"
    assert f"sweep {key} (now 110):" in result.output
    shutil.rmtree(out / "sweep" / "01_160")  # as if interrupted before the last value
    resumed = campaign("--cases", "6", "--workers", "1", "--method", "paper", "--quiet",
                       "--sweep", f"{key}=60,160", "--out", str(out), "--resume")
    assert resumed.exit_code == 0, resumed.output
    assert json.loads((out / "report.json").read_text())["sweep"] == sweep


def test_ctrl_c_leaves_a_campaign_that_resume_completes(tmp_path: Path) -> None:
    """SIGINT to the whole process group, as a terminal's Ctrl-C sends it: the workers are
    stopped, the batches done stay, and --resume runs only the others."""
    import os
    import signal
    import subprocess
    import time

    out = tmp_path / "out"
    command = [sys.executable, "-m", "sfxeh.cli", "campaign", "hallway_door", "--cases", "24",
               "--batch-size", "2", "--workers", "2", "--method", "sfxeh", "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "batches").glob("*.json"))) < 2:
        if process.poll() is not None:
            break
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "continue with the same command and --resume" in stderr
    kept = len(list((out / "batches").glob("*.json")))
    assert 2 <= kept < 12
    assert not list((out / "batches").glob(".*"))  # no half-written batch file
    resumed = subprocess.run(command + ["--resume", "--quiet"], capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert f"({2 * kept} cases resumed from disk)" in resumed.stdout
    report = json.loads((out / "report.json").read_text())
    assert report["complete"] and report["methods"]["sfxeh"]["cases"] == 24


def test_the_progress_bar_shows_cases_rate_and_eta(capsys: pytest.CaptureFixture[str]) -> None:
    from sfxeh.cli.campaign import _Progress

    bar = _Progress()
    bar(0, 10)
    bar(10, 10)
    bar.close()
    err = capsys.readouterr().err
    assert "[" + "#" * 30 + "] 10/10 cases" in err and "/s ETA 0:00" in err


def test_regression_a_campaign_folder_naming_the_old_runner_path_resumes(tmp_path: Path) -> None:
    """A campaign.json written before the layout names ``sfxeh.injection:CaseRunner``: the
    same class under its earlier path, so --resume goes on (in worker processes, which resolve
    the runner by that path) instead of calling it other parameters."""
    out = tmp_path / "out"
    first = campaign("--cases", "8", "--batch-size", "2", "--workers", "1", "--method", "sfxeh",
                     "--quiet", "--out", str(out))
    assert first.exit_code == 0, first.output
    settings = json.loads((out / "campaign.json").read_text())
    assert settings["runner"] == "sfxeh.running.injection:CaseRunner"
    settings["runner"] = "sfxeh.injection:CaseRunner"
    (out / "campaign.json").write_text(json.dumps(settings))
    kept = sorted((out / "batches").glob("*.json"))
    for batch in kept[2:]:
        batch.unlink()  # as an interrupted campaign leaves them
    before = json.loads((out / "report.json").read_text())
    (out / "report.json").unlink()
    resumed = campaign("--cases", "8", "--batch-size", "2", "--workers", "2", "--method", "sfxeh",
                       "--quiet", "--out", str(out), "--resume")
    assert resumed.exit_code == 0, resumed.output
    assert "(4 cases resumed from disk)" in resumed.output
    after = json.loads((out / "report.json").read_text())
    assert after["methods"] == before["methods"] and after["complete"]


def test_a_runner_of_another_class_is_other_parameters() -> None:
    from sfxeh.running.campaign import same_runner

    assert same_runner("sfxeh.injection:CaseRunner", "sfxeh.running.injection:CaseRunner")
    assert not same_runner("sfxeh.running.injection:CaseRunner", "sfxeh.running.tally:Tally")
    assert not same_runner("sfxeh.running.injection:CaseRunner", "no.such.module:Runner")
