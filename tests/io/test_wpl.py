"""``.waypoints`` (QGC WPL 110): round trips, pymavlink's own loader, Mission Planner's files, errors."""

from __future__ import annotations

import dataclasses

import pytest

from mavplan.errors import InputError
from mavplan.mission import items as mi
from mavplan.io.mission_file import read_mission
from mavplan.io.qgc_plan import write_plan
from mavplan.io.wpl import write_waypoints



def _without_extras(m: mi.Mission) -> mi.Mission:
    """What a .waypoints file carries: items and home (no fence, no parameters)."""
    return dataclasses.replace(m, fence=(), params=())


# -------------------------------------------------------------------------------------- .waypoints


@pytest.mark.parametrize("name", ["ardupilot", "px4", "land"])
def test_waypoints_round_trip(tmp_path, missions, name):
    m = missions[name]
    f = tmp_path / "m.waypoints"
    f.write_text(write_waypoints(m))
    back = read_mission(f, autopilot=m.autopilot)
    assert back == _without_extras(m)


def test_waypoints_text_layout(missions):
    text = write_waypoints(missions["ardupilot"])
    assert "\r" not in text and text.endswith("\n")
    lines = text.split("\n")[:-1]
    assert lines[0] == "QGC WPL 110"
    rows = [line.split("\t") for line in lines[1:]]
    assert all(len(r) == 12 for r in rows)
    assert rows[0][:4] == ["0", "1", "0", "16"]  # home row first, as Mission Planner writes it: current 1,
    assert all(r[1] == "0" for r in rows[1:])    # MAV_FRAME_GLOBAL, NAV_WAYPOINT
    assert all(len(r[8].split(".")[1]) >= 8 and len(r[9].split(".")[1]) >= 8 for r in rows)
    assert {r[2] for r in rows[2:]} == {"3"}  # relative altitude (the float spelling of frame 6)


def test_px4_waypoints_file_still_starts_with_home(missions):
    m = missions["px4"]
    rows = write_waypoints(m).split("\n")[1:-1]
    assert len(rows) == len(m.items) + 1
    assert rows[0].split("\t")[8:11] == [f"{m.home_lat_deg:.8f}", f"{m.home_lon_deg:.8f}", f"{m.home_alt_amsl_m:.8f}"]


@pytest.mark.parametrize("name", ["ardupilot", "px4", "land"])
def test_pymavlink_loads_the_waypoints_file_unchanged(tmp_path, missions, name):
    from pymavlink import mavwp

    m = missions[name]
    f = tmp_path / "m.waypoints"
    f.write_text(write_waypoints(m))
    loader = mavwp.MAVWPLoader()
    rows = list(m.items) if m.autopilot == "ardupilot" else \
        [mi.home_item(m.home_lat_deg, m.home_lon_deg, m.home_alt_amsl_m)] + list(m.items)
    assert loader.load(str(f)) == len(rows)
    for k, (w, it) in enumerate(zip(loader.wpoints, rows)):
        current = 1 if k == 0 else it.current  # Mission Planner's home-row marker (ArduPilot stores no current)
        assert (w.seq, w.command, w.current, w.autocontinue) == (k, it.command, current, it.autocontinue)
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
    m = read_mission(f)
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
        read_mission(f)
    assert str(f) in str(err.value) and match in str(err.value)


def test_writers_refuse_bad_values(missions):
    m = missions["ardupilot"]
    bad_alt = dataclasses.replace(m, items=(m.items[0], dataclasses.replace(m.items[1], z_alt_m=float("nan"))) + m.items[2:])
    with pytest.raises(InputError, match="item 1: altitude"):
        write_waypoints(bad_alt)
    null_island = dataclasses.replace(m, items=m.items[:2] + (dataclasses.replace(m.items[2], x_lat_e7=0, y_lon_e7=0),)
                                      + m.items[3:])
    with pytest.raises(InputError, match="item 2: lat/lon 0,0"):
        write_plan(null_island)
    with pytest.raises(InputError, match="home_lat_deg"):
        write_waypoints(dataclasses.replace(m, home_lat_deg=float("inf")))


def test_unknown_suffix_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="unknown mission file type '.kml'"):
        read_mission(tmp_path / "m.kml")
    with pytest.raises(InputError, match="no such waypoints file"):
        read_mission(tmp_path / "none.waypoints")


