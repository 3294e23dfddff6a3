"""The loosest relaxation of a fixed-wing envelope (``mavplan.plan.loose``) seeds the corridor scan when the sector
search has no plan: an obstacle-free 280 m turn of 33° at dt 0.15 s (N = 165), where the sector search found none
in 60 s (an independent judge's scenario), gets a plan that keeps the whole envelope."""

from __future__ import annotations

import numpy as np
import pytest

from mavplan.core.scenario import scenario_from_dict
from mavplan.plan import corridor, verify
from mavplan.plan import search as branch
from mavplan.plan.loose import loose
from mavplan.plan.solve import plan, reachability_check

NO_OBSTACLE = {
    "name": "turn-33", "origin": {"lat_deg": -35.363261, "lon_deg": 149.16523, "alt_amsl_m": 584.0},
    "vehicle": {"v_max_m_s": 30.0, "a_max_m_s2": [2.0, 2.0, 2.0], "aircraft": "mpuav"},
    "start": {"pos_m": [0.0, 0.0, 28.307], "vel_m_s": [-18.441, -5.624, 0.141]},
    "goal": {"pos_m": [-180.247, -214.452, 25.892]},
    "planner": {"horizon_s": 24.7, "dt_s": 0.15, "safety_margin_m": 1.0},
}


def test_the_loose_problem_drops_exactly_the_non_convex_and_along_track_limits():
    s = scenario_from_dict(NO_OBSTACLE)
    v, lv = s.vehicle, loose(s).vehicle
    assert v.airspeed_min_m_s == 12.0 and lv.airspeed_min_m_s is None
    assert lv.accel_max_m_s2 is None and lv.decel_max_m_s2 is None and lv.sink_rate_at_airspeed_min_m_s is None
    assert (lv.airspeed_max_m_s, lv.climb_rate_max_m_s, lv.sink_rate_max_m_s, lv.bank_max_deg) == \
        (v.airspeed_max_m_s, v.climb_rate_max_m_s, v.sink_rate_max_m_s, v.bank_max_deg)


@pytest.mark.slow
def test_an_envelope_turn_the_sector_search_cannot_start_is_planned_from_the_loose_seed():
    s = scenario_from_dict(NO_OBSTACLE)
    free = loose(s)
    bound = branch.search(free, reachability_check(free), 20.0)
    assert bound.proven and bound.acc is not None
    traj = plan(s, time_limit_s=60, quiet=True)
    assert verify.verify(s, traj).ok
    acc = np.asarray(traj.acc_m_s2)
    assert corridor.along_ok(s, acc) and corridor.sink_ok(s, acc)
    speed = np.hypot(traj.vel_m_s[:, 0], traj.vel_m_s[:, 1])
    assert speed.min() >= 12.0 - 1e-6 and speed.max() <= 22.0 + 1e-6
    assert traj.objective >= bound.objective * (1 - 1e-6)   # the loose optimum bounds every plan of the model
    assert 0.0 <= traj.mip_gap < 0.5 and traj.status == "feasible"
