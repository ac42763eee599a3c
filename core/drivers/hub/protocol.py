"""Sensor-hub line protocol, version 1 ("NFH1"), sans I/O: messages <-> checksummed lines.

The hub is an Arduino-class board with an IMU (accelerometer, gyro, magnetometer) and a
WiFi module that measures access points' RSSI. Each message is one ASCII line::

    $<TYPE>,<field>,<field>...*<CS>\\n

``CS`` is the XOR of every byte between ``$`` and ``*`` as two upper-case hex digits (a
receiver also accepts lower case and a ``\\r`` before the ``\\n``). A line is at most
:data:`MAX_LINE_BYTES` long. Numbers are decimal (``-12.345``, ``1e-3``); ``t_ms`` is the
hub's millisecond clock, an unsigned 32-bit counter that wraps.

Hub -> host:

=========================================================== =====================================
``$HELLO,nfhub,<version>,<firmware>*CS``                    at boot and in reply to VER
``$IMU,<t_ms>,<ax>,<ay>,<az>,<gx>,<gy>,<gz>,<mx>,<my>,<mz>*CS`` accel m/s^2 (specific force:
                                                            +g on z at rest), gyro rad/s, mag uT,
                                                            body FRD (x fwd, y right, z down)
``$RSSI,<t_ms>,<ap>,<dbm>*CS``                              one access point (id: 1-32 of
                                                            ``A-Z a-z 0-9 _ - : .``)
``$STA,<t_ms>,<RUN|IDLE>,<imu_hz>,<rssi_hz>,<dropped>*CS``  once a second and after a command;
                                                            dropped = samples lost to a full
                                                            output buffer
``$ERR,<code>,<text>*CS``                                   a command was refused
=========================================================== =====================================

Host -> hub: ``$VER*CS`` (answer HELLO), ``$START*CS`` / ``$STOP*CS`` (stream on / off),
``$RATE,<imu_hz>,<rssi_hz>*CS`` (sample rates; 0 turns a sensor off). The hub answers each
command with STA (or ERR). Compatibility: a host accepts a HELLO whose version has the same
integer part; unknown message types are skipped (later versions may add some), extra
trailing fields are ignored.

:class:`LineDecoder` never raises from ``feed``: bad checksums, overlong lines, malformed
fields and stray bytes are counted in :class:`LineStats` and skipped.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ..errors import ChecksumError, DecodeError, EncodeError, FramingError, ProtocolError

__all__ = [
    "MAX_LINE_BYTES",
    "PROTOCOL_VERSION",
    "HubError",
    "HubHello",
    "HubMessage",
    "HubStatus",
    "ImuSample",
    "LineDecoder",
    "LineStats",
    "RssiSample",
    "SetRate",
    "Start",
    "Stop",
    "Version",
    "decode_line",
    "encode_message",
    "line_checksum",
]

PROTOCOL_VERSION = 1
MAX_LINE_BYTES = 160
_AP_ID = re.compile(r"[A-Za-z0-9_\-:.]{1,32}")
_T_MS_MAX = 0xFFFFFFFF

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class ImuSample:
    t_ms: int
    accel_mps2: Vec3
    gyro_radps: Vec3
    mag_ut: Vec3


@dataclass(frozen=True, slots=True)
class RssiSample:
    t_ms: int
    ap_id: str
    dbm: float


@dataclass(frozen=True, slots=True)
class HubStatus:
    t_ms: int
    running: bool
    imu_rate_hz: float
    rssi_rate_hz: float
    dropped: int


@dataclass(frozen=True, slots=True)
class HubHello:
    version: int
    firmware: str


@dataclass(frozen=True, slots=True)
class HubError:
    code: int
    text: str


@dataclass(frozen=True, slots=True)
class SetRate:
    imu_rate_hz: float
    rssi_rate_hz: float


@dataclass(frozen=True, slots=True)
class Start:
    pass


@dataclass(frozen=True, slots=True)
class Stop:
    pass


@dataclass(frozen=True, slots=True)
class Version:
    pass


HubMessage = (
    ImuSample | RssiSample | HubStatus | HubHello | HubError | SetRate | Start | Stop | Version
)


def line_checksum(body: bytes) -> int:
    """XOR of the body's bytes (between ``$`` and ``*``)."""
    value = 0
    for byte in body:
        value ^= byte
    return value


