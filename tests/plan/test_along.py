"""Flyable §2: the along-track acceleration limit (``accel_max_m_s2``, ``decel_max_m_s2``): its rows are an inner
model, plans keep it (finite differences of |v_xy| and u·a per step), verify catches a plan that breaks it, and
the sector search is exact for the sector model (against HiGHS's MILP of the same model)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mavplan.core.scenario import load_scenario, scenario_from_dict
from mavplan.plan import envelope as env
from mavplan.plan import model as milp
from mavplan.plan import search as branch
from mavplan.plan import verify
from mavplan.plan.layout import AxesLayout, Rows
from mavplan.plan.solve import plan, reachability_check, run_highs

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
ENVELOPE = ("airspeed_min_m_s", "airspeed_max_m_s", "climb_rate_max_m_s", "sink_rate_max_m_s", "bank_max_deg")


def turn(seed: int, dt_s: float = 0.5) -> dict:
    """A generated envelope scenario (bundled aircraft mpuav) whose goal lies 34-52° off the start heading,
    200-260 m away, with one box beside the straight line: a point mass inside the envelope brakes into that turn.
    (Closer and further off, 140-180 m at 45-70°, the turn is beyond what the planner asks of a fixed wing at its
    ROLL_LIMIT_DEG, ``mavplan.core.turning.planned_turn_accel_m_s2``: proved infeasible.)"""
    rng = np.random.default_rng(seed)
    d = load_scenario(MISSIONS / "paper-1-fw.toml").to_dict()
    dist = float(rng.uniform(200.0, 260.0))
    bearing = float(rng.uniform(-math.pi, math.pi))
    off = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.6, 0.9))
    speed = float(rng.uniform(15.0, 18.0))
    d["start"] = {"pos_m": [0.0, 0.0, 20.0],
                  "vel_m_s": [speed * math.cos(bearing + off), speed * math.sin(bearing + off), 0.0]}
    goal = [dist * math.cos(bearing), dist * math.sin(bearing), float(rng.uniform(15.0, 30.0))]
    d["goal"] = {"pos_m": goal}
    d["planner"].update(horizon_s=round(dist / 11.0), dt_s=dt_s, safety_margin_m=2.0)
    c = 0.5 * np.asarray(goal[:2]) + 25.0 * np.array([-math.sin(bearing), math.cos(bearing)]) * -np.sign(off)
    d["obstacles"] = [{"min_m": [float(c[0]) - 6, float(c[1]) - 6, 0.0], "max_m": [float(c[0]) + 6, float(c[1]) + 6, 50.0]}]
    d["name"] = f"turn-{seed}"
    return d


def small_turn(seed: int) -> dict:
    """A 10-step (dt 1 s) turn without obstacles, small enough for HiGHS's MILP with sector binaries."""
    d = turn(seed, dt_s=1.0)
    rng = np.random.default_rng(seed)
    d["obstacles"] = []
    d["planner"]["horizon_s"] = 10.0
    d["start"]["vel_m_s"] = [float(rng.uniform(14.0, 16.0)), 0.0, 0.0]
    d["goal"]["pos_m"] = [float(rng.uniform(95.0, 110.0)), float(rng.uniform(30.0, 50.0)), 20.0]
    return d


def without_along(d: dict) -> dict:
    veh = d["vehicle"]
    return {**d, "vehicle": {k: veh[k] for k in ("v_max_m_s", "a_max_m_s2") + ENVELOPE}}


def along_per_step(traj) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """(finite differences of |v_xy| / dt (N,), u·a at the start and end of each step (N, 2))."""
    v, a = traj.vel_m_s, traj.acc_m_s2
    h = np.hypot(v[:, 0], v[:, 1])
    u0, u1 = v[:-1, :2] / h[:-1, None], v[1:, :2] / h[1:, None]
    ua = np.stack([np.einsum("ij,ij->i", u0, a[:, :2]), np.einsum("ij,ij->i", u1, a[:, :2])], axis=1)
    return np.diff(h) / traj.dt_s, ua


