"""Stream decoding: any split, garbage, corruption and random bytes (hypothesis)."""

from __future__ import annotations

from typing import get_args

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from core.drivers.arcos import (
    CommandDecoder,
    MalformedPacket,
    Packet,
    PacketDecoder,
    StandardSIP,
    SyncReply,
    UnknownPacket,
    encode_packet,
    encode_sip,
)
from core.drivers.arcos.framing import Framer

from .arcos_strategies import packets, sips

streams = st.lists(packets, min_size=1, max_size=6)


def feed_in_chunks(decoder: PacketDecoder, data: bytes, cuts: list[int]) -> list[Packet]:
    out: list[Packet] = []
    start = 0
    for cut in [*sorted({c % (len(data) + 1) for c in cuts}), len(data)]:
        out += decoder.feed(data[start:cut])
        start = cut
    return out


def interleave(garbage: list[bytes], items: list[Packet]) -> bytes:
    """garbage[i] before packet i; garbage beyond the packets at the end."""
    out = bytearray()
    for i, packet in enumerate(items):
        out += (garbage[i] if i < len(garbage) else b"") + encode_packet(packet)
    return bytes(out + b"".join(garbage[len(items) :]))


def is_subsequence(needle: list[Packet], haystack: list[Packet]) -> bool:
    it = iter(haystack)
    return all(any(item == candidate for candidate in it) for item in needle)


def sip(xpos: int) -> StandardSIP:
    return StandardSIP(xpos, 0, 0, 0, 0, 130)


@given(streams, st.lists(st.integers(min_value=0), max_size=20))
def test_any_split_of_a_stream_decodes_to_the_same_packets(
    items: list[Packet], cuts: list[int]
) -> None:
    data = b"".join(encode_packet(p) for p in items)
    decoder = PacketDecoder()
    assert feed_in_chunks(decoder, data, cuts) == items
    stats = decoder.stats
    assert (stats.packets, stats.bad_checksum, stats.garbage_bytes) == (len(items), 0, 0)
    assert decoder.buffered == 0


@given(streams)
def test_byte_by_byte_feeding_decodes_the_same_packets(items: list[Packet]) -> None:
    data = b"".join(encode_packet(p) for p in items)
    decoder = PacketDecoder()
    out = [p for i in range(len(data)) for p in decoder.feed(data[i : i + 1])]
    assert out == items


@given(streams, st.lists(st.binary(min_size=1, max_size=30), min_size=1, max_size=6))
def test_garbage_between_packets_never_raises_and_packets_are_recovered(
    items: list[Packet], garbage: list[bytes]
) -> None:
    # Garbage before, between and after the packets, with FA FB headers and any counts.
    data = interleave(garbage, items)
    decoder = PacketDecoder()
    out = decoder.feed(data) + decoder.flush()
    # Garbage may happen to hold a valid frame of its own; the real packets all survive.
    assert is_subsequence(items, out)
    stats = decoder.stats
    assert decoder.buffered == 0
    # Every byte is accounted for: in a delivered frame or counted as garbage.
    delivered = sum(len(encode_packet(p)) for p in out)
    assert delivered + stats.garbage_bytes == len(data)


@given(streams, st.lists(st.binary(max_size=30).filter(lambda g: 0xFA not in g), max_size=6))
def test_garbage_without_header_bytes_is_skipped_exactly(
    items: list[Packet], garbage: list[bytes]
) -> None:
    data = interleave(garbage, items)
    decoder = PacketDecoder()
    assert decoder.feed(data) + decoder.flush() == items
    assert decoder.stats.garbage_bytes == sum(len(g) for g in garbage)


@settings(max_examples=300)
@given(st.binary(max_size=600), st.lists(st.integers(min_value=0), max_size=10))
def test_random_bytes_never_raise(data: bytes, cuts: list[int]) -> None:
    decoder = PacketDecoder()
    out = feed_in_chunks(decoder, data, cuts) + decoder.flush()
    assert all(isinstance(p, get_args(Packet)) for p in out)
    stats = decoder.stats
    assert stats.packets == len(out)
    assert sum(len(encode_packet(p)) for p in out) + stats.garbage_bytes == len(data)
    commands = CommandDecoder()
    assert len(commands.feed(data) + commands.flush()) == stats.packets


