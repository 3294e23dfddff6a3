"""Planning around polygons and cylinders: the MILP over half-spaces, checked independently with shapely."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from mavplan.core.scenario import scenario_from_dict
from mavplan.errors import InputError
from mavplan.plan import prism_bounds, prisms, verify
from mavplan.plan.solve import plan

BASE = {
    "name": "u-and-mast",
    "origin": {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_amsl_m": 488.0},
    "vehicle": {"v_max_m_s": 20.0, "a_max_m_s2": [3.0, 3.0, 2.0]},
    "start": {"pos_m": [-40.0, 15.0, 10.0], "vel_m_s": [12.0, 0.0, 0.0]},
    "goal": {"pos_m": [110.0, 15.0, 10.0]},
    "planner": {"horizon_s": 14.0, "dt_s": 1.0, "safety_margin_m": 2.0, "ceiling_z_m": 50.0},
    "obstacles": [
        {"name": "U", "polygon_m": [[0, -10], [30, -10], [30, 40], [20, 40], [20, 0], [10, 0], [10, 40], [0, 40]],
         "z_min_m": 0.0, "z_max_m": 35.0},
        {"name": "mast", "center_m": [70.0, 15.0], "radius_m": 8.0, "z_min_m": 0.0, "z_max_m": 60.0},
    ],
}


@pytest.mark.slow
def test_path_around_a_u_shaped_building_and_a_mast_misses_the_real_shapes() -> None:
    s = scenario_from_dict(copy.deepcopy(BASE))
    info: dict = {}
    traj = plan(s, time_limit_s=60, quiet=True, stats=info.update)
    assert traj.arrival_step == 14
    assert info["lazy_rounds"] >= 1  # at dt 1 s the first optimum cut a corner between two steps
    # optimal only under the common-face rule it added, which the user did not ask for: the gap is to the bound
    # proved without it, and the status says so
    assert 0.0 < traj.mip_gap < 1.0 and traj.status == "feasible"
    verify.check(s, traj)
    u, mast = s.solids
    pos = traj.pos_m
    assert np.all((pos[:, 2] > 0) & (pos[:, 2] < 35))  # at the building's heights: only the footprint decides
    for k in range(len(pos) - 1):  # independent of mavplan's geometry: shapely on the straight legs
        leg = LineString([pos[k, :2], pos[k + 1, :2]])
        assert leg.intersection(u.footprint).length < 1e-6, k
        assert leg.distance(Point(mast.center_m)) >= mast.radius_m - 1e-6, k
        t = np.linspace(0, 1, 101)[:, None]  # and the flown arc between the steps
        arc = pos[k] + traj.vel_m_s[k] * t + 0.5 * traj.acc_m_s2[k] * t * t
        assert not any(u.footprint.contains(Point(x, y)) for x, y in arc[:, :2]), k
        assert np.min(np.hypot(*(arc[:, :2] - mast.center_m).T)) >= mast.radius_m - 1e-6, k


@pytest.mark.parametrize("milp_only", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_a_box_given_as_a_polygon_has_the_same_optimum_as_the_box(milp_only, monkeypatch) -> None:  # noqa: ANN001
    if milp_only:  # no first plan and no bound from the box search: HiGHS's MILP over the half-spaces alone
        monkeypatch.setattr(prisms, "box_plan", lambda *a: None)
        monkeypatch.setattr(prisms, "lower_bound", lambda *a: 0.0)
    box = {"min_m": [10.0, 0.0, 0.0], "max_m": [30.0, 30.0, 40.0]}
    d = copy.deepcopy(BASE)
    d["planner"].update(horizon_s=10.0, dt_s=0.5)
    d["goal"]["pos_m"] = [80.0, 15.0, 10.0]
    d["obstacles"] = [box]
    as_box = plan(scenario_from_dict(copy.deepcopy(d)), time_limit_s=60, quiet=True)
    d["obstacles"] = [{"polygon_m": [[10, 0], [30, 0], [30, 30], [10, 30]], "z_min_m": 0.0, "z_max_m": 40.0}]
    as_poly = plan(scenario_from_dict(d), time_limit_s=60, quiet=True)
    assert as_box.status == as_poly.status == "optimal"
    assert as_poly.objective == pytest.approx(as_box.objective, rel=2e-4)


MAST_BESIDE = {"name": "mast", "center_m": [50.0, 30.0], "radius_m": 8.0, "z_min_m": 0.0, "z_max_m": 60.0}
"""A mast whose axis is 15 m beside the straight path (y = 15 m)."""


@pytest.mark.parametrize("milp_only", [False, True])
def test_a_solid_s_own_bigger_margin_is_kept_by_every_planner_path(milp_only, monkeypatch) -> None:  # noqa: ANN001
    """With the planner's 2 m the mast is passed 15 m from its axis; with its own margin_m 9 m every step keeps
    17 m (the 16-gon grown by 9 m holds that disc), by the first plan, the bound and the MILP alike."""
    if milp_only:
        monkeypatch.setattr(prisms, "box_plan", lambda *a: None)
        monkeypatch.setattr(prisms, "lower_bound", lambda *a: 0.0)
    d = copy.deepcopy(BASE)
    d["obstacles"] = [dict(MAST_BESIDE)]
    plain_s = scenario_from_dict(copy.deepcopy(d))
    plain = plan(plain_s, time_limit_s=60, quiet=True)
    d["obstacles"][0]["margin_m"] = 9.0
    s = scenario_from_dict(d)
    assert s.solid_margin_of(0) == 9.0 and plain_s.solid_margin_of(0) == 2.0
    traj = plan(s, time_limit_s=60, quiet=True)

    def axis_m(t):  # noqa: ANN001, ANN202 - the steps' horizontal distances to the mast's axis
        return np.hypot(t.pos_m[:, 0] - 50.0, t.pos_m[:, 1] - 30.0)

    assert np.min(axis_m(plain)) < 16.0 and np.min(axis_m(traj)) >= 17.0 - 1e-4
    assert traj.objective > plain.objective and traj.status == "optimal"
    verify.check(s, traj)
    assert any("inside obstacle 0 'mast' grown by the margin" in p for p in verify.verify(s, plain).problems)
    if not milp_only:
        first = prism_bounds.box_plan(s, 10.0)
        assert first is not None and np.min(axis_m(first)) >= 17.0 - 1e-4
        assert prism_bounds.lower_bound(plain_s, 10.0) < prism_bounds.lower_bound(s, 10.0) <= traj.objective + 1e-6


def test_a_mast_on_the_start_is_refused_before_solving() -> None:
    d = copy.deepcopy(BASE)
    d["obstacles"].append({"center_m": [-41.0, 15.0], "radius_m": 0.5, "z_max_m": 20.0, "name": "pole"})
    with pytest.raises(InputError, match=r"start.pos_m \[-40.0, 15.0, 10.0\] is inside obstacles\[2\] 'pole'"):
        scenario_from_dict(d)


@pytest.mark.slow
def test_first_plan_is_safe_and_the_bounds_bracket_the_plan() -> None:
    s = scenario_from_dict(copy.deepcopy(BASE))
    first = prisms.box_plan(s, 30.0)
    assert first is not None
    verify.check(s, first)  # around the boxes that hold the pieces: safe for the real shapes
    lower = prisms.lower_bound(s, 30.0)
    best = plan(s, time_limit_s=60, quiet=True)
    assert 0.0 < lower <= best.objective * (1 + 1e-6) and best.objective <= first.objective * (1 + 1e-6)
    assert best.mip_gap <= (best.objective - lower) / best.objective + 1e-6  # the gap is to the best bound known
