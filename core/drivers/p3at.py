"""P3-AT client: the ARCOS connection, SIP decoding and the safety rules, over any transport.

Life cycle (``p3at-protocol.md`` section 3): open the port, SYNC0/1/2 with retries (a
SIP in reply means a previous session is still OPEN: send CLOSE and start again), pick the
conversion factors from the SYNC2 subclass, OPEN, CONFIG 1 (the CONFIGpac is awaited but
optional), SONAR, ENABLE, and wait for the first SIP. :meth:`P3ATClient.close` sends
ENABLE 0 and CLOSE.

Threads: the link's reader thread decodes SIPs into the newest state; a supervisor thread
sends PULSE when nothing else went out for ``pulse_period_s``, watches the SIP clock and
reconnects with back-off. The caller's thread only ever writes (``send``/``stop``) or
copies the newest state (``read``): nothing it calls waits for the robot.

Safety: the client is *stopped* after :meth:`stop`, :meth:`e_stop`, a broken link or no
SIP for ``sip_timeout_s``; ``status.stop_reason`` says why. While stopped no motion
command goes out (``send`` returns ``False``). A reconnect does not lift the stop: only
:meth:`resume` does. E-stop writes E_STOP at once, whatever the state.

Simulator quirks (section 9) that this client tolerates by design: the SIP type is always
0x32 (motion is read from the wheel speeds, not the type), every SIP carries all sixteen
sonar readings, SIPs flow before ENABLE, the temperature field reads -127, and no end of
stream follows CLOSE (close never waits for one).
"""

from __future__ import annotations

import contextlib
import logging
import math
import queue
import threading
import time

import numpy as np

from ..types import Command as Motion
from ..types import Pose2D
from .arcos import (
    ArcosParams,
    Command,
    ConfigPacket,
    ControllerReset,
    MalformedPacket,
    OdometryTracker,
    Packet,
    PacketDecoder,
    SonarBank,
    StandardSIP,
    SyncReply,
    encode_command,
    load_arcos_params,
    sip_state,
    vel2_argument,
)
from .errors import HandshakeError, LinkError, NotConnectedError
from .link import DeviceLink
from .p3at_types import LinkState, LinkStatus, P3ATConfig, P3ATReading
from .transport import BAUD_RATES, Transport

__all__ = ["P3ATClient"]

_log = logging.getLogger(__name__)
# Bytes still in flight from a session that was just closed are drained for this long.
_DRAIN_S = 0.2