@given(sips(), sips(), st.integers(min_value=0), st.integers(1, 255))
def test_a_corrupted_packet_is_dropped_and_the_next_one_recovered(
    first: StandardSIP, second: StandardSIP, position: int, flip: int
) -> None:
    assume(first != second)
    bad = bytearray(encode_sip(first))
    # Corrupt one byte after the header (a corrupted header is just garbage).
    index = 2 + position % (len(bad) - 2)
    bad[index] ^= flip
    decoder = PacketDecoder()
    out = decoder.feed(bytes(bad) + encode_sip(second)) + decoder.flush()
    assert out[-1] == second
    assert first not in out
    stats = decoder.stats
    assert stats.bad_checksum + stats.bad_count + stats.truncated >= 1


def test_bad_checksum_is_counted_and_resynchronised() -> None:
    good = encode_sip(sip(7))
    corrupt = bytearray(good)
    corrupt[-1] ^= 0x01
    decoder = PacketDecoder()
    assert decoder.feed(b"WMS2\r" + bytes(corrupt) + good) == [sip(7)]
    stats = decoder.stats
    assert (stats.bad_checksum, stats.packets) == (1, 1)
    assert stats.garbage_bytes == 5 + len(corrupt)


def test_a_count_that_swallows_the_next_packet_does_not_lose_it() -> None:
    # A corrupted count byte claims 200 bytes; the real packet inside must still decode.
    good = encode_sip(sip(42))
    decoder = PacketDecoder()
    out = decoder.feed(b"\xfa\xfb\xc8\x32" + good)
    assert out == []  # waiting for the 200 claimed bytes
    assert decoder.buffered == 4 + len(good)
    assert decoder.flush() == [sip(42)]
    assert decoder.stats.garbage_bytes == 4


def test_flush_drops_a_half_received_packet() -> None:
    frame = encode_sip(sip(1))
    decoder = PacketDecoder()
    assert decoder.feed(frame[:10]) == []
    assert decoder.flush() == []
    assert decoder.buffered == 0
    assert decoder.stats.garbage_bytes == 10
    assert decoder.stats.truncated == 1
    assert decoder.feed(frame) == [sip(1)]


def test_counts_below_three_are_skipped() -> None:
    decoder = PacketDecoder()
    assert decoder.feed(b"\xfa\xfb\x02\xfa\xfb\x03\x00\x00\x00") == [SyncReply(0)]
    assert decoder.stats.bad_count == 1


def test_a_lone_header_byte_at_the_end_waits_for_its_partner() -> None:
    decoder = PacketDecoder()
    frame = encode_sip(sip(3))
    assert decoder.feed(b"\x00\x01" + frame[:1]) == []
    assert decoder.buffered == 1
    assert decoder.feed(frame[1:]) == [sip(3)]


def test_malformed_payload_comes_out_as_malformed_packet() -> None:
    # A SIP type with a 3-byte payload: framed correctly, far too short for a SIP.
    short_sip = encode_packet(UnknownPacket(0x32, b"\x01\x02\x03"))
    decoder = PacketDecoder()
    [packet] = decoder.feed(short_sip + encode_sip(sip(5)))[:1]
    assert isinstance(packet, MalformedPacket)
    assert packet.packet_type == 0x32 and "SIP" in packet.reason
    assert decoder.stats.malformed == 1 and decoder.stats.packets == 2


def test_framer_handles_maximum_count() -> None:
    framer = Framer()
    frame = encode_packet(UnknownPacket(0x70, bytes(range(252))))
    assert frame[2] == 255
    assert framer.feed(frame) == [(0x70, bytes(range(252)))]
