"""``.plan``: QGroundControl's loader rules on every plan written, a plan QGC saved, fences, errors."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mavplan.errors import InputError
from mavplan.mission import items as mi
from mavplan.core.geodesy import geodetic_to_enu
from mavplan.core.scenario import Box
from mavplan.io.mission_file import read_mission
from mavplan.io.qgc_plan import YAW_PARAM4_COMMANDS, RallyPoint, qgc_problems, read_qgc_plan, write_plan
from mavplan.mission.build import build_mission, plan_mission
from mavplan.mission.options import MissionOptions

from synthetic_mission import swerve


DATA = Path(__file__).resolve().parents[1] / "data"
# Saved by QGroundControl (groundStation "QGroundControl"): a PX4 mission with an inclusion polygon, six
# exclusion circles, a camera-mode item with null params and a null yaw on every waypoint.  From the public
# repository asd65241/HKU-UAS-obstacle-avoidance, file mission.plan (commit b3d2348).
QGC_SAVED = DATA / "qgc-saved-hku-uas.plan"


def _yaw_unset(m: mi.Mission) -> mi.Mission:
    """``m`` as a .plan gives it back: an unused yaw (param4 0 on a NAV command) is QGC's null, NaN."""
    home = 1 if m.autopilot == "ardupilot" else 0  # the home row is plannedHomePosition, not an item
    items = m.items[:home] + tuple(dataclasses.replace(it, param4=float("nan")) if it.command in YAW_PARAM4_COMMANDS
                                   and it.param4 == 0.0 else it for it in m.items[home:])
    return dataclasses.replace(m, items=items, params=())


def _same(a: mi.Mission, b: mi.Mission) -> bool:
    return repr(a) == repr(b)  # NaN-aware: NaN != NaN, but its repr is the same


def _written_plans(missions) -> dict[str, str]:
    """Every kind of .plan mavplan writes: both autopilots, a landing, fences of every shape, rally points."""
    scenario, traj = swerve()
    fenced = build_mission(scenario, traj, MissionOptions(fence=True))
    shapes = read_qgc_plan(QGC_SAVED).mission.fence  # an inclusion polygon and exclusion circles
    return {
        **{name: write_plan(m) for name, m in missions.items()},
        "fence": write_plan(fenced),
        "circles": write_plan(dataclasses.replace(fenced, fence=fenced.fence + tuple(
            dataclasses.replace(f, seq=len(fenced.fence) + k) for k, f in enumerate(shapes)))),
        "rally": write_plan(missions["ardupilot"], rally_points=[(-35.36, 149.16, 50.0)]),
    }


def test_every_plan_written_follows_qgroundcontrols_loader_rules(missions):
    for name, text in _written_plans(missions).items():
        doc = json.loads(text)
        assert qgc_problems(doc) == [], name
        m = doc["mission"]
        assert m["version"] == 2 and m["globalPlanAltitudeMode"] == 1 and isinstance(m["firmwareType"], int)
        assert doc["geoFence"]["version"] == 2 and doc["rallyPoints"]["version"] == 2
        for item in m["items"]:
            keys = {"AltitudeMode", "Altitude", "AMSLAltAboveTerrain"} & set(item)
            assert keys in (set(), {"AltitudeMode", "Altitude", "AMSLAltAboveTerrain"}), item
            assert isinstance(item["autoContinue"], bool) and item["type"] == "SimpleItem"
            if item["command"] in YAW_PARAM4_COMMANDS:
                assert item["params"][3] is None  # an unset yaw, as QGC writes it
            if keys:
                assert item["frame"] == 3 and item["AltitudeMode"] == 1 and item["Altitude"] == item["params"][6]
                assert item["AMSLAltAboveTerrain"] is None
            else:
                assert item["frame"] == 2  # DO_ commands: no position, no altitude keys


