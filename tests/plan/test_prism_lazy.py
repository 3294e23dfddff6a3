"""Lazy obstacle generation (``mavplan.plan.prism_lazy``): each solve over a subset bounds the full problem, and
the loop ends on the full MILP's optimum; checked against HiGHS's MILP over every piece (the known answer)."""

from __future__ import annotations

import copy
import math
import time

import numpy as np
import pytest

from mavplan.core.scenario import scenario_from_dict
from mavplan.plan import boxes, prism_lazy, verify
from mavplan.plan.prism_bounds import box_plan
from mavplan.plan.solve import plan


def _rotated(cx: float, cy: float, w: float, h: float, deg: float) -> list[list[float]]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [[cx + c * x - s * y, cy + s * x + c * y] for x, y in
            ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))]


ROTATED = {
    "name": "rotated",
    "origin": {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_amsl_m": 488.0},
    "vehicle": {"v_max_m_s": 20.0, "a_max_m_s2": [3.0, 3.0, 2.0]},
    "start": {"pos_m": [0.0, 0.0, 10.0], "vel_m_s": [12.0, 0.0, 0.0]},
    "goal": {"pos_m": [130.0, 0.0, 10.0]},
    "planner": {"horizon_s": 13.0, "dt_s": 1.0, "safety_margin_m": 5.0, "ceiling_z_m": 50.0},
    "obstacles": [
        {"name": "diamond", "polygon_m": _rotated(40.0, 2.0, 12.0, 12.0, 45.0), "z_min_m": 0.0, "z_max_m": 35.0},
        {"name": "slab", "polygon_m": _rotated(85.0, -3.0, 24.0, 5.0, 60.0), "z_min_m": 0.0, "z_max_m": 30.0},
        {"name": "mast", "center_m": [62.0, 14.0], "radius_m": 4.0, "z_min_m": 0.0, "z_max_m": 45.0},
        {"name": "aside", "polygon_m": _rotated(60.0, -40.0, 10.0, 10.0, 20.0), "z_min_m": 0.0, "z_max_m": 30.0},
    ],
}


def _full_optimum(s) -> float:  # noqa: ANN001 - a Scenario
    """HiGHS's MILP over every piece (the same rows), solved to optimality: the step-wise optimum."""
    grown = prism_lazy.Grown.of(s)
    sub = prism_lazy.subset_model(s, grown, set(range(len(grown.keys))), boxes.reachability_check(s),
                                  prism_lazy.Rules(), 0.0)
    res = boxes.run_highs(sub.model, 120.0)
    assert res.status == "optimal"
    return res.objective


@pytest.fixture(scope="module")
def rotated():  # noqa: ANN201
    s = scenario_from_dict(copy.deepcopy(ROTATED))
    return s, _full_optimum(s)


def _lazy(s, best=None, lower: float = 0.0, limit_s: float = 60.0):  # noqa: ANN001, ANN202
    return prism_lazy.lazy_solve(s, boxes.reachability_check(s), prism_lazy.Grown.of(s), set(), best, lower,
                                 time.monotonic() + limit_s, boxes.Progress(True), 100_000)


@pytest.mark.parametrize("window", [prism_lazy.STEP_WINDOW, None, 0])
def test_the_lazy_bound_equals_the_full_milps_optimum_and_its_plan_is_verified(rotated, window,  # noqa: ANN001
                                                                               monkeypatch) -> None:
    monkeypatch.setattr(prism_lazy, "STEP_WINDOW", window)  # pieces at a few steps, at all, or at the entered ones
    s, opt = rotated
    out = _lazy(s)
    assert out.plan is not None and out.rule_rounds == 0  # no between-step rule: the step-wise optimum is safe
    verify.check(s, out.plan)
    assert out.bound == pytest.approx(opt, rel=2e-4)
    assert out.plan.objective == pytest.approx(opt, rel=2e-4)
    assert out.bound <= out.plan.objective * (1 + 1e-9)
    assert 1 <= out.chosen < len(prism_lazy.Grown.of(s).keys)  # it left some obstacle out ('aside', far off)


def test_with_a_first_plan_the_bound_never_exceeds_it_nor_the_optimum(rotated) -> None:  # noqa: ANN001
    s, opt = rotated
    first = box_plan(s, 30.0)
    assert first is not None
    verify.check(s, first)
    out = _lazy(s, best=first)
    assert out.plan is not None and out.plan.objective <= first.objective * (1 + 1e-9)
    verify.check(s, out.plan)
    assert out.bound <= opt * (1 + 2e-4) and out.bound <= first.objective * (1 + 1e-9)
    assert out.plan.objective == pytest.approx(opt, rel=2e-4)


def test_a_bound_stopped_by_the_time_limit_is_still_below_the_optimum(rotated) -> None:  # noqa: ANN001
    s, opt = rotated
    for limit_s in (0.05, 0.3, 1.0):
        out = _lazy(s, limit_s=limit_s)
        assert out.bound <= opt * (1 + 2e-4)
        if out.plan is not None:
            verify.check(s, out.plan)
            assert out.bound <= out.plan.objective * (1 + 1e-9)


def test_plan_proves_the_rotated_scenario_optimal_by_lazy_generation(rotated) -> None:  # noqa: ANN001
    s, opt = rotated
    info: dict = {}
    traj = plan(s, time_limit_s=60, quiet=True, stats=info.update)
    verify.check(s, traj)
    assert traj.status == "optimal" and traj.mip_gap <= 1e-4
    assert traj.objective == pytest.approx(opt, rel=2e-4)
    assert info["obstacle_rounds"] >= 1 and info["obstacles_chosen"] <= info["obstacles"]


def test_cost_bounds_hold_every_plan_that_costs_that_little(rotated) -> None:  # noqa: ANN001
    s, _ = rotated
    first = box_plan(s, 30.0)
    sb = prism_lazy.cost_bounds(s, first.objective)
    assert np.all(sb.pos_lo_m - 1e-9 <= first.pos_m) and np.all(first.pos_m <= sb.pos_hi_m + 1e-9)
    assert np.all(sb.vel_lo_m_s - 1e-9 <= first.vel_m_s) and np.all(first.vel_m_s <= sb.vel_hi_m_s + 1e-9)
    tight = prism_lazy.cost_bounds(s, 0.5 * first.objective)  # half the cost: strictly inside, narrower
    assert np.all(tight.pos_hi_m - tight.pos_lo_m <= sb.pos_hi_m - sb.pos_lo_m + 1e-9)


def test_a_city_is_proven_optimal_when_the_lazy_loop_finishes() -> None:
    from bench.world import make_city  # the bench's generator: a city of polygons, cylinders and boxes

    data = make_city(20, 1000.0, 3)
    data["planner"]["horizon_s"] = 60.0
    s = scenario_from_dict(data)
    info: dict = {}
    traj = plan(s, time_limit_s=60, quiet=True, stats=info.update)
    verify.check(s, traj)
    assert traj.status == "optimal", (traj.mip_gap, info.get("lazy_end"))


def test_the_staircase_inside_a_rotated_piece_covers_more_than_one_centred_box(rotated) -> None:  # noqa: ANN001
    from shapely.geometry import Polygon, box as shapely_box
    from shapely.ops import unary_union

    from mavplan.plan import prism_bounds

    s, opt = rotated
    d = s.planner.safety_margin_m
    diamond = s.solids[0].pieces[0]  # at 45°: the centred box is half of it
    grown = Polygon(diamond.xy_m).buffer(d, join_style="mitre", mitre_limit=1e3)
    stairs = prism_bounds._strip_boxes(diamond, d)
    centred = prism_bounds._inner_box(diamond, d)
    feet = [shapely_box(*(np.array(b.min_m[:2]) - b.margin_m), *(np.array(b.max_m[:2]) + b.margin_m))
            for b in stairs]
    assert all(grown.buffer(1e-6).contains(f) for f in feet)  # grown by their own margin: inside the grown piece
    c = centred.inflated(centred.margin_m)
    assert unary_union(feet).area > 1.3 * shapely_box(c.min_m[0], c.min_m[1], c.max_m[0], c.max_m[1]).area
    assert prism_bounds.lower_bound(s, 30.0) <= opt * (1 + 2e-4)  # still a bound
