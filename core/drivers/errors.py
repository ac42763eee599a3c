"""Exceptions raised by the device drivers (codecs, clients, emulators).

One tree for the whole ``core.drivers`` package, so a caller can catch as broadly or as
narrowly as it needs::

    DriverError                 anything a driver raises on purpose
    ├── ProtocolError           the bytes on the wire break the protocol
    │   ├── ChecksumError       a frame's checksum does not match its body
    │   ├── FramingError        bad header, impossible byte count, truncated frame
    │   └── DecodeError         a well-framed packet whose payload does not fit its type
    └── EncodeError             a value cannot be put on the wire (out of range, bad type);
                                also a ``ValueError``, since it is the caller's mistake

Stream decoders never raise these from ``feed``: they count bad input and resynchronise.
The exceptions appear when a single frame is decoded on purpose (``decode_frame``) or when
something is encoded.
"""

from __future__ import annotations

__all__ = [
    "ChecksumError",
    "DecodeError",
    "DriverError",
    "EncodeError",
    "FramingError",
    "ProtocolError",
]


class DriverError(Exception):
    """Base class of every exception raised on purpose by ``core.drivers``."""


class ProtocolError(DriverError):
    """Bytes received from a device violate its protocol."""


class ChecksumError(ProtocolError):
    """A frame's checksum does not match the checksum computed over its body."""


class FramingError(ProtocolError):
    """A frame has a wrong header, an impossible byte count or the wrong length."""


class DecodeError(ProtocolError):
    """A correctly framed packet whose payload does not match the layout of its type."""


class EncodeError(DriverError, ValueError):
    """A command or packet cannot be encoded: a value is out of range or of the wrong kind."""
