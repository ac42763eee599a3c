"""A real app per test: simulator backend, BBFH, a temporary maps folder."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import load_settings

TOKEN = "test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}", "X-Nfnav-Client": "operator"}


def make_client(tmp_path: Path, **flags: object) -> TestClient:
    base: dict[str, object] = {"token": TOKEN, "speed": "max", "maps_dir": str(tmp_path)}
    base.update(flags)
    return TestClient(create_app(load_settings(base, {})))


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    with make_client(tmp_path) as c:
        yield c
