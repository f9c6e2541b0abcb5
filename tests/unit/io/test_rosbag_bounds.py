"""Robot logs that must not lose data, hang or take the machine's memory: the input is never
written over, only regular files are read, metadata and compressed parts are bounded before they
are read or expanded.  Whatever could hang or grow runs in a bounded child process
(tests/unit/bounded.py)."""

from __future__ import annotations

import io
import os
import struct
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")

from click.testing import CliRunner  # noqa: E402

from sfxeh.cli import main  # noqa: E402
from sfxeh.common.errors import InputError  # noqa: E402
from sfxeh.io import decompression, rosbag, rosmsg  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bounded import cli, run_bounded  # noqa: E402
from test_rosbag import (  # noqa: E402
    GRAY, STORE, StoragePlugin, T, compressed_msg, diag_msg, header, scan_msg, write_bag)

REPO = Path(__file__).resolve().parents[3]
KB = str(REPO / "knowledge" / "hallway_door")
MiB = 1 << 20


def recording(path: Path, storage: StoragePlugin = StoragePlugin.SQLITE3) -> Path:
    """A short log of the hallway topics with the robot's own /diagnostics in it."""
    messages = []
    for t in range(4):
        stamp = 100.0 + t
        messages.append(("/bw_camera/image_raw/compressed", stamp, compressed_msg(stamp, GRAY)))
        messages.append(("/scan", stamp + 0.02, scan_msg(stamp + 0.02, np.full(180, 3.0))))
        messages.append(("/diagnostics", stamp + 0.5, diag_msg(stamp + 0.5, "robot base", 0)))
    return write_bag(path, messages, storage)


def invoke(*args: str) -> Any:
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


# -- data loss ---------------------------------------------------------------------------------


def test_output_bag_that_is_the_input_is_refused_and_the_recording_kept(tmp_path: Path) -> None:
    log = recording(tmp_path / "log")
    before = snapshot(log)
    result = invoke("replay", str(log), KB, "--topic", "bw_camera=/bw_camera/image_raw/compressed",
                    "--output-bag", str(log))
    assert result.exit_code == 2, result.output
    assert "is the input" in result.output
    assert snapshot(log) == before  # still sqlite3, its own /diagnostics still there
    assert any(name.endswith(".db3") for name in before)
    assert "/diagnostics" in {c.topic for c in rosbag._open_reader(log).connections}


def test_output_bag_holding_the_input_is_refused(tmp_path: Path) -> None:
    log = recording(tmp_path / "runs" / "log")
    result = invoke("replay", str(log), KB, "--topic", "bw_camera=/bw_camera/image_raw/compressed",
                    "--output-bag", str(tmp_path / "runs"))
    assert result.exit_code == 2, result.output
    assert snapshot(log) and (tmp_path / "runs" / "log" / "metadata.yaml").is_file()


@pytest.mark.parametrize("inside", ["storage", "metadata.yaml"])
def test_plot_into_the_input_log_is_refused_and_the_recording_kept(tmp_path: Path,
                                                                    inside: str) -> None:
    log = recording(tmp_path / "log", StoragePlugin.MCAP)
    before = snapshot(log)
    name = next(n for n in before if n.endswith(".mcap")) if inside == "storage" else inside
    result = invoke("replay", str(log), KB, "--topic", "bw_camera=/bw_camera/image_raw/compressed",
                    "--plot", str(log / name))
    assert result.exit_code == 2, result.output
    assert "is inside the input" in result.output or "is the input" in result.output
    assert snapshot(log) == before


def test_plot_that_is_the_bag_file_given_is_refused(tmp_path: Path) -> None:
    log = recording(tmp_path / "log", StoragePlugin.MCAP)
    mcap = next(p for p in log.iterdir() if p.suffix == ".mcap")
    before = mcap.read_bytes()
    result = invoke("replay", str(mcap), KB, "--topic",
                    "bw_camera=/bw_camera/image_raw/compressed", "--plot", str(mcap))
    assert result.exit_code == 2, result.output
    assert mcap.read_bytes() == before


# -- writing where it should not ---------------------------------------------------------------


