"""Sensor-hub client: the hub's line protocol over any transport, newest readings out.

Connection: open the port, ask VER until a HELLO of a compatible version answers, send
RATE, then START, and wait for the first STA. The link's reader thread decodes lines; the
caller's thread only copies the newest state (:meth:`HubClient.read`) or writes commands.
A supervisor thread declares the link lost when nothing arrived for ``silence_timeout_s``
(a running hub sends a STA every second, and samples far more often) and reconnects with
back-off, as the P3-AT client does.

Readings keep the hub's units and frame (:mod:`.protocol`: body FRD, m/s^2, rad/s, uT,
dBm). Each sample carries the hub's ``t_ms`` unwrapped to seconds since the first sample
(``hub_time_s``) and the host's monotonic arrival time (``host_time_s``).
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections import deque
from dataclasses import dataclass

from ..errors import HandshakeError, LinkError
from ..link import DeviceLink
from ..p3at_types import LinkState
from ..transport import Transport
from .protocol import (
    PROTOCOL_VERSION,
    HubHello,
    HubStatus,
    ImuSample,
    LineDecoder,
    RssiSample,
    SetRate,
    Start,
    Stop,
    Version,
    encode_message,
)

__all__ = ["HubClient", "HubConfig", "HubReading", "TimedImu", "TimedRssi"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class HubConfig:
    """``url``: pyserial URL; rates in Hz; timeouts and back-off in s."""

    url: str
    baud: int = 115200
    imu_rate_hz: float = 50.0
    rssi_rate_hz: float = 2.0
    hello_timeout_s: float = 0.3
    hello_attempts: int = 5
    silence_timeout_s: float = 1.5
    backoff_initial_s: float = 0.25
    backoff_max_s: float = 4.0
    reconnect: bool = True
    max_buffered_samples: int = 1000


@dataclass(frozen=True, slots=True)
class TimedImu:
    hub_time_s: float
    host_time_s: float
    sample: ImuSample


@dataclass(frozen=True, slots=True)
class TimedRssi:
    hub_time_s: float
    host_time_s: float
    sample: RssiSample


@dataclass(frozen=True, slots=True)
class HubReading:
    """What arrived since the previous read: IMU samples in order, the newest RSSI per
    access point (all time), the latest status, the link state and why it is not connected."""

    imu: tuple[TimedImu, ...]
    rssi: dict[str, TimedRssi]
    status: HubStatus | None
    state: LinkState
    reason: str
    bad_lines: int


class _Unwrapper:
    """The hub's 32-bit ms counter as continuous seconds from its first value."""

    def __init__(self) -> None:
        self._last: int | None = None
        self._total_ms = 0

    def __call__(self, t_ms: int) -> float:
        if self._last is not None:
            self._total_ms += (t_ms - self._last + (1 << 31)) % (1 << 32) - (1 << 31)
        self._last = t_ms
        return self._total_ms / 1000.0


