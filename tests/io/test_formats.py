"""Mission files: .waypoints (checked with pymavlink's own loader), .plan, GeoJSON and .parm, and their errors."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from mavplan.io import formats
from mavplan.mission import items as mi
from mavplan.errors import InputError
from mavplan.core.geodesy import geodetic_to_enu
from mavplan.mission.build import MissionOptions, build_mission, plan_mission
from mavplan.core.scenario import Box

from synthetic_mission import swerve


@pytest.fixture(scope="module")
def missions():
    scenario, traj = swerve()
    return {
        "ardupilot": build_mission(scenario, traj),
        "px4": build_mission(scenario, traj, MissionOptions(autopilot="px4")),
        "land": build_mission(scenario, traj, MissionOptions(end="land", takeoff=True)),
    }


def _without_extras(m: mi.Mission) -> mi.Mission:
    """What a .waypoints file carries: items and home (no fence, no parameters)."""
    return dataclasses.replace(m, fence=(), params=())


# -------------------------------------------------------------------------------------- .waypoints


@pytest.mark.parametrize("name", ["ardupilot", "px4", "land"])
def test_waypoints_round_trip(tmp_path, missions, name):
    m = missions[name]
    f = tmp_path / "m.waypoints"
    f.write_text(formats.write_waypoints(m))
    back = formats.read_mission(f, autopilot=m.autopilot)
    assert back == _without_extras(m)


def test_waypoints_text_layout(missions):
    text = formats.write_waypoints(missions["ardupilot"])
    assert "\r" not in text and text.endswith("\n")
    lines = text.split("\n")[:-1]
    assert lines[0] == "QGC WPL 110"
    rows = [line.split("\t") for line in lines[1:]]
    assert all(len(r) == 12 for r in rows)
    assert rows[0][:4] == ["0", "0", "0", "16"]  # home row first: MAV_FRAME_GLOBAL, NAV_WAYPOINT
    assert all(len(r[8].split(".")[1]) >= 8 and len(r[9].split(".")[1]) >= 8 for r in rows)
    assert {r[2] for r in rows[2:]} == {"3"}  # relative altitude (the float spelling of frame 6)


def test_px4_waypoints_file_still_starts_with_home(missions):
    m = missions["px4"]
    rows = formats.write_waypoints(m).split("\n")[1:-1]
    assert len(rows) == len(m.items) + 1
    assert rows[0].split("\t")[8:11] == [f"{m.home_lat_deg:.8f}", f"{m.home_lon_deg:.8f}", f"{m.home_alt_amsl_m:.8f}"]


@pytest.mark.parametrize("name", ["ardupilot", "px4", "land"])
def test_pymavlink_loads_the_waypoints_file_unchanged(tmp_path, missions, name):
    from pymavlink import mavwp

    m = missions[name]
    f = tmp_path / "m.waypoints"
    f.write_text(formats.write_waypoints(m))
    loader = mavwp.MAVWPLoader()
    rows = list(m.items) if m.autopilot == "ardupilot" else \
        [formats.home_item(m.home_lat_deg, m.home_lon_deg, m.home_alt_amsl_m)] + list(m.items)
    assert loader.load(str(f)) == len(rows)
    for k, (w, it) in enumerate(zip(loader.wpoints, rows)):
        assert (w.seq, w.command, w.current, w.autocontinue) == (k, it.command, it.current, it.autocontinue)
        assert mi.FRAME_CANONICAL.get(it.frame, it.frame) == w.frame
        assert [w.param1, w.param2, w.param3, w.param4] == [it.param1, it.param2, it.param3, it.param4]
        if it.frame != mi.FRAME_MISSION:
            assert round(w.x * 1e7) == it.x_lat_e7 and round(w.y * 1e7) == it.y_lon_e7
        assert w.z == it.z_alt_m


def test_mission_planner_style_file_is_read(tmp_path):
    f = tmp_path / "mp.txt"
    f.write_text("QGC WPL 110\r\n"
                 "0\t1\t0\t0\t0\t0\t0\t0\t-35.363261\t149.165230\t584.000000\t1\r\n"
                 "1\t0\t3\t16\t0.000000\t5.000000\t0.000000\t0.000000\t-35.362\t149.166\t30.000000\t1\r\n"
                 "2\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1\r\n")
    m = formats.read_mission(f)
    assert m.items[0].command == mi.CMD_NAV_WAYPOINT  # MP's home row has command 0
    assert m.items[1].frame == mi.FRAME_GLOBAL_RELATIVE_ALT_INT and m.items[1].x_lat_e7 == -353620000
    assert m.items[2].command == mi.CMD_NAV_RETURN_TO_LAUNCH and m.home_alt_amsl_m == 584.0


_HOME = "QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t-35.3\t149.1\t584\t1\n"
BAD_WAYPOINT_ROWS = [
    ("QGC WPL 120\n", "line 1: expected the header"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t-35.3\t149.1\t584\n", "line 2: expected 12 fields, got 11"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t-35.3\tabc\t584\t1\n", "line 2: longitude: 'abc' is not a number"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t-35.3\t149.1\t584\t1\n2\t0\t3\t16\t0\t0\t0\t0\t-35.3\t149.1\t5\t1\n",
     "line 3: seq 2 out of order"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t-35.3\t149.1\t584\t1\n1\t0\t3\t16\t0\t0\t0\t0\tnan\t149.1\t5\t1\n",
     "line 3: latitude: 'nan' is not finite"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t-35.3\t149.1\t584\t1\n1\t0\t3\t16\t0\tinf\t0\t0\t-35.3\t149.1\t5\t1\n",
     "line 3: param2: 'inf' is not finite"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t-35.3\t149.1\t584\t1\n1\t0\t3\t16\t0\t0\t0\t0\t0\t0\t5\t1\n",
     "line 3: lat/lon 0,0"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t0\t0\t584\t1\n", "line 2: home at lat/lon 0,0"),
    ("QGC WPL 110\n0\t0\t0\t16\t0\t0\t0\t0\t-35.3\t149.1\t584\t1\n1\t0\t3\t16\t0\t0\t0\t0\t95\t149.1\t5\t1\n",
     "line 3: lat/lon 95.0, 149.1 out of range"),
    ("QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\t-35.3\t149.1\t584\t1\n", "home row must be in MAV_FRAME_GLOBAL"),
    # values MISSION_ITEM_INT cannot carry were read as a mission (and an unknown frame turned -35.3° into -35 m)
    (_HOME + "1\t0\t3\t99999999999\t0\t0\t0\t0\t-35.3\t149.1\t5\t1\n", "line 3: command 99999999999 is not"),
    (_HOME + "1\t0\t99\t16\t0\t0\t0\t0\t-35.3\t149.1\t5\t1\n", "line 3: frame 99 is not a MAV_FRAME"),
    (_HOME + "1\t0\t-3\t16\t0\t0\t0\t0\t-35.3\t149.1\t5\t1\n", "line 3: frame -3 is not a MAV_FRAME"),
    (_HOME + "1\t0\t3\t16\t0\t0\t0\t0\t-35.3\t149.1\t5\t300\n", "line 3: autocontinue 300 is out of range"),
    (_HOME + "1\t0\t3\t16\t0\t0\t0\t0\t-35.3\t149.1\t1e300\t1\n", "line 3: altitude 1e+300 is not finite or"),
    (_HOME + "1\t0\t3\t16\t1e39\t0\t0\t0\t-35.3\t149.1\t5\t1\n", "line 3: param1 1e+39 is infinite or"),
]


@pytest.mark.parametrize("text, match", BAD_WAYPOINT_ROWS)
def test_malformed_waypoints_name_file_and_line(tmp_path, text, match):
    f = tmp_path / "bad.waypoints"
    f.write_text(text)
    with pytest.raises(InputError) as err:
        formats.read_mission(f)
    assert str(f) in str(err.value) and match in str(err.value)


def test_writers_refuse_bad_values(missions):
    m = missions["ardupilot"]
    bad_alt = dataclasses.replace(m, items=(m.items[0], dataclasses.replace(m.items[1], z_alt_m=float("nan"))) + m.items[2:])
    with pytest.raises(InputError, match="item 1: altitude"):
        formats.write_waypoints(bad_alt)
    null_island = dataclasses.replace(m, items=m.items[:2] + (dataclasses.replace(m.items[2], x_lat_e7=0, y_lon_e7=0),)
                                      + m.items[3:])
    with pytest.raises(InputError, match="item 2: lat/lon 0,0"):
        formats.write_plan(null_island)
    with pytest.raises(InputError, match="home_lat_deg"):
        formats.write_waypoints(dataclasses.replace(m, home_lat_deg=float("inf")))


def test_unknown_suffix_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="unknown mission file type '.kml'"):
        formats.read_mission(tmp_path / "m.kml")
    with pytest.raises(InputError, match="no such waypoints file"):
        formats.read_mission(tmp_path / "none.waypoints")


# ------------------------------------------------------------------------------------------- .plan


def test_plan_round_trip_with_fence(tmp_path):
    scenario, traj = swerve()
    m = build_mission(scenario, traj, MissionOptions(fence=True))
    assert len(m.fence) == 4
    f = tmp_path / "m.plan"
    f.write_text(formats.write_plan(m))
    back = formats.read_mission(f)
    assert back == dataclasses.replace(m, params=())
    doc = json.loads(f.read_text())
    assert doc["fileType"] == "Plan" and doc["mission"]["firmwareType"] == 3
    assert doc["mission"]["plannedHomePosition"] == [m.home_lat_deg, m.home_lon_deg, m.home_alt_amsl_m]
    assert len(doc["mission"]["items"]) == len(m.items) - 1  # home is plannedHomePosition, not an item
    assert [p["inclusion"] for p in doc["geoFence"]["polygons"]] == [False]
    assert doc["rallyPoints"] == {"points": [], "version": 2}


def test_plan_round_trip_px4(tmp_path, missions):
    f = tmp_path / "m.plan"
    f.write_text(formats.write_plan(missions["px4"]))
    assert json.loads(f.read_text())["mission"]["firmwareType"] == 12
    assert formats.read_mission(f) == missions["px4"]


def test_fence_leaves_out_a_box_the_mission_flies_over():
    scenario, traj = swerve()
    low = Box((150.0, -5.0, -10.0), (160.0, 5.0, 4.0), "low-shed")  # the plan passes over it at 10 m
    scenario = dataclasses.replace(scenario, obstacles=scenario.obstacles + (low,))
    build = plan_mission(scenario, traj, MissionOptions(fence=True))
    assert len(formats.fence_polygons(build.mission)) == 1
    assert any("obstacles[1] (low-shed) left out" in n for n in build.notes)
    # the one polygon kept is the real footprint of the block the plan flies around
    (poly,) = formats.fence_polygons(build.mission)
    lat, lon = np.array(poly).T / 1e7
    enu = geodetic_to_enu(scenario.origin, lat, lon, np.full(len(lat), scenario.origin.alt_amsl_m))
    block = scenario.obstacles[0]
    np.testing.assert_allclose(enu[:, :2], [[block.min_m[0], block.min_m[1]], [block.max_m[0], block.min_m[1]],
                                            [block.max_m[0], block.max_m[1]], [block.min_m[0], block.max_m[1]]],
                               atol=0.01)


def test_plan_rally_points_are_written():
    scenario, traj = swerve()
    m = build_mission(scenario, traj)
    doc = json.loads(formats.write_plan(m, rally_points=[(-35.36, 149.16, 50.0)]))
    assert doc["rallyPoints"]["points"] == [[-35.36, 149.16, 50.0]]


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d.update(fileType="Mission"), "not a QGroundControl plan"),
    (lambda d: d["mission"]["items"][0].update(type="ComplexItem"), "items\\[0\\]: ComplexItem items"),
    (lambda d: d["mission"]["items"][1]["params"].pop(), "items\\[1\\].params: expected 7 values"),
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(4, None), "items\\[1\\].params\\[4\\]: expected a finite"),
    (lambda d: d["mission"]["items"][1].update(command="16"), "items\\[1\\].command: expected int"),
    (lambda d: d["mission"].update(plannedHomePosition=[0, 0, 584]), "plannedHomePosition: lat/lon 0,0"),
    (lambda d: d["mission"].pop("items"), "mission.items: missing"),
    (lambda d: d["geoFence"]["polygons"].append({"inclusion": True, "polygon": [], "version": 1}), "inclusion"),
])
def test_malformed_plan_names_the_field(tmp_path, missions, mutate, match):
    doc = json.loads(formats.write_plan(missions["ardupilot"]))
    mutate(doc)
    f = tmp_path / "bad.plan"
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=match):
        formats.read_mission(f)


def test_plan_not_json(tmp_path):
    f = tmp_path / "bad.plan"
    f.write_text("{\n  oops")
    with pytest.raises(InputError, match="bad.plan: malformed JSON at line 2"):
        formats.read_mission(f)


def test_qgc_null_yaw_reads_as_unset(tmp_path, missions):
    doc = json.loads(formats.write_plan(missions["ardupilot"]))
    doc["mission"]["items"][1]["params"][3] = None  # QGroundControl writes NaN (unset yaw) as null
    f = tmp_path / "qgc.plan"
    f.write_text(json.dumps(doc))
    assert np.isnan(formats.read_mission(f).items[2].param4)


# ----------------------------------------------------------------------------------------- GeoJSON


def test_geojson_has_path_waypoints_and_obstacles_with_heights():
    scenario, traj = swerve()
    m = build_mission(scenario, traj)
    doc = json.loads(formats.write_geojson(m, scenario, traj))
    assert doc["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("planned-path") == 1 and kinds.count("mission-legs") == 1
    n_pos = sum(1 for it in m.items[1:] if it.command in mi.NAV_COMMANDS_WITH_POSITION)
    assert kinds.count("waypoint") == n_pos
    (box,) = [f for f in doc["features"] if f["properties"]["kind"] == "obstacle"]
    assert box["properties"]["top_m"] == 50.0 and box["properties"]["height_m"] == 50.0
    ring = box["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) == 5
    first = next(f for f in doc["features"] if f["properties"]["kind"] == "waypoint")
    lon, lat, alt = first["geometry"]["coordinates"]  # GeoJSON order: longitude first
    assert lon == pytest.approx(scenario.origin.lon_deg, abs=1e-6) and lat == pytest.approx(scenario.origin.lat_deg, abs=1e-6)
    assert alt == pytest.approx(scenario.origin.alt_amsl_m + scenario.start_pos_m[2], abs=0.01)
    path = next(f for f in doc["features"] if f["properties"]["kind"] == "planned-path")
    assert len(path["geometry"]["coordinates"]) == traj.arrival_step + 1


# -------------------------------------------------------------------------------------------- .parm


def test_params_round_trip_and_format(tmp_path, missions):
    m = missions["ardupilot"]
    text = formats.write_params(m)
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    assert all(len(line.split(" ")) == 2 for line in lines)
    assert "AIRSPEED_CRUISE " in text and "WP_RADIUS " in text and "ArduPlane 4.5" in text
    f = tmp_path / "m.parm"
    f.write_text(text)
    assert formats.read_params(f) == m.params


def test_params_reader_takes_mission_planner_commas_and_comments(tmp_path):
    f = tmp_path / "mp.param"
    f.write_text("# saved by Mission Planner\nWP_RADIUS,5\r\nNAVL1_PERIOD\t6  # tuned\n\nTECS_SPDWEIGHT 0.5\n")
    assert formats.read_params(f) == (("WP_RADIUS", 5.0), ("NAVL1_PERIOD", 6.0), ("TECS_SPDWEIGHT", 0.5))


@pytest.mark.parametrize("text, match", [
    ("WP_RADIUS 5 6\n", "line 1: expected 'NAME VALUE', got 3 fields"),
    ("wp_radius 5\n", "line 1: 'wp_radius' is not an ArduPilot parameter name"),
    ("WP_RADIUS nan\n", "line 1: WP_RADIUS: 'nan' is not finite"),
    ("WP_RADIUS 5\nWP_RADIUS 6\n", "line 2: WP_RADIUS given twice"),
    ("# only a comment\n", "no parameters"),
    ("A_VERY_LONG_PARAMETER_NAME 1\n", "not an ArduPilot parameter name"),
])
def test_malformed_params_name_file_and_line(tmp_path, text, match):
    f = tmp_path / "bad.parm"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        formats.read_params(f)


def test_px4_mission_has_no_parameter_file(missions):
    with pytest.raises(InputError, match="no ArduPilot parameters"):
        formats.write_params(missions["px4"])
