"""The campaign machinery on made-up records (campaign_fakes): batches written atomically,
resumed without loss or double counting, a dead worker's batch retried, Ctrl-C resumable; and
on the real closed loop, a case whose injector overran its budget run again."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from campaign_fakes import fake_record
from sfxeh.running import campaign
from sfxeh.running.campaign import Campaign, CampaignSpec, execute, records, spec_for
from sfxeh.common.errors import InputError
from sfxeh.running.tally import Tally


def fake_spec(runner: str = "campaign_fakes:FakeRunner", cases: int = 12,
              batch_size: int = 2, **changes: Any) -> CampaignSpec:
    return spec_for("hallway_door", seed=changes.pop("seed", 5), cases=cases,
                    batch_size=batch_size, runner=runner, **changes)


def expected_report(spec: CampaignSpec) -> dict[str, Any]:
    tally = Tally()
    for start in range(0, spec.cases, spec.batch_size):
        tally.add_batch([fake_record(spec.seed, i, m)
                         for i in range(start, min(start + spec.batch_size, spec.cases))
                         for m in spec.methods])
    return tally.report()


def test_a_serial_campaign_reports_every_case_once(tmp_path: Path) -> None:
    spec = fake_spec()
    outcome = Campaign(spec, tmp_path / "out", executor="serial").run()
    assert outcome.report["complete"] and outcome.ran == 12
    expected = expected_report(spec)
    assert outcome.report["methods"] == expected["methods"]
    assert sorted(p.name for p in (tmp_path / "out" / "batches").iterdir()) == [
        f"{n:06d}.json" for n in range(6)]
    stored = json.loads((tmp_path / "out" / "campaign.json").read_text())
    assert stored["cases"] == 12 and stored["methods"] == ["paper", "sfxeh"]


def test_resume_after_an_interruption_loses_nothing_and_counts_nothing_twice(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = fake_spec("campaign_fakes:InterruptingRunner")
    out = tmp_path / "out"
    monkeypatch.setenv("FAKE_STOP_AT", "7")
    with pytest.raises(KeyboardInterrupt):
        Campaign(spec, out, executor="serial").run()
    done = sorted(p.name for p in (out / "batches").iterdir())
    assert done == [f"{n:06d}.json" for n in range(3)]  # cases 0-5; batch 3 (6, 7) was cut
    assert not list((out / "batches").glob(".*"))  # no half-written file left
    monkeypatch.setenv("FAKE_STOP_AT", "-1")
    with pytest.raises(InputError, match="already holds a campaign"):
        Campaign(spec, out, executor="serial").run()
    outcome = Campaign(spec, out, executor="serial").run(resume=True)
    assert outcome.reused == 6 and outcome.ran == 6
    assert outcome.report["methods"] == expected_report(spec)["methods"]
    assert outcome.report["methods"]["sfxeh"]["cases"] == 12


def test_resume_with_other_parameters_is_refused_and_nothing_is_written(tmp_path: Path) -> None:
    out = tmp_path / "out"
    Campaign(fake_spec(), out, executor="serial").run()
    before = sorted(out.rglob("*"))
    with pytest.raises(InputError, match=r"other parameters: cases 12 \(now 14\)"):
        Campaign(fake_spec(cases=14), out, executor="serial").run(resume=True)
    with pytest.raises(InputError, match=r"seed 5 \(now 6\)"):
        Campaign(fake_spec(seed=6), out, executor="serial").run(resume=True)
    assert sorted(out.rglob("*")) == before
    with pytest.raises(InputError, match="holds no campaign to resume"):
        Campaign(fake_spec(), tmp_path / "new", executor="serial").run(resume=True)


def test_a_worker_that_dies_mid_batch_has_its_batch_retried_and_nothing_counted_twice(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    marks = tmp_path / "marks"
    marks.mkdir()
    monkeypatch.setenv("FAKE_MARKS", str(marks))
    spec = fake_spec("campaign_fakes:DyingRunner", cases=10)
    outcome = Campaign(spec, tmp_path / "out", executor="processes", workers=2).run()
    assert (marks / "died-at-3").exists()
    assert outcome.report["complete"] and outcome.given_up == []
    assert outcome.report["methods"] == expected_report(spec)["methods"]
    ran = [line for log in marks.glob("ran-*") for line in log.read_text().split("\n") if line]
    assert ran.count("3 sfxeh") == 1  # the dying attempt never returned, the retry did once


def test_a_batch_that_kills_its_worker_every_time_is_given_up_after_the_retries(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    marks = tmp_path / "marks"
    marks.mkdir()
    (marks / "died-at-3").write_text("x")
    monkeypatch.setenv("FAKE_MARKS", str(marks))
    monkeypatch.setenv("FAKE_POISON", "1")
    spec = fake_spec("campaign_fakes:DyingRunner", cases=10)
    campaign = Campaign(spec, tmp_path / "out", executor="processes", workers=2, retries=1)
    outcome = campaign.run()
    assert outcome.given_up == [3]  # cases 6 and 7
    assert not outcome.report["complete"] and outcome.report["batches"]["missing"] == [3]
    assert outcome.report["methods"]["sfxeh"]["cases"] == 8



@pytest.mark.parametrize("kind", ["injector", "extractor", "tests", "deadline"])
def test_a_case_that_ran_out_of_time_once_is_given_again_and_counted_once(kind: str) -> None:
    """A budget is wall-clock time: a loaded worker must not change the report.  The overrun
    is read from the record's ``overruns`` (the reason's words say nothing of budgets here)."""
    from campaign_fakes import OverrunningRunner
    from sfxeh.running.campaign import OVERRUN_RETRIES, _run_case

    once = OverrunningRunner("hallway_door", overruns=1, kind=kind)
    assert _run_case(once, 5, 3, "sfxeh") == {**fake_record(5, 3, "sfxeh"), "overruns": {}}
    assert once.calls == 2
    always = OverrunningRunner("hallway_door", overruns=99, kind=kind)
    record = _run_case(always, 5, 3, "sfxeh")
    assert list(record["overruns"]) == [kind]
    assert always.calls == OVERRUN_RETRIES + 1  # marked, not retried forever
    fewer = OverrunningRunner("hallway_door", overruns=99, kind=kind)
    _run_case(fewer, 5, 3, "sfxeh", retries=0)
    assert fewer.calls == 1


def test_the_report_counts_the_cases_that_always_ran_out_of_time_per_kind() -> None:
    from campaign_fakes import OverrunningRunner

    records = [fake_record(5, i, "sfxeh") for i in range(4)]
    for index, kind in ((1, "extractor"), (2, "tests"), (3, "tests")):
        records[index] = OverrunningRunner("hallway_door", overruns=1, kind=kind).run(5, index)
    records[3]["overruns"]["deadline"] = True
    tally = Tally()
    tally.add_batch(records)
    counted = tally.report()["methods"]["sfxeh"]
    assert counted["cases"] == 4  # each case once, the overrun ones among them
    assert counted["overruns"] == {
        "cases": 3, "injector": 0, "extractor": 1, "tests": 2, "deadline": 1,
        "by_budget": {"deadline": 1, "extractor:bw_camera": 1,
                      "tests:challenge:light_intensity": 2}}
    clean = Tally()
    clean.add_batch([fake_record(5, i, "sfxeh") for i in range(4)])
    assert clean.report()["methods"]["sfxeh"]["overruns"]["cases"] == 0


def test_resume_after_the_knowledge_base_changed_is_refused(tmp_path: Path) -> None:
    import shutil

    from sfxeh.knowledge import resolve_knowledge_path

    kb = tmp_path / "hallway_door"
    shutil.copytree(resolve_knowledge_path("hallway_door"), kb)
    out = tmp_path / "out"
    spec = spec_for(str(kb), cases=4, batch_size=2, runner="campaign_fakes:FakeRunner")
    Campaign(spec, out, executor="serial").run()
    preconditions = kb / "preconditions.yaml"
    preconditions.write_text(preconditions.read_text().replace("{min: 110}", "{min: 111}"))
    changed = spec_for(str(kb), cases=4, batch_size=2, runner="campaign_fakes:FakeRunner")
    with pytest.raises(InputError, match="fingerprint of the knowledge base, sensor modules and "
                                         r"fault model \(a file changed\)"):
        Campaign(changed, out, executor="serial").run(resume=True)


# -- the real closed loop: an injector that overruns its budget on a loaded machine -----------

FLAKY = '''
import os
import time
from pathlib import Path

import numpy as np

from sfxeh.sensing import Injection


def darken(query):
    """The lights go down; while $FLAKY_MARKS/slow exists this takes longer than any budget
    (a loaded machine), once when the file says so, else every time."""
    marks = Path(os.environ["FLAKY_MARKS"])
    with open(marks / "calls", "a") as log:
        log.write("x\\n")
    slow = marks / "slow"
    if slow.exists():
        if slow.read_text() == "once":
            slow.unlink()
        time.sleep(3)
    return Injection(frames={s: [(np.asarray(f) // 4).astype(np.uint8) for f in frames]
                             for s, frames in query.frames.items()})
'''

FLAKY_FAULTS = """bases: [{scenario: 20_data_lights_on.yaml, truth: present}]
faults:
  - {id: healthy, cause: none, rate: 0.3}
  - {id: dark, cause: environmental_change, precondition: light_intensity, sensors: [bw_camera],
     rate: 0.7, injector: 'flaky:darken', budget: 0.5}
