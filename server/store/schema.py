"""The store's schema and its migrations, versioned from the first table.

``schema_version`` holds one row: the number of migrations applied. :data:`MIGRATIONS` is the
ordered list; :func:`migrate` applies the missing ones in one transaction (``BEGIN
IMMEDIATE``: two processes opening one folder do not both migrate) and refuses a database a
newer nfnav made (:class:`StoreVersionError`), which it never touches. A new table or column
is a new :class:`Migration` appended at the end; a published one is never edited.
"""

from __future__ import annotations

import sqlite3
from dataclasses import dataclass

__all__ = [
    "MIGRATIONS",
    "SCHEMA_VERSION",
    "Migration",
    "StoreError",
    "StoreVersionError",
    "migrate",
]


class StoreError(ValueError):
    """The data folder's database cannot be used; the message says how to fix it."""


class StoreVersionError(StoreError):
    """The database was made by a newer nfnav (a higher schema version than this one knows)."""


@dataclass(frozen=True, slots=True)
class Migration:
    version: int
    what: str
    statements: tuple[str, ...]


MIGRATIONS: tuple[Migration, ...] = (
    Migration(
        1,
        "runs, parameter sets with their versions, calibrations and surveys",
        (
            """CREATE TABLE params_sets (
                id INTEGER PRIMARY KEY,
                version INTEGER NOT NULL,
                saved_utc TEXT NOT NULL,
                params_json TEXT NOT NULL
            )""",
            "CREATE INDEX params_sets_version ON params_sets (version)",
            """CREATE TABLE runs (
                id INTEGER PRIMARY KEY,
                started_utc TEXT NOT NULL,
                ended_utc TEXT NOT NULL,
                map TEXT NOT NULL,
                robot TEXT NOT NULL,
                controller TEXT NOT NULL,
                planner TEXT NOT NULL,
                result TEXT NOT NULL,
                reason TEXT NOT NULL,
                time_s REAL NOT NULL,
                path_length_m REAL NOT NULL,
                collisions INTEGER NOT NULL,
                escapes INTEGER NOT NULL,
                params_version INTEGER NOT NULL,
                params_set_id INTEGER REFERENCES params_sets (id),
                recording TEXT,
                record_json TEXT NOT NULL
            )""",
            "CREATE INDEX runs_started ON runs (started_utc)",
            """CREATE TABLE items (
                id INTEGER PRIMARY KEY,
                kind TEXT NOT NULL,
                name TEXT NOT NULL,
                created_utc TEXT NOT NULL,
                payload_json TEXT NOT NULL
            )""",
            "CREATE INDEX items_kind_name ON items (kind, name, id)",
        ),
    ),
)
SCHEMA_VERSION = MIGRATIONS[-1].version
"""The schema this nfnav reads and writes."""


def _version(conn: sqlite3.Connection) -> int:
    row = conn.execute("SELECT version FROM schema_version").fetchone()
    return 0 if row is None else int(row[0])


def migrate(conn: sqlite3.Connection, source: str) -> int:
    """Bring ``conn`` (autocommit mode) to :data:`SCHEMA_VERSION`; the version it had.

    Raises :class:`StoreVersionError` for a database from a newer nfnav, :class:`StoreError`
    when a migration fails (nothing of it is kept)."""
    conn.execute("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)")
    conn.execute("BEGIN IMMEDIATE")
    try:
        found = _version(conn)
        if found > SCHEMA_VERSION:
            raise StoreVersionError(
                f"{source}: the database has schema version {found}, made by a newer nfnav; "
                f"this one reads up to version {SCHEMA_VERSION}. Upgrade nfnav, or give "
                "another --data-dir"
            )
        for step in MIGRATIONS[found:]:
            for statement in step.statements:
                conn.execute(statement)
        if found < SCHEMA_VERSION:
            conn.execute("DELETE FROM schema_version")
            conn.execute("INSERT INTO schema_version (version) VALUES (?)", (SCHEMA_VERSION,))
        conn.execute("COMMIT")
    except sqlite3.Error as exc:
        conn.execute("ROLLBACK")
        raise StoreError(
            f"{source}: cannot bring the database to schema version {SCHEMA_VERSION} ({exc}); "
            "move the file away to start an empty history"
        ) from None
    except BaseException:
        conn.execute("ROLLBACK")
        raise
    return found
