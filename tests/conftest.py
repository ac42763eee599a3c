"""Session-wide safeguards: the test run never writes into the real home's data folder, and
no property test fails for being slow.

Hypothesis's default deadline (200 ms an example) is a wall-clock limit far tighter than any
of the product's margins: on a loaded machine it failed examples that were only late. The
``nfnav`` profile has no deadline; a test that wants one says so itself.

``nfnav serve`` keeps its data in a per-user folder by default (``$XDG_DATA_HOME/nfnav``,
:func:`server.store.default_data_dir`). For the whole run ``XDG_DATA_HOME`` points into a
temporary folder and ``NFNAV_DATA_DIR`` is unset (so a developer's own does not leak in);
child processes (``nfnav serve`` started by a test) inherit both. Each test then gets a
``XDG_DATA_HOME`` of its own, so served processes of two tests never share a history or a
parameter file.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("nfnav", deadline=None)
settings.load_profile("nfnav")

_SAVED: dict[str, str | None] = {}
_SESSION_DIR: tempfile.TemporaryDirectory[str] | None = None


def pytest_configure(config: pytest.Config) -> None:
    global _SESSION_DIR
    _SESSION_DIR = tempfile.TemporaryDirectory(prefix="nfnav-test-xdg-")
    for key in ("XDG_DATA_HOME", "NFNAV_DATA_DIR"):
        _SAVED[key] = os.environ.get(key)
    os.environ["XDG_DATA_HOME"] = _SESSION_DIR.name
    os.environ.pop("NFNAV_DATA_DIR", None)


def pytest_unconfigure(config: pytest.Config) -> None:
    for key, value in _SAVED.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    if _SESSION_DIR is not None:
        _SESSION_DIR.cleanup()


@pytest.fixture(autouse=True)
def data_home(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A fresh ``XDG_DATA_HOME`` for this test (and the processes it starts)."""
    folder = tmp_path_factory.mktemp("xdg-data")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_DATA_HOME", str(folder))
        mp.delenv("NFNAV_DATA_DIR", raising=False)
        yield folder
