"""The 3-D visibility-graph shortest path: over, around and under obstacles against hand-computed lengths, every
leg clear of the grown shapes by the shapes' own exact tests, None when there is no way."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
import pytest

from mavplan.core.scenario import scenario_from_dict
from mavplan.core.shapes import Prism
from mavplan.plan.visibility import shortest_path

MARGIN_M = 2.0
BASE = {
    "name": "vis",
    "origin": {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_amsl_m": 488.0},
    "vehicle": {"v_max_m_s": 20.0, "a_max_m_s2": [3.0, 3.0, 2.0]},
    "start": {"pos_m": [-100.0, 0.0, 10.0], "vel_m_s": [12.0, 0.0, 0.0]},
    "goal": {"pos_m": [100.0, 0.0, 10.0]},
    "planner": {"horizon_s": 20.0, "dt_s": 1.0, "safety_margin_m": MARGIN_M},
    "obstacles": [],
}


def scenario(obstacles: list[dict], **planner):  # noqa: ANN201 - a Scenario
    d = copy.deepcopy(BASE)
    d["obstacles"] = obstacles
    d["planner"].update(planner)
    return scenario_from_dict(d)


def wall(half_y_m: float, top_m: float) -> dict:
    """A 10 m thick wall across the straight line at x = 0 (grown: |x| <= 7, |y| <= half_y + 2, z <= top + 2)."""
    return {"min_m": [-5.0, -half_y_m, 0.0], "max_m": [5.0, half_y_m, top_m]}


def over_m(rise_m: float) -> float:
    """Start and goal 93 m from the grown wall's faces, climbing ``rise_m`` to its roof, 14 m across it."""
    return 2 * math.hypot(93.0, rise_m) + 14.0


def grown_shapes(s) -> list[Prism]:  # noqa: ANN001 - every obstacle grown by the margin, built from the shapes
    boxes = [Prism.from_box(np.subtract(b.min_m, MARGIN_M), np.add(b.max_m, MARGIN_M)) for b in s.obstacles]
    return boxes + [p.inflated(MARGIN_M) for solid in s.solids for p in solid.pieces]


