"""One embedded store for what the operator makes (SQLite in the data folder).

db        DataStore: the database file, the writer thread, reads and writes
schema    the tables and their versioned migrations (StoreError, StoreVersionError)
records   RunRecord and friends: a finished run's summary as the API and the state show it
summary   RunTracker: builds a run's summary while it goes, stores it when it ends
again     run_again: a stored run's map, controller, planner, start and goal, started anew
paths     default_data_dir: the per-user folder ``nfnav serve`` uses by default
"""

from __future__ import annotations

from server.store.db import DB_FILE, DataStore, Item, RunFilter, utc_now
from server.store.paths import default_data_dir
from server.store.records import (
    RESULTS,
    SERIES_POINTS,
    RunGoal,
    RunList,
    RunRecord,
    RunResult,
    RunSeries,
    RunStart,
)
from server.store.schema import MIGRATIONS, SCHEMA_VERSION, StoreError, StoreVersionError
from server.store.summary import RunTracker, thin_series

__all__ = [
    "DB_FILE",
    "MIGRATIONS",
    "RESULTS",
    "SCHEMA_VERSION",
    "SERIES_POINTS",
    "DataStore",
    "Item",
    "RunFilter",
    "RunGoal",
    "RunList",
    "RunRecord",
    "RunResult",
    "RunSeries",
    "RunStart",
    "RunTracker",
    "StoreError",
    "StoreVersionError",
    "default_data_dir",
    "thin_series",
    "utc_now",
]
