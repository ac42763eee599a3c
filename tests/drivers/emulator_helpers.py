"""Shared set-up for the emulator and client tests: a small open world and a device."""

from __future__ import annotations

import time
from collections.abc import Callable

import pytest

from core.drivers.arcos import Command, Packet, PacketDecoder, encode_command
from core.drivers.emulator import EmulatorConfig, P3ATDevice
from core.maps.model import Bounds, Map, Obstacle
from core.types import Pose2D

# A 20 m x 20 m room with one box 2 m ahead of the start: sonar sees something, and the
# robot can drive a few metres without touching anything.
START = Pose2D(0.0, 0.0, 0.0)


def room() -> Map:
    return Map(
        name="room",
        bounds=Bounds(-10.0, -10.0, 10.0, 10.0),
        obstacles=(
            Obstacle(
                kind="polygon",
                points=((2.5, -0.5), (3.0, -0.5), (3.0, 0.5), (2.5, 0.5)),
                id="box",
            ),
        ),
    )


def device(**settings: object) -> P3ATDevice:
    return P3ATDevice(room(), START, EmulatorConfig(**settings))  # type: ignore[arg-type]


class VirtualPeer:
    """Drive a :class:`P3ATDevice` on a virtual clock and decode what it sends."""

    def __init__(self, dev: P3ATDevice) -> None:
        self.dev = dev
        self.now_s = 0.0
        self.decoder = PacketDecoder()

    def send(self, cmd: int | Command, arg: int | str | bytes | None = None) -> list[Packet]:
        return self.decoder.feed(self.dev.receive(encode_command(cmd, arg), self.now_s))

    def run(self, duration_s: float, step_s: float = 0.01) -> list[tuple[float, Packet]]:
        """Advance the clock; returns (time, packet) of everything sent meanwhile."""
        out: list[tuple[float, Packet]] = []
        end = self.now_s + duration_s
        while self.now_s < end - 1e-9:
            self.now_s = round(self.now_s + step_s, 9)
            out.extend((self.now_s, p) for p in self.decoder.feed(self.dev.advance(self.now_s)))
        return out

    def connect(self, enable: bool = True) -> None:
        for seq in (0, 1, 2):
            self.send(seq)
        self.send(Command.OPEN)
        if enable:
            self.send(Command.ENABLE, 1)


def wait_for(predicate: Callable[[], bool], timeout_s: float, step_s: float = 0.005) -> float:
    """Seconds until ``predicate()`` held (fails the test after ``timeout_s``)."""
    start = time.monotonic()
    while not predicate():
        if time.monotonic() - start > timeout_s:
            pytest.fail(f"condition not met within {timeout_s} s")
        time.sleep(step_s)
    return time.monotonic() - start
