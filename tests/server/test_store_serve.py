"""``nfnav serve`` and its data folder, as a real process: the history of finished runs
survives a SIGKILL mid-run (the database opens, intact, with every finished run), and
without ``--data-dir`` the per-user folder is used and said at the start."""

from __future__ import annotations

import os
import queue
import re
import signal
import sqlite3
import subprocess
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

from client import Client
from server.store import DB_FILE, DataStore
from tests.client.live_server import nfnav_command

_TOKEN = "store-test-token"
_AUTH = {"Authorization": f"Bearer {_TOKEN}", "X-Nfnav-Client": "tester"}
_URL = re.compile(r"nfnav console: (http://\S+?)/\?token=")
_START_DEADLINE_S = 60.0  # numba and the simulator load slowly on a busy 2-core machine
_RUN_DEADLINE_S = 120.0


@contextmanager
def _served(maps: Path, *extra: str) -> Iterator[tuple[subprocess.Popen[str], str, list[str]]]:
    cmd = [
        *nfnav_command(),
        "serve",
        "--port",
        "0",
        "--token",
        _TOKEN,
        "--no-3d",
        "--speed",
        "max",
        "--seed",
        "1",
        "--maps-dir",
        str(maps),
        *extra,
    ]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
    )
    lines: queue.Queue[str] = queue.Queue()
    log: list[str] = []

    def pump() -> None:
        assert proc.stdout is not None
        for line in iter(proc.stdout.readline, ""):
            log.append(line)
            lines.put(line)

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + _START_DEADLINE_S
        url = None
        while url is None:
            assert proc.poll() is None, f"nfnav serve exited: {''.join(log)}"
            assert time.monotonic() < deadline, f"no URL in time: {''.join(log)}"
            try:
                match = _URL.search(lines.get(timeout=0.2))
            except queue.Empty:
                continue
            url = match.group(1) if match else None
        while True:
            try:
                if httpx.get(f"{url}/api/session", timeout=2.0).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert time.monotonic() < deadline, f"{url} did not answer: {''.join(log)}"
            time.sleep(0.05)
        yield proc, url, log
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


def _until(http: httpx.Client, path: str, pred: Any, timeout_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        body: dict[str, Any] = http.get(path).json()
        if pred(body):
            return body
        assert time.monotonic() < deadline, f"{path}: condition not met; last {body}"
        time.sleep(0.05)


def test_finished_runs_survive_a_sigkill_mid_run(tmp_path: Path) -> None:
    data = tmp_path / "data"
    with _served(tmp_path / "maps", "--data-dir", str(data)) as (proc, url, log):
        assert any(f"data folder: {data}" in line for line in log), "".join(log)
        with httpx.Client(base_url=url, headers=_AUTH, timeout=30.0) as http:
            finished = []
            for _ in range(2):
                assert http.post("/api/run/start").status_code == 200
                st = _until(
                    http, "/api/state", lambda s: s["run_state"] == "finished", _RUN_DEADLINE_S
                )
                finished.append(st["last_run"])
                assert http.post("/api/run/reset").status_code == 200
            assert [r["result"] for r in finished] == ["reached", "reached"]
            # Both are written before the third run begins (the writer is quick, not instant).
            _until(http, "/api/runs", lambda b: b["total"] == 2, 10.0)
            with Client(url, token=_TOKEN, client_id="tester") as nav:  # the Python client
                listed = nav.list_runs(result="reached", since=finished[0]["started_utc"][:10])
                assert listed.total == 2 and [r.id for r in listed.runs][::-1] == [
                    r["id"] for r in finished
                ]
                assert nav.get_stored_run(finished[0]["id"]).model_dump() == finished[0]
            assert http.put("/api/run/speed", json={"speed": "1"}).status_code == 200
            assert http.post("/api/run/start").status_code == 200
            _until(http, "/api/state", lambda s: s["time_s"] > 0.3, 30.0)
            assert http.get("/api/state").json()["run_state"] == "running"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=15)
        assert proc.returncode == -signal.SIGKILL
    conn = sqlite3.connect(data / DB_FILE)
    assert conn.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    rows = conn.execute("SELECT id, result FROM runs ORDER BY id").fetchall()
    conn.close()
    assert rows == [(finished[0]["id"], "reached"), (finished[1]["id"], "reached")]
    store = DataStore(data)  # the next start opens it and sees both
    runs, total = store.list_runs()
    store.close()
    assert total == 2 and runs[::-1] == finished


def test_serve_uses_the_per_user_data_folder_by_default(tmp_path: Path, data_home: Path) -> None:
    with _served(tmp_path / "maps") as (_proc, url, log):
        expected = data_home / "nfnav"
        assert any(f"data folder: {expected}" in line for line in log), "".join(log)
        assert httpx.get(f"{url}/api/runs").json() == {"runs": [], "total": 0}
    assert (expected / DB_FILE).is_file()