def assert_clear(s, path) -> None:  # noqa: ANN001
    pts = path.points_m
    assert np.allclose(pts[0], s.start_pos_m) and np.allclose(pts[-1], s.goal_pos_m)
    assert path.length_m == pytest.approx(float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    for a, b in zip(pts[:-1], pts[1:]):
        for shape in grown_shapes(s):
            assert not shape.segment_intersects(a, b), (a, b, shape)
    for solid in s.solids:  # and the real shapes (a cylinder's circle)
        for a, b in zip(pts[:-1], pts[1:]):
            assert not solid.segment_intersects(a, b)


def test_no_obstacles_is_the_straight_line() -> None:
    path = shortest_path(scenario([]))
    assert path.length_m == pytest.approx(200.0) and path.bends == 0 and path.error_bound_m == 0.0


def test_a_low_wide_wall_is_flown_over() -> None:
    s = scenario([wall(200.0, 18.0)])
    path = shortest_path(s)
    assert_clear(s, path)
    assert over_m(10.0) - 1e-6 <= path.length_m <= over_m(10.0) + path.error_bound_m
    assert path.graph_length_m >= path.length_m
    assert path.length_m == pytest.approx(over_m(10.0), abs=0.005)  # the bends slid along the roof edges (to y = 0)
    assert np.max(path.points_m[:, 2]) == pytest.approx(20.0, abs=0.01)


def test_a_tall_wall_is_flown_around_at_the_start_height_exactly() -> None:
    s = scenario([wall(30.0, 200.0)])
    path = shortest_path(s)
    assert_clear(s, path)
    around = 2 * math.hypot(93.0, 32.0) + 14.0
    assert path.length_m == pytest.approx(around, abs=0.01)  # corners at the start height are nodes
    assert np.allclose(path.points_m[:, 2], 10.0) and path.bends == 2


def test_a_ceiling_below_the_walls_top_sends_the_path_around() -> None:
    low = wall(30.0, 18.0)
    free = shortest_path(scenario([low]))
    assert free.length_m == pytest.approx(over_m(10.0), abs=0.005)  # over: 201.1 m < around 210.7 m
    s = scenario([low], ceiling_z_m=15.0)
    capped = shortest_path(s)
    assert_clear(s, capped)
    assert capped.length_m == pytest.approx(2 * math.hypot(93.0, 32.0) + 14.0, abs=0.01)
    assert np.max(capped.points_m[:, 2]) <= 15.0


def test_a_raised_slab_is_flown_under_without_a_floor() -> None:
    slab = {"min_m": [-5.0, -200.0, 20.0], "max_m": [5.0, 200.0, 200.0]}
    s = scenario([slab], floor_z_m="none")
    s = replace(s, start_pos_m=(-100.0, 0.0, 20.0), goal_pos_m=(100.0, 0.0, 20.0))
    path = shortest_path(s)
    assert_clear(s, path)
    assert path.length_m == pytest.approx(over_m(2.0), abs=0.005)
    assert np.min(path.points_m[:, 2]) == pytest.approx(18.0, abs=0.01)


def around_circle_m(radius_m: float, dist_m: float = 100.0) -> float:
    """Start and goal ``dist_m`` either side of a circle's centre: two tangents and the arc between them."""
    return 2 * math.sqrt(dist_m ** 2 - radius_m ** 2) + radius_m * (math.pi - 2 * math.acos(radius_m / dist_m))


def test_a_tower_is_passed_between_its_inscribed_and_circumscribed_circles() -> None:
    s = scenario([{"center_m": [0.0, 0.0], "radius_m": 10.0, "z_min_m": 0.0, "z_max_m": 100.0}])
    path = shortest_path(s)
    assert_clear(s, path)
    apothem = 10.0 + MARGIN_M  # the grown 16-gon holds the circle of its apothem and sits in its corners' one
    assert around_circle_m(apothem) < path.length_m < around_circle_m(apothem / math.cos(math.pi / 16))
    assert np.allclose(path.points_m[:, 2], 10.0)


def test_a_towers_own_margin_is_the_one_avoided() -> None:
    tower = {"center_m": [0.0, 0.0], "radius_m": 10.0, "z_min_m": 0.0, "z_max_m": 100.0, "margin_m": 6.0}
    path = shortest_path(scenario([tower]))
    for piece in scenario([tower]).solids[0].pieces:  # grown by its own 6 m, not the scenario's 2 m
        for a, b in zip(path.points_m[:-1], path.points_m[1:]):
            assert not piece.inflated(6.0).segment_intersects(a, b)
    assert around_circle_m(16.0) < path.length_m < around_circle_m(16.0 / math.cos(math.pi / 16))


def test_every_leg_misses_every_grown_shape_in_a_mixed_block() -> None:
    obstacles = [
        {"polygon_m": [[-40, -30], [-10, -30], [-10, 30], [-20, 30], [-20, -20], [-30, -20], [-30, 30],
                       [-40, 30]], "z_min_m": 0.0, "z_max_m": 35.0},  # a U
        {"center_m": [20.0, 3.0], "radius_m": 8.0, "z_min_m": 0.0, "z_max_m": 60.0},
        {"min_m": [45.0, -25.0, 0.0], "max_m": [60.0, 8.0, 14.0]},
        {"polygon_m": [[-80, 5], [-60, -10], [-55, 20]], "z_min_m": 4.0, "z_max_m": 25.0},
    ]
    s = scenario(obstacles, ceiling_z_m=30.0)
    path = shortest_path(s)
    assert path is not None and path.bends >= 1
    assert_clear(s, path)
    assert path.length_m > 200.0


def test_a_walled_in_goal_has_no_path() -> None:
    walls = [{"min_m": [60.0, -40.0, 0.0], "max_m": [70.0, 40.0, 100.0]},
             {"min_m": [130.0, -40.0, 0.0], "max_m": [140.0, 40.0, 100.0]},
             {"min_m": [60.0, -40.0, 0.0], "max_m": [140.0, -30.0, 100.0]},
             {"min_m": [60.0, 30.0, 0.0], "max_m": [140.0, 40.0, 100.0]}]
    assert shortest_path(scenario(walls, ceiling_z_m=50.0)) is None
    assert shortest_path(scenario(walls)) is not None  # without the ceiling: over the walls


def test_a_start_inside_a_grown_obstacle_has_no_path() -> None:
    s = scenario([wall(30.0, 200.0)])
    assert shortest_path(replace(s, start_pos_m=(-6.0, 0.0, 10.0))) is None


def test_too_many_nodes_coarsen_the_spacing_and_the_bound_says_so() -> None:
    s = scenario([wall(200.0, 18.0)])
    fine, coarse = shortest_path(s, spacing_m=2.0), shortest_path(s, spacing_m=2.0, max_nodes=10)
    assert coarse.spacing_m > fine.spacing_m == 2.0 and coarse.nodes <= 10
    assert_clear(s, coarse)
    for path in (fine, coarse):  # not monotone in the spacing (where the nodes fall decides), both within bound
        assert over_m(10.0) - 1e-6 <= path.length_m <= over_m(10.0) + path.error_bound_m


def test_past_its_deadline_the_path_search_stops_and_the_receding_route_is_the_straight_line() -> None:
    import time

    from mavplan.plan.horizon import route

    s = scenario([wall(30.0, 200.0)])
    with pytest.raises(TimeoutError):
        shortest_path(s, deadline=time.monotonic() - 1.0)
    guide = route(s, deadline=time.monotonic() - 1.0)
    np.testing.assert_allclose(guide.points_m, np.vstack([s.start_pos_m, s.goal_pos_m]))
    assert shortest_path(s, deadline=time.monotonic() + 60.0).bends > 0   # in time: round the wall
