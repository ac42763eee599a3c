"""The emulator's CONFIGpac: identity and the working limits it actually uses.

Filled through item 57 (``charge_threshold``), where the simulators stop. Speeds in mm/s
and deg/s, accelerations in mm/s^2 and deg/s^2, times in ms, as the firmware reports them.
"""

from __future__ import annotations

import math

from ..arcos import ConfigPacket
from .config import EmulatorConfig
from .motion import ArcosMotion

__all__ = ["config_packet"]

_TOP = 9999  # "absolute" limits: the simulators report this too


def _deg(value_rad: float) -> int:
    return round(math.degrees(value_rad))


def config_packet(config: EmulatorConfig, motion: ArcosMotion, baud_code: int) -> ConfigPacket:
    return ConfigPacket(
        robot_class="Pioneer",
        subclass=config.subclass,
        serial_number=config.serial_number,
        legacy_at_flag=0,
        rot_vel_top_deg_s=_TOP,
        trans_vel_top_mm_s=_TOP,
        rot_acc_top_deg_s2=_TOP,
        trans_acc_top_mm_s2=_TOP,
        pwm_max=1000,
        name=config.name,
        sip_cycle_ms=round(config.sip_period_s * 1000.0),
        host_baud_code=baud_code,
        aux1_baud_code=0,
        has_gripper=0,
        has_front_sonar=1,
        has_rear_sonar=1,
        low_battery_dv=115,
        rev_count=16570,
        watchdog_ms=round(config.watchdog_s * 1000.0),
        p2mpacs=1,
        stall_val=300,
        stall_count=200,
        joy_vel_mm_s=300,
        joy_rvel_deg_s=50,
        rot_vel_max_deg_s=_deg(motion.rot_vel_max_radps),
        trans_vel_max_mm_s=round(motion.trans_vel_max_mps * 1000.0),
        rot_accel_deg_s2=_deg(motion.rot_accel_radps2),
        rot_decel_deg_s2=_deg(motion.rot_decel_radps2),
        rot_kp=40,
        rot_kv=20,
        rot_ki=0,
        trans_accel_mm_s2=round(motion.trans_accel_mps2 * 1000.0),
        trans_decel_mm_s2=round(motion.trans_decel_mps2 * 1000.0),
        trans_kp=40,
        trans_kv=20,
        trans_ki=0,
        front_bumper_count=0,
        rear_bumper_count=0,
        charger_type=0,
        sonar_cycle_ms=round(config.sonar_period_s * 1000.0),
        autobaud=2,
        gyro_type=0,
        drift_factor=0,
        aux2_baud_code=0,
        aux3_baud_code=0,
        ticks_mm=config.ticks_per_mm,
        shutdown_dv=105,
        firmware_version="nfnav-emu-1",
        gyro_cw_cal=0,
        gyro_ccw_cal=0,
        kinematics_delay_ms=0,
        lat_vel_top_mm_s=0,
        lat_acc_top_mm_s2=0,
        lat_vel_max_mm_s=0,
        lat_accel_mm_s2=0,
        lat_decel_mm_s2=0,
        charge_threshold=0,
    )
