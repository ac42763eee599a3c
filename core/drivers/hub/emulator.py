"""The emulated sensor hub, sans I/O: the simulator's IMU and RSSI as protocol lines.

:class:`HubDevice` samples a :class:`core.sim.sensors.SensorSuite` (IMU in body FRD,
RSSI of the map's access points) from a :class:`core.sim.Simulator` and writes the lines
of :mod:`.protocol`. It has the same sans-I/O surface as the P3-AT emulator
(``receive``/``advance``/``flush_input``/``disconnect``), so
:class:`core.drivers.emulator.DeviceServer` serves it over TCP or a pty.

Sharing a simulator with :class:`core.drivers.emulator.P3ATDevice` gives a hub riding on
the emulated robot (``steps_sim=False``: the robot's device moves time; serve both under
one lock). Alone (``steps_sim=True``) the hub moves the simulator's clock itself and the
robot stands still. Like an Arduino whose serial port was reopened, the hub is idle after a
(re)connection until it receives START; it says HELLO at boot and on VER.

The hub clock ``t_ms`` is the simulator's time in ms (wrapping at 2**32), so tests can
line samples up with the true pose (``true_pose``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from ...maps.model import Map
from ...sim import Simulator
from ...sim.sensors import SensorParams, SensorSuite, motion_of, world_map_sensors
from ...types import Command, Pose2D
from ..emulator.config import Faults
from .protocol import (
    PROTOCOL_VERSION,
    HubError,
    HubHello,
    HubMessage,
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

__all__ = ["HubDevice", "HubEmulatorConfig"]

_MAX_RATE_HZ = 500.0
_NOT_ID = re.compile(r"[^A-Za-z0-9_\-:.]")


def _ap_id(name: str) -> str:
    """A map's access point name as a protocol id (other characters become ``_``)."""
    return _NOT_ID.sub("_", name)[:32] or "ap"


@dataclass(frozen=True, slots=True)
class HubEmulatorConfig:
    """Rates (Hz) at boot, the status period (s), the firmware name, the standalone tick."""

    imu_rate_hz: float = 50.0
    rssi_rate_hz: float = 2.0
    status_period_s: float = 1.0
    firmware: str = "nfhub-emu-1"
    tick_s: float = 0.01
    seed: int = 0


class HubDevice:
    """One emulated hub on ``sim`` in ``world_map``; see the module docstring."""

    def __init__(
        self,
        sim: Simulator,
        world_map: Map,
        config: HubEmulatorConfig = HubEmulatorConfig(),
        *,
        sensors: SensorParams | None = None,
        steps_sim: bool = True,
    ) -> None:
        self.config = config
        self.faults = Faults()
        self._sim = sim
        self._map = world_map
        self._sensor_params = sensors if sensors is not None else SensorParams()
        self._rng = np.random.default_rng(config.seed)
        self._steps_sim = steps_sim
        self._decoder = LineDecoder()
        self.imu_rate_hz = config.imu_rate_hz
        self.rssi_rate_hz = config.rssi_rate_hz
        self._suite = self._make_suite()
        self.running = False
        self.dropped = 0
        self._booted = False
        self._clock_s: float | None = None
        self._next_status_s = 0.0
        self.lines_sent = 0

    def _make_suite(self) -> SensorSuite:
        p = self._sensor_params
        # A rate of 0 turns a sensor off; the suite still needs a valid rate to run.
        params = replace(
            p,
            imu=replace(p.imu, rate_hz=self.imu_rate_hz or p.imu.rate_hz),
            rssi=replace(p.rssi, rate_hz=self.rssi_rate_hz or p.rssi.rate_hz),
        )
        return world_map_sensors(self._map, self._sim.robot, params, self._rng)

    @property
    def true_pose(self) -> Pose2D:
        return self._sim.pose

    @property
    def t_ms(self) -> int:
        return round(self._sim.time_s * 1000.0) & 0xFFFFFFFF

    # -- input --------------------------------------------------------------------------

    def receive(self, data: bytes, now_s: float) -> bytes:
        if self.faults.deaf:
            return b""
        out = [self._handle(m) for m in self._decoder.feed(data)]
        return self._emit([m for m in out if m is not None])

    def _handle(self, message: HubMessage) -> HubMessage | None:
        if isinstance(message, Version):
            return HubHello(PROTOCOL_VERSION, self.config.firmware)
        if isinstance(message, Start):
            self.running = True
        elif isinstance(message, Stop):
            self.running = False
        elif isinstance(message, SetRate):
            rates = (message.imu_rate_hz, message.rssi_rate_hz)
            if not all(0.0 <= r <= _MAX_RATE_HZ for r in rates):
                return HubError(2, f"rates must be 0..{_MAX_RATE_HZ:g} Hz")
            self.imu_rate_hz, self.rssi_rate_hz = rates
            self._suite = self._make_suite()
        else:
            return HubError(1, "not a command")
        return self._status()

    def _status(self) -> HubStatus:
        return HubStatus(self.t_ms, self.running, self.imu_rate_hz, self.rssi_rate_hz, self.dropped)

    def flush_input(self) -> None:
        self._decoder = LineDecoder()

    def disconnect(self) -> None:
        self._decoder = LineDecoder()
        self.running = False

    # -- time ---------------------------------------------------------------------------

    def advance(self, now_s: float) -> bytes:
        out: list[HubMessage] = []
        if not self._booted:
            self._booted = True
            out.append(HubHello(PROTOCOL_VERSION, self.config.firmware))
        if self._clock_s is None:
            self._clock_s = now_s
            self._next_status_s = now_s + self.config.status_period_s
        if self._steps_sim:
            tick = self.config.tick_s
            while self._clock_s + tick <= now_s + 1e-9:
                self._clock_s += tick
                self._sim.step(Command.stop(), tick)
                out.extend(self._sample())
        else:
            self._clock_s = now_s
            out.extend(self._sample())
        if now_s >= self._next_status_s:
            self._next_status_s += self.config.status_period_s
            out.append(self._status())
        return self._emit(out)

    def _sample(self) -> list[HubMessage]:
        frame = self._suite.poll(motion_of(self._sim))
        if not self.running:
            return []
        out: list[HubMessage] = []
        t_ms = self.t_ms
        if frame.imu is not None and self.imu_rate_hz > 0.0:
            imu = frame.imu
            out.append(ImuSample(t_ms, imu.accel_mps2, imu.gyro_radps, imu.mag_ut))
        if frame.rssi is not None and self.rssi_rate_hz > 0.0:
            out.extend(RssiSample(t_ms, _ap_id(ap), dbm) for ap, dbm in frame.rssi.dbm)
        return out

    def _emit(self, messages: list[HubMessage]) -> bytes:
        faults = self.faults
        if faults.silent:
            return b""
        out = bytearray()
        for message in messages:
            if faults.loss_rate and self._rng.random() < faults.loss_rate:
                self.dropped += 1
                continue
            line = bytearray(encode_message(message))
            if faults.corruption_rate and self._rng.random() < faults.corruption_rate:
                line[int(self._rng.integers(1, len(line) - 1))] ^= 0x01
            out += line
            self.lines_sent += 1
        return bytes(out)
