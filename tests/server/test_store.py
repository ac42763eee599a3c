"""The embedded store (server.store): round trips, migrations, the writer thread, series."""

from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Any

import pytest

from server.store import (
    DB_FILE,
    MIGRATIONS,
    SCHEMA_VERSION,
    SERIES_POINTS,
    DataStore,
    RunFilter,
    RunRecord,
    StoreError,
    StoreVersionError,
    default_data_dir,
    thin_series,
)


def _run(run_id: int, **over: Any) -> dict[str, Any]:
    record: dict[str, Any] = {
        "id": run_id,
        "started_utc": f"2026-12-{10 + run_id:02d}T09:00:00.000Z",
        "ended_utc": f"2026-12-{10 + run_id:02d}T09:01:00.000Z",
        "map": "cluttered",
        "robot": "p3at",
        "controller": "bbfh",
        "planner": "map",
        "result": "reached",
        "reason": "goal reached",
        "time_s": 42.5,
        "path_length_m": 12.25,
        "collisions": 0,
        "escapes": 1,
        "start": {"name": "s", "x_m": 1.0, "y_m": 2.0, "heading_rad": 0.5},
        "goal": {"name": "g", "x_m": 9.0, "y_m": 8.0},
        "params_version": 1,
        "recording": None,
        "series": {
            "t_s": [0.0, 1.0],
            "speed_mps": [0.0, 0.4],
            "x_m": [1.0, 1.4],
            "y_m": [2.0, 2.0],
        },
    }
    record.update(over)
    return RunRecord.model_validate(record).model_dump()


def test_runs_round_trip_and_filters(tmp_path: Path) -> None:
    store = DataStore(tmp_path)
    assert store.path == tmp_path / DB_FILE
    ids = [store.allocate_run_id() for _ in range(4)]
    assert ids == [1, 2, 3, 4]
    store.save_params(1, {"version": 1, "sim_noise": "none"})
    store.save_run(_run(1))
    store.save_run(_run(2, controller="vfh", result="stopped", reason="stopped by the operator"))
    store.save_run(_run(3, map="corridor", planner="none"))
    store.save_run(_run(4, result="fault", reason="control cycle failed"))
    assert store.flush()
    runs, total = store.list_runs()
    assert total == 4 and [r["id"] for r in runs] == [4, 3, 2, 1]  # newest first
    assert runs[-1] == _run(1)  # everything comes back, series included
    assert store.get_run(2) == _run(
        2, controller="vfh", result="stopped", reason="stopped by the operator"
    )
    assert store.get_run(99) is None
    assert store.run_params(1) == {"version": 1, "sim_noise": "none"}
    cases = {
        RunFilter(controller="vfh"): [2],
        RunFilter(map="corridor"): [3],
        RunFilter(planner="map", result="reached"): [1],
        RunFilter(since_utc="2026-12-13"): [4, 3],
        RunFilter(until_utc="2026-12-13"): [2, 1],
        RunFilter(since_utc="2026-12-12", until_utc="2026-12-14"): [3, 2],
    }
    for where, expected in cases.items():
        found, n = store.list_runs(where)
        assert [r["id"] for r in found] == expected and n == len(expected), where
    page, n = store.list_runs(limit=2, offset=1)
    assert [r["id"] for r in page] == [3, 2] and n == 4
    store.close()
    # A second store on the folder sees it all and goes on numbering.
    again = DataStore(tmp_path)
    assert again.list_runs()[1] == 4 and again.allocate_run_id() == 5
    again.close()


def test_calibrations_and_surveys(tmp_path: Path) -> None:
    store = DataStore(tmp_path)
    assert store.latest_calibration() is None and store.list_surveys() == []
    store.save_calibration("magnetometer", {"hard_iron_ut": [1.0, 2.0, 3.0]})
    store.save_calibration("magnetometer", {"hard_iron_ut": [1.5, 2.0, 3.0]})
    store.save_calibration("wheel", {"track_m": 0.4})
    store.save_survey("hospital", {"aps": 3})
    store.flush()
    latest = store.latest_calibration("magnetometer")
    assert latest is not None and latest.payload == {"hard_iron_ut": [1.5, 2.0, 3.0]}
    assert latest.kind == "calibration" and latest.created_utc.endswith("Z")
    assert [c.name for c in store.list_calibrations()] == ["wheel", "magnetometer", "magnetometer"]
    assert [s.payload for s in store.list_surveys("hospital")] == [{"aps": 3}]
    assert store.latest_survey("elsewhere") is None
    store.close()
    reopened = DataStore(tmp_path)
    latest = reopened.latest_calibration("wheel")
    assert latest is not None and latest.payload == {"track_m": 0.4}
    reopened.close()