def test_qgc_problems_sees_what_qgroundcontrol_refuses(missions):
    doc = json.loads(write_plan(missions["ardupilot"]))
    del doc["mission"]["items"][1]["AMSLAltAboveTerrain"]
    doc["mission"]["items"][2]["params"][3] = "north"
    doc["geoFence"]["polygons"] = [{"inclusion": False, "polygon": [[1, 2]], "version": 1}]
    assert qgc_problems(doc) == ["mission.items[1].AMSLAltAboveTerrain: missing",
                                 "mission.items[2].params: param1-4 must be numbers or null",
                                 "geoFence.polygons[0].polygon: must be 3 or more [lat, lon]"]


def test_a_plan_qgroundcontrol_saved_is_read():
    doc = json.loads(QGC_SAVED.read_text())
    assert doc["groundStation"] == "QGroundControl" and qgc_problems(doc) == []
    plan = read_qgc_plan(QGC_SAVED)
    m = plan.mission
    assert m.autopilot == "px4" and len(m.items) == len(doc["mission"]["items"]) == 16  # no home row on PX4
    assert (m.home_lat_deg, m.home_lon_deg, m.home_alt_amsl_m) == (38.14479831252449, -76.42773638527646, 0.0)
    camera, speed, takeoff = m.items[:3]
    assert camera.command == 530 and camera.frame == mi.FRAME_MISSION and np.isnan(camera.param3)
    assert speed.command == mi.CMD_DO_CHANGE_SPEED and speed.param2 == 12.0
    assert takeoff.command == mi.CMD_NAV_TAKEOFF and takeoff.frame == mi.FRAME_GLOBAL_RELATIVE_ALT_INT
    assert np.isnan(takeoff.param4) and takeoff.z_alt_m == 50.0 and takeoff.x_lat_e7 == 381447983
    assert m.items[-1].command == mi.CMD_NAV_RETURN_TO_LAUNCH
    kinds = [f.command for f in m.fence]
    assert kinds == [mi.CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION] * 12 + [mi.CMD_NAV_FENCE_CIRCLE_EXCLUSION] * 6
    assert m.fence[0].param1 == 12.0 and m.fence[12].param1 == pytest.approx(50.06215989965696)
    assert plan.cruise_speed_m_s == 15.0 and plan.rally_points == ()


def test_a_plan_qgroundcontrol_saved_survives_a_round_trip(tmp_path):
    m = read_qgc_plan(QGC_SAVED).mission
    f = tmp_path / "again.plan"
    f.write_text(write_plan(m))
    doc = json.loads(f.read_text())
    assert qgc_problems(doc) == []
    assert [c["inclusion"] for c in doc["geoFence"]["circles"]] == [False] * 6
    assert [p["inclusion"] for p in doc["geoFence"]["polygons"]] == [True]
    assert _same(read_qgc_plan(f).mission, m)


def test_plan_round_trip_with_fence(tmp_path):
    scenario, traj = swerve()
    m = build_mission(scenario, traj, MissionOptions(fence=True))
    assert len(m.fence) == 4
    f = tmp_path / "m.plan"
    f.write_text(write_plan(m))
    back = read_mission(f)
    assert _same(back, _yaw_unset(m))
    doc = json.loads(f.read_text())
    assert doc["fileType"] == "Plan" and doc["mission"]["firmwareType"] == 3
    assert doc["mission"]["plannedHomePosition"] == [m.home_lat_deg, m.home_lon_deg, m.home_alt_amsl_m]
    assert len(doc["mission"]["items"]) == len(m.items) - 1  # home is plannedHomePosition, not an item
    assert [p["inclusion"] for p in doc["geoFence"]["polygons"]] == [False]
    assert doc["rallyPoints"] == {"points": [], "version": 2}


def test_plan_round_trip_px4(tmp_path, missions):
    f = tmp_path / "m.plan"
    f.write_text(write_plan(missions["px4"]))
    assert json.loads(f.read_text())["mission"]["firmwareType"] == 12
    assert _same(read_mission(f), _yaw_unset(missions["px4"]))


def test_rally_points_round_trip(tmp_path, missions):
    f = tmp_path / "r.plan"
    f.write_text(write_plan(missions["ardupilot"], rally_points=[(-35.36, 149.16, 50.0)]))
    assert read_qgc_plan(f).rally_points == (RallyPoint(-35.36, 149.16, 50.0),)


