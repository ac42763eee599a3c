"""The embedded store: one SQLite file (``<data_dir>/nfnav.db``, WAL) for what the operator makes.

Runs (:mod:`server.store.records`), the parameter sets of every version the tuning records,
and a generic table of items (``kind``, ``name``, ``created_utc``, a JSON payload) for
calibrations and surveys. Without a data folder the database lives in memory (the session's
history, lost at exit).

Threads: writes are queued (:meth:`DataStore.save_run`, :meth:`save_params`, :meth:`save_item`
never wait for the disk) and one writer thread, started at the first write, commits them in
order; a write that fails (disk full, a locked file) is logged in one line and dropped, so the
control loop never waits for the database nor dies of it. A full queue drops the write the
same way. Reads run on the caller's thread. One connection serves both, under a lock (a write
is one short transaction). WAL with ``synchronous=NORMAL``: a committed write survives the
process being killed (only a power cut may lose the last ones).

Run ids are handed out here (:meth:`allocate_run_id`), when a run ends, so that the state's
``last_run`` carries the id its row gets; one server per data folder.
"""

from __future__ import annotations

import logging
import queue
import sqlite3
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import msgspec

from server.store.schema import StoreError, migrate

__all__ = ["DB_FILE", "DataStore", "Item", "RunFilter", "utc_now"]

DB_FILE = "nfnav.db"
"""The database's file in the data folder."""
_QUEUE_WRITES = 1000  # writes that may wait for the writer before new ones are dropped
_BUSY_TIMEOUT_MS = 5000  # another process holding the file: wait this long, then fail
_log = logging.getLogger(__name__)

_Write = Callable[[sqlite3.Connection], None]


def _dumps(value: object) -> str | None:
    """JSON text (msgspec: a run's record decodes ten times faster than with json); None
    for what JSON cannot hold (logged)."""
    try:
        return msgspec.json.encode(value).decode()
    except (msgspec.EncodeError, TypeError, OverflowError) as exc:
        _log.warning("store: not saved, not JSON: %s", exc)
        return None


def _loads(text: str) -> Any:
    return msgspec.json.decode(text)


def utc_now() -> str:
    """Now in UTC as the store writes it: ``2026-12-18T09:30:00.123Z``."""
    return datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


@dataclass(frozen=True, slots=True)
class Item:
    """A calibration, a survey (or another kind): what :meth:`DataStore.save_item` stored."""

    id: int
    kind: str
    name: str
    created_utc: str
    payload: Any


@dataclass(frozen=True, slots=True)
class RunFilter:
    """Which runs :meth:`DataStore.list_runs` answers: equal to each field given; started at
    or after ``since_utc`` and before ``until_utc`` (ISO strings as the store writes them)."""

    map: str | None = None
    controller: str | None = None
    planner: str | None = None
    result: str | None = None
    since_utc: str | None = None
    until_utc: str | None = None


_RUN_COLUMNS = (
    "id",
    "started_utc",
    "ended_utc",
    "map",
    "robot",
    "controller",
    "planner",
    "result",
    "reason",
    "time_s",
    "path_length_m",
    "collisions",
    "escapes",
    "params_version",
    "recording",
)


