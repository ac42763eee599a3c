"""The driver base: one transport, one reader thread, timeouts and logging in one place.

:class:`DeviceLink` owns a :class:`~core.drivers.transport.Transport`. Its reader thread
blocks on the port (never the caller's thread) and hands every chunk of bytes, with the
monotonic time it arrived, to ``on_data``; when the stream breaks it calls ``on_lost`` once
with the reason and stops. Writers from any thread go through :meth:`DeviceLink.write`,
which serialises them, logs them at DEBUG level and returns the time the bytes left the
process (the clients use it to measure command latency).

Protocol clients (:mod:`.p3at`, :mod:`.hub.client`) build on this and add only their
protocol: a sans-I/O codec fed from ``on_data``.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from .errors import LinkError, LinkLostError, TransportError
from .transport import Transport

__all__ = ["DeviceLink"]

DataHandler = Callable[[bytes, float], None]
LostHandler = Callable[[str], None]


class DeviceLink:
    """A transport with a reader thread. ``on_data(data, t_s)``, ``on_lost(reason)``."""

    def __init__(
        self,
        transport: Transport,
        on_data: DataHandler,
        on_lost: LostHandler,
        *,
        name: str = "device",
        logger: logging.Logger | None = None,
    ) -> None:
        self._transport = transport
        self._on_data = on_data
        self._on_lost = on_lost
        self._name = name
        self._log = logger or logging.getLogger(__name__)
        self._write_lock = threading.Lock()
        self._closing = threading.Event()
        self._thread: threading.Thread | None = None
        self.last_rx_s = 0.0
        self.last_tx_s = 0.0
        self.bytes_in = 0
        self.bytes_out = 0

    @property
    def url(self) -> str:
        return self._transport.url

    @property
    def transport(self) -> Transport:
        return self._transport

    @property
    def is_open(self) -> bool:
        return self._transport.is_open and not self._closing.is_set()

    def open(self) -> None:
        """Open the port and start reading (raises :class:`TransportError`)."""
        self._transport.open()
        self._closing.clear()
        now = time.monotonic()
        self.last_rx_s = now
        self.last_tx_s = now
        self._thread = threading.Thread(
            target=self._read_loop, name=f"{self._name}-reader", daemon=True
        )
        self._thread.start()
        self._log.info("%s: link open on %s", self._name, self.url)

    def write(self, data: bytes) -> float:
        """Send ``data`` now; returns the monotonic time it left the process.

        Raises :class:`LinkError` if the link is closed or the write fails (the link is then
        reported lost as well).
        """
        if not self.is_open:
            raise LinkLostError(f"{self._name}: link to {self.url} is closed")
        with self._write_lock:
            try:
                sent_s = self._transport.write(data)
            except LinkError as exc:
                self._lost(str(exc))
                raise
            self.last_tx_s = sent_s
            self.bytes_out += len(data)
        if self._log.isEnabledFor(logging.DEBUG):
            self._log.debug("%s > %s", self._name, data.hex(" "))
        return sent_s

    def close(self, *, wait: bool = True) -> None:
        """Stop the reader and close the port (idempotent; no ``on_lost`` call).

        ``wait=False`` does not join the reader thread (it ends by itself within one read
        timeout): for callers that may hold a lock the reader's handler needs.
        """
        self._closing.set()
        self._transport.close()
        thread, self._thread = self._thread, None
        if wait and thread is not None and thread is not threading.current_thread():
            thread.join(timeout=1.0)

    def _lost(self, reason: str) -> None:
        if self._closing.is_set():
            return
        self._closing.set()
        # The owner (the P3-AT or hub client) logs the event with what it did about it.
        self._log.debug("%s: link lost: %s", self._name, reason)
        self._transport.close()
        self._on_lost(reason)

    def _read_loop(self) -> None:
        transport = self._transport
        while not self._closing.is_set():
            try:
                data = transport.read()
            except (LinkLostError, TransportError) as exc:
                self._lost(str(exc))
                return
            if not data:
                continue
            now = time.monotonic()
            self.last_rx_s = now
            self.bytes_in += len(data)
            if self._log.isEnabledFor(logging.DEBUG):
                self._log.debug("%s < %s", self._name, data.hex(" "))
            try:
                self._on_data(data, now)
            except Exception:  # a handler bug must not kill the link silently
                self._log.exception("%s: data handler failed", self._name)
