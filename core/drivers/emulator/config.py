"""Settings of the P3-AT emulator (frozen) and its run-time fault switches (test hooks).

Units: SI, except the fields that mirror firmware parameters, which keep the firmware's
units in their names (``battery_dv`` in 0.1 V).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .motion import MotionLimits

__all__ = ["EmulatorConfig", "Faults"]


@dataclass(frozen=True, slots=True)
class EmulatorConfig:
    """How the emulated robot behaves (``p3at-protocol.md`` section 8).

    ``sip_period_s``: SIP clock. ``watchdog_s``: client silence after which the robot stops
    (set-points kept). ``tick_s``: control tick of the motion model and the simulator.
    ``subclass``: reported in SYNC2 and CONFIG, and selects the position units sent
    (``p3at``: 0.465 mm per unit). ``all_sonar_each_sip``: every SIP carries all sixteen
    readings (the simulators' behaviour) instead of the discs fired since the last SIP.
    ``odometry_noise_per_m``: standard deviation of the relative distance error of the
    odometry (m per m travelled); ``heading_noise_rad_per_m`` the heading error per metre.
    ``keep_setpoints_while_disabled``: motion commands received with the motors off are kept
    and act once they are enabled. ``restart_sync_out_of_order``: an out-of-order sync
    packet restarts the handshake (real ARCOS). ``session_survives_disconnect``: a TCP
    client leaving without CLOSE leaves the session OPEN (as a serial robot whose cable was
    pulled), to exercise the client's "already open" path. ``amrisim_quirks``: behave like
    the MobileSim-family simulator of section 9 (SIP type always 0x32, watchdog only
    counted, all sonar in each SIP, temperature -127, DIGIN/DIGOUT 0xFF, the motors flag set
    before ENABLE, name AMRISim).
    ``legacy_sip``: end the SIP after DIGOUT (old firmware).
    """

    name: str = "nfnav-emulator"
    subclass: str = "p3at-sh"
    serial_number: str = "EMU"
    sip_period_s: float = 0.1
    watchdog_s: float = 2.0
    tick_s: float = 0.01
    sonar_period_s: float = 0.04
    all_sonar_each_sip: bool = False
    odometry_noise_per_m: float = 0.0
    heading_noise_rad_per_m: float = 0.0
    battery_dv: int = 130
    ticks_per_mm: int = 128
    keep_setpoints_while_disabled: bool = True
    restart_sync_out_of_order: bool = True
    session_survives_disconnect: bool = False
    amrisim_quirks: bool = False
    legacy_sip: bool = False
    limits: MotionLimits = field(default_factory=MotionLimits)
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("sip_period_s", "watchdog_s", "tick_s", "sonar_period_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0 s, got {getattr(self, name)}")
        if self.tick_s > self.sip_period_s:
            raise ValueError("tick_s must not exceed sip_period_s")
        if self.odometry_noise_per_m < 0.0 or self.heading_noise_rad_per_m < 0.0:
            raise ValueError("odometry noise must be >= 0")


@dataclass(slots=True)
class Faults:
    """Faults switched at run time. ``loss_rate``: probability an outgoing packet is dropped;
    ``corruption_rate``: probability one byte of it is flipped; ``silent``: send nothing at
    all (SIPs stop, commands are still obeyed); ``deaf``: ignore everything received (as if
    the cable from the client were cut; the watchdog then stops the robot)."""

    loss_rate: float = 0.0
    corruption_rate: float = 0.0
    silent: bool = False
    deaf: bool = False