def _num(value: float) -> str:
    if not math.isfinite(value):
        raise EncodeError(f"hub fields must be finite numbers, got {value}")
    text = f"{value:.6g}"
    return "0" if text in ("-0", "0") else text


def _t(t_ms: int) -> str:
    if not 0 <= t_ms <= _T_MS_MAX:
        raise EncodeError(f"t_ms must be a 32-bit unsigned count, got {t_ms}")
    return str(t_ms)


def _fields(message: HubMessage) -> list[str]:
    if isinstance(message, ImuSample):
        values = (*message.accel_mps2, *message.gyro_radps, *message.mag_ut)
        return ["IMU", _t(message.t_ms), *(_num(v) for v in values)]
    if isinstance(message, RssiSample):
        if not _AP_ID.fullmatch(message.ap_id):
            raise EncodeError(f"access point id {message.ap_id!r}: 1-32 of A-Z a-z 0-9 _ - : .")
        return ["RSSI", _t(message.t_ms), message.ap_id, _num(message.dbm)]
    if isinstance(message, HubStatus):
        state = "RUN" if message.running else "IDLE"
        rates = (_num(message.imu_rate_hz), _num(message.rssi_rate_hz))
        return ["STA", _t(message.t_ms), state, *rates, str(int(message.dropped))]
    if isinstance(message, HubHello):
        return ["HELLO", "nfhub", str(message.version), _text(message.firmware)]
    if isinstance(message, HubError):
        return ["ERR", str(int(message.code)), _text(message.text)]
    if isinstance(message, SetRate):
        return ["RATE", _num(message.imu_rate_hz), _num(message.rssi_rate_hz)]
    if isinstance(message, Start):
        return ["START"]
    if isinstance(message, Stop):
        return ["STOP"]
    return ["VER"]


def _text(text: str) -> str:
    if any(c in text for c in ",*$\r\n") or not text.isascii():
        raise EncodeError(f"hub text {text!r} must be ASCII without , * $ or line breaks")
    return text


def encode_message(message: HubMessage) -> bytes:
    """The line of ``message``, ``$`` to ``\\n`` (raises :class:`EncodeError`)."""
    body = ",".join(_fields(message)).encode("ascii")
    line = b"$" + body + b"*" + f"{line_checksum(body):02X}".encode() + b"\n"
    if len(line) > MAX_LINE_BYTES:
        raise EncodeError(f"hub line of {len(line)} bytes exceeds {MAX_LINE_BYTES}")
    return line


def _float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"not a finite number: {text}")
    return value


def _uint(text: str) -> int:
    value = int(text)
    if not 0 <= value <= _T_MS_MAX:
        raise ValueError(f"not a 32-bit unsigned count: {text}")
    return value


def _parse(kind: str, f: list[str]) -> HubMessage | None:
    if kind == "IMU":
        t, *v = f[:10]
        if len(v) != 9:
            raise ValueError("IMU needs t_ms and nine numbers")
        x = [_float(s) for s in v]
        return ImuSample(_uint(t), (x[0], x[1], x[2]), (x[3], x[4], x[5]), (x[6], x[7], x[8]))
    if kind == "RSSI":
        if len(f) < 3 or not _AP_ID.fullmatch(f[1]):
            raise ValueError("RSSI needs t_ms, an access point id and dBm")
        return RssiSample(_uint(f[0]), f[1], _float(f[2]))
    if kind == "STA":
        if len(f) < 5 or f[1] not in ("RUN", "IDLE"):
            raise ValueError("STA needs t_ms, RUN|IDLE, two rates and a drop count")
        return HubStatus(_uint(f[0]), f[1] == "RUN", _float(f[2]), _float(f[3]), _uint(f[4]))
    if kind == "HELLO":
        if len(f) < 3 or f[0] != "nfhub":
            raise ValueError("HELLO needs nfhub, a version and a firmware name")
        return HubHello(int(f[1]), f[2])
    if kind == "ERR":
        return HubError(int(f[0]), f[1] if len(f) > 1 else "")
    if kind == "RATE":
        if len(f) < 2:
            raise ValueError("RATE needs the IMU and RSSI rates")
        return SetRate(_float(f[0]), _float(f[1]))
    if kind == "START":
        return Start()
    if kind == "STOP":
        return Stop()
    if kind == "VER":
        return Version()
    return None  # a type of a later version: skipped


