"""A campaign's out folder under attack or damage: batch files that are not what their name says,
records of the wrong shape, links planted inside the folder, huge or deeply nested files, an
unwritable folder, a billion cases, too many workers, the campaign killed under its workers, and
schedulers that are not Dask schedulers.  Nothing is counted twice or never, nothing is written
outside --out, nothing hangs or takes the memory (bounded child processes, tests/unit/bounded.py)."""

from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bounded import cli, run_bounded  # noqa: E402
from test_campaign import expected_report, fake_spec  # noqa: E402

from sfxeh.common.errors import InputError  # noqa: E402
from sfxeh.running import campaign as campaigning  # noqa: E402
from sfxeh.running.campaign import Campaign, CampaignSpec, worker_count  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
GiB = 1 << 30


def finished(tmp_path: Path, cases: int = 12) -> tuple[CampaignSpec, Path]:
    """A finished campaign, its report files written."""
    spec = fake_spec(cases=cases)
    out = tmp_path / "out"
    campaigning.execute(spec, out, executor="serial")
    return spec, out


# -- data loss ---------------------------------------------------------------------------------


def test_a_batch_file_copied_under_another_number_is_run_again(tmp_path: Path,
                                                               caplog: Any) -> None:
    spec, out = finished(tmp_path)
    batches = out / "batches"
    copy = json.loads((batches / "000001.json").read_text())
    copy.update(batch=2, start=4, stop=6)  # batch 1's cases under batch 2's name and range
    (batches / "000002.json").write_text(json.dumps(copy))
    with caplog.at_level(logging.WARNING):
        outcome = Campaign(spec, out, executor="serial").run(resume=True)
    assert outcome.ran == 2 and outcome.reused == 10
    assert outcome.report["methods"] == expected_report(spec)["methods"]
    assert "not batch 2 of this campaign" in caplog.text
    assert json.loads((batches / "000002.json").read_text())["records"][0]["index"] == 4


def test_a_batch_file_whose_records_were_edited_fails_its_digest(tmp_path: Path,
                                                                  caplog: Any) -> None:
    spec, out = finished(tmp_path)
    path = out / "batches" / "000003.json"
    content = json.loads(path.read_text())
    content["records"][0]["causes"] = []
    content["records"][0]["failed"] = not content["records"][0]["failed"]
    path.write_text(json.dumps(content))
    with caplog.at_level(logging.WARNING):
        outcome = Campaign(spec, out, executor="serial").run(resume=True)
    assert outcome.ran == 2 and "digest does not match" in caplog.text
    assert outcome.report["methods"] == expected_report(spec)["methods"]


def test_a_batch_file_of_another_seed_is_run_again(tmp_path: Path) -> None:
    spec, out = finished(tmp_path)
    other = fake_spec(seed=6)
    Campaign(other, tmp_path / "other", executor="serial").run()
    shutil.copy(tmp_path / "other" / "batches" / "000004.json", out / "batches" / "000004.json")
    outcome = Campaign(spec, out, executor="serial").run(resume=True)
    assert outcome.ran == 2
    assert outcome.report["methods"] == expected_report(spec)["methods"]


BAD_RECORDS: dict[str, Callable[[dict[str, Any]], Any]] = {
    "an int": lambda r: 7,
    "a null": lambda r: None,
    "causes a string": lambda r: {**r, "causes": "sensor_malfunction"},
    "faults of ints": lambda r: {**r, "faults": [1, 2]},
    "a cause's sensors a string": lambda r: {**r, "causes": [{"type": "x", "sensors": "bw"}]},
    "index a string": lambda r: {**r, "index": "3"},
    "overruns a list": lambda r: {**r, "overruns": ["deadline"]},
    "tests a string": lambda r: {**r, "tests": "many"},
}


@pytest.mark.parametrize("shape", BAD_RECORDS)
def test_records_of_the_wrong_shape_are_run_again_on_resume(tmp_path: Path, shape: str) -> None:
    spec, out = finished(tmp_path)
    path = out / "batches" / "000002.json"
    content = json.loads(path.read_text())
    content["records"][1] = BAD_RECORDS[shape](content["records"][1])
    content.pop("digest")  # as an older sfxeh wrote them: the shape alone must catch it
    path.write_text(json.dumps(content))
    outcome = Campaign(spec, out, executor="serial").run(resume=True)
    assert outcome.ran == 2
    assert outcome.report["methods"] == expected_report(spec)["methods"]