def test_in_memory_without_a_folder() -> None:
    store = DataStore(None)
    assert store.path is None
    store.save_run(_run(store.allocate_run_id()))
    store.flush()
    assert store.list_runs()[1] == 1
    store.close()


def test_a_failed_write_is_logged_and_the_writer_goes_on(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    store = DataStore(tmp_path)
    store.save_run(_run(1))
    store.save_run(_run(1))  # the same id again: the database refuses it
    store.save_run(_run(2))
    assert store.flush()
    assert [r["id"] for r in store.list_runs()[0]] == [2, 1]
    assert store.failed_writes == 1
    assert any("run 1 not saved" in r.getMessage() for r in caplog.records)
    store.save_calibration("magnetometer", {"fit": object()})  # not JSON: a line, no raise
    assert store.flush() and store.list_calibrations() == []
    store.close()
    store.save_run(_run(3))  # after close: the file opens again
    store.flush()
    assert store.list_runs()[1] == 3
    store.close()
    assert DataStore(tmp_path).list_runs()[1] == 3


def test_wal_and_schema_version(tmp_path: Path) -> None:
    DataStore(tmp_path).close()
    conn = sqlite3.connect(tmp_path / DB_FILE)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert conn.execute("SELECT version FROM schema_version").fetchall() == [(SCHEMA_VERSION,)]
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert {"schema_version", "runs", "params_sets", "items"} <= tables
    conn.close()


def test_migrations_are_numbered_in_order() -> None:
    assert [m.version for m in MIGRATIONS] == list(range(1, len(MIGRATIONS) + 1))
    assert len(MIGRATIONS) == SCHEMA_VERSION


def test_reopening_keeps_the_schema_and_the_data(tmp_path: Path) -> None:
    store = DataStore(tmp_path)
    store.save_run(_run(store.allocate_run_id()))
    store.close()
    for _ in range(2):
        DataStore(tmp_path).close()  # nothing to migrate: nothing changes
    conn = sqlite3.connect(tmp_path / DB_FILE)
    assert conn.execute("SELECT COUNT(*) FROM schema_version").fetchone()[0] == 1
    assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 1
    conn.close()


def test_a_database_from_a_newer_nfnav_is_refused_untouched(tmp_path: Path) -> None:
    DataStore(tmp_path).close()
    conn = sqlite3.connect(tmp_path / DB_FILE)
    conn.execute("UPDATE schema_version SET version = ?", (SCHEMA_VERSION + 1,))
    conn.commit()
    conn.close()
    with pytest.raises(StoreVersionError) as err:
        DataStore(tmp_path)
    message = str(err.value)
    assert f"schema version {SCHEMA_VERSION + 1}" in message and "newer nfnav" in message
    assert "Upgrade nfnav" in message and str(tmp_path / DB_FILE) in message
    conn = sqlite3.connect(tmp_path / DB_FILE)
    assert conn.execute("SELECT version FROM schema_version").fetchone()[0] == SCHEMA_VERSION + 1
    conn.close()


def test_a_file_that_is_not_a_database_is_refused(tmp_path: Path) -> None:
    (tmp_path / DB_FILE).write_bytes(b"not sqlite at all, " * 100)
    with pytest.raises(StoreError, match=r"not a usable nfnav database.*move the file away"):
        DataStore(tmp_path)


def test_the_series_stays_small_and_spread() -> None:
    n = 1234
    columns = {"t_s": [float(i) for i in range(n)], "x_m": [2.0 * i for i in range(n)]}
    thin = thin_series(columns)
    assert len(thin["t_s"]) == SERIES_POINTS
    assert thin["t_s"][0] == 0.0 and thin["t_s"][-1] == n - 1
    gaps = [b - a for a, b in zip(thin["t_s"], thin["t_s"][1:], strict=False)]
    assert max(gaps) - min(gaps) <= 1.0  # even spacing
    assert thin["x_m"] == [2.0 * t for t in thin["t_s"]]
    short = {"t_s": [0.0, 1.0]}
    assert thin_series(short) == short


def test_default_data_dir_is_per_user() -> None:
    assert default_data_dir({"XDG_DATA_HOME": "/x/share", "HOME": "/home/a"}) == Path(
        "/x/share/nfnav"
    )
    assert default_data_dir({"HOME": "/home/a"}) == Path("/home/a/.local/share/nfnav")
    # A relative XDG_DATA_HOME is ignored, as the XDG rule says.
    assert default_data_dir({"XDG_DATA_HOME": "rel", "HOME": "/home/a"}) == Path(
        "/home/a/.local/share/nfnav"
    )
