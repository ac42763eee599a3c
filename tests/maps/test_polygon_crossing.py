"""The sweep-line self-intersection test of map validation (core.maps.validate).

It must give the same answer as the pair-by-pair rule of
:func:`core.maps.geometry.polygon_self_intersection` (whether a polygon conflicts; the pair
reported may differ) and stay fast on polygons of 10 000 vertices, which the console
validates on its event loop at every map edit.
"""

from __future__ import annotations

import math
import random
import time

import pytest

from core.maps import Bounds, Map, Obstacle, validate_map
from core.maps.geometry import polygon_self_intersection
from core.maps.validate import _edges_conflict, polygon_crossing

Points = list[tuple[float, float]]


def _star(n_vertices: int, r_in_m: float = 0.5, r_out_m: float = 1.0) -> Points:
    """Spikes: even vertices on the outer circle, odd ones on the inner."""
    out = []
    for k in range(n_vertices):
        r = r_out_m if k % 2 == 0 else r_in_m
        a = 2.0 * math.pi * k / n_vertices
        out.append((r * math.cos(a), r * math.sin(a)))
    return out


def _comb(teeth: int) -> Points:
    """Teeth 1 m wide and 10 m tall, 1 m apart, on a 1 m thick spine (integer corners)."""
    out: Points = []
    for t in range(teeth):
        x = 2.0 * t
        out += [(x, 0.0), (x, 10.0), (x + 1.0, 10.0), (x + 1.0, 0.0)]
    return [*out, (2.0 * teeth - 1.0, -1.0), (0.0, -1.0)]


def _really_conflict(points: Points, pair: tuple[int, int]) -> bool:
    return _edges_conflict([(float(x), float(y)) for x, y in points], *pair)


def _random_polygon(rng: random.Random) -> Points:
    """Small polygons on a coarse integer grid: many collinear, touching and repeated
    points. Half are star-shaped around a centre (mostly simple), some with a vertex then
    moved onto another vertex or edge."""
    n = rng.randint(4, 14)
    g = rng.choice([2, 3, 4, 6, 10, 1000])
    if rng.random() < 0.4:
        return [(float(rng.randint(0, g)), float(rng.randint(0, g))) for _ in range(n)]
    cx, cy = g / 2 + 0.5 * rng.random(), g / 2 + 0.5 * rng.random()
    pts = sorted(
        {(float(rng.randint(0, g)), float(rng.randint(0, g))) for _ in range(n)},
        key=lambda p: math.atan2(p[1] - cy, p[0] - cx),
    )
    if len(pts) >= 4 and rng.random() < 0.5:
        i, j = rng.randrange(len(pts)), rng.randrange(len(pts))
        (ax, ay), (bx, by) = pts[j], pts[(j + 1) % len(pts)]
        t = rng.choice([0.0, 0.25, 0.5, 1.0])
        pts[i] = (ax + t * (bx - ax), ay + t * (by - ay))
    return pts


def test_the_sweep_agrees_with_the_pair_by_pair_rule() -> None:
    rng = random.Random(20261218)
    seen = {"simple": 0, "conflicting": 0}
    for _ in range(4000):
        pts = _random_polygon(rng)
        if len(pts) < 4:
            continue
        reference = polygon_self_intersection(pts)
        found = polygon_crossing(pts, brute_force_max_vertices=3)  # always the sweep
        assert (found is None) == (reference is None), (pts, reference, found)
        if found is not None:
            assert _really_conflict(pts, found), (pts, found)
        seen["simple" if found is None else "conflicting"] += 1
    assert min(seen.values()) > 1000  # both answers were exercised


def test_small_polygons_report_the_same_pair_as_before() -> None:
    bow_tie = [(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)]
    assert polygon_crossing(bow_tie) == polygon_self_intersection(bow_tie) == (0, 2)


@pytest.mark.parametrize("where", [0, 1, 2500, 4999, 9997, 9998])
def test_a_crossing_anywhere_in_a_10000_vertex_star_is_found(where: int) -> None:
    star = _star(10_000)
    assert polygon_crossing(star) is None
    # An outer vertex pulled four spikes along: its edges cut the spikes between.
    k = where - where % 2
    bent = list(star)
    bent[k] = star[(k + 8) % len(star)]
    bent[k] = (0.999 * bent[k][0], 0.999 * bent[k][1])  # not a repeated vertex
    pair = polygon_crossing(bent)
    assert pair is not None and _really_conflict(bent, pair)


def test_the_bent_star_is_a_real_crossing_by_the_old_rule() -> None:
    star = _star(200)
    bent = list(star)
    bent[100] = (0.999 * star[108][0], 0.999 * star[108][1])
    assert polygon_self_intersection(bent) is not None
    assert polygon_crossing(bent) is not None


@pytest.mark.parametrize("tooth", [0, 1, 1200, 2497])
def test_a_touch_anywhere_in_a_10000_vertex_comb_is_found(tooth: int) -> None:
    comb = _comb(2_500)
    assert len(comb) == 10_002 and polygon_crossing(comb) is None
    # The tooth's top right corner moved onto the next tooth's left side: a touch, exact.
    touching = list(comb)
    touching[4 * tooth + 2] = (2.0 * tooth + 2.0, 5.0)
    pair = polygon_crossing(touching)
    assert pair is not None and _really_conflict(touching, pair)


def test_a_10000_vertex_polygon_validates_quickly() -> None:
    star = _star(10_000, r_in_m=4.0, r_out_m=9.0)
    m = Map(
        "spiky", Bounds(-10.0, -10.0, 10.0, 10.0), obstacles=(Obstacle("polygon", tuple(star)),)
    )
    start_s = time.perf_counter()
    assert validate_map(m) == []
    elapsed_s = time.perf_counter() - start_s
    # A benchmark print, not a timed assertion (the pair-by-pair test took ~15-50 s here).
    print(f"validate_map, one 10 000-vertex star: {elapsed_s:.3f} s")
    crossed = list(star)
    crossed[5000] = (0.999 * star[5008][0], 0.999 * star[5008][1])
    problems = validate_map(
        Map("spiky", m.bounds, obstacles=(Obstacle("polygon", tuple(crossed)),))
    )
    assert len(problems) == 1 and "polygon is self-intersecting" in problems[0], problems