# -- writing where it should not ---------------------------------------------------------------


@pytest.mark.parametrize("planted", ["batches/000002.json", "report.md", "batches",
                                     "campaign.json"])
def test_a_link_planted_in_the_campaign_folder_is_refused_and_nothing_written_through_it(
        tmp_path: Path, planted: str) -> None:
    spec, out = finished(tmp_path)
    outside = tmp_path / "outside"
    outside.mkdir()
    victim = outside / "victim"
    place = out / planted
    if place.is_dir():
        shutil.copytree(place, victim)
        shutil.rmtree(place)
    else:
        shutil.copy(place, victim)
        place.unlink()
    place.symlink_to(victim)
    before = {p: p.read_bytes() for p in outside.rglob("*") if p.is_file()}
    if planted == "batches/000002.json":
        victim.unlink()  # a dangling link: resume would write batch 2 through it
        before = {}
    with pytest.raises(InputError, match="symbolic link"):
        campaigning.execute(spec, out, executor="serial", resume=True)
    assert {p: p.read_bytes() for p in outside.rglob("*") if p.is_file()} == before


def test_the_out_folder_itself_may_be_a_link(tmp_path: Path) -> None:
    spec = fake_spec()
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "out").symlink_to(real)
    outcome = campaigning.execute(spec, tmp_path / "out", executor="serial")
    assert outcome.report["complete"] and (real / "report.json").is_file()
    assert (tmp_path / "out").is_symlink()


