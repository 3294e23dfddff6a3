"""Flyable §7, the along-track limit's search: the speed profile it implies holds on every plan that keeps it,
the relaxed problem (the limit kept only as that profile) bounds every such plan from below, and the corridor
scan's plans keep the limit, the envelope and the boxes, with a gap to a bound that is never above them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mavplan.core.scenario import scenario_from_dict
from mavplan.core.turning import planned_turn_accel_m_s2
from mavplan.plan import corridor
from mavplan.plan import envelope as env
from mavplan.plan import model as milp
from mavplan.plan import search as branch
from mavplan.plan import verify
from mavplan.plan.solve import plan, reachability_check, run_highs
from plan.test_along import small_turn, turn, without_along


def random_along_plan(s, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """A random velocity sequence (N+1, 2) and accelerations (N, 2) from the start of ``s`` that keep the
    along-track limit exactly (both ends of every step) and |a_xy| within the per-axis box: each step draws an
    acceleration and halves it until it fits (within the planner's turn limit, ``planned_turn_accel_m_s2``)."""
    lim = env.limits(s)
    turn_m_s2 = planned_turn_accel_m_s2(s)
    n, dt = s.planner.n_steps, s.planner.dt_s
    lo, hi = -lim.along_decel_max_m_s2, lim.along_accel_max_m_s2
    v = [np.asarray(s.start_vel_m_s, float)[:2]]
    acc = []
    for _ in range(n):
        a = rng.uniform(-1.0, 1.0, 2) * lim.acc_max_m_s2[:2]
        if rng.random() < 0.5:  # brake as hard as allowed, often
            a = a - 3.0 * v[-1] / np.linalg.norm(v[-1])
        for _ in range(60):
            a = np.clip(a, -lim.acc_max_m_s2[:2], lim.acc_max_m_s2[:2])
            a = a * min(1.0, turn_m_s2 / max(float(np.linalg.norm(a)), 1e-12))
            w = v[-1] + dt * a
            ends = [float(x @ a / np.linalg.norm(x)) for x in (v[-1], w)]
            if min(ends) >= lo - 1e-12 and max(ends) <= hi + 1e-12:
                break
            a = 0.5 * a
        else:
            a = np.zeros(2)
        acc.append(a)
        v.append(v[-1] + dt * a)
    return np.array(v), np.array(acc)


@pytest.mark.parametrize("seed", range(6))
def test_the_speed_profile_and_the_heading_reach_hold_on_plans_that_keep_the_limit(seed):
    rng = np.random.default_rng(seed)
    s = scenario_from_dict(turn(seed, dt_s=float(rng.choice([0.15, 0.5, 1.0]))))
    lim = env.limits(s)
    assert lim.speed_floor_m_s is not None and lim.reach_rad is not None
    for _ in range(20):
        v, a = random_along_plan(s, rng)
        speed = np.hypot(v[:, 0], v[:, 1])
        if speed.min() < s.vehicle.airspeed_min_m_s:
            continue  # the profile is for plans inside the envelope
        assert np.all(speed >= np.minimum(lim.speed_floor_m_s, speed[0]) - 1e-9)
        assert np.all(speed >= lim.speed_floor_m_s - 1e-9)
        th = np.arctan2(v[:, 1], v[:, 0])
        off = np.abs((th - th[0] + math.pi) % (2 * math.pi) - math.pi)
        assert np.all(off <= lim.reach_rad + 1e-9)
        for k in range(1, len(v)):  # the step's sector candidates, with the reach, hold its heading
            assert env.sector_of(v[k]) in env.sector_candidates(lim, v[0], (), k)


def test_the_relaxed_problem_drops_the_along_rows_and_keeps_the_profile():
    s = scenario_from_dict(turn(3))
    lim, rel = env.limits(s), env.limits(env.relaxed(s))
    assert lim.along and not rel.along
    assert np.array_equal(lim.speed_floor_m_s, rel.speed_floor_m_s)
    assert env.limits(scenario_from_dict(without_along(turn(3)))).speed_floor_m_s is None


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 4])
def test_the_relaxed_bound_is_never_above_the_models_optimum_nor_a_corridor_plan(seed):
    # The same small scenarios as the sector search's test against HiGHS (N = 10): the relaxed problem's proved
    # optimum is a lower bound of the sector model's optimum (HiGHS's MILP), and of the corridor plan.
    d = small_turn(seed)
    s = scenario_from_dict(d)
    steps = reachability_check(s)
    relaxed = branch.search(env.relaxed(s), steps, 120.0)
    model = run_highs(milp.build(s, "mavplan", arrival_steps=steps), 120.0)
    assert relaxed.proven
    if model.status == "infeasible":
        return
    assert model.status == "optimal"
    assert relaxed.lower_bound <= model.objective * (1 + 1e-6) + 1e-6
    res = corridor.search(s, steps, 30.0)
    if res.acc is not None:
        assert corridor.along_ok(s, res.acc)
        assert relaxed.lower_bound <= res.objective * (1 + 1e-6) + 1e-6
        assert res.lower_bound <= res.objective + 1e-9
    assert res.lower_bound <= model.objective * (1 + 1e-6) + 1e-6  # the reported bound bounds the model too


@pytest.mark.parametrize("dt_s", [0.5, 0.25])
def test_the_scans_plan_keeps_the_limit_the_envelope_and_the_boxes(dt_s):
    d = turn(5, dt_s=dt_s)
    s = scenario_from_dict(d)
    traj = plan(s, time_limit_s=20, quiet=True)
    assert verify.verify(s, traj).ok
    assert corridor.along_ok(s, traj.acc_m_s2)
    free = plan(scenario_from_dict(without_along(d)), time_limit_s=20, quiet=True)
    assert traj.objective >= free.objective * (1 - 1e-4) - 1e-6  # the problem without the limit is a relaxation
    assert traj.objective * (1 - traj.mip_gap) <= free.objective * (1 + 1e-4) + 1e-6  # the gap is to a true bound
    lim = env.limits(s)
    speed = np.hypot(traj.vel_m_s[:, 0], traj.vel_m_s[:, 1])
    assert np.all(speed >= lim.speed_floor_m_s - 1e-6)
