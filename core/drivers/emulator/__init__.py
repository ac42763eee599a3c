"""Emulators of the robot's devices, backed by :mod:`core.sim`, serving the real protocols.

:class:`P3ATDevice` is the P3-AT's ARCOS firmware without I/O (:mod:`.device`);
:class:`DeviceServer` serves any such device over TCP loopback or a pseudo-terminal
(:mod:`.server`). The sensor hub's emulator lives in :mod:`core.drivers.hub.emulator`.
"""

from .config import EmulatorConfig, Faults
from .device import DeviceState, P3ATDevice
from .motion import ArcosMotion, MotionLimits
from .server import DeviceServer, EmulatedDevice

__all__ = [
    "ArcosMotion",
    "DeviceServer",
    "DeviceState",
    "EmulatedDevice",
    "EmulatorConfig",
    "Faults",
    "MotionLimits",
    "P3ATDevice",
]
