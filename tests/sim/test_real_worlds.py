"""Real robot maps (Stage bitmaps, an ARIA office) from the shipped data/: geometry and driving.

The published scenario table gives each start's and goal's clearance, computed outside this
project on the raster; the simulator's own geometry must agree to within a pixel.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import pytest

from core.datasets import data_dir
from core.maps.loader import load_map
from core.maps.model import Map
from core.robots import RobotSpec
from core.sim import ClearanceProbe, Simulator
from core.types import Command, Pose2D

DATA = data_dir("worlds")


def _scenarios() -> list[dict[str, Any]]:
    scenarios: list[dict[str, Any]] = json.loads((DATA / "scenarios.json").read_text())["scenarios"]
    return scenarios


def _load(scenario: dict[str, Any]) -> Map:
    path = DATA / scenario["map_file"]
    if path.suffix == ".png":
        return load_map(path, size_m=tuple(scenario["size_m"]))
    return load_map(path)


@pytest.mark.parametrize("scenario", _scenarios(), ids=lambda s: str(s["id"]))
def test_start_and_goal_clearance_match_the_published_table(
    p3at: RobotSpec, scenario: dict[str, Any]
) -> None:
    point_robot = dataclasses.replace(p3at, length_m=1e-3, width_m=1e-3)
    probe = ClearanceProbe(_load(scenario), point_robot)
    pixel_m = max(scenario.get("m_per_px") or [0.02])  # the ARIA map's point lattice: 20 mm
    for key in ("start", "goal"):
        x_m, y_m = scenario[f"{key}_xy_m"]
        got = probe.clearance(Pose2D(x_m, y_m, 0.0))
        # Published to 2 decimals, measured to pixel centres: within a pixel and the rounding.
        assert got == pytest.approx(scenario[f"clearance_{key}_m"], abs=pixel_m + 0.005), key


def test_wandering_in_the_cave_never_crosses_a_wall(p3at: RobotSpec) -> None:
    scenario = next(s for s in _scenarios() if s["id"] == "cave_1")
    world = _load(scenario)
    x_m, y_m = scenario["start_xy_m"]
    sim = Simulator(world, p3at, Pose2D(x_m, y_m, math.pi / 4))
    centre = ClearanceProbe(world, dataclasses.replace(p3at, length_m=1e-3, width_m=1e-3))
    command = Command(0.6, 0.0)
    travelled_m = 0.0
    for k in range(900):  # 90 s at 10 Hz
        before = sim.pose
        sim.step(command, 0.1)
        travelled_m += math.hypot(sim.pose.x_m - before.x_m, sim.pose.y_m - before.y_m)
        # The body centre stays at least (nearly) half a width from every wall.
        assert centre.clearance(sim.pose) > p3at.width_m / 2 - 0.03
        front = sim.sense().ranges_m[1:7].min()
        turn = 0.6 if (k // 50) % 2 else -0.6
        command = Command(0.0, 1.2) if front < 0.5 else Command(0.6, turn)
    assert travelled_m > 10.0  # it did get around
