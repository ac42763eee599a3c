"""``nfnav serve --record DIR`` (a real process, driven by the Python client): every run is
recorded to a file named by date-time, map and controller, listed and downloadable."""

from __future__ import annotations

import re
import time
from pathlib import Path

from client import Client
from core.record import read_recording
from tests.client.live_server import live_server

_AUTO_NAME = re.compile(r"^\d{4}-\d\d-\d\dT\d\d-\d\d-\d\d_cluttered_bbfh\.mcap$")


def test_serve_record_dir_records_each_run(tmp_path: Path) -> None:
    folder = tmp_path / "runs"
    with (
        live_server(tmp_path / "maps", "--record", str(folder)) as server,
        Client(server.url, token=server.token, client_id="tester") as nav,
    ):
        assert any(f"every run is recorded to {folder}" in line for line in server.log)
        assert nav.get_record().recording is False  # nothing until a run starts
        nav.start_run()
        deadline = time.monotonic() + 60.0
        while (record := nav.get_record()).last_file is None:
            assert time.monotonic() < deadline, f"no recording finished: {record}"
            time.sleep(0.1)
        assert nav.get_state().run_state == "finished" and not record.recording
        name = record.last_file
        assert _AUTO_NAME.fullmatch(name), name
        listed = nav.list_recordings()
        assert listed.folder == str(folder)
        assert [r.name for r in listed.recordings] == [name]
        data = nav.download_recording(name, tmp_path / "copy.mcap")
        assert data == (folder / name).read_bytes()
        # A manual recording next to it, named by the operator.
        nav.reset_run()
        assert nav.start_record("by-hand").file == "by-hand.mcap"
        assert nav.stop_record().last_file == "by-hand.mcap"
    rec = read_recording(tmp_path / "copy.mcap")
    assert not rec.truncated and rec.meta["auto"] is True and rec.meta["started_by"] == "tester"
    assert len(rec.get("/robot/pose/true")) > 100
    kinds = [(m["kind"], m["who"]) for _t, m in rec.get("/events")]
    assert ("run", "tester") in kinds and ("goal", "navigator") in kinds
    assert read_recording(folder / "by-hand.mcap").meta["auto"] is False