# -- tracebacks --------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["campaign.json", "batches/000001.json"])
def test_a_huge_campaign_file_is_refused_by_its_size_not_read(tmp_path: Path, which: str) -> None:
    spec, out = finished(tmp_path)
    with (out / which).open("ab") as stream:  # sparse: 3 GiB on paper
        stream.truncate(3 * GiB)
    code = ("import sys, logging\n"
            f"sys.path.insert(0, {str(HERE)!r})\n"
            "logging.basicConfig(level=logging.WARNING)\n"
            "from test_campaign import fake_spec\n"
            "from sfxeh.running.campaign import Campaign\n"
            "from sfxeh.common.errors import InputError\n"
            "try:\n"
            f"    o = Campaign(fake_spec(cases=12), {str(out)!r}, executor='serial').run(resume=True)\n"
            "    print('ran', o.ran)\n"
            "except InputError as exc:\n"
            "    print('refused:', exc); sys.exit(2)\n")
    done = run_bounded(["-c", code], memory=GiB + GiB // 2, timeout=120)
    if which == "campaign.json":
        assert done.code == 2 and "more than the limit of 1.0 MiB" in done.stdout, done.stderr
    else:  # a batch file: warned about and run again
        assert done.code == 0 and "ran 2" in done.stdout, done.stderr
        assert "more than the limit" in done.stderr
    # the same outcome's cost on a small file (a campaign.json of the wrong shape, refused; a
    # missing batch, run again): the imports and the cases alone, which with the ros extra
    # installed are above 500 MiB, so the huge file added nothing read
    _, small = finished(tmp_path / "small")
    if which == "campaign.json":
        (small / which).write_text("[1, 2]")
    else:
        (small / which).unlink()
    baseline = run_bounded(["-c", code.replace(repr(str(out)), repr(str(small)))],
                           memory=GiB + GiB // 2, timeout=120)
    assert baseline.code == done.code, baseline.stderr
    assert done.peak_bytes < baseline.peak_bytes + (64 << 20)


def test_a_deeply_nested_campaign_json_is_an_input_error(tmp_path: Path) -> None:
    spec, out = finished(tmp_path)
    (out / "campaign.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(InputError, match="campaign.json: cannot be read as a campaign file"):
        Campaign(spec, out, executor="serial").run(resume=True)


@pytest.mark.parametrize("text", ['{"format": 1, "knowledge": 3, "faults": null, "seed": "x", '
                                  '"cases": [], "max_faults": null, "methods": 5, '
                                  '"batch_size": null, "fingerprint": 1, "runner": 2}',
                                  "[1, 2]", "null", '"campaign"'])
def test_a_campaign_json_of_the_wrong_shape_is_an_input_error(tmp_path: Path, text: str) -> None:
    spec, out = finished(tmp_path)
    (out / "campaign.json").write_text(text)
    with pytest.raises(InputError, match="campaign"):
        Campaign(spec, out, executor="serial").run(resume=True)


def test_an_integer_draw_beyond_64_bits_is_refused_by_check(tmp_path: Path) -> None:
    from sfxeh.knowledge import load_knowledge
    from sfxeh.running.faults import check_faults
    from test_faults import KB, VALID

    path = tmp_path / "faults.yaml"
    path.write_text(VALID.replace("{integer: [2, 4]}", "{integer: [0, 100000000000000000000000000000]}"))
    model, found = check_faults(load_knowledge(KB), path)
    assert model is None
    (problem,) = [p for p in found if p.severity == "error"]
    assert problem.line == 20 and "64-bit" in problem.message


def test_a_billion_and_more_cases_are_refused_at_once_and_a_billion_are_lazy() -> None:
    done = run_bounded(cli("campaign", "hallway_door", "--cases", str(10**12), "--out",
                           "/nonexistent-sfxeh-folder/x"), memory=GiB + GiB // 2, timeout=60)
    assert done.code == 2 and "at most 1,000,000,000 cases" in done.stderr, done.stderr
    spec = fake_spec(cases=10**9, batch_size=200)
    assert spec.batch_count() == 5_000_000
    first = next(iter(spec.batches()))
    assert (first.start, first.stop) == (0, 200)


def test_an_out_folder_that_cannot_be_written_exits_2_naming_it(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from sfxeh.cli import main

    if os.geteuid() == 0:  # root writes anywhere: a folder that cannot be made, under a file
        (tmp_path / "ro").write_text("a file, not a folder\n")
    else:
        (tmp_path / "ro").mkdir(mode=0o500)
    out = str(tmp_path / "ro" / "out")
    result = CliRunner().invoke(main, ["campaign", "hallway_door", "--cases", "2", "--workers",
                                       "1", "--quiet", "--out", out], catch_exceptions=False)
    assert result.exit_code == 2, result.output
    assert out in result.output and "Traceback" not in result.output
    assert ("cannot be written" if os.geteuid() else "is a file, not a folder") in result.output


# -- resources ---------------------------------------------------------------------------------


def test_a_thousand_workers_are_capped_with_a_warning(caplog: Any) -> None:
    cores = os.cpu_count() or 1
    with caplog.at_level(logging.WARNING):
        assert worker_count(1000, 14) == min(14, 2 * cores)
    assert "--workers 1000" in caplog.text
    assert worker_count(0, 64) == cores and worker_count(3, 1) == 1
    spec = fake_spec(cases=28)
    assert Campaign(spec, Path("unused"), executor="processes", workers=1000).workers \
        == min(14, 2 * cores)


def _descendants(pid: int) -> list[int]:
    import psutil

    return [p.pid for p in psutil.Process(pid).children(recursive=True)]


def _alive(pids: list[int]) -> list[int]:
    import psutil

    out = []
    for pid in pids:
        try:
            if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                out.append(pid)
        except psutil.NoSuchProcess:
            pass
    return out


@pytest.mark.parametrize("sent", [signal.SIGTERM, signal.SIGKILL])
def test_workers_and_the_resource_tracker_end_with_their_campaign(tmp_path: Path,
                                                                  sent: int) -> None:
    code = ("import sys\n"
            f"sys.path.insert(0, {str(HERE)!r})\n"
            "from test_campaign import fake_spec\n"
            "from sfxeh.running.campaign import Campaign, Terminated\n"
            "try:\n"
            f"    Campaign(fake_spec('campaign_fakes:SlowRunner', cases=40), {str(tmp_path / 'out')!r},"
            " executor='processes', workers=2).run()\n"
            "except Terminated:\n"
            "    sys.exit(143)\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    process = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(_descendants(process.pid)) < 3:
            time.sleep(0.2)  # the resource tracker and two workers
        children = _descendants(process.pid)
        assert len(children) >= 3
        time.sleep(1.0)
        os.kill(process.pid, sent)
        process.wait(30)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and _alive(children):
            time.sleep(0.2)
        assert _alive(children) == []
        if sent == signal.SIGTERM:  # stopped as on Ctrl-C: its workers stopped, batches kept
            assert process.returncode == 143, process.stderr.read().decode()
    finally:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.wait()


# -- schedulers that are not ---------------------------------------------------------------------


class Server:
    """A TCP server on 127.0.0.1 that behaves as told, for at most ``life`` seconds."""

    def __init__(self, behaviour: str, life: float = 60.0) -> None:
        self.behaviour = behaviour
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.end = time.monotonic() + life
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while time.monotonic() < self.end:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            threading.Thread(target=self._one, args=(conn,), daemon=True).start()
        self.sock.close()

    def _one(self, conn: socket.socket) -> None:
        conn.settimeout(1.0)
        try:
            with conn:
                if self.behaviour == "http":
                    try:
                        conn.recv(65536)
                    except socket.timeout:
                        pass
                    conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
                    return
                if self.behaviour == "random":
                    conn.sendall(os.urandom(65536))
                while time.monotonic() < self.end:
                    if self.behaviour == "flood":
                        conn.sendall(b"\xff" * 65536)
                    else:
                        time.sleep(0.1)
        except OSError:
            pass

    def stop(self) -> None:
        self.end = 0.0
        self.thread.join(5)


@pytest.mark.parametrize("behaviour", ["silent", "http", "flood", "random"])
def test_a_scheduler_address_that_is_no_dask_scheduler_is_refused_in_time(behaviour: str) -> None:
    pytest.importorskip("distributed")
    server = Server(behaviour)
    try:
        code = ("import sys\n"
                "from sfxeh.running import campaign\n"
                "from sfxeh.common.errors import InputError\n"
                "campaign.CONNECT_TIMEOUT = 3.0\n"
                "try:\n"
                f"    campaign._dask_client('tcp://127.0.0.1:{server.port}')\n"
                "except InputError as exc:\n"
                "    print('refused:', exc); sys.exit(2)\n")
        done = run_bounded(["-c", code], memory=2 * GiB, timeout=60)  # a regression hangs
    finally:
        server.stop()
    assert done.code == 2, done.stdout + done.stderr
    assert "not a Dask scheduler" in done.stdout or "no Dask scheduler" in done.stdout
    assert "Traceback" not in done.stderr
    assert done.peak_bytes < 600 << 20


def test_sigterm_to_a_campaign_command_stops_it_as_ctrl_c_and_exits_143(tmp_path: Path) -> None:
    out = tmp_path / "out"
    command = [sys.executable, "-m", "sfxeh.cli", "campaign", "hallway_door", "--cases", "24",
               "--batch-size", "2", "--workers", "2", "--method", "sfxeh", "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and len(list((out / "batches").glob("*.json"))) < 1:
            if process.poll() is not None:
                break
            time.sleep(0.05)
        children = _descendants(process.pid)
        process.send_signal(signal.SIGTERM)  # to the campaign alone, as a service manager does
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert process.returncode == 143, stderr
    assert "continue with the same command and --resume" in stderr
    assert "Traceback" not in stderr
    assert not list((out / "batches").glob(".*"))
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _alive(children):
        time.sleep(0.2)
    assert _alive(children) == []


def test_a_permission_error_on_the_out_folder_is_an_input_error(tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch
                                                                ) -> None:
    """Whoever runs the tests (root writes anywhere): the folder's mkdir refused as the
    file system refuses an unwritable parent."""
    def refuse(self: Path, *args: Any, **kwargs: Any) -> None:
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "mkdir", refuse)
    with pytest.raises(InputError, match=r"cannot be written \(Permission denied\)"):
        Campaign(fake_spec(), tmp_path / "out", executor="serial").run()
