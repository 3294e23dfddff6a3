"""The speed-dependent sink limit, flown: paper-2-fw with obstacle-1's margin grown to 10.5 m (what ``plan --validate``
grew it to) planned a 1.8 m/s descent at ~13 m/s under the constant sink limit, which ArduPlane's TECS at idle
throttle flew nearly level: the calm flight ended 9.8 m above the goal.  With mpuav's sink line (under its idle
glide at every speed) the plan keeps to what the glide can sink and the calm flight ends within the margin."""

from __future__ import annotations

import numpy as np
import pytest

from mavplan.core.scenario import load_scenario
from mavplan.mission.build import plan_mission
from mavplan.plan.solve import plan
from mavplan.validate import fly_and_judge

from conftest import MISSIONS  # noqa: E402  (tests/ is on sys.path under pytest)


@pytest.mark.slow
@pytest.mark.sim
def test_paper_2_fw_with_a_grown_margin_ends_at_the_goal_in_its_calm_flight():
    scenario = load_scenario(MISSIONS / "paper-2-fw.toml").with_margins({0: 10.5})
    assert scenario.vehicle.sink_rate_at_airspeed_min_m_s is not None  # the bundled aircraft's line
    traj = plan(scenario, time_limit_s=60.0, quiet=True)
    speed = np.hypot(traj.vel_m_s[:, 0], traj.vel_m_s[:, 1])
    assert all(-traj.vel_m_s[k, 2] <= scenario.vehicle.sink_limit_m_s(float(speed[k])) + 1e-6
               for k in range(1, len(speed)))
    r = fly_and_judge(scenario, plan_mission(scenario, traj).mission)
    assert r.passed, r.failures
    assert r.end_reason == "goal" and r.goal_miss_m <= r.safety_margin_m
