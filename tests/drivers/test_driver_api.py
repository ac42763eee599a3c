"""The public surface of the driver modules beyond the ARCOS codec is pinned."""

from __future__ import annotations

import importlib

PUBLIC = {
    "core.drivers.transport": {"BAUD_RATES", "Transport"},
    "core.drivers.link": {"DeviceLink"},
    "core.drivers.p3at": {"P3ATClient"},
    "core.drivers.p3at_types": {"LinkState", "LinkStatus", "P3ATConfig", "P3ATReading"},
    "core.drivers.backend": {"P3ATRobot", "RobotReading"},
    "core.drivers.emulator": {
        "ArcosMotion", "DeviceServer", "DeviceState", "EmulatedDevice", "EmulatorConfig",
        "Faults", "MotionLimits", "P3ATDevice",
    },
    "core.drivers.hub": {
        "MAX_LINE_BYTES", "PROTOCOL_VERSION", "HubClient", "HubConfig", "HubDevice",
        "HubEmulatorConfig", "HubError", "HubHello", "HubMessage", "HubReading", "HubStatus",
        "ImuSample", "LineDecoder", "LineStats", "RssiSample", "SetRate", "Start", "Stop",
        "TimedImu", "TimedRssi", "Version", "decode_line", "encode_message", "line_checksum",
    },
}  # fmt: skip


def test_public_names_are_pinned_and_resolve() -> None:
    for name, expected in PUBLIC.items():
        module = importlib.import_module(name)
        assert set(module.__all__) == expected, name
        assert all(getattr(module, attr) is not None for attr in module.__all__)