def test_output_bag_through_a_link_replaces_its_target_and_the_link_stays(tmp_path: Path) -> None:
    log = recording(tmp_path / "log")
    earlier = tmp_path / "earlier"
    first = invoke("replay", str(log), KB, "--topic", "bw_camera=/bw_camera/image_raw/compressed",
                   "--output-bag", str(earlier))
    assert first.exit_code == 0, first.output
    link = tmp_path / "latest"
    link.symlink_to(earlier)
    again = invoke("replay", str(log), KB, "--topic", "bw_camera=/bw_camera/image_raw/compressed",
                   "--output-bag", str(link))
    assert again.exit_code == 0, again.output
    assert link.is_symlink() and os.readlink(link) == str(earlier)
    assert (earlier / "metadata.yaml").is_file()
    assert rosbag.read_diagnostics(link)  # the copy is readable through the link


def test_output_bag_link_to_the_input_is_refused(tmp_path: Path) -> None:
    log = recording(tmp_path / "log")
    before = snapshot(log)
    link = tmp_path / "out"
    link.symlink_to(log)
    result = invoke("replay", str(log), KB, "--topic", "bw_camera=/bw_camera/image_raw/compressed",
                    "--output-bag", str(link))
    assert result.exit_code == 2, result.output
    assert link.is_symlink() and snapshot(log) == before


# -- hangs -------------------------------------------------------------------------------------


def test_a_fifo_log_is_refused_not_waited_on(tmp_path: Path) -> None:
    fifo = tmp_path / "run.bag"
    os.mkfifo(fifo)
    done = run_bounded(cli("replay", str(fifo), KB), timeout=60)
    assert done.code == 2, done.stderr
    assert "FIFO" in done.stderr


def test_a_bag_folder_whose_storage_file_is_a_fifo_is_refused(tmp_path: Path) -> None:
    log = recording(tmp_path / "log", StoragePlugin.MCAP)
    mcap = next(p for p in log.iterdir() if p.suffix == ".mcap")
    mcap.unlink()
    os.mkfifo(mcap)
    done = run_bounded(cli("replay", str(log), KB, "--topic",
                           "bw_camera=/bw_camera/image_raw/compressed"), timeout=60)
    assert done.code == 2, done.stderr
    assert "FIFO" in done.stderr and mcap.name in done.stderr


# -- resources ---------------------------------------------------------------------------------


def test_huge_metadata_yaml_is_refused_by_its_size_before_it_is_read(tmp_path: Path) -> None:
    log = recording(tmp_path / "log", StoragePlugin.MCAP)
    metadata = log / "metadata.yaml"
    with metadata.open("ab") as stream:  # sparse: 512 MiB on paper, nothing on disk
        stream.truncate(512 * MiB)
    done = run_bounded(cli("replay", str(log), KB), memory=1 << 30, timeout=60)
    assert done.code == 2, done.stderr
    assert "metadata.yaml" in done.stderr and "more than the limit of 16.0 MiB" in done.stderr
    # the same refusal's cost on a small unreadable metadata.yaml: the imports alone (with the
    # ros extra installed they are several hundred MiB), so the huge file added nothing read
    small = recording(tmp_path / "small", StoragePlugin.MCAP)
    (small / "metadata.yaml").write_bytes(b"\x00" * 1024)
    baseline = run_bounded(cli("replay", str(small), KB), memory=1 << 30, timeout=60)
    assert baseline.code == 2, baseline.stderr
    assert done.peak_bytes < baseline.peak_bytes + 64 * MiB


def _zstd() -> Any:
    return decompression._zstd()


