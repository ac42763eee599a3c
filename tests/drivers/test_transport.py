"""Transports over pyserial URLs and the link base's reader thread."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from core.drivers.errors import LinkLostError, TransportError
from core.drivers.link import DeviceLink
from core.drivers.transport import Transport


def test_loop_url_reads_back_what_was_written() -> None:
    transport = Transport("loop://", read_timeout_s=0.01)
    transport.open()
    try:
        assert transport.read() == b""  # nothing yet: returns within the timeout
        sent_s = transport.write(bytes.fromhex("FAFB03000000"))
        assert sent_s <= time.monotonic()
        assert transport.read() == bytes.fromhex("FAFB03000000")
    finally:
        transport.close()
    assert not transport.is_open
    with pytest.raises(TransportError, match="not open"):
        transport.read()


def test_bad_urls_and_refused_connections_are_transport_errors() -> None:
    with pytest.raises(TransportError, match="empty port URL"):
        Transport("")
    with pytest.raises(TransportError, match="cannot open /nonexistent/tty"):
        Transport("/nonexistent/tty").open()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # nobody listens once closed
    with pytest.raises(TransportError, match="cannot open socket://"):
        Transport(f"socket://127.0.0.1:{port}").open()


def test_link_delivers_bytes_from_its_thread_and_reports_the_end_of_stream() -> None:
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    port = listener.getsockname()[1]
    received: list[tuple[bytes, float, str]] = []
    lost: list[str] = []
    done = threading.Event()

    def on_data(data: bytes, t_s: float) -> None:
        received.append((data, t_s, threading.current_thread().name))

    def on_lost(reason: str) -> None:
        lost.append(reason)
        done.set()

    link = DeviceLink(Transport(f"socket://127.0.0.1:{port}"), on_data, on_lost, name="probe")
    link.open()
    peer, _ = listener.accept()
    try:
        link.write(b"ping")
        assert peer.recv(16) == b"ping" and link.bytes_out == 4
        peer.sendall(b"pong")
        deadline = time.monotonic() + 1.0
        while b"".join(r[0] for r in received) != b"pong" and time.monotonic() < deadline:
            time.sleep(0.005)
        # A stream, not packets: the bytes may come in several chunks.
        assert b"".join(r[0] for r in received) == b"pong"
        assert {r[2] for r in received} == {"probe-reader"}
        peer.close()  # the peer hangs up
        assert done.wait(1.0) and "disconnected" in lost[0]
        assert not link.is_open
        with pytest.raises(LinkLostError):
            link.write(b"more")
    finally:
        link.close()
        listener.close()
