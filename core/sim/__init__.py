"""Headless pymunk simulator: a static world from a map, drive models, sonar with noise.

``Simulator`` is the entry point; ``footprint_clearance`` measures how close a footprint
comes to the obstacles (for metrics); ``parse_noise`` reads the noise settings' text form.
"""

from core.sim.clearance import ClearanceProbe, footprint_clearance
from core.sim.config import PhysicsTuning, SimConfig, SimSnapshot, SonarScan
from core.sim.noise import SonarNoise, parse_noise
from core.sim.simulator import Simulator

__all__ = [
    "ClearanceProbe",
    "PhysicsTuning",
    "SimConfig",
    "SimSnapshot",
    "Simulator",
    "SonarNoise",
    "SonarScan",
    "footprint_clearance",
    "parse_noise",
]
