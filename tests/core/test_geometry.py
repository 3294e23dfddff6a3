"""Exact box geometry, checked against dense sampling of the same segments and arcs."""

import numpy as np
import pytest

from mavplan.core.geometry import (
    arc_intersects_box,
    points_distance,
    points_inside,
    points_signed_distance,
    segment_distance,
    segment_intersects_box,
)
from mavplan.core.scenario import Box

BOX = Box((0.0, 0.0, 0.0), (1.0, 2.0, 3.0))


def test_segment_through_and_beside():
    assert segment_intersects_box([-1, 1, 1], [2, 1, 1], BOX)
    assert not segment_intersects_box([-1, 2.5, 1], [2, 2.5, 1], BOX)
    assert segment_distance([-1, 2.5, 1], [2, 2.5, 1], BOX) == pytest.approx(0.5)


def test_segment_grazing_a_face_is_not_inside():
    assert not segment_intersects_box([-1, 2.0, 1], [2, 2.0, 1], BOX)
    assert segment_distance([-1, 2.0, 1], [2, 2.0, 1], BOX) == pytest.approx(0.0)


def test_corner_cut_is_found_though_both_ends_are_outside():
    a, b = np.array([-0.5, 0.8, 1.0]), np.array([0.8, -0.5, 1.0])
    assert not points_inside(np.vstack([a, b]), BOX).any()
    assert segment_intersects_box(a, b, BOX)


def test_signed_distance_inside_is_depth():
    d = points_signed_distance(np.array([[0.5, 1.0, 1.5], [3.0, 1.0, 1.5]]), BOX)
    assert d[0] == pytest.approx(-0.5)
    assert d[1] == pytest.approx(2.0)


@pytest.mark.parametrize("seed", range(5))
def test_against_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    ts = np.linspace(0.0, 1.0, 20001)[:, None]
    for _ in range(60):
        a, b = rng.uniform(-2, 4, 3), rng.uniform(-2, 4, 3)
        pts = a + (b - a) * ts
        assert segment_distance(a, b, BOX) == pytest.approx(points_distance(pts, BOX).min(), abs=1e-3)
        assert segment_intersects_box(a, b, BOX) == bool(points_inside(pts, BOX, 0.0).any())
        v, acc = rng.uniform(-4, 4, 3), rng.uniform(-4, 4, 3)
        arc = a + v * ts + 0.5 * acc * ts**2
        assert arc_intersects_box(a, v, acc, 1.0, BOX) == bool(points_inside(arc, BOX).any())


def test_arc_bulging_into_box_while_chord_stays_clear():
    # The chord from p0 to p1 runs along y = -0.2 (outside); the arc bows up into the box and back.
    p0, v0, acc = np.array([0.2, -0.2, 1.0]), np.array([0.6, 2.0, 0.0]), np.array([0.0, -4.0, 0.0])
    p1 = p0 + v0 + 0.5 * acc
    assert not segment_intersects_box(p0, p1, BOX)
    assert arc_intersects_box(p0, v0, acc, 1.0, BOX)
