"""The websocket's client-message parser (``server.ws.reply_to_client``) under fuzzing.

Whatever a client sends (not JSON, nesting past the recursion limit, numbers past Python's
digit limit, NaN, binary frames, megabytes), the parser answers a ping with a pong the
browser can parse (strict JSON, ``t`` a finite number, a short string or null) and ignores
the rest. Before, a deeply nested message ended the connection (RecursionError in the
receiver), a binary frame raised KeyError out of the handler (an ASGI traceback), and
``{"t": NaN}`` was echoed as ``NaN``, which ``JSON.parse`` rejects.
"""

from __future__ import annotations

import json
import math
import random

import pytest
from fastapi.testclient import TestClient
from hypothesis import given, settings
from hypothesis import strategies as st

from core.bench.fuzz_inputs import ws_message
from server.ws import MAX_CLIENT_MESSAGE_CHARS, MAX_PING_T_CHARS, reply_to_client
from tests.server.test_ws import receive

FUZZ = settings(derandomize=True, database=None, deadline=None, max_examples=300)

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=300),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(), children),
    max_leaves=20,
)


def _check_reply(reply: str | None) -> None:
    if reply is None:
        return
    pong = json.loads(reply, parse_constant=_no_constants)  # strict: what JSON.parse accepts
    assert set(pong) == {"type", "t"} and pong["type"] == "pong"
    t = pong["t"]
    assert t is None or isinstance(t, int | float | str)
    assert not isinstance(t, float) or math.isfinite(t)
    assert not isinstance(t, str) or len(t) <= MAX_PING_T_CHARS


def _no_constants(name: str) -> None:
    raise AssertionError(f"the reply holds {name}, which JSON.parse rejects")


@FUZZ
@given(rng=st.randoms(use_true_random=False))
def test_generated_and_mutated_messages(rng: random.Random) -> None:
    _check_reply(reply_to_client(ws_message(rng)))


@FUZZ
@given(t=json_values, extra=st.dictionaries(st.text(max_size=5), json_values, max_size=3))
def test_any_ping_gets_a_pong_the_browser_can_parse(t: object, extra: dict[str, object]) -> None:
    message = json.dumps({**extra, "type": "ping", "t": t})
    reply = reply_to_client(message)
    if len(message) > MAX_CLIENT_MESSAGE_CHARS:
        assert reply is None
        return
    assert reply is not None
    _check_reply(reply)
    echoed = json.loads(reply)["t"]
    assert echoed is None or echoed == t


@FUZZ
@given(st.text(max_size=600) | st.binary(max_size=600))
def test_random_text_and_binary_are_ignored_or_answered(message: str | bytes) -> None:
    _check_reply(reply_to_client(message))


@pytest.mark.parametrize(
    ("message", "expected"),
    [
        ('{"type": "ping", "t": 42}', {"type": "pong", "t": 42}),
        ('{"type": "ping", "t": NaN}', {"type": "pong", "t": None}),  # was echoed as NaN
        ('{"type": "ping", "t": 1e999}', {"type": "pong", "t": None}),  # Infinity
        ('{"type": "ping", "t": [1, 2]}', {"type": "pong", "t": None}),
        ('{"type": "ping"}', {"type": "pong", "t": None}),
        ("[" * 100_000, None),  # too long: ignored unread
        ("[" * 4000, None),  # nested past the recursion limit (was RecursionError)
        ('{"type": "ping", "t": ' + "9" * 4000 + "}", {"type": "pong", "t": None}),  # > 2**53
        (b'{"type": "ping", "t": 1}', None),  # binary frames (was KeyError)
        ('{"type": "pong"}', None),
        ("not json", None),
    ],
)
def test_messages_found_by_fuzzing(
    message: str | bytes, expected: dict[str, object] | None
) -> None:
    reply = reply_to_client(message)
    assert (None if reply is None else json.loads(reply)) == expected


def test_the_socket_survives_binary_and_hostile_messages(client: TestClient) -> None:
    """End to end: junk on /ws is ignored and the next ping still gets its pong."""
    with client.websocket_connect("/ws", subprotocols=["nfnav.v1"]) as ws:
        receive(ws)  # the snapshot
        ws.send_bytes(b"\x00\xff binary")
        ws.send_text("[" * 4000)
        ws.send_text('{"type": "ping", "t": NaN}')
        ws.send_text(json.dumps({"type": "ping", "t": "after"}))
        pongs = []
        for _ in range(200):
            msg = receive(ws)
            if isinstance(msg, dict) and msg["type"] == "pong":
                pongs.append(msg["t"])
                if len(pongs) == 2:
                    break
        assert pongs == [None, "after"]
