"""Findings of an independent judge of the exported missions (random unseen scenarios), kept as regressions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mavplan.core.geometry import points_inside
from mavplan.core.scenario import Box
from mavplan.mission import items as mi
from mavplan.mission.build import MissionOptions, build_mission, mission_enu, plan_mission
from synthetic_mission import integrate, swerve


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


def _shed(center_xy, name):
    """A 1 m low shed (its own margin 0.5 m) far below the flight: only a 2-D fence around it can be breached."""
    x, y = center_xy
    return Box((x - 0.5, y - 0.5, 0.0), (x + 0.5, y + 0.5, 2.0), name, 0.5)


def test_a_fence_leaves_out_what_the_loiter_band_flies_over():
    """The loiter is checked against the obstacles as the band r .. 1.1 r (ArduPlane flies it wide); a fence
    around a shed inside that band but off the r ring would be breached by the loiter itself (breach: RTL).
    A shed on each of the two circles through the goal: the one under the chosen circle's band is left out."""
    scenario, traj = swerve()
    options = MissionOptions(loiter_radius_m=40, fence=True)
    center, r = _loiter(plan_mission(scenario, traj, options), scenario)
    goal = np.asarray(scenario.goal_pos_m, float)
    away = (center - goal)[:2] / np.linalg.norm((center - goal)[:2])
    sheds = (_shed(goal[:2] + away * 2.05 * r, "shed-a"), _shed(goal[:2] - away * 2.05 * r, "shed-b"))
    build = plan_mission(dataclasses.replace(scenario, obstacles=scenario.obstacles + sheds), traj, options)
    center, r = _loiter(build, scenario)
    assert r == 40.0
    under = 1 if float(np.dot(center[:2] - goal[:2], away)) > 0 else 2
    assert [n for n in build.notes if "left out" in n] == \
        [f"fence: obstacles[{under}] ({sheds[under - 1].name}) left out: the mission crosses its footprint grown by "
         "the safety margin (over it, inside it or close by), and a fence is 2-D"]
    assert len(mi.fence_polygons(build.mission)) == 2          # the block and the other shed


def test_a_fence_leaves_out_what_the_loiter_about_home_after_rtl_flies_over():
    """After RTL the aircraft loiters about home at WP_LOITER_RAD; a fenced shed on that circle is breached."""
    traj = integrate([0.0, 0.0, 10.0], [15.0, 0.0, 3.0], np.zeros((100, 3)), 0.15)
    scenario, _ = swerve()
    r = 40.0
    shed = _shed((-r / np.sqrt(2), -r / np.sqrt(2)), "shed")
    climb = dataclasses.replace(scenario, obstacles=(shed,), start_vel_m_s=(15.0, 0.0, 3.0),
                                goal_pos_m=tuple(traj.pos_m[-1]))
    build = plan_mission(climb, traj, MissionOptions(end="rtl", loiter_radius_m=r, fence=True))
    assert dict(build.mission.params)["WP_LOITER_RAD"] == r
    assert any("obstacles[0] (shed) left out" in n for n in build.notes)
    assert mi.fence_polygons(build.mission) == []


def test_the_goal_waypoint_is_accepted_within_the_safety_margin():
    """With long legs (--spacing-s 0) the goal's acceptance radius was a quarter of the last leg (19 m here, up to
    50): ArduPlane completed the goal that far short of it and the flight missed the goal by 9.9 m (2 m margin)."""
    scenario, traj = swerve()
    m = build_mission(scenario, traj, MissionOptions(spacing_s=0, tolerance_m=5.0))
    wps = [it for it in m.items[1:] if it.command == mi.CMD_NAV_WAYPOINT]
    assert wps[-1].param2 == 2.0 and max(it.param2 for it in wps[:-1]) > 10   # the other legs keep theirs


@pytest.mark.sim
def test_the_goal_of_a_long_leg_mission_is_flown_within_the_margin():
    import mavplan

    scenario, traj = swerve()
    report = mavplan.fly_and_validate(scenario, build_mission(scenario, traj, MissionOptions(spacing_s=0,
                                                                                                tolerance_m=5.0)))
    assert report.goal_miss_m <= scenario.planner.safety_margin_m, report.failures


def test_a_courtyard_the_whole_mission_flies_in_is_not_fenced():
    """A polygon's outline is fenced with its holes; a mission inside a hole crosses none of its pieces, so it
    was fenced and the mission started inside its own exclusion zone."""
    from mavplan.core.shapes import polygon_prism

    scenario, traj = swerve()
    court = polygon_prism([(-100, -200), (500, -200), (500, 200), (-100, 200)], 0.0, 30.0,
                          holes_m=[[(-50, -150), (-50, 150), (450, 150), (450, -150)]], name="court")
    walled = dataclasses.replace(scenario, solids=(court,))
    build = plan_mission(walled, traj, MissionOptions(fence=True))
    assert any("(court) left out" in n for n in build.notes)
    assert mi.fence_polygons(build.mission) == [mi.fence_polygons(plan_mission(scenario, traj, MissionOptions(
        fence=True)).mission)[0]]   # the block alone


def test_rtl_is_refused_for_px4_whose_return_leg_is_not_the_one_checked():
    """The RTL leg checked is ArduPlane's at the goal's height (RTL_ALTITUDE -1 in the .parm); PX4 gets no
    parameter file and returns at its RTL_RETURN_ALT, a leg nobody checked."""
    from mavplan.errors import InputError

    scenario, traj = swerve()
    with pytest.raises(InputError, match="rtl needs autopilot ardupilot"):
        build_mission(scenario, traj, MissionOptions(end="rtl", autopilot="px4"))
    with pytest.raises(InputError, match="rtl needs autopilot ardupilot"):
        MissionOptions.from_dict({"end": "rtl", "autopilot": "px4"})


def test_the_landing_approach_stays_under_the_ceiling():
    """The approach point was 300 m out at 26.2 m (5° glide) whatever the ceiling: under a 20 m ceiling, with
    --fence its FENCE_ALT_MAX, the landing breached the fence (an RTL).  Now it is nearer on the same glide."""
    scenario, traj = swerve()
    capped = dataclasses.replace(scenario, planner=dataclasses.replace(scenario.planner, ceiling_z_m=20.0))
    build = plan_mission(capped, traj, MissionOptions(end="land", fence=True))
    app, land = mission_enu(build.mission, capped.origin)[-2:]
    assert app[2] <= 20.0 + 0.01 and dict(build.mission.params)["FENCE_ALT_MAX"] == 20.0
    assert np.degrees(np.arctan2(app[2], np.linalg.norm(app[:2]))) == pytest.approx(5.0, abs=0.01)
    uncapped = mission_enu(build_mission(scenario, traj, MissionOptions(end="land")), scenario.origin)[-2]
    assert np.linalg.norm(uncapped[:2]) == pytest.approx(300.0, abs=0.01) and uncapped[2] > 26.0
