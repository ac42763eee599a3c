"""Exceptions raised by the device drivers (codecs, clients, emulators).

One tree for the whole ``core.drivers`` package, so a caller can catch as broadly or as
narrowly as it needs::

    DriverError                 anything a driver raises on purpose
    ├── ProtocolError           the bytes on the wire break the protocol
    │   ├── ChecksumError       a frame's checksum does not match its body
    │   ├── FramingError        bad header, impossible byte count, truncated frame
    │   └── DecodeError         a well-framed packet whose payload does not fit its type
    ├── EncodeError             a value cannot be put on the wire (out of range, bad type);
    │                           also a ``ValueError``, since it is the caller's mistake
    └── LinkError               the link to a device does not work
        ├── TransportError      the port cannot be opened, read or written (pyserial and
        │                       OS errors are translated into this once, in the transport)
        ├── HandshakeError      the device did not answer the connection sequence
        ├── LinkLostError       an open link went quiet or broke (no packet within the
        │                       link timeout, end of stream, controller reset)
        └── NotConnectedError   the client is not connected (never, or no longer)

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
    "HandshakeError",
    "LinkError",
    "LinkLostError",
    "NotConnectedError",
    "ProtocolError",
    "TransportError",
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


class LinkError(DriverError):
    """The link to a device does not work; ``str(exc)`` says what was observed."""


class TransportError(LinkError):
    """A port cannot be opened, read or written (translated from pyserial / OS errors)."""


class HandshakeError(LinkError):
    """The device did not complete the connection sequence (no answer, wrong answers)."""


class LinkLostError(LinkError):
    """An established link broke: silence past the timeout, end of stream, device reset."""


class NotConnectedError(LinkError):
    """An operation needs a connected client and there is none."""
