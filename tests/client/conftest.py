"""One live server for the client's tests; each test gets a client on a clean session."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from client import Client
from tests.client.live_server import LiveServer, live_server


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    with live_server(tmp_path_factory.mktemp("maps")) as srv:
        yield srv


def clean_session(nav: Client) -> None:
    """Free the lease, stop, pace max, BBFH with the map planner, cluttered live (a fresh
    run at its first start). Only what differs is changed: rebuilding the navigator costs."""
    if nav.get_lease().holder is not None:
        nav.take_over_lease("cleanup")
        nav.release_lease()
    nav.stop()
    info = nav.get_session()
    if info.speed != "max":
        nav.set_speed("max")
    if nav.get_planner().planner != "map":
        nav.set_planner("map")
    if info.controller != "bbfh":
        nav.set_controller("bbfh")
    nav.load_map("cluttered")


@pytest.fixture
def nav(server: LiveServer) -> Iterator[Client]:
    with Client(server.url, server.token, client_id="test-operator") as c:
        clean_session(c)
        yield c