"""


@pytest.fixture
def flaky(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[CampaignSpec, Path]:
    """A campaign whose injector overruns when told to, its runner built (and warmed up) in this
    process before: the serial executor then uses that runner."""
    import shutil

    from sfxeh.running.campaign import runner_for
    from sfxeh.knowledge import resolve_knowledge_path

    kb = tmp_path / "door"
    shutil.copytree(resolve_knowledge_path("hallway_door"), kb)
    (kb / "sensors").mkdir()
    (kb / "sensors" / "flaky.py").write_text(FLAKY)
    faults = tmp_path / "faults.yaml"
    faults.write_text(FLAKY_FAULTS)
    marks = tmp_path / "marks"
    marks.mkdir()
    monkeypatch.setenv("FLAKY_MARKS", str(marks))
    spec = spec_for(str(kb), str(faults), seed=4, cases=5, batch_size=3, methods=["sfxeh"])
    runner_for(spec, "sfxeh")
    (marks / "calls").write_text("")
    return spec, marks


def calls(marks: Path) -> int:
    return len((marks / "calls").read_text().split())


def without_timings(report: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in report.items() if key != "timings"}


def test_a_case_whose_injector_overran_once_gives_the_report_of_a_run_that_never_did(
        tmp_path: Path, flaky: tuple[CampaignSpec, Path]) -> None:
    spec, marks = flaky
    clean = Campaign(spec, tmp_path / "clean", executor="serial").run()
    assert clean.report["methods"]["sfxeh"]["overruns"]["cases"] == 0
    injected = calls(marks)
    assert injected >= 1, "no case of the dark fault among 5"
    (marks / "slow").write_text("once")
    again = Campaign(spec, tmp_path / "again", executor="serial").run()
    assert not (marks / "slow").exists()  # the first injection overran...
    assert calls(marks) == 2 * injected + 1  # ...and only that case ran again, once
    assert without_timings(again.report) == without_timings(clean.report)


def test_a_case_that_overruns_every_time_is_marked_in_the_report_not_retried_forever(
        tmp_path: Path, flaky: tuple[CampaignSpec, Path]) -> None:
    spec, marks = flaky
    (marks / "slow").write_text("always")
    out = tmp_path / "out"
    outcome = execute(spec, out, executor="serial", overrun_retries=1)
    stored_records = list(records(out))
    dark = sum(bool(r["faults"]) for r in stored_records)
    assert dark >= 1 and calls(marks) == 2 * dark  # each dark case: once, and one retry
    section = outcome.report["methods"]["sfxeh"]
    assert section["cases"] == 5  # counted once each
    assert section["errors"] == {"injection": dark}
    assert section["overruns"] == {"cases": dark, "injector": dark, "extractor": 0, "tests": 0,
                                   "deadline": 0, "by_budget": {"injector:dark": dark}}
    text = (out / "report.md").read_text()
    assert "**Load-dependent**: a time budget ran out in every run of " \
           f"{dark} sfxeh case{'s' if dark != 1 else ''}" in text
    assert f"| injector dark | {dark} |" in text
    stored = json.loads((out / "report.json").read_text())
    assert stored["methods"]["sfxeh"]["overruns"]["injector"] == dark
    assert [r["overruns"] for r in stored_records if r["faults"]] == [{"injector": ["dark"]}] * dark


def test_regression_a_dask_client_given_without_the_cluster_extra_names_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """`distributed` was imported unguarded when a caller passed its own Client: a bare
    ImportError instead of the message naming the extra."""
    from sfxeh.running import campaign
    from sfxeh.common.errors import InputError

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    with pytest.raises(InputError, match=r"a Dask client: .*pip install 'sfxeh\[cluster\]'"):
        campaign._distributed(object())


def test_regression_an_interruption_while_drawing_leaves_no_report_that_says_complete(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A SIGINT just after report.json was written left the pictures unwritten: the pictures
    now come first, report.json (complete: true) last."""
    from sfxeh.render import scorecard
    from sfxeh.running.campaign import write_report

    spec = fake_spec()
    report = Campaign(spec, tmp_path / "out", executor="serial").run().report
    assert report["complete"]
    out = tmp_path / "report"
    out.mkdir()

    def interrupted(_: Any) -> bytes:
        raise KeyboardInterrupt

    monkeypatch.setattr(scorecard, "accuracy_picture", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_report(out, report)
    assert sorted(p.name for p in out.iterdir()) == []  # nothing says complete
    monkeypatch.undo()
    written = write_report(out, report)
    assert [p.name for p in written] == ["confusion.png", "accuracy.png", "report.md",
                                         "report.json"]
    assert json.loads((out / "report.json").read_text())["complete"] is True


# -- what every process that runs cases sets up ---------------------------------------------


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_regression_every_process_that_runs_cases_sets_it_not_only_under_dask(
        monkeypatch: pytest.MonkeyPatch, allocator_calls: list[str]) -> None:
    """It was applied only when Dask's variable was set, so the serial executor and local
    workers ran cases with glibc's default thresholds (conftest.py records the call; that
    glibc takes it: tests/unit/common/test_allocator.py)."""
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    monkeypatch.setattr(campaign, "_RUNNERS", {})
    spec = campaign.spec_for("hallway_door", seed=1, cases=2, batch_size=2,
                             runner="campaign_fakes:FakeRunner")
    campaign.runner_for(spec, "sfxeh")
    assert allocator_calls == ["keep_freed_memory"]
    campaign.runner_for(spec, "paper")  # once per process, before its first runner
    assert allocator_calls == ["keep_freed_memory"]


def test_regression_a_worker_process_computes_opencv_on_one_thread() -> None:
    """OpenCV's pthreads pool (a thread per core, which Dask's OMP_NUM_THREADS=1 does not
    reach) made two workers on two cores compete with each other's image operations."""
    pytest.importorskip("cv2")
    script = ("import cv2; from sfxeh.running import campaign; cv2.setNumThreads(4); "
              "campaign._quiet_worker(); print(cv2.getNumThreads())")
    root = str(Path(__file__).resolve().parents[3])
    done = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True,
                          text=True, timeout=120, env=dict(os.environ, PYTHONPATH=root))
    assert done.stdout.strip() == "1"


