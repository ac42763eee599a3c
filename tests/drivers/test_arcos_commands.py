"""Every command of the ARCOS table encodes with its argument kind; bad arguments refused."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.drivers.arcos import (
    COMMAND_SPECS,
    ArgKind,
    Command,
    CommandDecoder,
    CommandSpec,
    checksum,
    encode_command,
    pack_two_bytes,
    polling_argument,
    unpack_two_bytes,
    vel2_argument,
)
from core.drivers.errors import DriverError, EncodeError

SPECS = sorted(COMMAND_SPECS.values(), key=lambda s: s.command)


def sample_arg(spec: CommandSpec) -> int | bytes | None:
    """A valid, non-trivial argument for ``spec`` (negative where the kind allows it)."""
    if spec.arg is ArgKind.NONE:
        return None
    if spec.arg is ArgKind.STR:
        return b"\x01\x02\x03"
    if spec.arg_range is not None:
        return spec.arg_range[1]
    if spec.arg is ArgKind.UINT:
        return 500
    if spec.arg is ArgKind.TWO_BYTES:
        return pack_two_bytes(-3, 7)
    return -1234


def test_table_covers_the_spec_command_numbers() -> None:
    expected = {
        *range(0, 14), 15, 17, 18, 19, 20, 21, 22, 23, 26, 28, 29, 30, 32, 33,
        *range(35, 46), 47, 48, 49, 50, 51, 52, 53, 55, 56, 58, 60, 61, 62, 66, 67, 68,
        *range(70, 81), *range(82, 90), 92, 93, 250, 253, 255,
    }  # fmt: skip
    assert set(COMMAND_SPECS) == expected
    assert all(spec.command == number for number, spec in COMMAND_SPECS.items())
    assert Command["SYNC0"] is Command.PULSE and Command["SYNC2"] is Command.CLOSE


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.command.name)
def test_every_command_encodes_its_argument_layout(spec: CommandSpec) -> None:
    arg = sample_arg(spec)
    frame = encode_command(spec.command, arg)
    assert frame[:2] == b"\xfa\xfb"
    assert frame[2] == len(frame) - 3
    assert frame[3] == spec.command
    assert int.from_bytes(frame[-2:], "big") == checksum(frame[3:-2])
    payload = frame[4:-2]
    if arg is None:
        assert frame[2] == 3 and payload == b""
    elif isinstance(arg, bytes):
        assert payload == bytes((0x2B, len(arg))) + arg
    else:
        assert frame[2] == 6
        assert payload[0] == (0x3B if arg >= 0 else 0x1B)
        assert int.from_bytes(payload[1:], "little") == abs(arg)
    [decoded] = CommandDecoder().feed(frame)
    assert (decoded.number, decoded.arg) == (spec.command, arg)


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.command.name)
def test_every_command_refuses_the_wrong_argument_kind(spec: CommandSpec) -> None:
    if spec.arg is ArgKind.NONE:
        with pytest.raises(EncodeError, match="takes no argument"):
            encode_command(spec.command, 1)
    elif spec.arg is ArgKind.STR:
        with pytest.raises(EncodeError, match="string"):
            encode_command(spec.command, 5)
    else:
        with pytest.raises(EncodeError, match="integer"):
            encode_command(spec.command, "5")
        if not spec.arg_optional:
            with pytest.raises(EncodeError, match="needs an argument"):
                encode_command(spec.command)


def test_integer_wire_range_is_checked() -> None:
    assert encode_command(Command.VEL, 32767)[5:7] == b"\xff\x7f"
    assert encode_command(Command.VEL, -32767)[4:7] == b"\x1b\xff\x7f"
    for bad in (32768, -32768, 10**6):
        with pytest.raises(EncodeError, match=r"-32767\.\.32767"):
            encode_command(Command.VEL, bad)
    with pytest.raises(EncodeError, match=r"uint 0\.\.32767"):
        encode_command(Command.SETV, -1)
    with pytest.raises(EncodeError, match="integer"):
        encode_command(Command.VEL, True)


def test_documented_ranges_are_checked() -> None:
    assert encode_command(Command.HOSTBAUD, 4)[4:7] == b"\x3b\x04\x00"
    with pytest.raises(EncodeError, match=r"HOSTBAUD takes 0\.\.4"):
        encode_command(Command.HOSTBAUD, 5)
    with pytest.raises(EncodeError, match=r"ENABLE takes 0\.\.1"):
        encode_command(Command.ENABLE, 2)
    with pytest.raises(EncodeError, match=r"SONAR_CYCLE takes 2\.\.120"):
        encode_command(Command.SONAR_CYCLE, 1)


def test_two_byte_commands_take_signed_or_unsigned_words() -> None:
    # DIGOUT mask 0xFF, values 0x01: the word 0xFF01 is the signed short -255.
    unsigned = encode_command(Command.DIGOUT, 0xFF01)
    assert unsigned == encode_command(Command.DIGOUT, pack_two_bytes(0xFF, 0x01))
    assert unsigned[4:7] == b"\x1b\xff\x00"
    assert encode_command(Command.VEL2, -32768)[4:7] == b"\x1b\x00\x80"
    with pytest.raises(EncodeError, match="16-bit word"):
        encode_command(Command.VEL2, 0x10000)


def test_commands_outside_the_table_infer_the_argument() -> None:
    assert encode_command(14) == bytes.fromhex("FAFB03 0E 000E")
    assert encode_command(14, -2)[4:7] == b"\x1b\x02\x00"
    assert encode_command(238, "hi")[4:8] == b"\x2b\x02hi"
    with pytest.raises(EncodeError, match=r"0\.\.255"):
        encode_command(256)


def test_string_arguments_are_bounded_and_latin1() -> None:
    assert len(encode_command(Command.TTY2, b"x" * 192)) == 200
    with pytest.raises(EncodeError, match="too long"):
        encode_command(Command.TTY2, b"x" * 193)
    with pytest.raises(EncodeError, match="Latin-1"):
        encode_command(Command.SAY, "\u2603")
    assert encode_command(Command.POLLING, "")[2:6] == b"\x05\x03\x2b\x00"


def test_encode_errors_are_value_errors_and_driver_errors() -> None:
    with pytest.raises(ValueError):
        encode_command(Command.ENABLE, 7)
    with pytest.raises(DriverError):
        encode_command(Command.ENABLE, 7)


def test_vel2_and_polling_helpers_refuse_out_of_range() -> None:
    assert vel2_argument(2540, -2560, 20) == pack_two_bytes(127, -128)
    with pytest.raises(EncodeError, match="left wheel"):
        vel2_argument(2600, 0, 20)
    with pytest.raises(EncodeError, match=r"1\.\.32"):
        polling_argument([0, 5])
    with pytest.raises(EncodeError, match="high byte"):
        pack_two_bytes(256, 0)


@given(st.integers(-128, 127), st.integers(-128, 127))
def test_two_bytes_pack_and_unpack_are_inverse(high: int, low: int) -> None:
    value = pack_two_bytes(high, low)
    assert -32768 <= value <= 32767
    assert unpack_two_bytes(value) == (high, low)
    # What the server rebuilds from the wire equals what the client packed.
    [decoded] = CommandDecoder().feed(encode_command(Command.VEL2, value))
    assert isinstance(decoded.arg, int)
    assert unpack_two_bytes(decoded.arg) == (high, low)


@given(st.sampled_from(SPECS), st.data())
def test_any_valid_argument_round_trips_through_the_server_decoder(
    spec: CommandSpec, data: st.DataObject
) -> None:
    arg: int | bytes | None
    if spec.arg is ArgKind.NONE:
        arg = None
    elif spec.arg is ArgKind.STR:
        arg = data.draw(st.binary(max_size=192))
    elif spec.arg_range is not None:
        arg = data.draw(st.integers(*spec.arg_range))
    elif spec.arg is ArgKind.UINT:
        arg = data.draw(st.integers(0, 32767))
    else:
        arg = data.draw(st.integers(-32767, 32767))
    [decoded] = CommandDecoder().feed(encode_command(spec.command, arg))
    assert decoded.command is spec.command
    assert decoded.arg == arg
