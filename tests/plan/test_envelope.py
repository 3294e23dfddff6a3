"""Flyable: the planner keeps the fixed-wing envelope, is exact for the model it states (against HiGHS's MILP
of the same model), refuses a start outside the envelope, honours per-box margins, and calls optimal only what
is optimal without the between-step rule."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mavplan.core.scenario import load_scenario, scenario_from_dict
from mavplan.errors import EnvelopeError
from mavplan.plan import envelope as env
from mavplan.plan import model as milp
from mavplan.plan import search as branch
from mavplan.plan import verify
from mavplan.plan.solve import plan, reachability_check, run_highs

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def small(seed: int, **vehicle) -> dict:
    """A random small scenario (N = 16 at dt 0.5 s) with one box and the given envelope keys."""
    rng = np.random.default_rng(seed)
    d = load_scenario(MISSIONS / "paper-1.toml").to_dict()
    d["vehicle"].update(v_max_m_s=20.0, a_max_m_s2=[3.0, 3.0, 2.0], **vehicle)
    d["planner"].update(horizon_s=8.0, dt_s=0.5, safety_margin_m=1.0)
    heading = rng.uniform(-0.6, 0.6)
    speed = rng.uniform(13.0, 16.0)
    d["start"] = {"pos_m": [0.0, 0.0, 10.0], "vel_m_s": [speed * math.cos(heading), speed * math.sin(heading), 0.0]}
    d["goal"] = {"pos_m": [float(rng.uniform(70, 100)), float(rng.uniform(-30, 30)), float(rng.uniform(5, 15))]}
    c = rng.uniform([35, -10], [50, 10])
    d["obstacles"] = [{"min_m": [float(c[0]), float(c[1]) - 4, 0.0], "max_m": [float(c[0]) + 6, float(c[1]) + 4, 30.0]}]
    return d


FW = dict(airspeed_min_m_s=12.0, airspeed_max_m_s=18.0, climb_rate_max_m_s=2.0, sink_rate_max_m_s=2.0,
          bank_max_deg=25.0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_search_matches_highs_on_the_envelope_model(seed):
    # The same model (inner polygons, sector polygon of the minimum speed) solved by the search and by HiGHS's
    # MILP with sector binaries: the same optimum, and the plan keeps every envelope limit.
    s = scenario_from_dict(small(seed, **FW))
    ours = branch.search(s, reachability_check(s), 60.0)
    res = run_highs(milp.build(s, "mavplan", arrival_steps=reachability_check(s)), 60.0)
    assert ours.proven
    if ours.acc is None:
        assert res.status == "infeasible"
        return
    assert res.status == "optimal"
    assert ours.objective == pytest.approx(res.objective, rel=2e-4, abs=1e-6)


@pytest.mark.slow
def test_search_matches_highs_where_the_minimum_speed_binds():
    # The goal lies behind and to the left: a point mass would brake and reverse, the fixed wing must turn
    # at no less than 12 m/s.  The search branches on heading sectors; HiGHS's MILP has sector binaries.
    d = small(5, **FW)
    d.update(obstacles=[], goal={"pos_m": [-50.0, 105.0, 10.0]})
    d["planner"].update(horizon_s=15.0, dt_s=1.0)
    s = scenario_from_dict(d)
    steps = reachability_check(s)
    ours = branch.search(s, steps, 120.0)
    res = run_highs(milp.build(s, "mavplan", arrival_steps=steps), 120.0)
    assert ours.proven and res.status == "optimal"
    assert ours.objective == pytest.approx(res.objective, rel=2e-4, abs=1e-6)
    d["vehicle"] = {k: d["vehicle"][k] for k in ("v_max_m_s", "a_max_m_s2")}
    point_mass = branch.search(scenario_from_dict(d), steps, 60.0)
    assert point_mass.objective < ours.objective - 1.0  # the envelope binds here


@pytest.mark.slow
def test_paper_2_fw_is_proven_inside_the_envelope_and_costs_more_than_the_point_mass():
    d = load_scenario(MISSIONS / "paper-2-fw.toml").to_dict()  # its envelope without the along-track limit
    d["vehicle"] = {k: v for k, v in d["vehicle"].items() if k not in ("aircraft", "accel_max_m_s2", "decel_max_m_s2")}
    s = scenario_from_dict(d)
    traj = plan(s, time_limit_s=60, quiet=True)
    assert traj.status == "optimal" and verify.verify(s, traj).ok
    v, a = traj.vel_m_s, traj.acc_m_s2
    h = np.hypot(v[:, 0], v[:, 1])
    veh = s.vehicle
    assert h.min() >= veh.airspeed_min_m_s - 1e-6 and h.max() <= veh.airspeed_max_m_s + 1e-6
    assert v[:, 2].max() <= veh.climb_rate_max_m_s + 1e-6 and v[:, 2].min() >= -veh.sink_rate_max_m_s - 1e-6
    assert np.hypot(a[:, 0], a[:, 1]).max() <= veh.turn_accel_max_m_s2 + 1e-6
    assert traj.objective >= 106.1360 - 1e-3  # the point-mass optimum is a relaxation of this problem
    k = traj.arrival_step  # the state at the goal lies in the envelope too
    assert veh.airspeed_min_m_s - 1e-6 <= h[k] <= veh.airspeed_max_m_s + 1e-6


def test_a_slow_plan_breaks_the_envelope_in_verify():
    s = scenario_from_dict(small(1, **FW))
    slow = np.zeros((s.planner.n_steps + 1, 3))
    slow[:, 0] = 10.0
    probs = verify.envelope_problems(s, slow, np.zeros((s.planner.n_steps, 3)))
    assert probs and "airspeed_min_m_s" in probs[0]


def test_start_outside_the_envelope_is_refused_before_solving():
    d = small(1, **FW)
    d["start"]["vel_m_s"] = [8.0, 0.0, 0.0]
    with pytest.raises(EnvelopeError, match="airspeed_min_m_s"):
        plan(scenario_from_dict(d), time_limit_s=5, quiet=True)


def test_polygons_are_inner_and_the_sector_polygon_keeps_the_minimum_speed():
    s = scenario_from_dict(small(1, **FW))
    lim = env.limits(s)
    rng = np.random.default_rng(0)
    v = rng.uniform(-25, 25, size=(4000, 2))
    # a velocity the polygon rows accept (step 1 of a two-step profile; step 0 is the given start) is inside
    ok_v = np.array([not env.polygon_violations(lim, np.vstack([[0.0, 0.0], v[k]]), np.zeros((1, 2)))
                     for k in range(4000)])
    assert ok_v.sum() > 1000 and not ok_v.all()
    assert np.all(np.hypot(v[ok_v, 0], v[ok_v, 1]) <= lim.speed_max_xy_m_s + 1e-9)  # inside the circle
    near = np.hypot(v[:, 0], v[:, 1]) <= lim.speed_max_xy_m_s * math.cos(math.pi / env.POLYGON_SIDES)
    assert ok_v[near].all()  # and it gives away at most 1 - cos(pi/P) of the limit
    fast = env.speed_shortfall(lim, np.vstack([[0.0, 0.0], v]))[1:] <= 0
    assert np.all(np.hypot(v[fast, 0], v[fast, 1]) >= lim.speed_min_xy_m_s)  # outside the minimum-speed circle
    assert lim.sector_radius_m_s / math.cos(math.pi / env.SECTORS) / lim.speed_min_xy_m_s - 1 < 0.02


@pytest.mark.slow
def test_a_box_margin_of_its_own_is_kept_by_the_plan():
    s = load_scenario(MISSIONS / "paper-2.toml").with_margins({0: 6.0})
    traj = plan(s, time_limit_s=60, quiet=True)
    box = s.obstacles[0]
    lo, hi = np.asarray(box.min_m) - 6.0, np.asarray(box.max_m) + 6.0
    inside = np.all((traj.pos_m > lo + 1e-4) & (traj.pos_m < hi - 1e-4), axis=1)
    assert not inside.any() and verify.verify(s, traj).ok


@pytest.mark.slow
def test_optimal_only_without_the_between_step_rule():
    # At dt 2 s the common-face rule is added; the plan's gap is then measured to a bound proved without it,
    # and "optimal" only when that gap is closed.
    d = load_scenario(MISSIONS / "paper-1.toml").to_dict()
    d["planner"].update(horizon_s=20.0, dt_s=2.0, safety_margin_m=0.5)
    s = scenario_from_dict(d)
    st: dict = {}
    traj = plan(s, time_limit_s=60, quiet=True, stats=st.update)
    assert st["lazy_rounds"] > 0
    free = branch.search(s, reachability_check(s), 60.0)  # no rule: a relaxation of the safe problem
    assert free.proven
    want = max(0.0, (traj.objective - free.lower_bound) / traj.objective)
    assert traj.mip_gap >= want - 1e-9
    assert (traj.status == "optimal") == (traj.mip_gap <= 1e-4)
