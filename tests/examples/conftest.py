"""One live server for the examples' tests."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.client.live_server import LiveServer, live_server


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    with live_server(tmp_path_factory.mktemp("maps")) as srv:
        yield srv
