"""ARCOS packet envelope: header, byte count, checksum, and a resynchronising stream framer.

Every packet, in either direction, is::

    offset 0   1     2        3     4 .. N        N+1 N+2
           FA  FB    N        id    payload       checksum (big-endian)

``N`` counts the bytes after itself: id + payload + the two checksum bytes, so the whole
frame is ``N + 3`` bytes and ``3 <= N <= 255``. The checksum covers id and payload only.

:class:`Framer` turns an arbitrarily split byte stream into ``(id, payload)`` pairs. It is
sans-I/O (no clock, no port): the transport that owns it calls :meth:`Framer.flush` when the
line has been quiet for longer than the intra-packet timeout, which drops a half-received
frame the way a firmware's 100 ms timeout does.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ChecksumError, EncodeError, FramingError

__all__ = [
    "HEADER",
    "MAX_COUNT",
    "MAX_SEND_PACKET_BYTES",
    "MIN_COUNT",
    "Framer",
    "FramerStats",
    "build_frame",
    "checksum",
    "split_frame",
]

HEADER = b"\xfa\xfb"
#: Smallest byte count: id + 2 checksum bytes.
MIN_COUNT = 3
#: The count is one byte; a receiver accepts every count up to this.
MAX_COUNT = 255
#: Whole-packet size a sender should stay within (ARIA and the simulators use 200).
MAX_SEND_PACKET_BYTES = 200


def checksum(body: bytes) -> int:
    """The 16-bit ARCOS checksum of ``body`` (the id byte through the last payload byte).

    Bytes are taken in pairs as big-endian words and summed modulo 2**16; an odd last byte
    is XOR-ed into the low byte rather than added.
    """
    total = 0
    pairs_end = len(body) - (len(body) % 2)
    for i in range(0, pairs_end, 2):
        total = (total + ((body[i] << 8) | body[i + 1])) & 0xFFFF
    if len(body) % 2:
        total ^= body[-1]
    return total


def build_frame(packet_id: int, payload: bytes = b"") -> bytes:
    """Wrap ``payload`` into a complete frame with id ``packet_id``.

    Raises :class:`EncodeError` if the id is not a byte or the frame would not fit the
    one-byte count (payload longer than 252 bytes).
    """
    if not 0 <= packet_id <= 0xFF:
        raise EncodeError(f"packet id must be 0..255, got {packet_id}")
    count = 1 + len(payload) + 2
    if count > MAX_COUNT:
        raise EncodeError(
            f"payload of {len(payload)} bytes does not fit one packet "
            f"(at most {MAX_COUNT - 3} bytes after the id)"
        )
    body = bytes((packet_id,)) + payload
    return HEADER + bytes((count,)) + body + checksum(body).to_bytes(2, "big")


def split_frame(frame: bytes) -> tuple[int, bytes]:
    """Check one complete frame and return ``(id, payload)``.

    Raises :class:`FramingError` for a wrong header, count or length and
    :class:`ChecksumError` when the checksum does not match.
    """
    if len(frame) < MIN_COUNT + 3 or frame[:2] != HEADER:
        raise FramingError(f"not an ARCOS frame (need FA FB and >= 6 bytes): {frame[:8].hex(' ')}")
    count = frame[2]
    if count < MIN_COUNT:
        raise FramingError(f"byte count {count} is below the minimum of {MIN_COUNT}")
    if len(frame) != count + 3:
        raise FramingError(f"byte count {count} says {count + 3} bytes, frame has {len(frame)}")
    body = frame[3:-2]
    received = int.from_bytes(frame[-2:], "big")
    expected = checksum(body)
    if received != expected:
        raise ChecksumError(
            f"checksum {received:04X} does not match {expected:04X} for id 0x{body[0]:02X}"
        )
    return body[0], bytes(body[1:])


@dataclass(frozen=True, slots=True)
class FramerStats:
    """Counters of a stream decoder (a snapshot; the decoder keeps counting).

    ``packets``: frames with a good checksum handed out. ``bad_checksum``: candidate frames
    rejected for their checksum. ``bad_count``: headers followed by a count below 3.
    ``truncated``: incomplete frames abandoned by :meth:`Framer.flush`.
    ``garbage_bytes``: every byte thrown away while hunting for a header, including the
    bytes of rejected frames. ``malformed``: good frames whose payload did not fit their
    type (still handed out, as a malformed packet). Every byte fed is either in a
    delivered frame, in ``garbage_bytes``, or still buffered.
    """

    packets: int = 0
    bad_checksum: int = 0
    bad_count: int = 0
    truncated: int = 0
    garbage_bytes: int = 0
    malformed: int = 0


class Framer:
    """Stream framer: bytes in, ``(id, payload)`` frames out, never raises on bad input.

    After a bad checksum or an impossible count it skips only the first header byte and
    searches again, so a corrupted count that "swallowed" the following packet does not
    lose that packet.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._packets = 0
        self._bad_checksum = 0
        self._bad_count = 0
        self._truncated = 0
        self._garbage = 0
        self._malformed = 0

    @property
    def stats(self) -> FramerStats:
        return FramerStats(
            packets=self._packets,
            bad_checksum=self._bad_checksum,
            bad_count=self._bad_count,
            truncated=self._truncated,
            garbage_bytes=self._garbage,
            malformed=self._malformed,
        )

    @property
    def buffered(self) -> int:
        """Bytes held back waiting for the rest of a frame."""
        return len(self._buffer)

    def count_malformed(self) -> None:
        """Record that a delivered frame did not decode (called by the typed decoders)."""
        self._malformed += 1

    def feed(self, data: bytes) -> list[tuple[int, bytes]]:
        """Add ``data`` and return every complete, checksum-valid frame now available."""
        self._buffer += data
        return self._drain(final=False)

    def flush(self) -> list[tuple[int, bytes]]:
        """Give up on any incomplete frame (line timeout or end of stream).

        Frames that can still be completed from the buffered bytes are returned; everything
        else is counted as garbage and the buffer is left empty.
        """
        return self._drain(final=True)

    def _skip(self, n: int) -> None:
        del self._buffer[:n]
        self._garbage += n

    def _drain(self, *, final: bool) -> list[tuple[int, bytes]]:
        frames: list[tuple[int, bytes]] = []
        buf = self._buffer
        while buf:
            start = buf.find(HEADER)
            if start < 0:
                # Keep a lone trailing FA: it may be the first half of the next header.
                keep = 1 if buf[-1] == HEADER[0] and not final else 0
                self._skip(len(buf) - keep)
                break
            if start:
                self._skip(start)
            if len(buf) < 3:
                if final:
                    self._truncated += 1
                    self._skip(len(buf))
                break
            count = buf[2]
            if count < MIN_COUNT:
                self._bad_count += 1
                self._skip(1)
                continue
            end = count + 3
            if len(buf) < end:
                if not final:
                    break
                # Quiet line: this frame will never complete; look for a header inside it.
                self._truncated += 1
                self._skip(1)
                continue
            body = bytes(buf[3 : end - 2])
            if checksum(body) != int.from_bytes(buf[end - 2 : end], "big"):
                self._bad_checksum += 1
                self._skip(1)
                continue
            del buf[:end]
            self._packets += 1
            frames.append((body[0], body[1:]))
        return frames
