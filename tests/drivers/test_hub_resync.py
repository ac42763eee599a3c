"""The hub's line decoder finds the next good line after any junk, however it is split.

Found by the fuzz bench (``python -m core.bench.fuzz_bench --targets hub_random``): after
more than MAX_LINE_BYTES of junk without a line break, the decoder threw the whole buffer
away, including the first bytes of a good line that had arrived in the same read, so that
line was lost (about one stream in ten of random junk).
"""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from core.drivers.hub import ImuSample, LineDecoder, RssiSample, encode_message
from core.drivers.hub.protocol import MAX_LINE_BYTES

GOOD = RssiSample(12345, "ap_1", -61.0)


def _feed(data: bytes, cuts: list[int]) -> tuple[LineDecoder, list[object]]:
    decoder = LineDecoder()
    points = sorted({c % (len(data) + 1) for c in cuts})
    out: list[object] = []
    for a, b in itertools.pairwise([0, *points, len(data)]):
        out += decoder.feed(data[a:b])
    return decoder, out


def test_a_good_line_arriving_with_the_end_of_long_junk_is_kept() -> None:
    junk = b"x" * (MAX_LINE_BYTES - 10)
    line = encode_message(GOOD)
    # One read brings the last junk bytes and the first half of the line: the buffer passes
    # MAX_LINE_BYTES with no line break in it.
    decoder, out = _feed(junk + line, [len(junk) - 5, len(junk) + 20])
    assert out == [GOOD]
    assert decoder.stats.garbage_bytes == len(junk)


@settings(derandomize=True, database=None, deadline=None, max_examples=300)
@given(
    junk=st.binary(max_size=3 * MAX_LINE_BYTES),
    cuts=st.lists(st.integers(min_value=0), max_size=8),
    imu=st.booleans(),
)
def test_the_good_line_after_any_junk_is_decoded(junk: bytes, cuts: list[int], imu: bool) -> None:
    good = ImuSample(7, (0.5, -1.0, 9.8), (0.0, 0.01, -0.02), (20.0, -3.5, 40.0)) if imu else GOOD
    _, out = _feed(junk + encode_message(good), cuts)
    assert out and out[-1] == good