def decode_line(line: bytes) -> HubMessage | None:
    """Decode one line (with or without its line break); ``None`` for an unknown type.

    Raises :class:`FramingError` (no ``$``/``*``, too long), :class:`ChecksumError` or
    :class:`DecodeError` (fields do not fit the type).
    """
    text = line.rstrip(b"\r\n")
    if len(text) + 1 > MAX_LINE_BYTES:
        raise FramingError(f"hub line of {len(text) + 1} bytes exceeds {MAX_LINE_BYTES}")
    star = text.rfind(b"*")
    if not text.startswith(b"$") or star < 0 or len(text) - star != 3:
        raise FramingError(f"not a hub line ($...*CS): {text[:40]!r}")
    body = text[1:star]
    try:
        expected = int(text[star + 1 :], 16)
    except ValueError:
        raise FramingError(f"checksum {text[star + 1 :]!r} is not two hex digits") from None
    if line_checksum(body) != expected:
        raise ChecksumError(f"hub line checksum {expected:02X}, computed {line_checksum(body):02X}")
    try:
        kind, *fields = body.decode("ascii").split(",")
        return _parse(kind, fields)
    except (ValueError, IndexError, UnicodeDecodeError) as exc:
        raise DecodeError(f"bad hub line {body[:40]!r}: {exc}") from exc


@dataclass(slots=True)
class LineStats:
    """Counters of a :class:`LineDecoder`: good messages, and each kind of rejected line."""

    messages: int = 0
    unknown: int = 0
    bad_checksum: int = 0
    bad_framing: int = 0
    malformed: int = 0
    garbage_bytes: int = 0


class LineDecoder:
    """Stream decoder: hub bytes in, messages out; any split, any garbage, never raises."""

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.stats = LineStats()

    def feed(self, data: bytes) -> list[HubMessage]:
        self._buffer += data
        out: list[HubMessage] = []
        while True:
            end = self._buffer.find(b"\n")
            if end < 0:
                if len(self._buffer) > MAX_LINE_BYTES:  # no line break in sight: resync
                    # Keep a line that may have started at the last '$' (a line holds one
                    # '$'), else its first bytes would go with the garbage before it.
                    start = self._buffer.rfind(b"$")
                    keep = len(self._buffer) - start if start >= 0 else 0
                    self._discard(len(self._buffer) - (keep if keep < MAX_LINE_BYTES else 0))
                break
            line = bytes(self._buffer[: end + 1])
            del self._buffer[: end + 1]
            self._line(line, out)
        return out

    def _discard(self, count: int) -> None:
        self.stats.garbage_bytes += count
        self.stats.bad_framing += 1
        del self._buffer[:count]

    def _line(self, line: bytes, out: list[HubMessage]) -> None:
        start = line.rfind(b"$")  # garbage before the last '$' is not part of this line
        if start < 0:
            self.stats.garbage_bytes += len(line)
            return
        self.stats.garbage_bytes += start
        try:
            message = decode_line(line[start:])
        except ChecksumError:
            self.stats.bad_checksum += 1
            return
        except FramingError:
            self.stats.bad_framing += 1
            return
        except ProtocolError:
            self.stats.malformed += 1
            return
        if message is None:
            self.stats.unknown += 1
            return
        self.stats.messages += 1
        out.append(message)