def zstd_zeros(size: int, declare: bool) -> bytes:
    """``size`` zero bytes as one zstd frame, its content size in the header or not."""
    zstd = _zstd()
    if declare:
        compressor = zstd.ZstdCompressor()
        compressor.set_pledged_input_size(size)
    else:
        compressor = zstd.ZstdCompressor()
    out = io.BytesIO()
    block = bytes(MiB)
    for _ in range(size // MiB):
        out.write(compressor.compress(block))
    out.write(compressor.flush())
    return out.getvalue()


@pytest.mark.parametrize("declare", [True, False])
def test_compressed_storage_file_bomb_is_refused_before_it_expands(tmp_path: Path,
                                                                   declare: bool) -> None:
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, Writer

    bag = tmp_path / "log"
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=STORE)
        writer.write(conn, 10**9, STORE.serialize_cdr(scan_msg(1.0, np.full(180, 3.0)),
                                                       "sensor_msgs/msg/LaserScan"))
    (packed,) = [p for p in bag.iterdir() if p.suffix in (".zst", ".zstd")]
    packed.write_bytes(zstd_zeros(512 * MiB, declare))
    assert packed.stat().st_size < 200 * 1024
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    code = ("import sys, shutil, pathlib, threading, time\n"
            "from sfxeh.knowledge import load_knowledge\n"
            "from sfxeh.io.rosbag import BagSource\n"
            "from sfxeh.common.errors import InputError\n"
            f"scratch = pathlib.Path({str(scratch)!r}); peak = [0]\n"
            "def watch():\n"
            "    while True:\n"
            "        peak[0] = max(peak[0], sum(p.stat().st_size for p in scratch.rglob('*') if p.is_file()))\n"
            "        time.sleep(0.01)\n"
            "threading.Thread(target=watch, daemon=True).start()\n"
            f"kb = load_knowledge({KB!r})\n"
            "try:\n"
            f"    BagSource({str(bag)!r}, kb, {{'laser': __import__('sfxeh.knowledge', fromlist=['Topic']).Topic(('/scan',))}})\n"
            "except InputError as exc:\n"
            "    time.sleep(0.05); print('refused:', exc); print('peak', peak[0]); sys.exit(2)\n")
    done = run_bounded(["-c", code], memory=2 << 30, timeout=120, env={"TMPDIR": str(scratch)})
    assert done.code == 2, done.stderr + done.stdout
    assert "decompression bomb" in done.stdout
    assert ("declares 512.0 MiB" in done.stdout) == declare
    written = int(done.stdout.split("peak")[-1])
    limit = decompression.limit_for(packed.stat().st_size)
    assert written <= limit + MiB  # at most the limit reached the temporary folder
    if declare:
        # refused from the frame header: nothing of the bomb written (the watcher sums every file
        # in the child's TMPDIR; late in the whole suite a 4-byte file appears there that is not
        # the decompression's, which writes in blocks of a MiB)
        assert written < 64 * 1024
    assert done.peak_bytes < 600 * MiB


def mcap_with_chunk(path: Path, payload: bytes, compression: str, declared: int) -> Path:
    """A minimal MCAP (no summary section) whose one chunk holds ``payload`` as compressed
    records, declaring ``declared`` bytes uncompressed."""
    def string(text: str) -> bytes:
        return struct.pack("<I", len(text)) + text.encode()

    def record(op: int, body: bytes) -> bytes:
        return bytes([op]) + struct.pack("<Q", len(body)) + body

    magic = b"\x89MCAP0\r\n"
    chunk = (struct.pack("<QQQI", 0, 10**9, declared, 0) + string(compression)
             + struct.pack("<Q", len(payload)) + payload)
    body = (magic + record(0x01, string("ros2") + string("test")) + record(0x06, chunk)
            + record(0x0F, struct.pack("<I", 0)))
    footer = record(0x02, struct.pack("<QQI", 0, 0, 0))
    path.write_bytes(body + footer + magic)
    return path