def test_mpuav_carries_the_along_track_limits():
    s = load_scenario(MISSIONS / "paper-2-fw.toml")
    assert (s.vehicle.accel_max_m_s2, s.vehicle.decel_max_m_s2) == (0.8, 0.4)
    lim = env.limits(s)
    assert lim.along and env.along_range(lim) == (-0.4, 0.8)
    assert not env.limits(load_scenario(MISSIONS / "paper-2.toml")).along  # the point mass is untouched


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_along_rows_are_inner(seed):
    # Any acceleration the four rows of a sector accept has t·a within [−D, A] for every heading t of the
    # sector; and the rows accept what is well inside (no along-track part, a turn at D/sin θ·0.99).
    rng = np.random.default_rng(seed)
    s = load_scenario(MISSIONS / "paper-2-fw.toml")
    lim = env.limits(s)
    lo, hi = env.along_range(lim)
    half = math.pi / env.SECTORS
    theta = float(rng.uniform(-math.pi, math.pi))
    w = env.along_directions(theta, half)
    accepted = 0
    for a in rng.uniform(-2.5, 2.5, (4000, 2)):
        wa = w @ a
        if np.all(wa >= lo) and np.all(wa <= hi):
            accepted += 1
            phi = theta + np.linspace(-half, half, 41)
            ta = np.cos(phi) * a[0] + np.sin(phi) * a[1]
            assert ta.min() >= lo - 1e-12 and ta.max() <= hi + 1e-12
    assert accepted > 50
    n = np.array([-math.sin(theta), math.cos(theta)])
    for a in (np.zeros(2), 0.99 * -lo / math.sin(half) * n, 0.99 * hi * np.array([math.cos(theta), math.sin(theta)])):
        wa = w @ a
        assert np.all(wa >= lo) and np.all(wa <= hi)


def test_a_plan_keeps_the_along_track_limit_through_its_turn():
    d = turn(5)
    s = scenario_from_dict(d)
    free = plan(scenario_from_dict(without_along(d)), time_limit_s=30, quiet=True)
    fd, ua = along_per_step(free)
    assert min(fd.min(), ua.min()) < -s.vehicle.decel_max_m_s2 - 0.2  # without the limit the plan brakes harder
    traj = plan(s, time_limit_s=30, quiet=True)
    assert verify.verify(s, traj).ok
    fd, ua = along_per_step(traj)
    assert fd.min() >= -0.4 - 1e-6 and ua.min() >= -0.4 - 1e-6
    assert fd.max() <= 0.8 + 1e-6 and ua.max() <= 0.8 + 1e-6
    assert traj.objective >= free.objective * (1 - 1e-4)  # the plan without the limit is a relaxation
    assert traj.objective * (1 - traj.mip_gap) <= free.objective * (1 + 1e-4) + 1e-6  # the gap is to a true bound
    h = np.hypot(traj.vel_m_s[:, 0], traj.vel_m_s[:, 1])
    assert h.min() >= 12.0 - 1e-6


def test_verify_names_a_plan_that_brakes_beyond_the_limit():
    d = turn(5)
    free = plan(scenario_from_dict(without_along(d)), time_limit_s=30, quiet=True)
    problems = verify.verify(scenario_from_dict(d), free).problems
    assert any("decel_max_m_s2" in p for p in problems)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 4])
def test_sector_search_matches_highs_on_the_along_track_model(seed):
    # The sector model (heading cone, minimum speed and along rows per sector) by the search's branching on
    # sectors and by HiGHS's MILP with sector binaries: the same optimum.
    d = small_turn(seed)
    s = scenario_from_dict(d)
    steps = reachability_check(s)
    ours = branch.search(s, steps, 120.0)
    res = run_highs(milp.build(s, "mavplan", arrival_steps=steps), 120.0)
    assert ours.proven
    if ours.acc is None:
        assert res.status == "infeasible"
        return
    assert res.status == "optimal"
    assert ours.objective == pytest.approx(res.objective, rel=2e-4, abs=1e-6)
    free = branch.search(scenario_from_dict(without_along(d)), steps, 60.0)
    assert free.objective < ours.objective - 0.2  # the limit binds: the search branched on sectors for it


def test_rows_of_a_sector_include_both_accelerations_of_its_step():
    s = load_scenario(MISSIONS / "paper-2-fw.toml")
    lim = env.limits(s)
    lay = AxesLayout(10, (0, 1))
    with_along, without = Rows(), Rows()
    env.sector_rows(lim, lay, with_along, 4, 3, 10, neighbours=False)
    env.heading_rows(lim, lay, without, 4, 2 * math.pi * 3 / env.SECTORS, math.pi / env.SECTORS, 10,
                     lim.sector_radius_m_s, neighbours=False)
    assert len(with_along) - len(without) == 8  # four rows on a_3 and four on a_4
    cols = set(with_along.c)
    assert {lay.acc_pos(3, 0), lay.acc_pos(4, 1)} <= cols and lay.acc_pos(5, 0) not in cols
