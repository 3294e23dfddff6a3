"""Findings of an independent judge of the exported missions (random unseen scenarios), kept as regressions."""

from __future__ import annotations

import dataclasses

import numpy as np

from mavplan.core.geometry import points_inside
from mavplan.core.scenario import Box
from mavplan.mission.build import MissionOptions, mission_enu, plan_mission
from synthetic_mission import swerve


def _loiter(build, scenario):
    item = build.mission.items[-1]
    return mission_enu(build.mission, scenario.origin)[-1], abs(item.param3)


def _ring(center, r, z, n=4000):
    ang = np.linspace(0.0, 2 * np.pi, n)
    return np.column_stack([center[0] + r * np.cos(ang), center[1] + r * np.sin(ang), np.full_like(ang, z)])


def test_the_loiter_circle_written_in_whole_metres_is_the_one_checked():
    """--loiter-radius-m 25.4 is written (param3, WP_LOITER_RAD) and flown as 25 m: the circle of 25 m, not the
    band from 25.4 m out, must clear the obstacles.  A small box just inside 25.4 m of the first choice's centre
    (its own margin 0) lies on the 25 m ring only."""
    scenario, traj = swerve()
    options = MissionOptions(loiter_radius_m=25.4)
    first = plan_mission(scenario, traj, options)
    center, r = _loiter(first, scenario)
    assert r == 25.0 and dict(first.mission.params)["WP_LOITER_RAD"] == 25.0
    goal = np.asarray(scenario.goal_pos_m, float)
    away = (center - goal)[:2] / np.linalg.norm((center - goal)[:2])   # across the circle from the goal
    mid = center[:2] + away * 25.05
    post = Box((mid[0] - 0.15, mid[1] - 0.15, goal[2] - 5.0), (mid[0] + 0.15, mid[1] + 0.15, goal[2] + 5.0),
               "post", 0.0)
    posted = dataclasses.replace(scenario, obstacles=scenario.obstacles + (post,))
    build = plan_mission(posted, traj, options)
    center, r = _loiter(build, posted)
    assert r == 25.0
    ring = _ring(center, r, goal[2])
    for box in posted.inflated_obstacles:
        assert not np.any(points_inside(ring, box))
    assert abs(float(np.linalg.norm((center - goal)[:2])) - 25.0) < 0.01   # through the goal (degE7 rounding)
