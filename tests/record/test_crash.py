"""Crash safety: a recording killed with SIGKILL reads up to its last complete chunk.

The child process records a long real run with small chunks and is killed mid-run; the
file has no footer, yet every finished chunk reads back, in order, fully decoded. Files
cut at arbitrary bytes (a crash at any moment) read as prefixes of the complete recording.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from core.record import channels as ch
from core.record import read_recording
from core.record.reader import Recording
from tests.record.conftest import RecordedRun

ROOT = Path(__file__).resolve().parents[2]

_CHILD = """
import sys
from pathlib import Path
from tests.record.conftest import run_u_trap
run_u_trap(Path(sys.argv[1]), max_time_s=600.0, chunk_size_bytes=16 * 1024)
"""


def _check_prefix(rec: Recording) -> None:
    assert rec.message_count > 0 and rec.chunks >= 1
    for topic, messages in rec.messages.items():
        times = [t for t, _ in messages]
        assert times == sorted(times), topic
        assert all(isinstance(m, dict) and m for _, m in messages), topic
    # A cycle's messages may straddle the last chunk: the per-cycle channels differ by <= 1.
    counts = [len(rec.get(t)) for t in (ch.POSE_TRUE, ch.SONAR, ch.CMD, ch.NAV_STATE)]
    assert max(counts) - min(counts) <= 1


def test_sigkill_mid_run_leaves_every_finished_chunk_readable(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    log = tmp_path / "child.log"
    with log.open("w") as err:
        child = subprocess.Popen(
            [sys.executable, "-c", _CHILD, str(path)],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=err,
        )
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            if child.poll() is not None:
                pytest.fail(f"the recording child ended early: {log.read_text()}")
            if path.exists() and path.stat().st_size > 60_000:
                break
            time.sleep(0.05)
        else:
            pytest.fail("the child wrote no 60 kB within 60 s")
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == -signal.SIGKILL
    rec = read_recording(path)
    assert rec.truncated
    assert "unfinished" in rec.stopped_at or "unreadable" in rec.stopped_at
    assert rec.chunks >= 3
    _check_prefix(rec)
    assert len(rec.get(ch.POSE_TRUE)) >= 10
    assert rec.meta["map"] == "u_trap"
    assert "map.json" in rec.attachments


@pytest.mark.parametrize("fraction", [0.02, 0.3, 0.55, 0.8, 0.97])
def test_a_file_cut_anywhere_reads_as_a_prefix(
    recorded_run: RecordedRun, tmp_path: Path, fraction: float
) -> None:
    full = read_recording(recorded_run.path)
    data = recorded_run.path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    rec = read_recording(cut)
    assert rec.truncated
    assert rec.chunks <= full.chunks
    for topic, messages in rec.messages.items():
        assert messages == full.messages[topic][: len(messages)], topic
    if rec.message_count:
        _check_prefix(rec)
