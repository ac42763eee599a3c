"""The sensor hub: its line protocol (:mod:`.protocol`, sans I/O), the client
(:mod:`.client`) and an emulator backed by the simulator's sensor models (:mod:`.emulator`);
:mod:`.phone` makes a phone the hub (the console's ``/phone`` page, ``serve --hub phone``).
"""

from .client import HubClient, HubConfig, HubReading, TimedImu, TimedRssi
from .emulator import HubDevice, HubEmulatorConfig
from .protocol import (
    MAX_LINE_BYTES,
    PROTOCOL_VERSION,
    HubError,
    HubHello,
    HubMessage,
    HubStatus,
    ImuSample,
    LineDecoder,
    LineStats,
    RssiSample,
    SetRate,
    Start,
    Stop,
    Version,
    decode_line,
    encode_message,
    line_checksum,
)

__all__ = [
    "MAX_LINE_BYTES",
    "PROTOCOL_VERSION",
    "HubClient",
    "HubConfig",
    "HubDevice",
    "HubEmulatorConfig",
    "HubError",
    "HubHello",
    "HubMessage",
    "HubReading",
    "HubStatus",
    "ImuSample",
    "LineDecoder",
    "LineStats",
    "RssiSample",
    "SetRate",
    "Start",
    "Stop",
    "TimedImu",
    "TimedRssi",
    "Version",
    "decode_line",
    "encode_message",
    "line_checksum",
]
