"""The exact search stays exact when it gets faster: ``AxisLP`` (accelerations only, lazy rows) solves the same
LP as ``NodeLP``, and the search proves the optimum HiGHS proves on the paper's literal MILP, on small random
box scenarios (with a floor, a ceiling, eq. (5), per-box margins)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mavplan.core.scenario import load_scenario, scenario_from_dict
from mavplan.plan import model as milp
from mavplan.plan import search as branch
from mavplan.plan.bounds import box_bounds, forward_bounds
from mavplan.plan.boxes import reachability_check, run_highs
from mavplan.plan.relax import AxisLP, NodeLP

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def random_scenario(seed: int, n_boxes: int = 2, dt_s: float = 1.0) -> dict:
    """N = 16 at dt 1 s: a start flying roughly east, a goal 120–180 m away, ``n_boxes`` boxes near the line."""
    rng = np.random.default_rng(seed)
    d = load_scenario(MISSIONS / "paper-1.toml").to_dict()
    d["planner"].update(horizon_s=16.0 * dt_s, dt_s=dt_s, safety_margin_m=float(rng.uniform(1, 3)),
                        predict_initial_state=bool(seed % 2))
    if seed % 3 == 0:
        d["planner"]["ceiling_z_m"] = 40.0
    d["start"] = {"pos_m": [0.0, 0.0, 10.0], "vel_m_s": [float(v) for v in rng.uniform([6, -3, -1], [12, 3, 2])]}
    goal = [float(rng.uniform(120, 180)), float(rng.uniform(-30, 30)), float(rng.uniform(5, 30))]
    d["goal"] = {"pos_m": goal}
    obstacles = []
    for b in range(n_boxes):
        c = np.array(goal) * rng.uniform(0.3, 0.7) + rng.uniform([-10, -15, 0], [10, 15, 0])
        half = rng.uniform([5, 5, 10], [15, 20, 30])
        box = {"name": f"b{b}", "min_m": [float(c[0] - half[0]), float(c[1] - half[1]), -5.0],
               "max_m": [float(c[0] + half[0]), float(c[1] + half[1]), float(half[2] + 5)]}
        if b == 1 and seed % 2:
            box["margin_m"] = 4.0
        obstacles.append(box)
    d["obstacles"] = obstacles
    return d


@pytest.mark.parametrize("seed", range(4))
def test_axis_lp_solves_the_node_lp_of_its_axis(seed):
    # Random node bounds (faces chosen at random steps, the goal at a random arrival step): same optimum, same
    # infeasibility, and its solution keeps every bound and the dynamics.
    rng = np.random.default_rng(seed)
    s = scenario_from_dict(random_scenario(seed, dt_s=0.5))
    base = forward_bounds(s).intersect(box_bounds(s))
    n = s.planner.n_steps
    for i in range(3):
        fast, ref = AxisLP(s, i, base), NodeLP(s, (i,), base)
        for _ in range(25):
            lo, hi = base.pos_lo_m[:, i].copy(), base.pos_hi_m[:, i].copy()
            K = int(rng.integers(n // 2, n + 1))
            lo[K] = hi[K] = s.goal_pos_m[i]
            for k in rng.integers(1, n + 1, size=int(rng.integers(0, 5))):
                mid = float(rng.uniform(lo[k], hi[k])) if np.isfinite(hi[k] - lo[k]) else s.goal_pos_m[i]
                if rng.random() < 0.5:
                    lo[k] = max(lo[k], mid)
                else:
                    hi[k] = min(hi[k], mid)
            a, b = fast.relax(lo, hi), ref.relax(lo, hi)
            assert (a is None) == (b is None)
            if a is None:
                continue
            assert a[0] == pytest.approx(b[0], rel=1e-6, abs=1e-6)
            pos, vel, acc = fast.lay.unpack(a[1], i)
            assert np.all(pos >= lo - 1e-6) and np.all(pos <= hi + 1e-6)
            assert np.all(vel >= base.vel_lo_m_s[:, i] - 1e-6) and np.all(vel <= base.vel_hi_m_s[:, i] + 1e-6)
            dt = s.planner.dt_s
            assert np.allclose(pos[1:], pos[:-1] + dt * vel[:-1] + 0.5 * dt * dt * acc, atol=1e-6)
            assert np.sum(np.abs(acc)) == pytest.approx(a[0], abs=1e-6)


@pytest.mark.parametrize("seed", range(6))
def test_search_proves_the_optimum_of_the_literal_milp(seed):
    s = scenario_from_dict(random_scenario(seed))
    steps = reachability_check(s)
    ours = branch.search(s, steps, 60.0)
    res = run_highs(milp.build(s, "paper"), 60.0)
    assert res.status in ("optimal", "infeasible")
    if res.status == "infeasible":
        assert ours.proven and ours.acc is None
        return
    assert ours.proven
    assert ours.objective == pytest.approx(res.objective, rel=2e-4, abs=1e-6)
