"""Sensor-hub line protocol (goldens, properties), its emulator and its client over a pty."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.drivers.emulator import DeviceServer
from core.drivers.errors import ChecksumError, DecodeError, EncodeError, FramingError
from core.drivers.hub import (
    HubClient,
    HubConfig,
    HubDevice,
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
    decode_line,
    encode_message,
)
from core.drivers.p3at_types import LinkState
from core.maps.model import AccessPoint
from core.robots import load_robot
from core.sim import SimConfig, Simulator
from core.types import Pose2D

from .emulator_helpers import room

# Checksums worked by hand: V^E^R = 0x56^0x45^0x52 = 0x41, and so on.
GOLDEN: dict[bytes, HubMessage] = {
    b"$VER*41\n": Version(),
    b"$START*40\n": Start(),
    b"$STOP*18\n": Stop(),
}


def test_golden_lines() -> None:
    for line, message in GOLDEN.items():
        assert encode_message(message) == line
        assert decode_line(line) == message
    assert decode_line(b"$ver*61\r\n") is None  # types are case-sensitive: unknown, skipped
    assert decode_line(b"$STOP*18\r\n") == Stop()  # CR LF accepted


def test_decode_errors_are_typed() -> None:
    with pytest.raises(ChecksumError):
        decode_line(b"$VER*42\n")
    with pytest.raises(FramingError):
        decode_line(b"VER*41\n")
    with pytest.raises(FramingError):
        decode_line(b"$" + b"A" * 200 + b"*00\n")
    body = b"IMU,1,2,3"
    cs = 0
    for b in body:
        cs ^= b
    with pytest.raises(DecodeError):
        decode_line(b"$" + body + f"*{cs:02X}\n".encode())
    with pytest.raises(EncodeError):
        encode_message(RssiSample(0, "bad id", -40.0))
    with pytest.raises(EncodeError):
        encode_message(ImuSample(0, (math.nan, 0, 0), (0, 0, 0), (0, 0, 0)))
    widest = (-1.23457e-195,) * 3
    assert len(encode_message(ImuSample(0xFFFFFFFF, widest, widest, widest))) <= 160


finite = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False).map(lambda x: float(f"{x:.6g}"))
vec = st.tuples(finite, finite, finite)
t_ms = st.integers(0, 0xFFFFFFFF)
messages = st.one_of(
    st.builds(ImuSample, t_ms, vec, vec, vec),
    st.builds(RssiSample, t_ms, st.from_regex(r"[A-Za-z0-9_\-:.]{1,32}", fullmatch=True), finite),
    st.builds(
        HubStatus, t_ms, st.booleans(), finite.map(abs), finite.map(abs), st.integers(0, 10**6)
    ),
    st.builds(HubHello, st.integers(0, 99), st.from_regex(r"[a-z0-9.\-]{1,20}", fullmatch=True)),
    st.builds(SetRate, finite.map(abs), finite.map(abs)),
    st.sampled_from([Start(), Stop(), Version()]),
)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(messages, min_size=1, max_size=8),
    st.lists(st.integers(0, 400), max_size=6),
    st.binary(max_size=40),
)
def test_any_split_and_garbage_never_raise_and_keep_good_lines(
    msgs: list[HubMessage], cuts: list[int], garbage: bytes
) -> None:
    stream = b"".join(encode_message(m) for m in msgs)
    decoder = LineDecoder()
    out: list[HubMessage] = []
    points = sorted({c % (len(stream) + 1) for c in cuts})
    for a, b in zip([0, *points], [*points, len(stream)], strict=True):
        out += decoder.feed(stream[a:b])
    assert out == msgs
    # Garbage then the same lines: every line after the garbage's line break survives.
    noisy = LineDecoder()
    got = noisy.feed(garbage + b"\n" + stream)
    assert got[-len(msgs) :] == msgs or got == msgs


def test_emulator_streams_imu_and_rssi_on_the_virtual_clock() -> None:
    world = room()
    world = world.with_access_point(AccessPoint("ap_e", 5.0, 0.0, -30.0, 2.0, 0.0))
    sim = Simulator(world, load_robot("p3at"), Pose2D(0.0, 0.0, 0.0), SimConfig(physics_dt_s=0.01))
    hub = HubDevice(sim, world)
    decoder = LineDecoder()
    out = decoder.feed(hub.advance(0.0))
    assert out == [HubHello(1, "nfhub-emu-1")]
    assert decoder.feed(hub.receive(encode_message(SetRate(20.0, 2.0)), 0.0))[0] == HubStatus(
        0, False, 20.0, 2.0, 0
    )
    decoder.feed(hub.receive(encode_message(Start()), 0.0))
    got: list[HubMessage] = []
    for i in range(1, 101):
        got += decoder.feed(hub.advance(i * 0.01))
    imu = [m for m in got if isinstance(m, ImuSample)]
    rssi = [m for m in got if isinstance(m, RssiSample)]
    assert 19 <= len(imu) <= 21 and len(rssi) == 2
    assert imu[-1].accel_mps2[2] == pytest.approx(9.8, abs=0.8)  # gravity on +z (FRD) at rest
    # P0 - 10 gamma log10(d): -30 - 20 log10(5) = -44 dB at 5 m, up to the default noise.
    assert rssi[0].ap_id == "ap_e" and rssi[0].dbm == pytest.approx(-44.0, abs=12.0)
    assert any(isinstance(m, HubStatus) for m in got)  # the 1 s status line
    decoder.feed(hub.receive(encode_message(Stop()), 1.0))
    assert not [m for m in decoder.feed(hub.advance(1.5)) if isinstance(m, ImuSample)]


def test_client_over_a_pty_reads_samples_and_reports_silence() -> None:
    world = room().with_access_point(AccessPoint("ap_e", 5.0, 0.0))
    sim = Simulator(world, load_robot("p3at"), Pose2D(0.0, 0.0, 0.0), SimConfig(physics_dt_s=0.01))
    with DeviceServer(HubDevice(sim, world), pty=True) as srv:
        client = HubClient(HubConfig(url=srv.url, imu_rate_hz=100.0, silence_timeout_s=0.4))
        client.connect()
        try:
            client.read()
            time.sleep(0.5)
            reading = client.read()
            assert reading.state is LinkState.CONNECTED
            assert len(reading.imu) >= 30  # 100 Hz for 0.5 s
            steps = [b.hub_time_s - a.hub_time_s for a, b in itertools.pairwise(reading.imu)]
            assert float(np.median(steps)) == pytest.approx(0.01, abs=1e-9)
            assert "ap_e" in reading.rssi
            srv.device.faults.silent = True
            start = time.monotonic()
            while client.state is LinkState.CONNECTED and time.monotonic() - start < 2.0:
                time.sleep(0.01)
            assert client.read().reason.startswith("hub silent")
            srv.device.faults.silent = False
            while client.state is not LinkState.CONNECTED and time.monotonic() - start < 4.0:
                time.sleep(0.01)
            assert client.state is LinkState.CONNECTED and client.reconnects == 1
        finally:
            client.close()