def test_regression_a_workers_batch_text_is_the_file_the_campaign_process_would_write(
        tmp_path: Path) -> None:
    """Workers send their batch's results file as text (the campaign process of many workers
    spent its time unpickling, cleaning and encoding records): the same file, byte for byte."""
    spec = fake_spec(cases=4, batch_size=4)
    content = campaign.run_batch(spec, campaign.Batch(0, 0, 4))
    content["records"][0]["handling_ms"] = float("nan")  # cleaned to null either way
    by_process, by_worker = campaign.Store(tmp_path / "a"), campaign.Store(tmp_path / "b")
    by_process.write(content)
    by_worker.write(campaign.batch_text(content), 0)
    written = by_process.path(0).read_bytes()
    assert written == by_worker.path(0).read_bytes()
    assert json.loads(written)["records"][0]["handling_ms"] is None
    with pytest.raises(ValueError, match="under its number"):
        by_worker.write(campaign.batch_text(content))


def test_regression_a_workers_batch_text_is_proved_before_it_counts(tmp_path: Path) -> None:
    """A worker's text is written as it came, so it carries the digest the campaign checks on
    reading: a batch file edited after it was written does not count."""
    spec = fake_spec(cases=4, batch_size=4)
    batch = campaign.Batch(0, 0, 4)
    store = campaign.Store(tmp_path / "out")
    store.write(campaign.batch_text(campaign.run_batch(spec, batch)), 0)
    assert store.read(spec, batch) is not None
    edited = json.loads(store.path(0).read_text())
    edited["records"][0]["tests"] = 99
    store.path(0).write_text(json.dumps(edited))
    assert store.read(spec, batch) is None
