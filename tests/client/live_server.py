"""A real ``nfnav serve`` in a subprocess, for the client's and the examples' tests.

Started as the ``nfnav`` executable next to the interpreter (simulator backend, a token,
``--speed max``, ``--no-3d``, a free port chosen by the server, a temporary maps folder);
ready once ``GET /api/session`` answers, within a generous deadline; terminated (then
killed) at the end.
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx

__all__ = ["TOKEN", "LiveServer", "live_server", "nfnav_command"]

TOKEN = "client-test-token"
_URL = re.compile(r"nfnav console: (http://\S+?)/\?token=")
_START_DEADLINE_S = 60.0  # numba and the simulator load slowly on a busy 2-core machine


@dataclass(frozen=True, slots=True)
class LiveServer:
    url: str
    token: str
    maps_dir: Path
    log: list[str]
    proc: subprocess.Popen[str]  # to kill it as a crash would (it is reaped either way)


def nfnav_command() -> list[str]:
    """The ``nfnav`` script beside this interpreter (else the one on PATH)."""
    beside = Path(sys.executable).with_name("nfnav")
    if beside.exists():
        return [str(beside)]
    found = shutil.which("nfnav")
    if found is None:
        raise RuntimeError("no nfnav executable: pip install -e . first")
    return [found]


def _pump(stream: object, lines: queue.Queue[str], log: list[str]) -> None:
    assert hasattr(stream, "readline")
    for line in iter(stream.readline, ""):
        log.append(line)
        lines.put(line)


@contextmanager
def live_server(maps_dir: Path, *extra: str) -> Iterator[LiveServer]:
    cmd = [
        *nfnav_command(),
        "serve",
        "--port",
        "0",
        "--token",
        TOKEN,
        "--no-3d",
        "--speed",
        "max",
        "--backend",
        "sim",
        "--seed",
        "1",
        "--maps-dir",
        str(maps_dir),
        *extra,
    ]
    # Tests take and release the lease far more often than an operator: a roomy budget.
    env = {
        **os.environ,
        "PYTHONUNBUFFERED": "1",
        "NFNAV_LEASE_BURST": "10000",
        "NFNAV_LEASE_RATE_PER_S": "1000",
    }
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    log: list[str] = []
    lines: queue.Queue[str] = queue.Queue()
    reader = threading.Thread(target=_pump, args=(proc.stdout, lines, log), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + _START_DEADLINE_S
        url = None
        while url is None:
            if proc.poll() is not None:
                raise RuntimeError(f"nfnav serve exited with {proc.returncode}: {''.join(log)}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"nfnav serve printed no URL in time: {''.join(log)}")
            try:
                match = _URL.search(lines.get(timeout=0.2))
            except queue.Empty:
                continue
            if match:
                url = match.group(1)
        while True:
            try:
                if httpx.get(f"{url}/api/session", timeout=2.0).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"nfnav serve at {url} did not answer in time: {''.join(log)}")
            time.sleep(0.05)
        yield LiveServer(url=url, token=TOKEN, maps_dir=maps_dir, log=log, proc=proc)
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=15)
        reader.join(timeout=5)
        if proc.stdout is not None:
            proc.stdout.close()
