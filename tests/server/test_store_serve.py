"""``nfnav serve`` and its data folder, as a real process: the history of finished runs
survives a SIGKILL mid-run (the database opens, intact, with every finished run), and
without ``--data-dir`` the per-user folder is used and said at the start."""

from __future__ import annotations

import signal
import sqlite3
import time
from pathlib import Path
from typing import Any

import httpx

from client import Client
from server.store import DB_FILE, DataStore
from tests.client.live_server import TOKEN, live_server

_AUTH = {"Authorization": f"Bearer {TOKEN}", "X-Nfnav-Client": "tester"}
_RUN_DEADLINE_S = 120.0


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
    with live_server(tmp_path / "maps", "--data-dir", str(data)) as srv:
        proc, url, log = srv.proc, srv.url, srv.log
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
            with Client(url, token=TOKEN, client_id="tester") as nav:  # the Python client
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
    with live_server(tmp_path / "maps") as srv:
        url, log = srv.url, srv.log
        expected = data_home / "nfnav"
        assert any(f"data folder: {expected}" in line for line in log), "".join(log)
        assert httpx.get(f"{url}/api/runs").json() == {"runs": [], "total": 0}
    assert (expected / DB_FILE).is_file()
