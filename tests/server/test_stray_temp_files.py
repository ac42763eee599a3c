"""At start the console removes what interrupted saves left in its maps and data folders
(core.atomic's temporary files older than a minute), one INFO line per folder."""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

import pytest

from tests.server.conftest import make_client


def test_the_console_cleans_its_folders_at_start(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    maps, data = tmp_path / "maps", tmp_path / "data"
    maps.mkdir()
    data.mkdir()
    old_s = time.time() - 300.0
    stale = [maps / ".maze.json.a1b2c3d4.tmp", maps / ".x.json.zz_9yy8x.tmp"]
    stale += [data / ".params.json.q1w2e3r4.tmp"]
    fresh = data / ".params.json.fresh123.tmp"  # a writer's, maybe busy right now
    kept = [maps / "notes.txt", maps / ".notes.tmp", data / "params.json.bak"]
    for path in (*stale, fresh, *kept):
        path.write_text("{")
        if path is not fresh:
            os.utime(path, (old_s, old_s))
    with (
        caplog.at_level(logging.INFO, logger="server.app"),
        make_client(tmp_path, maps_dir=str(maps), data_dir=str(data)) as client,
    ):
        assert client.get("/api/maps").status_code == 200
    assert not any(p.exists() for p in stale)
    assert fresh.exists() and all(p.exists() for p in kept)
    lines = [r.getMessage() for r in caplog.records if r.name == "server.app"]
    assert lines == [
        f"maps folder {maps}: removed 2 stray temporary file(s) of interrupted saves",
        f"data folder {data}: removed 1 stray temporary file(s) of interrupted saves",
    ]
    assert all(r.levelno == logging.INFO for r in caplog.records if r.name == "server.app")
