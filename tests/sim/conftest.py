"""Small worlds and robots for the simulator tests, built with the map model."""

from __future__ import annotations

import pytest

from core.maps.model import Bounds, Map, Obstacle, rectangle
from core.robots import RobotSpec, load_robot


@pytest.fixture(scope="session")
def p3at() -> RobotSpec:
    return load_robot("p3at")


@pytest.fixture(scope="session")
def car() -> RobotSpec:
    return load_robot("car")


def open_map(*obstacles: Obstacle, half_size_m: float = 10.0, walls: bool = True) -> Map:
    """A square world centred on the origin holding ``obstacles``."""
    h = half_size_m
    return Map("test", Bounds(-h, -h, h, h), tuple(obstacles), boundary_walls=walls)


def wall_at_x(x_m: float, thickness_m: float = 0.2, half_length_m: float = 5.0) -> Obstacle:
    """An axis-aligned wall whose west face is the line x = ``x_m``."""
    return rectangle(x_m, -half_length_m, x_m + thickness_m, half_length_m, id="wall")
