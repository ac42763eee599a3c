"""Golden byte vectors from the protocol spec (p3at-protocol.md 2.2, 2.3, 3.2, 5.1, 6.1)."""

from __future__ import annotations

import math

import pytest

from core.drivers.arcos import (
    ClientCommand,
    Command,
    CommandDecoder,
    ConfigPacket,
    SonarReading,
    StandardSIP,
    SyncReply,
    checksum,
    decode_frame,
    encode_command,
    encode_config,
    encode_packet,
    encode_sip,
    heading_units,
    load_arcos_params,
    polling_argument,
    position_units,
    rot_vel_units,
    split_frame,
    vel2_argument,
    wheel_velocity_units,
)


def hexbytes(text: str) -> bytes:
    return bytes.fromhex(text.replace(" ", ""))


# (command, argument, bytes on the wire) from the worked-examples table.
COMMAND_VECTORS = [
    (Command.SYNC0, None, "FA FB 03 00 00 00"),
    (Command.SYNC1, None, "FA FB 03 01 00 01"),
    (Command.SYNC2, None, "FA FB 03 02 00 02"),
    (Command.PULSE, None, "FA FB 03 00 00 00"),
    (Command.OPEN, None, "FA FB 03 01 00 01"),
    (Command.CLOSE, None, "FA FB 03 02 00 02"),
    (Command.ENABLE, 1, "FA FB 06 04 3B 01 00 05 3B"),
    (Command.VEL, 300, "FA FB 06 0B 3B 2C 01 37 3C"),
    (Command.VEL, -300, "FA FB 06 0B 1B 2C 01 37 1C"),
    (Command.RVEL, 20, "FA FB 06 15 3B 14 00 29 3B"),
    (Command.SONAR, 1, "FA FB 06 1C 3B 01 00 1D 3B"),
    (Command.CONFIG, 1, "FA FB 06 12 3B 01 00 13 3B"),
    (Command.OPEN, 1, "FA FB 06 01 3B 01 00 02 3B"),
    (Command.CLOSE, 1, "FA FB 06 02 3B 01 00 03 3B"),
    (Command.STOP, None, "FA FB 03 1D 00 1D"),
    (Command.E_STOP, None, "FA FB 03 37 00 37"),
    (Command.HEAD, 90, "FA FB 06 0C 3B 5A 00 66 3B"),
    (Command.POLLING, bytes(range(1, 9)), "FA FB 0D 03 2B 08 01 02 03 04 05 06 07 08 17 33"),
    (Command.VEL2, -1275, "FA FB 06 20 1B FB 04 1B 1F"),
]

SYNC2_REPLY = "FA FB 18 02 50 33 41 54 00 50 69 6F 6E 65 65 72 00 70 33 61 74 2D 73 68 00 87 E7"
SIP_EXAMPLE = (
    "FA FB 28 33 E8 03 06 7F 00 04 95 00 FB 00 82 00 00 00 04 1F 00 00"
    " 02 03 F0 05 0B 3B 0B 00 00 00 FF FF 82 00 00 64 00 00 00 83 8D"
)
# The same SIP as fields: x 1000 mm, y -250 mm, 90 deg, v 200 mm/s, 10 deg/s, 13.0 V.
SIP_EXAMPLE_FIELDS = StandardSIP(
    xpos=1000,
    ypos=0x7F06,
    thpos=1024,
    left_vel=149,
    right_vel=251,
    battery_dv=130,
    control=1024,
    flags=0x001F,
    sonar=(SonarReading(3, 1520), SonarReading(11, 2875)),
    digin=0xFF,
    digout=0xFF,
    battery_x10_dv=130,
    charge_state=0,
    rot_vel=100,
    fault_flags=0,
    sip_type=0x33,
)


@pytest.mark.parametrize(("cmd", "arg", "wire"), COMMAND_VECTORS)
def test_command_encodes_to_spec_bytes(cmd: Command, arg: int | bytes | None, wire: str) -> None:
    assert encode_command(cmd, arg) == hexbytes(wire)


@pytest.mark.parametrize(("cmd", "arg", "wire"), COMMAND_VECTORS)
def test_spec_bytes_decode_to_the_command(cmd: Command, arg: int | bytes | None, wire: str) -> None:
    decoded = CommandDecoder().feed(hexbytes(wire))
    assert len(decoded) == 1
    assert decoded[0].number == cmd
    assert decoded[0].arg == arg


def test_seta_negative_example_body() -> None:
    # 2.3: "SETA -500 = 05 1B F4 01" (the body between count and checksum).
    assert encode_command(Command.SETA, -500)[3:-2] == hexbytes("05 1B F4 01")


def test_checksum_arithmetic_of_the_examples() -> None:
    assert checksum(b"") == 0
    assert checksum(b"\x00") == 0x0000
    assert checksum(b"\x02") == 0x0002
    assert checksum(hexbytes("04 3B 01 00")) == 0x053B
    assert checksum(hexbytes("0B 3B 2C 01")) == 0x373C
    # Odd length: pairs summed, the last byte XOR-ed, not added.
    assert checksum(hexbytes("03 2B 08 01 02 03 04 05 06 07 08")) == 0x1733
    # The SYNC2 reply's words add up to 0x387E7: the carry out of 16 bits is dropped.
    body = hexbytes(SYNC2_REPLY)[3:-2]
    assert sum((body[i] << 8) | body[i + 1] for i in range(0, len(body), 2)) == 0x387E7
    assert checksum(body) == 0x87E7


