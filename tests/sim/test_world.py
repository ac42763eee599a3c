"""Static geometry from maps: convex pieces, shapes per obstacle kind, boundary walls."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.maps.model import Obstacle, rectangle
from core.robots import RobotSpec
from core.sim.sonar import SonarRig
from core.sim.world import (
    OBSTACLE_CATEGORY,
    OBSTACLE_COLLISION_TYPE,
    build_static_shapes,
    convex_pieces,
    merge_boxes,
    polygon_area,
    triangulate,
)
from tests.sim.conftest import open_map

U_SHAPE = [(0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (2.0, 3.0), (2.0, 1.0), (1.0, 1.0), (1.0, 3.0)]
U_SHAPE.append((0.0, 3.0))


def _is_convex_ccw(points: list[tuple[float, float]]) -> bool:
    n = len(points)
    for i in range(n):
        (ax, ay), (bx, by), (cx, cy) = points[i], points[(i + 1) % n], points[(i + 2) % n]
        if (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) < -1e-12:
            return False
    return True


def test_convex_polygon_is_kept_whole_and_turned_counter_clockwise() -> None:
    clockwise = [(0.0, 0.0), (0.0, 1.0), (2.0, 1.0), (2.0, 0.0)]
    pieces = convex_pieces(clockwise)
    assert len(pieces) == 1
    assert polygon_area(pieces[0]) == pytest.approx(2.0)


def test_u_shape_splits_into_convex_pieces_of_the_same_area() -> None:
    pieces = convex_pieces(U_SHAPE)
    assert len(pieces) >= 3
    assert all(_is_convex_ccw(p) for p in pieces)
    assert sum(polygon_area(p) for p in pieces) == pytest.approx(polygon_area(U_SHAPE))


def test_triangulation_covers_the_polygon() -> None:
    triangles = triangulate(U_SHAPE)
    assert len(triangles) == len(U_SHAPE) - 2
    assert sum(polygon_area(t) for t in triangles) == pytest.approx(polygon_area(U_SHAPE))


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(0.3, 2.0), min_size=5, max_size=12),
)
def test_star_shaped_polygons_decompose_without_losing_area(radii: list[float]) -> None:
    n = len(radii)
    ring = [
        (r * math.cos(2 * math.pi * k / n), r * math.sin(2 * math.pi * k / n))
        for k, r in enumerate(radii)
    ]
    pieces = convex_pieces(ring)
    assert all(_is_convex_ccw(p) for p in pieces)
    assert sum(polygon_area(p) for p in pieces) == pytest.approx(polygon_area(ring), rel=1e-6)


def test_degenerate_polygons_give_no_shapes() -> None:
    assert convex_pieces([(0.0, 0.0), (1.0, 0.0)]) == []
    assert convex_pieces([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]) == []


def test_every_obstacle_kind_becomes_tagged_static_shapes() -> None:
    space = pymunk.Space()
    world = open_map(
        rectangle(1.0, 1.0, 2.0, 2.0),
        Obstacle("polygon", tuple(U_SHAPE)),
        Obstacle("polyline", ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0)), thickness_m=0.1),
        Obstacle("circle", ((5.0, 5.0),), radius_m=0.4),
    )
    shapes = build_static_shapes(space.static_body, world)
    polys = [s for s in shapes if isinstance(s, pymunk.Poly)]
    segments = [s for s in shapes if isinstance(s, pymunk.Segment)]
    circles = [s for s in shapes if isinstance(s, pymunk.Circle)]
    assert len(segments) == 2 and all(s.radius == pytest.approx(0.05) for s in segments)
    assert len(circles) == 1 and circles[0].offset == (5.0, 5.0)
    # one rectangle, >= 3 U pieces, 4 boundary boxes
    assert len(polys) >= 1 + 3 + 4
    assert all(s.collision_type == OBSTACLE_COLLISION_TYPE for s in shapes)
    assert all(s.filter.categories == OBSTACLE_CATEGORY for s in shapes)


def test_boundary_walls_only_when_asked() -> None:
    space = pymunk.Space()
    with_walls = build_static_shapes(space.static_body, open_map(walls=True))
    without = build_static_shapes(space.static_body, open_map(walls=False))
    assert len(with_walls) == 4
    assert without == []
    space.add(*with_walls)
    inside = space.point_query_nearest((0.0, 0.0), 0.0, pymunk.ShapeFilter())
    outside = space.point_query_nearest((10.5, 0.0), 0.0, pymunk.ShapeFilter())
    assert inside is None
    assert outside is not None


def test_raster_cells_merge_into_fewer_boxes_covering_the_same_cells() -> None:
    rng = np.random.default_rng(4)
    occupied = rng.random((30, 30)) < 0.35
    occupied[10, :] = True  # a full wall row and column, as in a bitmap
    occupied[:, 20] = True
    cells = [(j * 0.1, i * 0.1, (j + 1) * 0.1, (i + 1) * 0.1) for i, j in np.argwhere(occupied)]
    merged = merge_boxes(cells)
    assert len(merged) < 0.6 * len(cells)
    area = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in merged)
    assert area == pytest.approx(len(cells) * 0.01)
    # Every cell centre is covered, and every merged box is made of occupied cells only.
    for i in range(30):
        for j in range(30):
            cx, cy = (j + 0.5) * 0.1, (i + 0.5) * 0.1
            inside = any(x0 < cx < x1 and y0 < cy < y1 for x0, y0, x1, y1 in merged)
            assert inside == bool(occupied[i, j])


def test_merged_and_unmerged_worlds_read_the_same_sonar(p3at: RobotSpec) -> None:
    rng = np.random.default_rng(9)
    occupied = rng.random((80, 80)) < 0.08
    occupied[35:45, 35:45] = False
    cells = tuple(
        rectangle(-4 + j * 0.1, -4 + i * 0.1, -4 + (j + 1) * 0.1, -4 + (i + 1) * 0.1)
        for i, j in np.argwhere(occupied)
    )
    world = open_map(*cells, half_size_m=4.0)
    rigs = []
    for merge in (True, False):
        space = pymunk.Space()
        space.add(*build_static_shapes(space.static_body, world, merge=merge))
        rigs.append(SonarRig(space, p3at, 3))
    for heading in np.linspace(-3.0, 3.0, 12):
        merged, _, _ = rigs[0].measure(0.0, 0.0, float(heading))
        single, _, _ = rigs[1].measure(0.0, 0.0, float(heading))
        np.testing.assert_allclose(merged, single, atol=1e-9)


def test_a_comb_decomposes_into_its_teeth_and_spine() -> None:
    # 200 teeth on a spine: 802 vertices, many reflex corners. The merged triangles must
    # cover it exactly, convex, and not much more finely than its 201 natural pieces.
    ring = [(0.0, 0.0), (200.0, 0.0)]
    for k in range(199, -1, -1):
        ring += [(k + 1.0, 2.0), (k + 0.5, 2.0), (k + 0.5, 1.0), (k + 0.0, 1.0)]
    pieces = convex_pieces(ring)
    assert all(_is_convex_ccw(p) for p in pieces)
    assert sum(polygon_area(p) for p in pieces) == pytest.approx(polygon_area(ring), rel=1e-9)
    assert 201 <= len(pieces) <= 4 * 201