class DataStore:
    """See the module docstring. ``folder`` None: in memory.

    :meth:`close` finishes the writes and closes the file; a later read or write opens it
    again (an app's lifespan may end and start again on the same session)."""

    def __init__(self, folder: Path | None) -> None:
        self.path = None if folder is None else folder / DB_FILE
        self._source = ":memory:" if self.path is None else str(self.path)
        if folder is not None:
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise StoreError(
                    f"{self._source}: cannot make the data folder ({exc.strerror or exc}); give "
                    "a writable --data-dir"
                ) from None
        conn = self._open()
        self._conn: sqlite3.Connection | None = conn
        self._lock = threading.Lock()  # the connection: one user at a time
        self._ids = threading.Lock()
        self._last_run_id = int(conn.execute("SELECT COALESCE(MAX(id), 0) FROM runs").fetchone()[0])
        self._queue: queue.Queue[_Write | None] = queue.Queue(maxsize=_QUEUE_WRITES)
        self._writer: threading.Thread | None = None
        self.failed_writes = 0
        self.dropped_writes = 0
        #: The parameter versions queued by this process (the tracker stores each once).
        self.params_saved: set[int] = set()

    def _open(self) -> sqlite3.Connection:
        """The database, in WAL mode and migrated (:class:`StoreError` saying why not)."""
        source = self._source
        try:
            conn = sqlite3.connect(source, isolation_level=None, check_same_thread=False)
        except sqlite3.Error as exc:
            raise StoreError(
                f"{source}: cannot open the database ({exc}); give a writable --data-dir"
            ) from None
        try:
            conn.execute(f"PRAGMA busy_timeout = {_BUSY_TIMEOUT_MS}")
            conn.execute("PRAGMA journal_mode = WAL")
            conn.execute("PRAGMA synchronous = NORMAL")
            conn.execute("PRAGMA foreign_keys = ON")
            migrate(conn, source)
        except sqlite3.DatabaseError as exc:
            conn.close()
            raise StoreError(
                f"{source}: not a usable nfnav database ({exc}); move the file away to start "
                "an empty history"
            ) from None
        except BaseException:
            conn.close()
            raise
        return conn

    def _connection(self) -> sqlite3.Connection:
        """The open connection (under ``_lock``), opened again after :meth:`close`."""
        if self._conn is None:
            self._conn = self._open()
        return self._conn

    # -- writing (queued) -------------------------------------------------------------------
    def _put(self, what: str, write: _Write) -> None:
        def logged(conn: sqlite3.Connection) -> None:
            try:
                write(conn)
            except (sqlite3.Error, ValueError, TypeError) as exc:
                self.failed_writes += 1
                _log.warning("store: %s not saved: %s", what, exc)

        with self._ids:
            if self._writer is None:  # each writer has a queue of its own
                self._queue = queue.Queue(maxsize=_QUEUE_WRITES)
                self._writer = threading.Thread(
                    target=self._write_loop, args=(self._queue,), name="store-writer", daemon=True
                )
                self._writer.start()
            try:
                self._queue.put_nowait(logged)
            except queue.Full:
                self.dropped_writes += 1
                _log.warning("store: %s not saved: %d writes already wait", what, _QUEUE_WRITES)

    def _write_loop(self, writes: queue.Queue[_Write | None]) -> None:
        while True:
            write = writes.get()
            try:
                if write is None:
                    return
                with self._lock:
                    write(self._connection())
            except Exception:  # never the end of the writer (StoreError: cannot reopen)
                self.failed_writes += 1
                _log.warning("store: a write failed", exc_info=True)
            finally:
                writes.task_done()

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until every queued write is done; False when ``timeout_s`` passed first."""
        deadline = time.monotonic() + timeout_s
        while self._queue.unfinished_tasks:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.005)
        return True

    def close(self, timeout_s: float = 5.0) -> None:
        """Finish the queued writes (within ``timeout_s``), then close the file (an
        in-memory database stays: closing would lose it)."""
        with self._ids:
            writer, self._writer = self._writer, None
            if writer is not None:
                try:
                    self._queue.put(None, timeout=timeout_s)
                except queue.Full:
                    _log.warning("store: the writer did not catch up within %g s", timeout_s)
        if writer is not None:
            writer.join(timeout_s)
            if writer.is_alive():
                _log.warning("store: writes still pending at close may be lost")
                return  # the writer still uses the connection
        with self._lock:
            if self.path is not None and self._conn is not None:
                self._conn.close()
                self._conn = None

    def allocate_run_id(self) -> int:
        with self._ids:
            self._last_run_id += 1
            return self._last_run_id

    def save_run(self, record: Mapping[str, Any]) -> None:
        """Queue a finished run (a :class:`~server.store.records.RunRecord`'s dict)."""
        values = [record[c] for c in _RUN_COLUMNS]
        text = _dumps(record)
        if text is None:
            return
        columns = ", ".join(_RUN_COLUMNS)
        marks = ", ".join("?" * len(_RUN_COLUMNS))

        def write(conn: sqlite3.Connection) -> None:
            conn.execute(
                f"INSERT INTO runs ({columns}, params_set_id, record_json) VALUES ({marks}, "
                "(SELECT MAX(id) FROM params_sets WHERE version = ?), ?)",
                (*values, record["params_version"], text),
            )

        self._put(f"run {record['id']}", write)

    def save_params(self, version: int, params: Mapping[str, Any]) -> None:
        """Queue the parameter set of ``version`` (runs that follow refer to it)."""
        text = _dumps(params)
        if text is None:
            return
        saved = utc_now()
        self.params_saved.add(version)

        def write(conn: sqlite3.Connection) -> None:
            conn.execute(
                "INSERT INTO params_sets (version, saved_utc, params_json) VALUES (?, ?, ?)",
                (version, saved, text),
            )

        self._put(f"parameters version {version}", write)

    def save_item(self, kind: str, name: str, payload: object) -> None:
        """Queue an item (a calibration, a survey): kept with the time it was saved."""
        text = _dumps(payload)
        if text is None:
            return
        created = utc_now()

        def write(conn: sqlite3.Connection) -> None:
            conn.execute(
                "INSERT INTO items (kind, name, created_utc, payload_json) VALUES (?, ?, ?, ?)",
                (kind, name, created, text),
            )

        self._put(f"{kind} {name!r}", write)

    # -- reading ----------------------------------------------------------------------------
    def _rows(self, sql: str, args: Sequence[object] = ()) -> list[tuple[Any, ...]]:
        with self._lock:
            return self._connection().execute(sql, args).fetchall()

    def list_runs(
        self, where: RunFilter | None = None, *, limit: int = 50, offset: int = 0
    ) -> tuple[list[dict[str, Any]], int]:
        """The runs matching ``where``, newest first (``limit`` of them from ``offset``), and
        how many match in all."""
        f = where or RunFilter()
        clauses: list[str] = []
        args: list[object] = []
        for column in ("map", "controller", "planner", "result"):
            value = getattr(f, column)
            if value is not None:
                clauses.append(f"{column} = ?")
                args.append(value)
        if f.since_utc is not None:
            clauses.append("started_utc >= ?")
            args.append(f.since_utc)
        if f.until_utc is not None:
            clauses.append("started_utc < ?")
            args.append(f.until_utc)
        cond = f" WHERE {' AND '.join(clauses)}" if clauses else ""
        total = int(self._rows(f"SELECT COUNT(*) FROM runs{cond}", args)[0][0])
        rows = self._rows(
            f"SELECT record_json FROM runs{cond} ORDER BY id DESC LIMIT ? OFFSET ?",
            [*args, limit, offset],
        )
        return [_loads(r[0]) for r in rows], total

    def get_run(self, run_id: int) -> dict[str, Any] | None:
        rows = self._rows("SELECT record_json FROM runs WHERE id = ?", (run_id,))
        return _loads(rows[0][0]) if rows else None

    def run_params(self, run_id: int) -> dict[str, Any] | None:
        """The parameter set the run drove with (None: not recorded)."""
        rows = self._rows(
            "SELECT p.params_json FROM runs r JOIN params_sets p ON p.id = r.params_set_id "
            "WHERE r.id = ?",
            (run_id,),
        )
        return _loads(rows[0][0]) if rows else None

    def params_versions(self) -> list[tuple[int, str, dict[str, Any]]]:
        """Every parameter set saved: (version, saved_utc, parameters), oldest first."""
        rows = self._rows("SELECT version, saved_utc, params_json FROM params_sets ORDER BY id")
        return [(int(v), str(s), _loads(p)) for v, s, p in rows]

    def list_items(
        self, kind: str, name: str | None = None, *, limit: int | None = None
    ) -> list[Item]:
        """The items of ``kind`` (and ``name``), newest first (the ``limit`` newest)."""
        sql = "SELECT id, kind, name, created_utc, payload_json FROM items WHERE kind = ?"
        args: list[object] = [kind]
        if name is not None:
            sql += " AND name = ?"
            args.append(name)
        rows = self._rows(
            sql + " ORDER BY id DESC LIMIT ?", [*args, -1 if limit is None else limit]
        )
        return [Item(int(i), k, n, c, _loads(p)) for i, k, n, c, p in rows]

    def latest_item(self, kind: str, name: str | None = None) -> Item | None:
        items = self.list_items(kind, name, limit=1)
        return items[0] if items else None

    # -- calibrations and surveys -----------------------------------------------------------
    def save_calibration(self, name: str, payload: object) -> None:
        """Queue a calibration (``name``: what it calibrates, e.g. ``magnetometer``)."""
        self.save_item("calibration", name, payload)

    def latest_calibration(self, name: str | None = None) -> Item | None:
        return self.latest_item("calibration", name)

    def list_calibrations(self, name: str | None = None) -> list[Item]:
        return self.list_items("calibration", name)

    def save_survey(self, name: str, payload: object) -> None:
        """Queue a survey (``name``: the operator's, e.g. the map it was made on)."""
        self.save_item("survey", name, payload)

    def latest_survey(self, name: str | None = None) -> Item | None:
        return self.latest_item("survey", name)

    def list_surveys(self, name: str | None = None) -> list[Item]:
        return self.list_items("survey", name)