class P3ATClient:
    """One robot over one URL; see the module docstring."""

    def __init__(self, config: P3ATConfig, *, logger: logging.Logger | None = None) -> None:
        self.config = config
        self._log = logger or _log
        self._lock = threading.RLock()  # guards state below and serialises commands
        self._state = LinkState.DISCONNECTED
        self._stopped = True
        self._stop_reason = "not connected"
        self._link: DeviceLink | None = None
        self._decoder = PacketDecoder()
        self._handshake: queue.Queue[Packet] | None = None
        self._params: ArcosParams = load_arcos_params(config.fallback_subclass)
        self._identity = SyncReply(2)
        self._config_packet: ConfigPacket | None = None
        self._config_event = threading.Event()
        self._sip_event = threading.Condition(self._lock)
        self._tracker = OdometryTracker(self._params)
        self._bank = SonarBank(self._params, config.sonar_max_range_m)
        self._fresh = np.zeros(self._params.sonar_count, dtype=np.bool_)
        self._times = np.full(self._params.sonar_count, math.nan)
        self._latest: StandardSIP | None = None
        self._latest_s = 0.0
        self._sip_count = 0
        self._bad_frames = 0
        self._reconnects = 0
        self._last_error = ""
        self._next_attempt_s = 0.0
        self._backoff_s = config.backoff_initial_s
        self._supervisor: threading.Thread | None = None
        self._closing = threading.Event()
        #: (issued, on the wire) monotonic times of the latest motion command.
        self.last_command_times_s: tuple[float, float] | None = None

    # -- connection ---------------------------------------------------------------------

    def connect(self) -> None:
        """Connect now (blocking): raises :class:`HandshakeError` / :class:`TransportError`.

        After success the client is running (not stopped) and supervised.
        """
        self._establish()
        with self._lock:
            self._stopped = False
            self._stop_reason = ""
        self._supervisor = threading.Thread(
            target=self._supervise, name="p3at-supervisor", daemon=True
        )
        self._supervisor.start()

    def _establish(self) -> None:
        cfg = self.config
        rates = (cfg.baud, *cfg.baud_fallbacks) if cfg.is_serial else (cfg.baud,)
        for i, baud in enumerate(rates):
            try:
                self._establish_at(baud)
                return
            except HandshakeError:
                if i == len(rates) - 1:
                    raise
                self._log.info("no handshake at %d baud; trying %d", baud, rates[i + 1])

    def _establish_at(self, baud: int) -> None:
        with self._lock:
            self._state = LinkState.CONNECTING
            self._decoder = PacketDecoder()
            self._handshake = queue.Queue()
        link = DeviceLink(
            Transport(self.config.url, baud=baud),
            self._on_data,
            self._on_lost,
            name="p3at",
            logger=self._log,
        )
        try:
            link.open()
            with self._lock:
                self._link = link
            identity = self._sync(link)
            self._start_session(link, identity)
        except LinkError as exc:
            link.close()
            with self._lock:
                self._state = LinkState.LOST
                self._last_error = str(exc)
            raise

    def _sync(self, link: DeviceLink) -> SyncReply:
        cfg = self.config
        silent = 0
        for attempt in range(cfg.sync_attempts):
            expect = 0
            link.write(encode_command(Command.PULSE))  # SYNC0
            while True:
                reply = self._next_handshake_packet(cfg.sync_timeout_s)
                if reply is None:
                    silent += 1
                    if silent == 2:
                        # A session left OPEN at another stage may need a nudge back to WAIT.
                        link.write(encode_command(Command.CLOSE))
                    break
                if isinstance(reply, StandardSIP):
                    self._log.info("robot already open (SIP during sync): closing it first")
                    link.write(encode_command(Command.CLOSE))
                    self._drain(_DRAIN_S)
                    break
                if isinstance(reply, SyncReply) and reply.seq == expect:
                    if expect == 2:
                        return reply
                    expect += 1
                    link.write(encode_command(expect))  # SYNC1 / SYNC2
                    continue
                self._log.debug("sync attempt %d: unexpected %r, restarting", attempt, reply)
                self._drain(_DRAIN_S / 2)
                break
        raise HandshakeError(
            f"no ARCOS handshake on {cfg.url} after {cfg.sync_attempts} attempts "
            f"({silent} without any answer): is the robot on and the URL right?"
        )

    def _next_handshake_packet(self, timeout_s: float) -> Packet | None:
        q = self._handshake
        assert q is not None
        try:
            return q.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def _drain(self, duration_s: float) -> None:
        time.sleep(duration_s)
        q = self._handshake
        assert q is not None
        while not q.empty():
            q.get_nowait()

    def _start_session(self, link: DeviceLink, identity: SyncReply) -> None:
        cfg = self.config
        try:
            params = load_arcos_params(identity.subclass)
        except ValueError:
            self._log.warning(
                "unknown subclass %r: using %s factors", identity.subclass, cfg.fallback_subclass
            )
            params = load_arcos_params(cfg.fallback_subclass)
        with self._lock:
            self._identity = identity
            self._params = params
            self._tracker = OdometryTracker(params)
            self._bank = SonarBank(params, cfg.sonar_max_range_m)
            self._fresh = np.zeros(params.sonar_count, dtype=np.bool_)
            self._times = np.full(params.sonar_count, math.nan)
            self._latest = None
            self._config_event.clear()
            self._handshake = None  # from here on packets go to the session handlers
        link.write(encode_command(Command.OPEN))
        link.write(encode_command(Command.CONFIG, 1))
        if not self._config_event.wait(cfg.config_timeout_s):
            self._log.warning(
                "no CONFIG packet within %.1f s: using defaults", cfg.config_timeout_s
            )
        config = self._config_packet
        target = cfg.switch_baud
        if (
            target is not None
            and cfg.is_serial
            and config is not None
            and config.can_switch_baud
            and target > link.transport.baud
        ):
            self._switch_baud(link, target)
        link.write(encode_command(Command.SONAR, 1 if cfg.sonar_on else 0))
        if cfg.enable_motors:
            link.write(encode_command(Command.ENABLE, 1))
        deadline = time.monotonic() + cfg.first_sip_timeout_s
        with self._sip_event:
            while self._latest is None:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    raise HandshakeError(f"{cfg.url}: no SIP within {cfg.first_sip_timeout_s} s")
                self._sip_event.wait(left)
            self._state = LinkState.CONNECTED
            self._backoff_s = cfg.backoff_initial_s
        self._log.info(
            "connected to %s (%s %s) on %s",
            identity.name,
            identity.robot_class,
            identity.subclass,
            cfg.url,
        )

    def _switch_baud(self, link: DeviceLink, baud: int) -> None:
        """HOSTBAUD, then listen at the new rate; back to the old one if nothing comes."""
        old = link.transport.baud
        link.write(encode_command(Command.HOSTBAUD, BAUD_RATES.index(baud)))
        time.sleep(0.01)  # let the command leave at the old rate
        link.transport.set_baud(baud)
        time.sleep(0.01)
        count = self._sip_count
        deadline = time.monotonic() + 0.9
        while time.monotonic() < deadline:
            link.write(encode_command(Command.PULSE))
            if self.wait_sip(count, 0.1):
                self._log.info("HOST port now at %d baud", baud)
                return
        self._log.warning("no SIP at %d baud: staying at %d", baud, old)
        link.transport.set_baud(old)

    # -- incoming -----------------------------------------------------------------------

    def _on_data(self, data: bytes, now_s: float) -> None:
        packets = self._decoder.feed(data)
        stats = self._decoder.stats
        self._bad_frames = stats.bad_checksum + stats.malformed + stats.bad_count
        handshake = self._handshake
        for packet in packets:
            if handshake is not None:
                handshake.put(packet)
            elif isinstance(packet, StandardSIP):
                self._on_sip(packet, now_s)
            elif isinstance(packet, ConfigPacket):
                self._config_packet = packet
                self._config_event.set()
            elif isinstance(packet, ControllerReset):
                self._lose("the robot's controller reset", send_stop=False)
            elif isinstance(packet, MalformedPacket):
                self._log.debug("malformed packet: %s", packet.reason)

    def _on_sip(self, sip: StandardSIP, now_s: float) -> None:
        with self._sip_event:
            self._tracker.update(sip)
            _, fresh = self._bank.update(sip)
            self._fresh |= fresh
            self._times[fresh] = now_s
            self._latest = sip
            self._latest_s = now_s
            self._sip_count += 1
            self._sip_event.notify_all()

    def _on_lost(self, reason: str) -> None:
        self._lose(f"link lost: {reason}", send_stop=False)

    def _lose(self, reason: str, *, send_stop: bool) -> None:
        with self._lock:
            if self._state is not LinkState.CONNECTED:
                return
            self._state = LinkState.LOST
            self._last_error = reason
            self._enter_stop(reason)
            link, self._link = self._link, None
            self._next_attempt_s = time.monotonic() + self._backoff_s
        if link is not None:
            if send_stop:
                # The robot may still hear us even if we no longer hear it: stop it at once.
                with contextlib.suppress(LinkError):
                    link.write(encode_command(Command.E_STOP))
            # No join: this may run in a thread holding the lock the reader waits for.
            link.close(wait=False)
        self._log.warning("P3-AT stopped: %s", reason)

    # -- supervision --------------------------------------------------------------------

    def _supervise(self) -> None:
        cfg = self.config
        while not self._closing.wait(cfg.supervise_period_s):
            now = time.monotonic()
            with self._lock:
                state, link, last_sip = self._state, self._link, self._latest_s
            if state is LinkState.CONNECTED and link is not None:
                if now - last_sip > cfg.sip_timeout_s:
                    self._lose(
                        f"no SIP for {1000.0 * (now - last_sip):.0f} ms "
                        f"(limit {1000.0 * cfg.sip_timeout_s:.0f} ms)",
                        send_stop=True,
                    )
                elif now - link.last_tx_s >= cfg.pulse_period_s:
                    # A failed write is reported as a loss by the link itself.
                    with contextlib.suppress(LinkError):
                        link.write(encode_command(Command.PULSE))
            elif state is LinkState.LOST and cfg.reconnect and now >= self._next_attempt_s:
                self._try_reconnect()

    def _try_reconnect(self) -> None:
        try:
            self._establish()
        except LinkError as exc:
            with self._lock:
                self._backoff_s = min(self._backoff_s * 2.0, self.config.backoff_max_s)
                self._next_attempt_s = time.monotonic() + self._backoff_s
            self._log.info("reconnect failed (%s); next try in %.2f s", exc, self._backoff_s)
            return
        with self._lock:
            self._reconnects += 1

    # -- commands -----------------------------------------------------------------------

    def _enter_stop(self, reason: str) -> None:
        self._stopped = True
        self._stop_reason = reason

    def send(self, command: Motion) -> bool:
        """Drive with ``command`` (forward speed, CCW yaw rate). ``False`` if not sent
        because the client is stopped or not connected."""
        issued = time.monotonic()
        cfg = self.config
        speed = _clamp(command.speed_mps, cfg.max_speed_mps)
        turn = _clamp(command.turn_rate_radps, cfg.max_turn_rate_radps)
        with self._lock:
            link = self._link
            if self._stopped or self._state is not LinkState.CONNECTED or link is None:
                return False
            frames = self._motion_frames(speed, turn)
            try:
                on_wire = link.write(frames)
            except LinkError:
                return False
            self.last_command_times_s = (issued, on_wire)
        return True

    def _motion_frames(self, speed_mps: float, turn_rate_radps: float) -> bytes:
        if self.config.use_vel2:
            params = self._params
            half_difference_mm_s = turn_rate_radps / params.diff_conv_factor
            left = speed_mps * 1000.0 - half_difference_mm_s
            right = speed_mps * 1000.0 + half_difference_mm_s
            limit = 127 * params.vel2_divisor
            arg = vel2_argument(_clamp(left, limit), _clamp(right, limit), params.vel2_divisor)
            return encode_command(Command.VEL2, arg)
        # One write for both axes: the wire spaces them, and no STOP can slip between.
        return encode_command(Command.VEL, round(speed_mps * 1000.0)) + encode_command(
            Command.RVEL, round(math.degrees(turn_rate_radps))
        )

    def stop(self, reason: str = "stop requested") -> None:
        """Enter the stop state and ramp the robot to a halt (STOP)."""
        self._stop_with(Command.STOP, reason)

    def e_stop(self, reason: str = "emergency stop") -> None:
        """Enter the stop state and send E_STOP at once (stops within one firmware tick)."""
        self._stop_with(Command.E_STOP, reason)

    def _stop_with(self, command: Command, reason: str) -> None:
        frame = encode_command(command)
        if command is Command.E_STOP:
            # Before taking the lock: an e-stop must not wait behind anything.
            link = self._link
            if link is not None:
                with contextlib.suppress(LinkError):
                    link.write(frame)
        with self._lock:
            self._enter_stop(reason)
            link = self._link
            if command is not Command.E_STOP and link is not None:
                with contextlib.suppress(LinkError):
                    link.write(frame)

    def resume(self) -> None:
        """Lift the stop state (raises :class:`NotConnectedError` unless connected)."""
        with self._lock:
            if self._state is not LinkState.CONNECTED:
                raise NotConnectedError(
                    f"cannot resume: link is {self._state.value} ({self._stop_reason})"
                )
            self._stopped = False
            self._stop_reason = ""

    def close(self) -> None:
        """Disable the motors, CLOSE the session and release the port (idempotent)."""
        self._closing.set()
        supervisor, self._supervisor = self._supervisor, None
        if supervisor is not None and supervisor is not threading.current_thread():
            supervisor.join(timeout=2.0)
        with self._lock:
            link, self._link = self._link, None
            self._enter_stop("closed")
            self._state = LinkState.CLOSED
        if link is None:
            return
        try:
            link.write(encode_command(Command.ENABLE, 0))
            time.sleep(self.config.close_wait_s)
            link.write(encode_command(Command.CLOSE))
        except LinkError:
            pass
        link.close()

    # -- state out ----------------------------------------------------------------------

    @property
    def status(self) -> LinkStatus:
        with self._lock:
            age = time.monotonic() - self._latest_s if self._latest is not None else math.inf
            return LinkStatus(
                state=self._state,
                url=self.config.url,
                stopped=self._stopped,
                stop_reason=self._stop_reason,
                robot_name=self._identity.name,
                subclass=self._identity.subclass,
                sip_count=self._sip_count,
                last_sip_age_s=age,
                reconnects=self._reconnects,
                bad_frames=self._bad_frames,
                last_error=self._last_error,
                config_received=self._config_packet is not None,
            )

    @property
    def params(self) -> ArcosParams:
        return self._params

    @property
    def config_packet(self) -> ConfigPacket | None:
        return self._config_packet

    def wait_sip(self, after_count: int, timeout_s: float) -> bool:
        """Block until more than ``after_count`` SIPs have arrived (for pacing a loop)."""
        deadline = time.monotonic() + timeout_s
        with self._sip_event:
            while self._sip_count <= after_count:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return False
                self._sip_event.wait(left)
            return True

    def read(self) -> P3ATReading:
        """The newest state; sonar ``fresh`` covers every SIP since the previous ``read``."""
        status = self.status
        with self._lock:
            sip = self._latest
            fresh = self._fresh.copy()
            self._fresh[:] = False
            ranges = self._bank.ranges_m
            times = self._times.copy()
            pose = self._tracker.pose if sip is not None else Pose2D(0.0, 0.0, 0.0)
            params = self._params
            stamp = self._latest_s
        if sip is None:
            return P3ATReading(
                stamp, 0, pose, 0.0, 0.0, 0.0, 0.0, ranges, fresh, times, math.nan,
                False, False, False, status,
            )  # fmt: skip
        state = sip_state(sip, params)
        return P3ATReading(
            time_s=stamp,
            sip_count=status.sip_count,
            odometry=pose,
            speed_mps=state.speed_mps,
            turn_rate_radps=state.turn_rate_radps,
            left_wheel_mps=state.left_wheel_mps,
            right_wheel_mps=state.right_wheel_mps,
            sonar_ranges_m=ranges,
            sonar_fresh=fresh,
            sonar_times_s=times,
            battery_v=state.battery_v,
            motors_enabled=state.motors_enabled,
            left_stalled=state.left_stalled,
            right_stalled=state.right_stalled,
            link=status,
            extras={
                "stop_button": state.stop_button,
                "control_heading_rad": state.control_heading_rad,
            },
        )


def _clamp(value: float, limit: float) -> float:
    number = float(value)
    if not math.isfinite(number):
        return 0.0  # never let NaN reach the wheels
    return max(-limit, min(limit, number))
