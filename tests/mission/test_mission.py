"""Trajectory → mission: safe straight legs, close to the plan, ending on the goal; the items a fixed-wing needs."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from mavplan.flight.fly import fly_mission
from mavplan.mission import items as mi
from mavplan.errors import InputError, UnsafePlanError
from mavplan.core.geometry import points_inside, segment_intersects_box
from mavplan.mission.build import (MissionOptions, build_mission, mission_enu, mission_from_plan_file,
                             plan_mission, positional_items, select_waypoints)
from mavplan.core.scenario import Box, Origin
from mavplan.core.trajectory import plan_to_json
from mavplan.mission.waypoints import _corner_detour

from synthetic_mission import dense_trajectory, distance_to_polyline, integrate, swerve


def _legs(points):
    return list(zip(points[:-1], points[1:]))


def _flown(mission, scenario):
    """ENU corners of the legs the aircraft flies (the loiter centre is not a leg end)."""
    pts = [p for it, p in zip(positional_items(mission), mission_enu(mission, scenario.origin))
           if it.command != mi.CMD_NAV_LOITER_UNLIM]
    return np.array(pts)


def _assert_legs_clear(points, boxes, tol_m=0.0):
    for a, b in _legs(points):
        for box in boxes:
            assert not segment_intersects_box(a, b, box, tol_m=tol_m), (a, b, box)


# ------------------------------------------------------------------------------------ waypoint choice


def test_the_straight_line_would_hit_the_box_but_every_leg_clears_it():
    scenario, traj = swerve()
    box = scenario.inflated_obstacles[0]
    assert segment_intersects_box(np.array(scenario.start_pos_m), np.array(scenario.goal_pos_m), box)
    for spacing in (1.0, 0.0):
        mission = build_mission(scenario, traj, MissionOptions(spacing_s=spacing))
        flown = _flown(mission, scenario)
        _assert_legs_clear(flown, scenario.inflated_obstacles, tol_m=0.01)  # degE7 rounding: mm
        np.testing.assert_allclose(flown[0], scenario.start_pos_m, atol=0.01)
        np.testing.assert_allclose(flown[-1], scenario.goal_pos_m, atol=0.01)


def test_selection_ends_exactly_on_the_goal_and_starts_on_the_start():
    scenario, traj = swerve()
    sel = select_waypoints(scenario, traj)
    assert tuple(sel.points_m[-1]) == scenario.goal_pos_m
    assert tuple(sel.points_m[0]) == scenario.start_pos_m


@pytest.mark.parametrize("tolerance_m", [0.3, 1.0, 2.0, 5.0])
def test_every_point_of_the_continuous_trajectory_is_within_tolerance_of_the_legs(tolerance_m):
    scenario, traj = swerve()
    sel = select_waypoints(scenario, traj, tolerance_m=tolerance_m, spacing_s=0)
    dist = distance_to_polyline(dense_trajectory(traj), sel.points_m)
    assert float(dist.max()) <= tolerance_m + 1e-9
    assert float(sel.deviation_m.max()) <= tolerance_m + 1e-9
    assert float(dist.max()) <= float(sel.deviation_m.max()) + 1e-9  # the bound bounds


def test_looser_tolerance_or_spacing_never_needs_more_waypoints():
    scenario, traj = swerve()
    counts = [len(select_waypoints(scenario, traj, tolerance_m=tol, spacing_s=0).index) for tol in (0.2, 0.5, 1, 2, 4)]
    assert counts == sorted(counts, reverse=True) and counts[0] > counts[-1]
    spaced = [len(select_waypoints(scenario, traj, spacing_s=s).index) for s in (0.5, 1.0, 2.0, 0)]
    assert spaced == sorted(spaced, reverse=True) and spaced[0] > spaced[-1]


def test_spacing_bounds_the_planned_time_between_waypoints():
    scenario, traj = swerve()
    sel = select_waypoints(scenario, traj, spacing_s=1.0)
    gaps = np.diff(sel.t_s[sel.index])
    assert float(gaps.max()) <= 1.0 + 1e-9
    # fewest waypoints: 15 s at ≤ 6 steps (0.9 s) per leg needs ceil(100/6) = 17 legs
    assert len(sel.index) - 1 == math.ceil(traj.arrival_step / 6)


def test_default_tolerance_is_the_safety_margin():
    scenario, traj = swerve(margin_m=0.5)
    sel = select_waypoints(scenario, traj, spacing_s=0)
    assert float(sel.deviation_m.max()) <= 0.5
    sel_wide = select_waypoints(scenario, traj, tolerance_m=2.0, spacing_s=0)
    assert len(sel_wide.index) < len(sel.index)


def test_corner_detour_keeps_both_legs_outside_the_box():
    box = Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    a, b = np.array([0.9, 1.05, 0.5]), np.array([1.05, 0.9, 0.5])
    assert segment_intersects_box(a, b, box)  # both ends outside, the chord clips the corner
    c = _corner_detour(a, b, box)
    assert not segment_intersects_box(a, c, box) and not segment_intersects_box(c, b, box)
    assert _corner_detour(np.array([-1, 0.5, 0.5]), np.array([2, 0.5, 0.5]), box) is None  # straight through


def test_a_plan_clipping_an_inflated_corner_between_samples_still_gives_clear_legs():
    # Coarse steps (1.5 s): the samples stay outside the inflated box, the chords between them clip its corners.
    scenario, traj = swerve(dt=1.5)
    scenario = dataclasses.replace(scenario, obstacles=(Box((80.0, -20.0, -10.0), (100.0, 15.0, 50.0)),))
    box = scenario.inflated_obstacles[0]
    assert not np.any(points_inside(traj.pos_m, box))
    clipped = [k for k in range(traj.n_steps) if segment_intersects_box(traj.pos_m[k], traj.pos_m[k + 1], box)]
    assert len(clipped) == 2
    build = plan_mission(scenario, traj)
    _assert_legs_clear(_flown(build.mission, scenario), scenario.inflated_obstacles, tol_m=0.01)
    assert len(build.selection.path_m) == len(traj.pos_m) + 2  # one corner point per clipped step
    dist = distance_to_polyline(dense_trajectory(traj), build.selection.points_m)
    assert float(dist.max()) <= float(build.selection.deviation_m.max()) + 1e-9


def test_a_plan_through_a_box_is_refused():
    scenario, traj = swerve()
    inside = dataclasses.replace(scenario, obstacles=(Box((80.0, 10.0, -10.0), (100.0, 30.0, 50.0)),))
    with pytest.raises(UnsafePlanError, match="obstacles\\[0\\]"):
        build_mission(inside, traj)


# ------------------------------------------------------------------------------------------- items


def test_ardupilot_mission_has_home_at_seq_0_then_speed_then_waypoints_then_loiter():
    scenario, traj = swerve()
    m = build_mission(scenario, traj)
    assert m.autopilot == "ardupilot"
    assert [it.seq for it in m.items] == list(range(len(m.items)))
    home = m.items[0]
    assert (home.command, home.frame) == (mi.CMD_NAV_WAYPOINT, mi.FRAME_GLOBAL)
    assert (home.x_lat_e7, home.y_lon_e7, home.z_alt_m) == (-353632610, 1491652300, 584.0)
    assert m.items[1].command == mi.CMD_DO_CHANGE_SPEED
    assert m.items[-1].command == mi.CMD_NAV_LOITER_UNLIM
    wps = m.items[2:-1]
    assert all(it.command == mi.CMD_NAV_WAYPOINT and it.frame == mi.FRAME_GLOBAL_RELATIVE_ALT_INT for it in wps)
    assert all(it.param2 == int(it.param2) and 2 <= it.param2 <= 50 for it in wps)  # whole metres (ArduPlane)


def test_px4_mission_has_no_home_item_and_no_parameter_file():
    scenario, traj = swerve()
    ap = build_mission(scenario, traj)
    px4 = build_mission(scenario, traj, MissionOptions(autopilot="px4"))
    assert px4.items[0].command == mi.CMD_DO_CHANGE_SPEED and px4.items[0].seq == 0
    assert [dataclasses.replace(it, seq=0) for it in px4.items] == [dataclasses.replace(it, seq=0) for it in ap.items[1:]]
    assert px4.params == ()


def test_change_speed_and_cruise_airspeed_are_the_mean_planned_speed():
    scenario, traj = swerve()
    m = build_mission(scenario, traj)
    mean = float(np.mean(np.linalg.norm(np.diff(traj.pos_m, axis=0), axis=1) / traj.dt_s))
    speed = m.items[1]
    assert (speed.param1, speed.param3) == (0.0, -1.0)  # airspeed; throttle unchanged
    assert speed.param2 == pytest.approx(mean, abs=0.05)
    assert dict(m.params)["AIRSPEED_CRUISE"] == speed.param2


def test_speed_steps_add_change_speed_items_where_the_plan_speeds_up():
    acc = np.tile([1.0, 0.0, 0.0], (100, 1))  # 12 → 27 m/s along x
    traj = integrate([0.0, 0.0, 30.0], [12.0, 0.0, 0.0], acc, 0.15)
    scenario, _ = swerve()
    scenario = dataclasses.replace(scenario, obstacles=(), start_vel_m_s=(12.0, 0.0, 0.0),
                                   goal_pos_m=tuple(traj.pos_m[-1]), start_pos_m=(0.0, 0.0, 30.0))
    m = build_mission(scenario, traj, MissionOptions(speed_step_m_s=2.0))
    speeds = [it.param2 for it in m.items if it.command == mi.CMD_DO_CHANGE_SPEED]
    assert len(speeds) >= 5 and speeds[1:] == sorted(speeds[1:])
    assert np.all(np.abs(np.diff(speeds[1:])) > 2.0)


def test_loiter_circle_passes_through_the_goal_and_clears_the_boxes():
    scenario, traj = swerve()
    build = plan_mission(scenario, traj)
    loiter = build.mission.items[-1]
    r = abs(loiter.param3)
    center = mission_enu(build.mission, scenario.origin)[-1]
    goal = np.array(scenario.goal_pos_m)
    assert float(np.linalg.norm((center - goal)[:2])) == pytest.approx(r, abs=0.5)
    ang = np.linspace(0, 2 * np.pi, 2000)
    ring = np.column_stack([center[0] + r * np.cos(ang), center[1] + r * np.sin(ang), np.full_like(ang, goal[2])])
    for box in scenario.inflated_obstacles:
        assert not np.any(points_inside(ring, box))
    assert dict(build.mission.params)["WP_LOITER_RAD"] == r


def test_loiter_that_cannot_clear_is_refused():
    scenario, traj = swerve()
    walls = (Box((215.0, -200.0, -10.0), (400.0, -6.0, 50.0)), Box((215.0, 6.0, -10.0), (400.0, 200.0, 50.0)),
             Box((235.0, -6.0, -10.0), (400.0, 6.0, 50.0)))
    boxed = dataclasses.replace(scenario, obstacles=scenario.obstacles + walls)
    with pytest.raises(UnsafePlanError, match="loiter"):
        build_mission(boxed, traj, MissionOptions(loiter_radius_m=60))


def _climb(margin_m: float = 2.0, climb_m_s: float = 3.0, boxes=()):
    """(Scenario, Trajectory): a steady straight climb east from (0, 0, 10) m, 15 s at 15 m/s."""
    traj = integrate([0.0, 0.0, 10.0], [15.0, 0.0, climb_m_s], np.zeros((100, 3)), 0.15)
    scenario, _ = swerve()
    planner = dataclasses.replace(scenario.planner, safety_margin_m=margin_m)
    return dataclasses.replace(scenario, obstacles=tuple(boxes), start_vel_m_s=(15.0, 0.0, climb_m_s),
                               goal_pos_m=tuple(traj.pos_m[-1]), planner=planner), traj


def test_rtl_end_returns_at_goal_height_when_the_way_home_is_clear():
    scenario, traj = _climb(boxes=(Box((100.0, 20.0, 0.0), (120.0, 40.0, 80.0)),))
    m = build_mission(scenario, traj, MissionOptions(end="rtl"))
    assert m.items[-1].command == mi.CMD_NAV_RETURN_TO_LAUNCH
    assert dict(m.params)["RTL_ALTITUDE"] == -1.0


def test_rtl_through_a_box_is_refused():
    scenario, traj = swerve()  # home is behind the block the plan swerves around
    with pytest.raises(UnsafePlanError, match="RTL .* obstacles\\[0\\]"):
        build_mission(scenario, traj, MissionOptions(end="rtl"))


def test_landing_sequence_lands_at_home_with_clear_legs():
    scenario, traj = swerve()
    m = build_mission(scenario, traj, MissionOptions(end="land"))
    assert [it.command for it in m.items[-3:]] == [mi.CMD_DO_LAND_START, mi.CMD_NAV_WAYPOINT, mi.CMD_NAV_LAND]
    land = m.items[-1]
    assert (land.x_lat_e7, land.y_lon_e7, land.z_alt_m) == (m.items[0].x_lat_e7, m.items[0].y_lon_e7, 0.0)
    flown = _flown(m, scenario)
    _assert_legs_clear(flown, scenario.inflated_obstacles, tol_m=0.01)
    approach = flown[-2]
    glide = math.degrees(math.atan2(approach[2], float(np.linalg.norm(approach[:2]))))
    assert glide == pytest.approx(5.0, abs=0.1)


def test_takeoff_lead_in_brings_the_aircraft_onto_the_start_heading():
    scenario, traj = swerve()
    build = plan_mission(scenario, traj, MissionOptions(takeoff=True))
    m = build.mission
    assert m.items[1].command == mi.CMD_NAV_TAKEOFF and m.items[1].z_alt_m == pytest.approx(20.0, abs=0.01)
    assert (m.items[1].x_lat_e7, m.items[1].y_lon_e7) == (0, 0)  # "here": ArduPlane ignores a take-off's lat/lon
    enu = mission_enu(m, scenario.origin)
    lead = enu[0:3]  # three lead-in points, then the start
    start = np.array(scenario.start_pos_m)
    np.testing.assert_allclose(enu[3], start, atol=0.01)
    assert float(np.linalg.norm((start - lead[0])[:2])) == pytest.approx(400.0, abs=0.01)
    heading = (start - lead)[:, :2] / np.linalg.norm((start - lead)[:, :2], axis=1)[:, None]
    np.testing.assert_allclose(heading, np.tile([1.0, 0.0], (3, 1)), atol=1e-4)  # along the start velocity (degE7: mm)
    assert np.all(np.diff(lead[:, 2]) <= 1e-9)  # descending from the take-off height onto the start height
    _assert_legs_clear(build.flown_m, scenario.inflated_obstacles)


def test_takeoff_stays_under_the_ceiling():
    # The default take-off height max(start height, 20 m) used to climb above a lower ceiling.
    scenario, traj = swerve()
    low = dataclasses.replace(scenario, planner=dataclasses.replace(scenario.planner, ceiling_z_m=15.0))
    assert scenario.start_pos_m[2] <= 15.0
    m = build_mission(low, traj, MissionOptions(takeoff=True))
    assert m.items[1].command == mi.CMD_NAV_TAKEOFF and m.items[1].z_alt_m == pytest.approx(15.0, abs=0.01)
    assert max(it.z_alt_m for it in positional_items(m)) <= 15.0 + 0.05  # (ENU up vs. height: Earth's curvature)
    with pytest.raises(InputError, match="takeoff_alt_m 30 m is above the scenario's ceiling_z_m 15 m"):
        build_mission(low, traj, MissionOptions(takeoff=True, takeoff_alt_m=30.0))


def test_lead_in_through_a_box_is_refused():
    scenario, traj = swerve()
    behind = dataclasses.replace(scenario, obstacles=scenario.obstacles + (Box((-250.0, -5.0, 0.0), (-200.0, 5.0, 40.0)),))
    with pytest.raises(UnsafePlanError, match="lead-in"):
        build_mission(behind, traj, MissionOptions(takeoff=True))
    build_mission(behind, traj)  # without take-off the box behind the start does not matter


def test_item_limit_is_refused_with_a_clear_error():
    scenario, traj = swerve()
    n = len(build_mission(scenario, traj).items)
    build_mission(scenario, traj, MissionOptions(max_items=n))
    with pytest.raises(InputError, match=f"{n} items, more than the limit of {n - 1}"):
        build_mission(scenario, traj, MissionOptions(max_items=n - 1))


# ------------------------------------------------------------------------------------- parameters


def test_parameters_follow_the_plan_and_the_sitl_measurements():
    scenario, traj = swerve(speed_m_s=22.0, dt=0.15)
    m = build_mission(scenario, traj)
    p = dict(m.params)
    radii = [it.param2 for it in m.items if it.command == mi.CMD_NAV_WAYPOINT][1:]
    assert p["WP_RADIUS"] == float(np.floor(np.median(radii) + 0.5))
    # 1 s spacing at ~22 m/s: the values measured best in ArduPlane SITL (radius 5 m, L1 period 6 s)
    assert p["WP_RADIUS"] == 5 and p["NAVL1_PERIOD"] in (5.5, 6.0)
    assert p["TECS_SPDWEIGHT"] == 0.5
    assert p["AIRSPEED_MAX"] >= p["AIRSPEED_CRUISE"]
    long_legs = dict(build_mission(scenario, traj, MissionOptions(spacing_s=0)).params)
    assert long_legs["NAVL1_PERIOD"] > p["NAVL1_PERIOD"] and long_legs["WP_RADIUS"] > p["WP_RADIUS"]


def test_height_demand_filter_lag_fits_in_a_quarter_of_the_margin_on_climbs():
    scenario, traj = _climb(margin_m=10.0, climb_m_s=3.0)
    p = dict(build_mission(scenario, traj).params)
    assert 0.5 < p["TECS_HDEM_TCONST"] and 3.0 * p["TECS_HDEM_TCONST"] <= 0.25 * 10.0
    assert p["TECS_CLMB_MAX"] == 5.0  # 1.2 × 3 m/s is below ArduPlane's default
    steep = dict(build_mission(*_climb(margin_m=2.0, climb_m_s=8.0)).params)
    assert steep["TECS_HDEM_TCONST"] == 0.5 and steep["TECS_CLMB_MAX"] >= 1.2 * 8.0


# ------------------------------------------------------------------------------------- bad values


@pytest.mark.parametrize("options, match", [
    (MissionOptions(autopilot="apm"), "autopilot"),
    (MissionOptions(end="crash"), "end behaviour"),
    (MissionOptions(tolerance_m=-1.0), "tolerance_m"),
    (MissionOptions(spacing_s=float("nan")), "spacing_s"),
    (MissionOptions(lead_in_m=0.0), "lead_in_m"),
    (MissionOptions(acceptance_radius_m=300.0), "acceptance_radius_m"),
    (MissionOptions(max_items=1), "max_items"),
    (MissionOptions(loiter_radius_m=float("inf")), "loiter_radius_m"),
])
def test_bad_options_are_refused(options, match):
    scenario, traj = swerve()
    with pytest.raises(InputError, match=match):
        build_mission(scenario, traj, options)


def test_non_finite_trajectory_and_null_island_are_refused():
    scenario, traj = swerve()
    pos = traj.pos_m.copy()
    pos[5, 0] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        build_mission(scenario, dataclasses.replace(traj, pos_m=pos))
    with pytest.raises(InputError, match="0,0"):
        build_mission(dataclasses.replace(scenario, origin=Origin(0.0, 0.0, 0.0)), traj)
    far = traj.pos_m.copy()
    far[traj.arrival_step] += 1.0
    with pytest.raises(InputError, match="from the goal"):
        build_mission(scenario, dataclasses.replace(traj, pos_m=far))


def test_mission_from_plan_file_is_built_with_the_options_it_was_exported_with(tmp_path):
    scenario, traj = swerve()
    land = MissionOptions(end="land", spacing_s=2.0)
    f = tmp_path / "plan.json"
    f.write_text(plan_to_json(scenario, traj, land.to_dict()))
    m = mission_from_plan_file(f)
    assert m == build_mission(scenario, traj, land) and m.items[-1].command == mi.CMD_NAV_LAND
    assert m != build_mission(scenario, traj)  # not the default (loiter) mission
    assert mission_from_plan_file(f, MissionOptions()) == build_mission(scenario, traj)  # explicit options win
    px4 = mission_from_plan_file(f, autopilot="px4")
    assert px4 == build_mission(scenario, traj, dataclasses.replace(land, autopilot="px4"))


def test_plan_file_without_mission_options_is_refused_unless_options_are_given(tmp_path):
    scenario, traj = swerve()
    f = tmp_path / "old.json"
    f.write_text(plan_to_json(scenario, traj))
    with pytest.raises(InputError, match="old.json: carries no mission_options"):
        mission_from_plan_file(f)
    assert mission_from_plan_file(f, MissionOptions()) == build_mission(scenario, traj)


def test_mission_options_round_trip_through_json_and_bad_ones_name_the_key(tmp_path):
    o = MissionOptions(end="land", takeoff=True, tolerance_m=0.5, spacing_s=None, fence=True)
    assert MissionOptions.from_dict(json.loads(json.dumps(o.to_dict()))) == o
    assert MissionOptions.from_dict({}) == MissionOptions()
    with pytest.raises(InputError, match="unknown mission option 'ends'"):
        MissionOptions.from_dict({"ends": "land"})
    with pytest.raises(InputError, match=r"p.json: mission_options\.end behaviour must be one of"):
        MissionOptions.from_dict({"end": "crash"}, "p.json: mission_options")
    with pytest.raises(InputError, match=r"mission_options\.takeoff must be true or false"):
        MissionOptions.from_dict({"takeoff": "yes"})
    with pytest.raises(InputError, match="expected an object"):
        MissionOptions.from_dict([1, 2])


# ------------------------------------------------------------------------------- the paper missions


@pytest.mark.slow
def test_every_leg_of_the_paper_missions_clears_the_real_and_inflated_boxes(paper_plan):
    scenario, traj = paper_plan
    for options in (MissionOptions(), MissionOptions(spacing_s=0), MissionOptions(takeoff=True, end="land")):
        build = plan_mission(scenario, traj, options)
        flown = _flown(build.mission, scenario)
        if options.takeoff:
            flown = np.vstack([np.zeros(3), flown])
        _assert_legs_clear(flown, scenario.obstacles)
        _assert_legs_clear(flown, scenario.inflated_obstacles, tol_m=0.01)
        np.testing.assert_allclose(build.selection.points_m[-1], scenario.goal_pos_m, atol=0)
        dense = dense_trajectory(traj)
        pts = build.selection.points_m
        dist = distance_to_polyline(dense, pts)
        assert float(dist.max()) <= scenario.planner.safety_margin_m + 1e-9
        # and the other way: every point of the legs is as close to the trajectory
        on_legs = np.vstack([a + (b - a) * np.linspace(0, 1, 50)[:, None] for a, b in _legs(pts)])
        assert float(distance_to_polyline(on_legs, dense).max()) <= float(build.selection.deviation_m.max()) + 1e-6
        assert build.min_leg_clearance_m > 0


# ------------------------------------------------------------------------------- flyable by ArduPlane


def _max_turn_deg(log, window_s: float = 8.0) -> float:
    """Largest heading change of the flown ground track within any ``window_s``."""
    psi = np.unwrap(np.arctan2(log.vel_m_s[:, 0], log.vel_m_s[:, 1]))
    n = int(window_s * 100)
    return math.degrees(float(np.max(np.abs(psi[n:] - psi[:-n]))))


@pytest.mark.slow
@pytest.mark.sim
def test_corner_waypoint_too_close_to_turn_at_is_flown_in_order_without_a_loop_and_clear():
    # tests/data/city-corner.toml: the corner-detour waypoint sits 4 m and 6 m from its neighbours at
    # 16 m/s; flown with a 2 m acceptance radius the aircraft passed the *next* waypoint's finish line
    # while completing it, ArduPlane restarted that leg from where it was, and it flew a full circle, then
    # a 14° climb with TECS_PITCH_MAX 15° ran ~8 m low into obstacles[1].
    from pathlib import Path

    from mavplan.flight.fly import fly_mission
    from mavplan.core.scenario import load_scenario
    from mavplan.plan.solve import plan
    from mavplan.validate import validate_flight

    scenario = load_scenario(Path(__file__).parents[1] / "data" / "city-corner.toml")
    traj = plan(scenario, time_limit_s=60.0, quiet=True)
    m = build_mission(scenario, traj)
    log = fly_mission(scenario, m)
    assert log.end_reason == "goal"
    assert _max_turn_deg(log) < 180.0  # the plan S-turns gently; a loop turns 360°
    seqs = [it.seq for it in positional_items(m) if it.command == mi.CMD_NAV_WAYPOINT]
    flown = list(dict.fromkeys(int(s) for s in log.target_seq))
    assert flown == [s for s in seqs if s in flown] and seqs[-1] in flown  # in order, to the goal
    report = validate_flight(scenario, log)
    # (the verdict now also fails calm-air accelerations and a goal missed by more than the margin — this
    # plan ends 22 m high, it cannot sink that fast — so only the clearance is this test's concern)
    assert not any("enters" in f or "crosses" in f for f in report.failures), report.failures
    assert report.min_clearance_m > 0.0


def test_tecs_pitch_limit_leaves_room_above_the_steepest_planned_climb():
    level = dict(build_mission(*_climb(climb_m_s=0.0)).params)
    assert level["TECS_PITCH_MAX"] == 15.0 and "PTCH_LIM_MAX_DEG" not in level  # ArduPlane's defaults
    steep = dict(build_mission(*_climb(climb_m_s=4.0)).params)  # 14.9° at 15 m/s
    assert steep["TECS_PITCH_MAX"] >= math.degrees(math.atan2(4.0, 15.0)) + 5.0
    assert steep["PTCH_LIM_MAX_DEG"] >= steep["TECS_PITCH_MAX"]  # TECS takes the smaller of the two


def _raised(dz_m: float):
    """The swerve scenario and plan lifted by ``dz_m`` (start, goal, boxes and trajectory)."""
    scenario, traj = swerve()
    up = np.array([0.0, 0.0, dz_m])
    boxes = tuple(Box(tuple(np.add(b.min_m, up)), tuple(np.add(b.max_m, up)), b.name) for b in scenario.obstacles)
    scenario = dataclasses.replace(scenario, start_pos_m=tuple(np.add(scenario.start_pos_m, up)),
                                   goal_pos_m=tuple(np.add(scenario.goal_pos_m, up)), obstacles=boxes)
    return scenario, dataclasses.replace(traj, pos_m=traj.pos_m + up)


@pytest.mark.slow
@pytest.mark.sim
def test_takeoff_mission_from_a_start_20_m_high_or_more_is_flown_without_an_out_and_back():
    # With the start >= 20 m high the take-off item sat on the start point (home, at the start height);
    # a flight begun at the start flew 400 m back to the first lead-in point and returned (vx down to
    # -17 m/s), timing out after 75 s instead of reaching the goal in 15 s.
    scenario, traj = _raised(25.0)
    assert scenario.start_pos_m[2] >= 20.0
    m = build_mission(scenario, traj, MissionOptions(takeoff=True))
    takeoff = next(it for it in m.items if it.command == mi.CMD_NAV_TAKEOFF)
    assert (takeoff.x_lat_e7, takeoff.y_lon_e7) == (0, 0) and takeoff.z_alt_m == pytest.approx(35.0)
    log = fly_mission(scenario, m)
    assert log.end_reason == "goal"
    heading = np.asarray(scenario.start_vel_m_s[:2]) / np.linalg.norm(scenario.start_vel_m_s[:2])
    assert float(np.min(log.vel_m_s[:, :2] @ heading)) > 0.0  # never flies back along the start heading
    assert log.t_s[-1] < traj.t_s[-1] + 5.0


@pytest.mark.slow
@pytest.mark.sim
def test_px4_takeoff_mission_from_a_high_start_is_flown_without_an_out_and_back():
    # PX4's NAV_TAKEOFF keeps its position (home at the take-off height): for a start 25 m high that is the start
    # point, and the validator took it as passed and flew back to the first lead-in point.  The flight starts
    # airborne, so no take-off item is flown (one home-row rule, mavplan.mission.home, for both autopilots).
    scenario, traj = _raised(25.0)
    m = build_mission(scenario, traj, MissionOptions(takeoff=True, autopilot="px4"))
    takeoff = next(it for it in m.items if it.command == mi.CMD_NAV_TAKEOFF)
    assert (takeoff.x_lat_e7, takeoff.y_lon_e7) != (0, 0)
    log = fly_mission(scenario, m)
    assert log.end_reason == "goal"
    heading = np.asarray(scenario.start_vel_m_s[:2]) / np.linalg.norm(scenario.start_vel_m_s[:2])
    assert float(np.min(log.vel_m_s[:, :2] @ heading)) > 0.0
    assert log.t_s[-1] < traj.t_s[-1] + 5.0


# ------------------------------------------------------------------------------------------------ fence


def test_fence_sets_the_parameters_that_make_ardupilot_use_it():
    scenario, traj = swerve()
    build = plan_mission(scenario, traj, MissionOptions(fence=True))
    p = dict(build.mission.params)
    assert len(mi.fence_polygons(build.mission)) == 1
    assert (p["FENCE_ENABLE"], p["FENCE_TYPE"], p["FENCE_ACTION"]) == (1.0, 4.0, 1.0)  # polygon; RTL on breach
    assert "FENCE_ALT_MAX" not in p  # no ceiling
    assert not any("FENCE" in k for k in dict(build_mission(scenario, traj).params))  # only with --fence


def test_the_ceiling_becomes_an_altitude_fence():
    scenario, traj = swerve()
    capped = dataclasses.replace(scenario, planner=dataclasses.replace(scenario.planner, ceiling_z_m=60.0))
    p = dict(build_mission(capped, traj, MissionOptions(fence=True)).params)
    assert p["FENCE_TYPE"] == 5.0 and p["FENCE_ALT_MAX"] == 60.0  # polygon | max altitude


def test_a_fence_that_protects_nothing_says_so_and_enables_nothing():
    scenario, traj = swerve()
    low = dataclasses.replace(scenario, obstacles=(Box((150.0, -5.0, -10.0), (160.0, 5.0, 4.0), "low-shed"),))
    build = plan_mission(low, traj, MissionOptions(fence=True))
    assert build.mission.fence == () and not any("FENCE" in k for k in dict(build.mission.params))
    assert any("obstacles[0] (low-shed) left out" in n for n in build.notes)
    assert sum("protects nothing" in n for n in build.notes) == 1


def test_hdem_tconst_below_the_documented_range_carries_its_reason():
    build = plan_mission(*_climb(margin_m=2.0, climb_m_s=3.0))
    assert dict(build.mission.params)["TECS_HDEM_TCONST"] == 0.5
    assert len(build.param_notes) == 1 and "documented 1.0-5.0 s" in build.param_notes[0]
    level = plan_mission(*swerve())
    assert dict(level.mission.params)["TECS_HDEM_TCONST"] == 3.0 and level.param_notes == ()


# ------------------------------------------------------------------------- polygon and cylinder obstacles


@pytest.mark.slow
def test_legs_the_mission_adds_keep_the_margin_from_polygon_obstacles():
    from mavplan.core.shapes import polygon_prism

    scenario, traj = swerve()
    (x0, y0, z0), (x1, y1, z1) = scenario.obstacles[0].min_m, scenario.obstacles[0].max_m
    prism = polygon_prism([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], z0, z1, name="block")
    as_solid = dataclasses.replace(scenario, obstacles=(), solids=(prism,))
    loose = MissionOptions(spacing_s=0, tolerance_m=30.0)
    # the mission used to test its legs against the boxes only: with the block as a polygon the fewest
    # legs within 30 m of the plan cut straight through it
    ignored = _flown(build_mission(dataclasses.replace(scenario, obstacles=()), traj, loose), scenario)
    assert any(prism.segment_intersects(a, b) for a, b in _legs(ignored))
    grown = [p.inflated(scenario.planner.safety_margin_m) for p in prism.pieces]
    flown = _flown(build_mission(as_solid, traj, loose), as_solid)
    for a, b in _legs(flown):
        assert not any(g.segment_intersects(a, b, tol_m=0.01) for g in grown), (a, b)


def test_loiter_circle_and_landing_keep_clear_of_a_cylinder():
    from mavplan.core.shapes import cylinder

    scenario, traj = swerve()
    build = plan_mission(scenario, traj)
    centre, goal = np.array(build.loiter_center_m), np.asarray(scenario.goal_pos_m)
    far = centre + (centre - goal)  # the point of the chosen circle opposite the goal
    mast = cylinder(far[:2], 3.0, 0.0, 60.0, name="mast")
    moved = plan_mission(dataclasses.replace(scenario, solids=(mast,)), traj)
    assert float((np.array(moved.loiter_center_m) - goal) @ (centre - goal)) < 0  # the other side now
    other = cylinder((np.array(moved.loiter_center_m) * 2 - goal)[:2], 3.0, 0.0, 60.0)  # both sides blocked:
    both = plan_mission(dataclasses.replace(scenario, solids=(mast, other)), traj)
    np.testing.assert_allclose(both.loiter_center_m, goal)  # the last resort, centred on the goal (disc clear)
    # and a mast inside that disc: the aircraft flies straight on from the goal and loiters beyond the masts
    inside = cylinder((goal + 0.5 * (centre - goal))[:2], 3.0, 0.0, 60.0)
    masts = (mast, other, inside)
    ahead = plan_mission(dataclasses.replace(scenario, solids=masts), traj)
    items = ahead.mission.items
    assert items[-1].command == mi.CMD_NAV_LOITER_UNLIM and items[-2].command == mi.CMD_NAV_WAYPOINT
    run_out, c = np.array(ahead.flown_m[-1]), np.array(ahead.loiter_center_m)
    r = float(np.linalg.norm(run_out[:2] - c[:2]))
    assert r == pytest.approx(abs(items[-1].param3), abs=0.6) and np.linalg.norm(run_out - goal) > 1.0
    u = np.asarray(traj.vel_m_s[traj.arrival_step][:2], float)
    d = run_out[:2] - goal[:2]
    assert float(u[0] * d[1] - u[1] * d[0]) == pytest.approx(0.0, abs=1e-6)   # straight on
    reach = scenario.planner.safety_margin_m + 3.0
    for m in masts:   # the ring keeps the margin from each mast; the run-out leg too
        axis = np.asarray(m.center_m, float)
        assert abs(float(np.linalg.norm(axis - c[:2])) - r) > reach
        t = np.clip(np.dot(axis - goal[:2], run_out[:2] - goal[:2]) / np.sum((run_out[:2] - goal[:2]) ** 2), 0, 1)
        assert np.linalg.norm(goal[:2] + t * (run_out[:2] - goal[:2]) - axis) > reach
    with pytest.raises(UnsafePlanError, match="no loiter circle"):  # a mast just ahead too: none fits
        block = cylinder((goal[:2] + u / np.linalg.norm(u) * 0.3 * r), 3.0, 0.0, 60.0)
        plan_mission(dataclasses.replace(scenario, solids=(*masts, block)), traj)
    home_mast = cylinder((0.0, 0.0), 3.0, 0.0, 60.0, name="home-mast")  # on the touchdown point
    with pytest.raises(UnsafePlanError, match="no straight landing approach"):
        plan_mission(dataclasses.replace(scenario, solids=(home_mast,)), traj, MissionOptions(end="land"))


def test_fence_holds_polygon_outlines_and_cylinder_circles_and_leaves_out_what_is_flown_over():
    from mavplan.core.shapes import cylinder, polygon_prism
    from mavplan.io.qgc_plan import write_plan

    scenario, traj = swerve()
    tower = cylinder((60.0, 60.0), 5.0, 0.0, 80.0, name="tower")
    hall = polygon_prism([(120.0, 40.0), (140.0, 40.0), (130.0, 60.0)], 0.0, 30.0, name="hall")
    shed = polygon_prism([(150.0, -5.0), (160.0, -5.0), (160.0, 5.0), (150.0, 5.0)], 0.0, 4.0, name="shed")
    build = plan_mission(dataclasses.replace(scenario, solids=(tower, hall, shed)), traj, MissionOptions(fence=True))
    fence = build.mission.fence
    assert [it.seq for it in fence] == list(range(len(fence)))
    circles = [it for it in fence if it.command == mi.CMD_NAV_FENCE_CIRCLE_EXCLUSION]
    assert len(circles) == 1 and circles[0].param1 == 5.0
    polygon_sizes = [int(it.param1) for it in fence if it.command == mi.CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION]
    assert sorted(set(polygon_sizes)) == [3, 4]  # the block (a box) and the hall; the shed is flown over
    assert any("obstacles[3] (shed) left out" in n for n in build.notes)
    plan = json.loads(write_plan(build.mission))["geoFence"]
    assert len(plan["circles"]) == 1 and len(plan["polygons"]) == 2


def test_the_arrays_of_a_build_are_read_only():
    build = plan_mission(*swerve())
    for arr in (build.flown_m, build.selection.path_m, build.selection.index, build.selection.points_m):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0


def test_leg_clearance_counts_polygon_and_cylinder_obstacles():
    from mavplan.core.shapes import cylinder

    scenario, traj = swerve()
    alone = dataclasses.replace(scenario, obstacles=())
    assert plan_mission(alone, traj).min_leg_clearance_m == math.inf
    # a mast 7 m below the first leg's path (the path runs east at 10 m height from the origin)
    mast = cylinder((30.0, -12.0), 5.0, 0.0, 5.0, name="mast")
    build = plan_mission(dataclasses.replace(alone, solids=(mast,)), traj)
    dense = np.vstack([a + (b - a) * s for a, b in _legs(build.flown_m) for s in np.linspace(0, 1, 400)[:, None]])
    dh = np.maximum(np.hypot(dense[:, 0] - 30.0, dense[:, 1] + 12.0) - 5.0, 0.0)  # the exact circle
    exact = float(np.min(np.hypot(dh, np.maximum(dense[:, 2] - 5.0, 0.0))))
    assert 10.0 < exact < 13.0
    assert build.min_leg_clearance_m == pytest.approx(exact, abs=0.2)  # (pieces circumscribe the circle)


def test_the_loiter_band_out_to_a_wider_circle_clears_the_boxes():
    """ArduPlane flies a loiter a little wider than asked (SITL: 129 m flown at 137 m): a box beyond the asked
    circle but within ``LOITER_WIDEN`` of it moves the loiter away."""
    from mavplan.mission.manoeuvres import LOITER_WIDEN

    scenario, traj = swerve()
    o = MissionOptions(loiter_radius_m=60.0)
    c = np.array(plan_mission(scenario, traj, o).loiter_center_m)
    goal = np.asarray(scenario.goal_pos_m, float)
    out = (c - goal) / np.linalg.norm(c - goal)
    far = c + out * 60.0 * (1 + LOITER_WIDEN) / 2       # between the asked circle and the widened one
    d = scenario.planner.safety_margin_m
    assert np.linalg.norm(far[:2] - c[:2]) - 0.5 - d > 60.0   # the asked ring alone would clear its grown box
    box = Box((far[0] - 0.5, far[1] - 0.5, 0.0), (far[0] + 0.5, far[1] + 0.5, goal[2] + 20.0), "post")
    moved = plan_mission(dataclasses.replace(scenario, obstacles=(*scenario.obstacles, box)), traj, o)
    c2 = np.array(moved.loiter_center_m)
    gap = np.linalg.norm(far[:2] - c2[:2])
    assert not (60.0 - 0.5 - d - 1e-6 < gap < 60.0 * LOITER_WIDEN + 0.5 + d + 1e-6)