class HubClient:
    """One hub over one URL; see the module docstring."""

    def __init__(self, config: HubConfig, *, logger: logging.Logger | None = None) -> None:
        self.config = config
        self._log = logger or _log
        self._lock = threading.Lock()
        self._state = LinkState.DISCONNECTED
        self._reason = "not connected"
        self._link: DeviceLink | None = None
        self._decoder = LineDecoder()
        self._clock = _Unwrapper()
        self._imu: deque[TimedImu] = deque(maxlen=config.max_buffered_samples)
        self._rssi: dict[str, TimedRssi] = {}
        self._status: HubStatus | None = None
        self._hello: HubHello | None = None
        self._hello_event = threading.Event()
        self._status_event = threading.Event()
        self._last_rx_s = 0.0
        self._backoff_s = config.backoff_initial_s
        self._next_attempt_s = 0.0
        self._closing = threading.Event()
        self._supervisor: threading.Thread | None = None
        self.reconnects = 0

    def connect(self) -> None:
        """Connect now (blocking); raises :class:`HandshakeError` / ``TransportError``."""
        self._establish()
        self._supervisor = threading.Thread(
            target=self._supervise, name="hub-supervisor", daemon=True
        )
        self._supervisor.start()

    def _establish(self) -> None:
        cfg = self.config
        with self._lock:
            self._state = LinkState.CONNECTING
            self._decoder = LineDecoder()
        self._hello_event.clear()
        self._status_event.clear()
        link = DeviceLink(
            Transport(cfg.url, baud=cfg.baud), self._on_data, self._on_lost, name="hub"
        )
        try:
            link.open()
            self._link = link
            for _ in range(cfg.hello_attempts):
                link.write(encode_message(Version()))
                if self._hello_event.wait(cfg.hello_timeout_s):
                    break
            hello = self._hello
            if hello is None or not self._hello_event.is_set():
                raise HandshakeError(f"no HELLO from a sensor hub on {cfg.url}")
            if hello.version != PROTOCOL_VERSION:
                raise HandshakeError(
                    f"hub speaks protocol {hello.version}, this client {PROTOCOL_VERSION}"
                )
            self._status_event.clear()
            link.write(encode_message(SetRate(cfg.imu_rate_hz, cfg.rssi_rate_hz)))
            link.write(encode_message(Start()))
            deadline = time.monotonic() + cfg.hello_timeout_s * cfg.hello_attempts
            while not (self._status is not None and self._status.running):
                if time.monotonic() > deadline:
                    raise HandshakeError(f"hub on {cfg.url} did not start streaming")
                self._status_event.wait(0.05)
                self._status_event.clear()
        except LinkError as exc:
            link.close()
            with self._lock:
                self._link = None
                self._state = LinkState.LOST
                self._reason = str(exc)
            raise
        with self._lock:
            self._state = LinkState.CONNECTED
            self._reason = ""
            self._last_rx_s = time.monotonic()
            self._backoff_s = cfg.backoff_initial_s
        self._log.info("hub %s (protocol %d) on %s", hello.firmware, hello.version, cfg.url)

    def _on_data(self, data: bytes, now_s: float) -> None:
        messages = self._decoder.feed(data)
        with self._lock:
            self._last_rx_s = now_s
            for m in messages:
                if isinstance(m, ImuSample):
                    self._imu.append(TimedImu(self._clock(m.t_ms), now_s, m))
                elif isinstance(m, RssiSample):
                    self._rssi[m.ap_id] = TimedRssi(self._clock(m.t_ms), now_s, m)
                elif isinstance(m, HubStatus):
                    self._status = m
                    self._status_event.set()
                elif isinstance(m, HubHello):
                    self._hello = m
                    self._hello_event.set()

    def _on_lost(self, reason: str) -> None:
        self._lose(f"link lost: {reason}")

    def _lose(self, reason: str) -> None:
        with self._lock:
            if self._state is not LinkState.CONNECTED:
                return
            self._state = LinkState.LOST
            self._reason = reason
            link, self._link = self._link, None
            self._next_attempt_s = time.monotonic() + self._backoff_s
        if link is not None:
            link.close(wait=False)
        self._log.warning("hub: %s", reason)

    def _supervise(self) -> None:
        cfg = self.config
        while not self._closing.wait(0.02):
            now = time.monotonic()
            with self._lock:
                state, last = self._state, self._last_rx_s
            if state is LinkState.CONNECTED and now - last > cfg.silence_timeout_s:
                self._lose(f"hub silent for {now - last:.1f} s")
            elif state is LinkState.LOST and cfg.reconnect and now >= self._next_attempt_s:
                try:
                    self._establish()
                    self.reconnects += 1
                except LinkError as exc:
                    self._backoff_s = min(2.0 * self._backoff_s, cfg.backoff_max_s)
                    self._next_attempt_s = time.monotonic() + self._backoff_s
                    self._log.info("hub reconnect failed: %s", exc)

    def read(self) -> HubReading:
        """Samples since the previous read, newest RSSI per access point, link state."""
        with self._lock:
            imu = tuple(self._imu)
            self._imu.clear()
            stats = self._decoder.stats
            return HubReading(
                imu=imu,
                rssi=dict(self._rssi),
                status=self._status,
                state=self._state,
                reason=self._reason,
                bad_lines=stats.bad_checksum + stats.bad_framing + stats.malformed,
            )

    @property
    def state(self) -> LinkState:
        return self._state

    def close(self) -> None:
        """STOP the stream and release the port (idempotent)."""
        self._closing.set()
        if self._supervisor is not None:
            self._supervisor.join(timeout=2.0)
            self._supervisor = None
        with self._lock:
            link, self._link = self._link, None
            self._state = LinkState.CLOSED
            self._reason = "closed"
        if link is not None:
            with contextlib.suppress(LinkError):
                link.write(encode_message(Stop()))
            link.close()
