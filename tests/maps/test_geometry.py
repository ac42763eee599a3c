"""Rectangle merging of rasters and the small geometry used by validation."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from core.maps import Obstacle, merge_rectangles, point_in_obstacle, rectangle
from core.maps.geometry import (
    first_obstacle_containing,
    polygon_area,
    polygon_self_intersection,
)


def test_merging_keeps_identical_runs_together() -> None:
    occ = np.zeros((6, 8), dtype=np.bool_)
    occ[1:4, 1:3] = True  # a 3x2 block: one rectangle
    occ[2, 4:8] = True  # a run touching the right edge
    occ[5, :] = True  # a full bottom row
    assert merge_rectangles(occ) == [(1, 4, 1, 3), (2, 3, 4, 8), (5, 6, 0, 8)]


def test_an_l_shape_splits_where_the_runs_change() -> None:
    occ = np.array([[1, 0], [1, 0], [1, 1]], dtype=np.bool_)
    assert merge_rectangles(occ) == [(0, 2, 0, 1), (2, 3, 0, 2)]


@settings(max_examples=60, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 12), st.integers(1, 12))))
def test_rectangles_tile_the_occupied_cells_exactly(occ: npt.NDArray[np.bool_]) -> None:
    cover = np.zeros(occ.shape, dtype=np.int64)
    for r0, r1, c0, c1 in merge_rectangles(occ):
        assert 0 <= r0 < r1 <= occ.shape[0] and 0 <= c0 < c1 <= occ.shape[1]
        cover[r0:r1, c0:c1] += 1
    # Every occupied cell covered once, nothing else covered.
    assert np.array_equal(cover, occ.astype(np.int64))


def test_self_intersection_finds_crossing_and_touching_edges() -> None:
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    assert polygon_self_intersection(square) is None
    assert polygon_self_intersection([(0, 0), (1, 1), (1, 0), (0, 1)]) == (0, 2)  # bow tie
    # A vertex touching a non-adjacent edge: (1, 0) lies on edge 0.
    assert polygon_self_intersection([(0, 0), (2, 0), (2, 2), (1, 0), (0, 2)]) == (0, 2)
    # A concave but simple polygon passes.
    assert polygon_self_intersection([(0, 0), (2, 0), (2, 2), (1, 1), (0, 2)]) is None


def test_self_intersection_on_large_polygons_uses_the_same_rule() -> None:
    # 100-gon (vectorised path): a circle is simple; swapping two vertices makes it cross.
    angles = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    ring = [(float(np.cos(a)), float(np.sin(a))) for a in angles]
    assert polygon_self_intersection(ring) is None
    ring[10], ring[50] = ring[50], ring[10]
    assert polygon_self_intersection(ring) is not None


def test_area_and_point_tests() -> None:
    box = rectangle(0, 0, 2, 1)
    assert polygon_area(box.points) == 2.0  # counter-clockwise: positive
    assert point_in_obstacle(1.0, 0.5, box) and not point_in_obstacle(2.5, 0.5, box)
    wall = Obstacle("polyline", ((0.0, 0.0), (4.0, 0.0)), thickness_m=0.2)
    assert point_in_obstacle(2.0, 0.09, wall) and not point_in_obstacle(2.0, 0.11, wall)
    disc = Obstacle("circle", ((0.0, 0.0),), radius_m=1.0)
    assert point_in_obstacle(0.6, 0.6, disc) and not point_in_obstacle(0.8, 0.8, disc)
    obstacles = [box, wall, disc]
    assert first_obstacle_containing(1.5, 0.5, obstacles) == 0
    assert first_obstacle_containing(3.5, 0.05, obstacles) == 1
    assert first_obstacle_containing(-0.5, -0.5, obstacles) == 2
    assert first_obstacle_containing(3.0, 3.0, obstacles) is None