def test_helpers_build_the_spec_arguments() -> None:
    assert vel2_argument(-100.0, 100.0, 20.0) == -1275
    assert encode_command(Command.VEL2, vel2_argument(-100, 100, 20)) == hexbytes(
        "FA FB 06 20 1B FB 04 1B 1F"
    )
    assert polling_argument(range(1, 9)) == bytes(range(1, 9))
    assert encode_command(Command.POLLING, "\x01\x02\x03\x04\x05\x06\x07\x08") == hexbytes(
        COMMAND_VECTORS[17][2]
    )


def test_sync2_reply_golden_both_ways() -> None:
    reply = SyncReply(2, name="P3AT", robot_class="Pioneer", subclass="p3at-sh")
    assert encode_packet(reply) == hexbytes(SYNC2_REPLY)
    assert decode_frame(hexbytes(SYNC2_REPLY)) == reply


def test_sync_echoes_decode_as_sync_replies() -> None:
    assert decode_frame(hexbytes("FA FB 03 00 00 00")) == SyncReply(0)
    assert decode_frame(hexbytes("FA FB 03 01 00 01")) == SyncReply(1)
    assert encode_packet(SyncReply(1)) == hexbytes("FA FB 03 01 00 01")


def test_sip_example_golden_both_ways() -> None:
    assert encode_sip(SIP_EXAMPLE_FIELDS) == hexbytes(SIP_EXAMPLE)
    assert decode_frame(hexbytes(SIP_EXAMPLE)) == SIP_EXAMPLE_FIELDS


def test_sip_example_from_si_state_with_the_unit_helpers() -> None:
    p = load_arcos_params("p3at-sh")
    left, right = wheel_velocity_units(0.2, math.radians(10.0), p)
    assert (left, right) == (149, 251)
    assert position_units(1.0, p) == 1000
    assert position_units(-0.25, p) == 0x7F06
    assert heading_units(math.pi / 2, p) == 1024
    assert rot_vel_units(math.radians(10.0)) == 100


def test_sip_sizes_match_the_spec() -> None:
    bare = StandardSIP(0, 0, 0, 0, 0, 130, sonar=tuple(SonarReading(i, 5000) for i in range(16)))
    assert len(encode_sip(bare)) == 30 + 3 * 16
    # AMRISim's SIP, through STATE OF CHARGE with 16 readings, is 89 bytes (measured).
    amrisim = StandardSIP(
        0, 0, 0, 0, 0, 130,
        sonar=bare.sonar,
        battery_x10_dv=130, charge_state=0, rot_vel=0, fault_flags=0,
        lat_vel=0, temperature_c=-127, state_of_charge=0,
    )  # fmt: skip
    assert len(encode_sip(amrisim)) == 41 + 3 * 16 == 89


def test_amrisim_config_is_122_bytes_from_type_to_end_of_data() -> None:
    amrisim = ConfigPacket(
        robot_class="Pioneer", subclass="p3at-sh", serial_number="SIM", legacy_at_flag=0,
        rot_vel_top_deg_s=9999, trans_vel_top_mm_s=9999, rot_acc_top_deg_s2=9999,
        trans_acc_top_mm_s2=9999, pwm_max=9999, name="AMRISim", sip_cycle_ms=100,
        host_baud_code=0, aux1_baud_code=0, has_gripper=0, has_front_sonar=1,
        has_rear_sonar=1, low_battery_dv=110, rev_count=0, watchdog_ms=2000, p2mpacs=1,
        stall_val=0, stall_count=0, joy_vel_mm_s=0, joy_rvel_deg_s=0, rot_vel_max_deg_s=150,
        trans_vel_max_mm_s=3000, rot_accel_deg_s2=100, rot_decel_deg_s2=100, rot_kp=0,
        rot_kv=0, rot_ki=0, trans_accel_mm_s2=300, trans_decel_mm_s2=300, trans_kp=0,
        trans_kv=0, trans_ki=0, front_bumper_count=0, rear_bumper_count=0, charger_type=0,
        sonar_cycle_ms=40, autobaud=2, gyro_type=0, drift_factor=0, aux2_baud_code=0,
        aux3_baud_code=0, ticks_mm=0, shutdown_dv=0, firmware_version="S.0", gyro_cw_cal=0,
        gyro_ccw_cal=0, kinematics_delay_ms=0, lat_vel_top_mm_s=0, lat_acc_top_mm_s2=0,
        lat_vel_max_mm_s=0, lat_accel_mm_s2=0, lat_decel_mm_s2=0, charge_threshold=0,
    )  # fmt: skip
    frame = encode_config(amrisim)
    packet_type, payload = split_frame(frame)
    assert packet_type == 0x20
    assert 1 + len(payload) == 122
    decoded = decode_frame(frame)
    assert decoded == amrisim
    assert isinstance(decoded, ConfigPacket)
    assert decoded.can_switch_baud and decoded.pdb_port is None


def test_client_command_exposes_named_command() -> None:
    assert ClientCommand(11, hexbytes("3B 2C 01")).command is Command.VEL
    assert ClientCommand(14).command is None
