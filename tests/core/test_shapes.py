"""Obstacle shapes: convex pieces, half-spaces, growth by the margin, exact segment/arc tests, bad geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from mavplan.core.geometry import arc_intersects_box, segment_intersects_box
from mavplan.core.scenario import Box
from mavplan.core.shapes import CYLINDER_SIDES, Prism, convex_pieces, cylinder, polygon_prism
from mavplan.errors import InputError

U_SHAPE = [(0, 0), (30, 0), (30, 30), (20, 30), (20, 10), (10, 10), (10, 30), (0, 30)]


def _union_check(poly: Polygon, rings: list) -> None:
    parts = [Polygon(r) for r in rings]
    for p in parts:
        assert p.is_valid and p.convex_hull.area - p.area < 1e-9
    union = shapely.union_all(parts)
    assert union.symmetric_difference(poly).area < 1e-9 * poly.area
    assert sum(p.area for p in parts) == pytest.approx(poly.area, rel=1e-12)  # no overlaps


def test_u_shaped_building_splits_into_convex_pieces_whose_union_is_it() -> None:
    u = polygon_prism(U_SHAPE, 0.0, 35.0, name="U")
    assert len(u.pieces) == 3  # the fewest convex pieces a U can have
    _union_check(u.footprint, [p.xy_m for p in u.pieces])


def test_polygon_with_a_courtyard_and_random_star_polygons() -> None:
    court = polygon_prism([(0, 0), (40, 0), (40, 40), (0, 40)], 0, 20, holes_m=[[(10, 10), (30, 10), (30, 30), (10, 30)]])
    _union_check(court.footprint, [p.xy_m for p in court.pieces])
    assert not court.contains(np.array([20.0, 20.0, 5.0]))[0] and court.contains(np.array([5.0, 20.0, 5.0]))[0]
    rng = np.random.default_rng(7)
    for _ in range(20):
        m = int(rng.integers(5, 25))
        ang = (np.arange(m) + rng.uniform(0, 0.8, m)) * 2 * np.pi / m  # star-shaped about 0: simple
        rad = rng.uniform(5, 50, m)
        poly = polygon_prism(np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]), 0, 10)
        _union_check(poly.footprint, convex_pieces(poly.footprint))


def test_a_box_prism_agrees_with_the_box_tests() -> None:
    box = Box((0.0, 0.0, 0.0), (10.0, 20.0, 5.0))
    prism = Prism.from_box(box.min_m, box.max_m)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-5, 25, (2000, 3))
    assert np.array_equal(prism.contains(pts), np.all((pts > 1e-6) & (pts < np.array([10, 20, 5]) - 1e-6), axis=1))
    hits = 0
    for _ in range(400):
        a, b = rng.uniform(-5, 25, 3), rng.uniform(-5, 25, 3)
        v, acc = rng.uniform(-10, 10, 3), rng.uniform(-4, 4, 3)
        seg = prism.segment_intersects(a, b)
        assert seg == segment_intersects_box(a, b, box)
        assert prism.arc_intersects(a, v, acc, 1.5) == arc_intersects_box(a, v, acc, 1.5, box)
        hits += seg
    assert 50 < hits < 350  # both outcomes were exercised


def test_growth_by_the_margin_covers_every_point_within_it() -> None:
    u = polygon_prism(U_SHAPE, 0.0, 35.0)
    d = 3.0
    grown = [p.inflated(d) for p in u.pieces]
    rng = np.random.default_rng(2)
    pts = np.column_stack([rng.uniform(-6, 36, 4000), rng.uniform(-6, 36, 4000), rng.uniform(-4, 39, 4000)])
    fp = u.footprint
    near = np.array([fp.distance(Point(x, y)) < d - 1e-3 and -d + 1e-3 < z < 35 + d - 1e-3 for x, y, z in pts])
    inside = np.any([g.contains(pts) for g in grown], axis=0)
    assert near.sum() > 500 and np.all(inside[near])
    lo, hi = grown[0].bounds_m
    assert np.all(np.asarray(grown[0].xy_m).min(axis=0) - d >= lo[:2] - 1e-9) and hi[2] == 38.0


def test_cylinder_is_a_circumscribed_polygon_and_its_checks_use_the_circle() -> None:
    r = 12.0
    c = cylinder((100.0, -50.0), r, 0.0, 60.0, name="mast")
    piece = c.pieces[0]
    assert len(piece.xy_m) == CYLINDER_SIDES
    corner = np.hypot(*(np.asarray(piece.xy_m) - [100.0, -50.0]).T)
    assert np.allclose(corner, r / math.cos(math.pi / CYLINDER_SIDES))
    _, off = piece.faces
    n, _ = piece.faces
    assert np.allclose(off[:-2] - n[:-2, :2] @ np.array([100.0, -50.0]), r)  # apothem = radius: the circle is never cut
    # a chord at 11.9 m from the axis cuts the circle; at 12.1 m it misses the circle but cuts the polygon
    a, b = np.array([60.0, -50 + 11.9, 10.0]), np.array([140.0, -50 + 11.9, 10.0])
    assert c.segment_intersects(a, b)
    a2, b2 = a + [0, 0.2, 0], b + [0, 0.2, 0]
    assert not c.segment_intersects(a2, b2) and not piece.segment_intersects(a2, b2)
    assert not c.segment_intersects(np.array([80.0, -50.0, 61.0]), np.array([120.0, -50.0, 61.0]))  # over the top


def test_cylinder_arc_test_matches_dense_sampling() -> None:
    c = cylinder((0.0, 0.0), 10.0, 0.0, 30.0)
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(300):
        p0 = rng.uniform(-25, 25, 3) * [1, 1, 0.0] + [0, 0, rng.uniform(-5, 35)]
        v0, acc = rng.uniform(-20, 20, 3), rng.uniform(-8, 8, 3)
        t = np.linspace(0, 2.0, 20001)[:, None]
        track = p0 + v0 * t + 0.5 * acc * t * t
        exact = c.arc_intersects(p0, v0, acc, 2.0)
        if np.any(c.contains(track, tol_m=1e-3)):  # a sample well inside: the arc enters
            assert exact
        if not np.any(c.contains(track, tol_m=-1e-3)):  # no sample even near: it does not
            assert not exact
        hits += exact
    assert 30 < hits < 270


@pytest.mark.parametrize("pts, z, message", [
    ([(0, 0), (10, 10), (10, 0), (0, 10)], (0, 10), "not simple: self-intersection near (5.00, 5.00)"),
    ([(0, 0), (1, 1)], (0, 10), "has 2 distinct points; a polygon needs at least 3"),
    ([(0, 0), (1, 1), (0, 0)], (0, 10), "has 2 distinct points"),
    ([(0, 0), (1, 1), (2, 2)], (0, 10), "no area"),
    ([(0, 0), (1, 0), (0, 1)], (5, 5), "zero or negative height"),
])
def test_bad_polygons_get_one_line_naming_the_feature(pts, z, message) -> None:  # noqa: ANN001
    with pytest.raises(InputError) as exc:
        polygon_prism(pts, *z, where="obstacles[3] 'Town hall'")
    text = str(exc.value)
    assert text.startswith("obstacles[3] 'Town hall': ") and message in text and "\n" not in text


def test_bad_cylinders() -> None:
    with pytest.raises(InputError, match="mast: radius_m must be > 0"):
        cylinder((0, 0), 0.0, 0, 10, where="mast")
    with pytest.raises(InputError, match="mast: zero or negative height"):
        cylinder((0, 0), 5.0, 10, 3, where="mast")
