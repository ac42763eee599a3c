"""Sector forces on the active window (thesis 3.3.4.1, eq 3.16, algorithm 3.1).

The window is split by the robot's heading into octants of 45 degrees, numbered
counter-clockwise from straight behind on the right (relative angle -180 deg):

    0: [-180, -135)  rear right (ignored)      4: [0, 45)     NW  (north, west half)
    1: [-135,  -90)  east, rear half            5: [45, 90)    WN  (west, north half)
    2: [ -90,  -45)  EN  (east, north half)     6: [90, 135)   west, rear half
    3: [ -45,    0)  NE  (north, east half)     7: [135, 180)  rear left (ignored)

Sectors: North = 3+4 (±45 deg ahead), West = 5+6 (45..135 deg left), East = 1+2. The
thesis's figure with the sector angles is lost; these are the design choice, documented in
``params/bbfh.json``. Each cell contributes ``K_F * C / d**2`` to its sector (eq 3.16 taken as
a magnitude: algorithm 3.1 sums an odd scalar, the sum of the unit vector's components,
which is sign-indefinite; we use the magnitude). ``d`` is the distance in metres from the
robot's position to the cell centre, floored at ``min_distance_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.types import FloatArray


@dataclass(frozen=True, slots=True)
class SectorParams:
    force_constant: float = 0.1
    min_distance_m: float = 0.2
    octant_deg: float = 45.0


@dataclass(frozen=True, slots=True)
class SectorForces:
    """Forces per sector; compass names relative to the robot (north = ahead)."""

    north: float
    west: float
    east: float
    north_west: float
    north_east: float
    west_north: float
    east_north: float

    @property
    def left_front(self) -> float:
        """WN + NW: what obstacle avoidance compares to decide the turn direction."""
        return self.west_north + self.north_west

    @property
    def right_front(self) -> float:
        return self.east_north + self.north_east

    def as_dict(self) -> dict[str, float]:
        return {
            "north": self.north,
            "west": self.west,
            "east": self.east,
            "north_west": self.north_west,
            "north_east": self.north_east,
            "west_north": self.west_north,
            "east_north": self.east_north,
        }


ZERO_FORCES = SectorForces(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class SectorForceCalculator:
    """Precomputes each window cell's bearing and 1/d^2 once; ``forces`` is then cheap.

    Distances are measured from the robot's cell to each cell, as the thesis defines
    d(i, j); the centre cell itself is at ``min_distance_m``.
    """

    def __init__(self, active_cells: int, cell_m: float, params: SectorParams) -> None:
        self.params = params
        self.active_cells = active_cells
        self.cell_m = cell_m
        h = active_cells // 2
        idx = (np.arange(active_cells, dtype=np.float64) - h) * cell_m
        dy, dx = np.meshgrid(idx, idx, indexing="ij")
        d2 = np.maximum(dx * dx + dy * dy, params.min_distance_m**2)
        self._gain = (params.force_constant / d2).ravel()
        self._bearing = np.arctan2(dy, dx).ravel()
        self._octant_rad = math.radians(params.octant_deg)

    def forces(self, window: FloatArray, heading_rad: float) -> SectorForces:
        """Sector forces of an active window (rows along world y) at ``heading_rad``."""
        flat = window.ravel()
        nz = np.flatnonzero(flat)
        if nz.size == 0:
            return ZERO_FORCES
        rel = self._bearing[nz] + (math.pi - heading_rad)
        octant = (np.mod(rel, 2.0 * math.pi) // self._octant_rad).astype(np.intp)
        np.minimum(octant, 7, out=octant)
        o = np.bincount(octant, weights=flat[nz] * self._gain[nz], minlength=8)
        return SectorForces(
            north=float(o[3] + o[4]),
            west=float(o[5] + o[6]),
            east=float(o[1] + o[2]),
            north_west=float(o[4]),
            north_east=float(o[3]),
            west_north=float(o[5]),
            east_north=float(o[2]),
        )