def test_fence_leaves_out_a_box_the_mission_flies_over():
    scenario, traj = swerve()
    low = Box((150.0, -5.0, -10.0), (160.0, 5.0, 4.0), "low-shed")  # the plan passes over it at 10 m
    scenario = dataclasses.replace(scenario, obstacles=scenario.obstacles + (low,))
    build = plan_mission(scenario, traj, MissionOptions(fence=True))
    assert len(mi.fence_polygons(build.mission)) == 1
    assert any("obstacles[1] (low-shed) left out" in n for n in build.notes)
    # the one polygon kept is the real footprint of the block the plan flies around
    (poly,) = mi.fence_polygons(build.mission)
    lat, lon = np.array(poly).T / 1e7
    enu = geodetic_to_enu(scenario.origin, lat, lon, np.full(len(lat), scenario.origin.alt_amsl_m))
    block = scenario.obstacles[0]
    np.testing.assert_allclose(enu[:, :2], [[block.min_m[0], block.min_m[1]], [block.max_m[0], block.min_m[1]],
                                            [block.max_m[0], block.max_m[1]], [block.min_m[0], block.max_m[1]]],
                               atol=0.01)


def test_plan_rally_points_are_written():
    scenario, traj = swerve()
    m = build_mission(scenario, traj)
    doc = json.loads(write_plan(m, rally_points=[(-35.36, 149.16, 50.0)]))
    assert doc["rallyPoints"]["points"] == [[-35.36, 149.16, 50.0]]


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d.update(fileType="Mission"), "not a QGroundControl plan"),
    (lambda d: d["mission"]["items"][0].update(type="ComplexItem"), "items\\[0\\]: ComplexItem items"),
    (lambda d: d["mission"]["items"][1]["params"].pop(), "items\\[1\\].params: expected 7 values"),
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(4, None), "items\\[1\\].params\\[4\\]: expected a finite"),
    (lambda d: d["mission"]["items"][1].update(command="16"), "items\\[1\\].command: expected int"),
    (lambda d: d["mission"].update(plannedHomePosition=[0, 0, 584]), "plannedHomePosition: lat/lon 0,0"),
    (lambda d: d["mission"].pop("items"), "mission.items: missing"),
    (lambda d: d["geoFence"]["polygons"].append({"inclusion": True, "polygon": [], "version": 1}),
     "geoFence.polygons\\[0\\]: a polygon needs at least 3 vertices"),
    (lambda d: d["mission"]["items"][1].pop("AMSLAltAboveTerrain"), "items\\[1\\].AMSLAltAboveTerrain: missing"),
    (lambda d: d["mission"]["items"][1].update(Altitude=99.5), "items\\[1\\]: Altitude 99.5 differs from params"),
    (lambda d: d["mission"]["items"][1].update(AltitudeMode=9), "items\\[1\\].AltitudeMode: expected"),
    (lambda d: d["geoFence"]["circles"].append({"circle": {"center": [-35.3, 149.1], "radius": -5}, "inclusion": True,
                                                "version": 1}), "geoFence.circles\\[0\\].circle.radius: must be > 0"),
    (lambda d: d["rallyPoints"]["points"].append([95, 149.1, 50]), "rallyPoints.points\\[0\\]: lat/lon 95"),
])
def test_malformed_plan_names_the_field(tmp_path, missions, mutate, match):
    doc = json.loads(write_plan(missions["ardupilot"]))
    mutate(doc)
    f = tmp_path / "bad.plan"
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=match):
        read_mission(f)


def test_plan_not_json(tmp_path):
    f = tmp_path / "bad.plan"
    f.write_text("{\n  oops")
    with pytest.raises(InputError, match="bad.plan: malformed JSON at line 2"):
        read_mission(f)


def test_qgc_null_yaw_reads_as_unset(tmp_path, missions):
    doc = json.loads(write_plan(missions["ardupilot"]))
    doc["mission"]["items"][1]["params"][3] = None  # QGroundControl writes NaN (unset yaw) as null
    f = tmp_path / "qgc.plan"
    f.write_text(json.dumps(doc))
    assert np.isnan(read_mission(f).items[2].param4)


