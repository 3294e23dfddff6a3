"""Findings of an independent judge about the flown track (random unseen scenarios), kept as regressions."""

from __future__ import annotations

import pytest

WRAP = """
name = "wrap"
[origin]
lat_deg = 65.5
lon_deg = 179.999
alt_amsl_m = 20.0
[vehicle]
v_max_m_s = 30.0
a_max_m_s2 = [2.0, 2.0, 2.0]
[start]
pos_m = [-100.0, 0.0, 25.0]
vel_m_s = [16.0, 0.0, 0.0]
[goal]
pos_m = [250.0, 0.0, 25.0]
[planner]
horizon_s = 26.0
dt_s = 0.5
safety_margin_m = 3.0
"""


@pytest.mark.sim
def test_a_flight_across_the_antimeridian_reaches_the_goal(tmp_path):
    """A straight 350 m east from 46 m west of lon 180 (origin 179.999° E, 65.5° N): the mission's items were right
    (pymap3d wraps), but the flown track ended at x = -16,663,472 m after 108 s (goal miss 204 m): the flight's
    position took long-gc-deg - lon0 unwrapped (mavplan/flight/fly.py ``read_pos``)."""
    import mavplan

    path = tmp_path / "wrap.toml"
    path.write_text(WRAP)
    scenario = mavplan.load_scenario(path)
    mission = mavplan.build_mission(scenario, mavplan.plan_trajectory(scenario))
    report = mavplan.fly_and_validate(scenario, mission)
    assert report.end_reason == "goal" and report.goal_miss_m < 3.0, report.failures
