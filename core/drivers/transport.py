"""Byte transports over pyserial URLs: the only module of the project that imports pyserial.

A :class:`Transport` is one open byte stream to a device, named by a pyserial URL:

* a device path (``/dev/ttyUSB0``, or the slave side of a pseudo-terminal) for the robot's
  HOST serial port, 8N1, no flow control, raw;
* ``socket://127.0.0.1:8101`` for TCP peers (MobileSim / AMRISim, a Wi-Fi serial bridge,
  the emulators of this package);
* ``loop://`` (what is written is read back) and the other pyserial handlers (``spy://``
  to log the traffic) for tests and debugging.

Reads block for at most ``read_timeout_s`` and return whatever arrived (possibly nothing);
writes block for at most ``write_timeout_s``. Every pyserial or OS failure leaves this
module as :class:`~core.drivers.errors.TransportError` (or
:class:`~core.drivers.errors.LinkLostError` when an open stream ended), so callers never
see a third-party exception.
"""

from __future__ import annotations

import contextlib
import logging
import socket
import time

import serial

from .errors import LinkLostError, TransportError

__all__ = ["BAUD_RATES", "Transport"]

#: Rates a P3-AT's HOST port can run at (HOSTBAUD codes 0..4, in that order).
BAUD_RATES: tuple[int, ...] = (9600, 19200, 38400, 57600, 115200)

_log = logging.getLogger(__name__)


class Transport:
    """One byte stream to a device. Not thread-safe for concurrent writers: the caller
    (:class:`~core.drivers.link.DeviceLink`) serialises writes; one reader at a time."""

    def __init__(
        self,
        url: str,
        *,
        baud: int = 9600,
        read_timeout_s: float = 0.02,
        write_timeout_s: float = 0.5,
    ) -> None:
        if not url:
            raise TransportError("empty port URL: give a device path or socket://host:port")
        if read_timeout_s <= 0.0 or write_timeout_s <= 0.0:
            raise ValueError("transport timeouts must be > 0 s")
        self.url = url
        self._baud = baud
        self._read_timeout_s = read_timeout_s
        self._write_timeout_s = write_timeout_s
        self._port: serial.SerialBase | None = None

    # -- life cycle ---------------------------------------------------------------------

    def open(self) -> None:
        """Open the port (raises :class:`TransportError` saying why it cannot)."""
        if self._port is not None:
            return
        try:
            port = serial.serial_for_url(
                self.url,
                baudrate=self._baud,
                bytesize=serial.EIGHTBITS,
                parity=serial.PARITY_NONE,
                stopbits=serial.STOPBITS_ONE,
                timeout=self._read_timeout_s,
                write_timeout=self._write_timeout_s,
                xonxoff=False,
                rtscts=False,
                dsrdtr=False,
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise TransportError(f"cannot open {self.url}: {exc}") from exc
        _disable_nagle(port)
        self._port = port
        _log.debug("opened %s at %d baud", self.url, self._baud)

    def close(self) -> None:
        port, self._port = self._port, None
        if port is None:
            return
        sock = getattr(port, "_socket", None)
        if isinstance(sock, socket.socket):
            # pyserial's socket close() sleeps 0.3 s ("for quick reconnects") and skips
            # close() when shutdown() fails on a reset link: close the socket here instead.
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)
            sock.close()
            port._socket = None
            port.is_open = False
            return
        try:
            port.close()
        except (serial.SerialException, OSError) as exc:  # closing a dead link is fine
            _log.debug("closing %s: %s", self.url, exc)

    @property
    def is_open(self) -> bool:
        return self._port is not None

    @property
    def baud(self) -> int:
        return self._baud

    def set_baud(self, baud: int) -> None:
        """Change the local line speed (serial ports; ignored by socket:// and loop://)."""
        self._baud = baud
        if self._port is not None:
            try:
                self._port.baudrate = baud
            except (serial.SerialException, OSError, ValueError) as exc:
                raise TransportError(f"cannot set {self.url} to {baud} baud: {exc}") from exc

    # -- I/O ----------------------------------------------------------------------------

    def _require(self) -> serial.SerialBase:
        if self._port is None:
            raise TransportError(f"{self.url} is not open")
        return self._port

    def read(self, max_bytes: int = 4096) -> bytes:
        """Whatever arrived within the read timeout (``b""`` if nothing)."""
        port = self._require()
        try:
            waiting = port.in_waiting
            data = port.read(max(1, min(max_bytes, waiting)) if waiting else 1)
            if data and port.in_waiting:
                data += port.read(min(max_bytes - len(data), port.in_waiting))
        except serial.SerialException as exc:
            # pyserial reports the peer closing a socket or a pty as a SerialException.
            raise LinkLostError(f"{self.url}: {exc}") from exc
        except (OSError, TypeError, AttributeError, ValueError) as exc:
            # A port closed by another thread mid-read surfaces as one of these.
            raise LinkLostError(f"{self.url}: read failed ({exc})") from exc
        return bytes(data)

    def write(self, data: bytes) -> float:
        """Write all of ``data``; returns the monotonic time (s) once it left this process."""
        port = self._require()
        try:
            port.write(data)
            port.flush()
        except serial.SerialTimeoutException as exc:
            raise TransportError(
                f"{self.url}: write timed out after {self._write_timeout_s} s"
            ) from exc
        except (serial.SerialException, OSError, TypeError, AttributeError, ValueError) as exc:
            raise LinkLostError(f"{self.url}: write failed ({exc})") from exc
        return time.monotonic()

    def discard_input(self) -> None:
        """Drop bytes received but not read yet."""
        port = self._require()
        try:
            port.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise LinkLostError(f"{self.url}: {exc}") from exc


def _disable_nagle(port: serial.SerialBase) -> None:
    """Send small packets at once on TCP links.

    A command is a few bytes; with Nagle's algorithm on, one written while the previous
    one is unacknowledged waits for the peer's delayed ACK (tens of milliseconds).
    """
    sock = getattr(port, "_socket", None)
    if isinstance(sock, socket.socket) and sock.family in (socket.AF_INET, socket.AF_INET6):
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except OSError as exc:
            _log.debug("TCP_NODELAY not set: %s", exc)
