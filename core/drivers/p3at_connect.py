"""Pieces of the P3-AT client's protocol that need no client state: the SYNC handshake, the
HOSTBAUD switch, and motion commands as frames (``p3at-protocol.md`` sections 1, 3, 4).

Units: speeds in SI in, ARCOS units (mm/s, deg/s, VEL2 divisor units) on the wire.
"""

from __future__ import annotations

import logging
import math
import queue
import time
from collections.abc import Callable

from .arcos import (
    ArcosParams,
    Command,
    Packet,
    StandardSIP,
    SyncReply,
    encode_command,
    vel2_argument,
)
from .errors import HandshakeError
from .link import DeviceLink
from .p3at_types import P3ATConfig
from .transport import BAUD_RATES

__all__ = ["Inbox", "clamp", "motion_frames", "switch_baud", "sync_handshake"]

# Bytes still in flight from a session that was just closed are drained for this long.
_DRAIN_S = 0.2
# ARIA listens this long at a new rate before going back to the old one.
_BAUD_PROBE_S = 0.9


class Inbox:
    """The packets the reader thread hands over during the handshake."""

    def __init__(self, packets: queue.Queue[Packet]) -> None:
        self._packets = packets

    def next(self, timeout_s: float) -> Packet | None:
        try:
            return self._packets.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def drain(self, duration_s: float) -> None:
        """Wait ``duration_s``, then forget whatever arrived."""
        time.sleep(duration_s)
        while not self._packets.empty():
            self._packets.get_nowait()


def sync_handshake(
    link: DeviceLink, inbox: Inbox, config: P3ATConfig, log: logging.Logger
) -> SyncReply:
    """SYNC0, SYNC1, SYNC2 with retries; returns the robot's identity (SYNC2 answer).

    A SIP instead of an echo means a session is still OPEN (ids 0-2 are then PULSE, OPEN,
    CLOSE): send CLOSE, drain, start again. After two silent tries a CLOSE is sent once to
    knock a half-open session back to its wait state. Raises :class:`HandshakeError`.
    """
    silent = 0
    for attempt in range(config.sync_attempts):
        expect = 0
        link.write(encode_command(Command.PULSE))  # SYNC0
        while True:
            reply = inbox.next(config.sync_timeout_s)
            if reply is None:
                silent += 1
                if silent == 2:
                    link.write(encode_command(Command.CLOSE))
                break
            if isinstance(reply, StandardSIP):
                log.info("robot already open (SIP during sync): closing it first")
                link.write(encode_command(Command.CLOSE))
                inbox.drain(_DRAIN_S)
                break
            if isinstance(reply, SyncReply) and reply.seq == expect:
                if expect == 2:
                    return reply
                expect += 1
                link.write(encode_command(expect))  # SYNC1 / SYNC2
                continue
            log.debug("sync attempt %d: unexpected %r, restarting", attempt, reply)
            inbox.drain(_DRAIN_S / 2)
            break
    raise HandshakeError(
        f"no ARCOS handshake on {config.url} after {config.sync_attempts} attempts "
        f"({silent} without any answer): is the robot on and the URL right?"
    )


def switch_baud(
    link: DeviceLink, baud: int, sip_arrived: Callable[[], bool], log: logging.Logger
) -> bool:
    """HOSTBAUD, then listen at the new rate (PULSE, ~100 ms waits via ``sip_arrived``);
    back to the old rate if no SIP comes within 0.9 s. Returns whether it switched."""
    old = link.transport.baud
    link.write(encode_command(Command.HOSTBAUD, BAUD_RATES.index(baud)))
    time.sleep(0.01)  # let the command leave at the old rate
    link.transport.set_baud(baud)
    time.sleep(0.01)
    deadline = time.monotonic() + _BAUD_PROBE_S
    while time.monotonic() < deadline:
        link.write(encode_command(Command.PULSE))
        if sip_arrived():
            log.info("HOST port now at %d baud", baud)
            return True
    log.warning("no SIP at %d baud: staying at %d", baud, old)
    link.transport.set_baud(old)
    return False


def clamp(value: float, limit: float) -> float:
    """``value`` within +-``limit``; a non-finite value becomes 0 (never NaN to the wheels)."""
    number = float(value)
    if not math.isfinite(number):
        return 0.0
    return max(-limit, min(limit, number))


def motion_frames(
    speed_mps: float, turn_rate_radps: float, params: ArcosParams, use_vel2: bool
) -> bytes:
    """The frames that set both axes: VEL + RVEL, or one VEL2 (wheel speeds)."""
    if use_vel2:
        half_difference_mm_s = turn_rate_radps / params.diff_conv_factor
        left = speed_mps * 1000.0 - half_difference_mm_s
        right = speed_mps * 1000.0 + half_difference_mm_s
        limit = 127 * params.vel2_divisor
        arg = vel2_argument(clamp(left, limit), clamp(right, limit), params.vel2_divisor)
        return encode_command(Command.VEL2, arg)
    # One write for both axes: the wire spaces them, and no STOP can slip between.
    return encode_command(Command.VEL, round(speed_mps * 1000.0)) + encode_command(
        Command.RVEL, round(math.degrees(turn_rate_radps))
    )
