"""I/O shells that serve a sans-I/O emulated device over TCP (loopback) or a pseudo-terminal.

A device offers ``receive(data, now_s) -> bytes``, ``advance(now_s) -> bytes``,
``flush_input()`` and ``disconnect()`` (:class:`EmulatedDevice`). :class:`DeviceServer`
runs it in a background thread from ``time.monotonic()``: it waits for input or the next
control tick (whichever comes first), feeds the device, and writes whatever it returns.

* TCP: listens on 127.0.0.1 only (never on other interfaces), one client at a time; a
  client that leaves is reported to the device, and the next one is accepted on the same
  port at once. ``port=0`` picks a free port (see :attr:`DeviceServer.url`).
* PTY: a pseudo-terminal pair in raw mode; clients open the slave path like a serial
  device (:attr:`DeviceServer.url`). The emulator keeps the slave open, so a client may
  close and reopen it.

Test hooks: :meth:`DeviceServer.drop_client` (pull the TCP link), :meth:`DeviceServer.inject`
(raw bytes to the client) and
:attr:`DeviceServer.cut` (a cut cable: nothing passes either way, the link stays up).
"""

from __future__ import annotations

import contextlib
import logging
import os
import select
import socket
import threading
import time
import tty
from typing import Generic, Protocol, TypeVar

__all__ = ["DeviceServer", "EmulatedDevice"]

_log = logging.getLogger(__name__)
# A half-received frame is abandoned after this much quiet (p3at-protocol.md section 8).
_INTRA_PACKET_TIMEOUT_S = 0.1


class EmulatedDevice(Protocol):
    def receive(self, data: bytes, now_s: float) -> bytes: ...
    def advance(self, now_s: float) -> bytes: ...
    def flush_input(self) -> None: ...
    def disconnect(self) -> None: ...


DeviceT = TypeVar("DeviceT", bound=EmulatedDevice)


class DeviceServer(Generic[DeviceT]):
    """Serve ``device`` on TCP ``port`` (``pty=False``) or on a new pseudo-terminal."""

    def __init__(
        self,
        device: DeviceT,
        *,
        port: int = 8101,
        pty: bool = False,
        tick_s: float = 0.005,
        name: str = "emulator",
        lock: threading.Lock | None = None,
    ) -> None:
        self.device = device
        self._tick_s = tick_s
        self._name = name
        # Guards the device against the test hooks, and against another server's device
        # when two share one simulator (pass the same lock to both).
        self._lock = lock if lock is not None else threading.Lock()
        self._stop = threading.Event()
        self._client: socket.socket | None = None
        self._listener: socket.socket | None = None
        self._master: int | None = None
        self._slave: int | None = None
        self.cut = False
        self.clients_served = 0
        if pty:
            master, slave = os.openpty()
            tty.setraw(slave)
            os.set_blocking(master, False)
            self._master, self._slave = master, slave
            self.url = os.ttyname(slave)
        else:
            listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            listener.bind(("127.0.0.1", port))
            listener.listen(1)
            listener.setblocking(False)
            self._listener = listener
            self.port = listener.getsockname()[1]
            self.url = f"socket://127.0.0.1:{self.port}"
        self._thread = threading.Thread(target=self._run, name=f"{name}-server", daemon=True)

    def start(self) -> DeviceServer[DeviceT]:
        """Start serving (idempotent, so ``with DeviceServer(...).start()`` works too)."""
        if self._thread.is_alive():
            return self
        self._thread.start()
        _log.info("%s serving on %s", self._name, self.url)
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = None
        for sock in (self._client, self._listener):
            if sock is not None:
                sock.close()
        self._client = self._listener = None

    def __enter__(self) -> DeviceServer[DeviceT]:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def drop_client(self) -> None:
        """Close the TCP client's connection now (the device is told it left)."""
        with self._lock:
            client, self._client = self._client, None
            if client is not None:
                client.close()
                self.device.disconnect()

    def inject(self, data: bytes) -> None:
        """Send raw ``data`` to the client now (garbage, hand-made frames)."""
        with self._lock:
            self._write(data)

    def call(self, fn_name: str, *args: object) -> object:
        """Run a device method under the server's lock (for tests poking the device)."""
        with self._lock:
            return getattr(self.device, fn_name)(*args)

    @property
    def lock(self) -> threading.Lock:
        return self._lock

    # -- the loop -----------------------------------------------------------------------

    def _run(self) -> None:
        last_rx = time.monotonic()
        pending_partial = False
        while not self._stop.is_set():
            readable = self._wait()
            now = time.monotonic()
            out = b""
            data = self._read(readable)
            with self._lock:
                if data:
                    last_rx = now
                    pending_partial = True
                    if not self.cut:
                        out += self.device.receive(data, now)
                elif pending_partial and now - last_rx > _INTRA_PACKET_TIMEOUT_S:
                    self.device.flush_input()
                    pending_partial = False
                out += self.device.advance(now)
            if out and not self.cut:
                self._write(out)

    def _wait(self) -> bool:
        """Wait up to one tick for input; whether there is some."""
        fd: int | None = None
        if self._master is not None:
            fd = self._master
        elif self._client is not None:
            fd = self._client.fileno()
        elif self._listener is not None:
            fd = self._listener.fileno()
        if fd is None or fd < 0:
            time.sleep(self._tick_s)
            return False
        try:
            readable, _, _ = select.select([fd], [], [], self._tick_s)
        except (OSError, ValueError):  # closed under us by a hook
            return False
        return bool(readable)

    def _read(self, readable: bool) -> bytes:
        if not readable:
            return b""
        if self._master is not None:
            try:
                return os.read(self._master, 4096)
            except (BlockingIOError, OSError):
                return b""
        if self._client is None:
            self._accept()
            return b""
        try:
            data = self._client.recv(4096)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError:
            data = b""
        if not data:
            self.drop_client()
        return data

    def _accept(self) -> None:
        assert self._listener is not None
        try:
            client, _ = self._listener.accept()
        except (BlockingIOError, OSError):
            return
        client.setblocking(False)
        client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._client = client
        self.clients_served += 1

    def _write(self, data: bytes) -> None:
        if self._master is not None:
            with contextlib.suppress(OSError):
                os.write(self._master, data)
            return
        client = self._client
        if client is None:
            return
        try:
            client.sendall(data)
        except OSError:
            self.drop_client()