def lz4_zeros(size: int) -> bytes:
    from lz4.frame import LZ4FrameCompressor

    compressor = LZ4FrameCompressor()
    out = io.BytesIO()
    out.write(compressor.begin())
    block = bytes(MiB)
    for _ in range(size // MiB):
        out.write(compressor.compress(block))
    out.write(compressor.flush())
    return out.getvalue()


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
@pytest.mark.parametrize("lying", [False, True])
def test_mcap_chunk_bomb_is_refused_before_it_is_decompressed(tmp_path: Path, compression: str,
                                                              lying: bool) -> None:
    size = 768 * MiB
    payload = zstd_zeros(size, False) if compression == "zstd" else lz4_zeros(size)
    assert len(payload) < 4 * MiB
    # an honest chunk header declares what it expands to; a lying one a kilobyte
    mcap = mcap_with_chunk(tmp_path / "bomb.mcap", payload, compression,
                           1024 if lying else size)
    done = run_bounded(cli("replay", str(mcap), KB), memory=2 << 30, timeout=120)
    assert done.code == 2, done.stderr
    assert ("expands past the 1.0 KiB it declares" if lying else "decompression bomb") \
        in done.stderr
    assert done.peak_bytes < 500 * MiB


def test_bounded_decompressors_give_back_what_was_compressed() -> None:
    """Real data within its limit comes back byte for byte, in one frame or several."""
    data = (np.arange(3 * MiB, dtype=np.uint32) * 2654435761 % 251).astype(np.uint8).tobytes()
    zstd = _zstd()
    assert decompression.zstd_bounded(zstd.compress(data), 4 * MiB) == data
    two = zstd.compress(data[:MiB]) + zstd.compress(data[MiB:])
    assert decompression.zstd_bounded(two, 4 * MiB) == data
    import lz4.frame

    assert decompression.lz4_bounded(lz4.frame.compress(data), 4 * MiB) == data
    assert decompression.chunk(zstd.compress(data), "zstd", len(data)) == data
    with pytest.raises(InputError, match="decompression bomb"):
        decompression.zstd_bounded(zstd.compress(data), MiB)
    with pytest.raises(InputError, match="truncated"):
        decompression.zstd_bounded(zstd.compress(data)[:1000], 4 * MiB)


# -- unclear -----------------------------------------------------------------------------------


def test_image_whose_step_is_shorter_than_a_row_says_the_step(tmp_path: Path) -> None:
    message = T["sensor_msgs/msg/Image"](header=header(1.0), height=240, width=320,
                                         encoding="bgr8", is_bigendian=0, step=320 * 2,
                                         data=np.zeros(240 * 320 * 4, np.uint8))
    with pytest.raises(rosmsg.Unusable) as caught:
        rosmsg.image(message)
    text = str(caught.value)
    assert "step 640" in text and "shorter than a row" in text and "960" in text


def test_compressed_message_bomb_is_refused_not_expanded(tmp_path: Path) -> None:
    import sqlite3

    from rosbags.rosbag2 import CompressionFormat, CompressionMode, Writer

    bag = tmp_path / "log"
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3)
    writer.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=STORE)
        for i in range(3):
            writer.write(conn, (1 + i) * 10**9, STORE.serialize_cdr(
                scan_msg(1.0 + i, np.full(180, 3.0)), "sensor_msgs/msg/LaserScan"))
    (db,) = [p for p in bag.iterdir() if p.suffix == ".db3"]
    bomb = zstd_zeros(768 * MiB, True)
    with sqlite3.connect(db) as connection:
        connection.execute("UPDATE messages SET data = ? WHERE id = 2", (bomb,))
    done = run_bounded(cli("replay", str(bag), KB, "--topic", "laser=/scan"), memory=2 << 30,
                       timeout=120)
    assert done.code == 2, done.stderr
    assert "a compressed message" in done.stderr and "decompression bomb" in done.stderr
    assert done.peak_bytes < 500 * MiB


@pytest.mark.parametrize("sent, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_an_interrupt_while_the_output_bag_is_written_leaves_no_half_bag_and_says_the_summary(
        tmp_path: Path, sent: str, code: int) -> None:
    import signal
    import subprocess
    import time

    scan = STORE.serialize_cdr(scan_msg(1.0, np.full(180, 3.0)), "sensor_msgs/msg/LaserScan")
    log = tmp_path / "log"
    from rosbags.rosbag2 import Writer as Writer2

    with Writer2(log, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=STORE)
        for i in range(150_000):  # 30 s of a 5 kHz scanner: the copy takes a while to write
            writer.write(conn, 10**9 + i * 200_000, scan)
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, *cli("replay", str(log), KB, "--topic",
                                                     "laser=/scan", "--rate", "1",
                                                     "--output-bag", str(out))],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and process.poll() is None:
            if any(p.name.startswith(".out.") for p in tmp_path.iterdir()):
                break
            time.sleep(0.01)
        assert process.poll() is None, "the bag was written before the signal could be sent"
        time.sleep(0.2)
        process.send_signal(getattr(signal, sent))
        stdout, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert process.returncode == code, stderr
    assert "cycles:" in stdout  # the summary, as after an interrupt of the replay itself
    assert "Aborted" not in stdout + stderr and "Traceback" not in stderr
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_regression_a_missing_log_reads_as_a_sentence(tmp_path: Path) -> None:
    """A missing log said "it not found" (the path's kind without its verb)."""
    from sfxeh.common.errors import PathError
    from sfxeh.knowledge import load_knowledge

    with pytest.raises(PathError) as caught:
        rosbag.BagSource(tmp_path / "no log", load_knowledge(KB), {})
    assert str(caught.value).endswith("': it is not found") and caught.value.missing
