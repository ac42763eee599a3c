"""Teleop with the deadman kept alive.

The server stops a teleop robot when no command came for ``deadman_s`` (500 ms) of wall
time. :class:`TeleopSession` holds the control lease (acquired, or taken over when asked),
switches the mode to ``teleop`` and resends the latest command every ``period_s`` from a
background thread, until the block ends; then it stops the robot (``POST /api/run/stop``,
which always wins) and releases the lease if it took it (one held before is kept).

    with client.teleop_session(name="square") as drive:
        drive.send(0.4, 0.0)  # forward at 0.4 m/s, repeated until changed
        ...
        drive.send(0.0, 0.0)

A failure of the keepalive (say another client took the lease over: 409) is raised by the
next :meth:`TeleopSession.send` and when the block ends.
"""

from __future__ import annotations

import threading
from types import TracebackType
from typing import TYPE_CHECKING

from client.errors import NfnavError
from client.models import TeleopOut

if TYPE_CHECKING:
    from client.http import Client

__all__ = ["TeleopSession"]


class TeleopSession:
    """Lease + mode teleop + a keepalive thread; see the module docstring."""

    def __init__(
        self,
        client: Client,
        *,
        name: str = "teleop",
        take_over: bool = False,
        period_s: float = 0.1,
    ) -> None:
        if period_s <= 0:
            raise ValueError(f"period_s {period_s}: give a positive period (0.1 s is 10 Hz)")
        self.client = client
        self.name = name
        self.take_over = take_over
        self.period_s = period_s
        #: The server's answer to the latest command sent (clamped to the robot's limits).
        self.last: TeleopOut | None = None
        self._command = (0.0, 0.0)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._error: NfnavError | None = None
        self._thread: threading.Thread | None = None
        self._held_before = False

    def __enter__(self) -> TeleopSession:
        c = self.client
        self._held_before = c.get_lease().you_hold_it
        if self.take_over:
            c.take_over_lease(self.name)
        else:
            c.acquire_lease(self.name)
        try:
            c.set_mode("teleop")
            self.last = c.teleop(0.0, 0.0)
        except BaseException:
            if not self._held_before:
                c.release_lease()
            raise
        if self.period_s >= self.last.deadman_s:
            self._leave()
            raise ValueError(
                f"period_s {self.period_s:g}: resend faster than the server's deadman "
                f"({self.last.deadman_s:g} s)"
            )
        self._thread = threading.Thread(target=self._keepalive, name="nfnav-teleop", daemon=True)
        self._thread.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._leave()
        if exc is None and self._error is not None:
            raise self._error

    def _leave(self) -> None:
        c = self.client
        c.stop()
        if not self._held_before and c.get_lease().you_hold_it:
            c.release_lease()  # only a lease this session took

    def _keepalive(self) -> None:
        while not self._stop.wait(self.period_s):
            # Read and send under one lock, so a send() in between cannot be overtaken.
            with self._lock:
                try:
                    self.last = self.client.teleop(*self._command)
                except NfnavError as exc:  # told to the caller by the next send()
                    self._error = exc
                    return

    def send(self, speed_mps: float, turn_rate_radps: float) -> TeleopOut:
        """Drive at ``speed_mps`` and ``turn_rate_radps`` (counter-clockwise positive) from
        now until the next :meth:`send` or the end of the block."""
        if self._error is not None:
            raise self._error
        with self._lock:
            self._command = (speed_mps, turn_rate_radps)
            out = self.client.teleop(speed_mps, turn_rate_radps)
            self.last = out
        return out

    def halt(self) -> TeleopOut:
        """Command zero speed (the session stays in teleop)."""
        return self.send(0.0, 0.0)

    @property
    def error(self) -> NfnavError | None:
        """The keepalive's failure, if any."""
        return self._error
