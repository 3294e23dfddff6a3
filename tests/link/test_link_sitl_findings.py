"""Regressions from a real ArduPlane 4.6.2 SITL check: what the vehicle accepted or changed, pinned on the fake
vehicle (which stores through ``mavplan.link.ardupilot_storage``) and on the writers."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from conftest import fw_plan_json
from mavplan.cli import main
from mavplan.io.qgc_plan import YAW_PARAM4_COMMANDS, write_plan
from mavplan.io.wpl import write_waypoints
from mavplan.link import ardupilot_storage as aps
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig
from mavplan.mission.build import build_mission
from mavplan.mission.items import MissionItem
from mavplan.mission.options import MissionOptions

pytestmark = [pytest.mark.link, pytest.mark.slow]

QUICK = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2)
FAST = ["--timeout-s", "0.5", "--item-timeout-s", "0.1", "--retries", "3", "--heartbeat-timeout-s", "3"]
POS = dict(x_lat_e7=-353632622, y_lon_e7=1491652374, z_alt_m=30.0)


def test_loiter_with_an_unset_yaw_is_accepted_and_loiter_turns_and_time_are_not():
    # SITL 4.6.2: NAV_LOITER_UNLIM with param4 NaN is ACKed and reads back 0; LOITER_TURNS/TIME are refused (ACK 9)
    assert aps.readback(MissionItem(3, 17, 3, param3=60.0, param4=math.nan, **POS)).param4 == 0.0
    for command in (18, 19):
        with pytest.raises(aps.StorageError) as info:
            aps.readback(MissionItem(3, command, 3, param1=2.0, param4=math.nan, **POS))
        assert info.value.result == 9  # MAV_MISSION_INVALID_PARAM4
    # so the .plan writer may leave only the yaws ArduPilot takes unset
    assert 17 in YAW_PARAM4_COMMANDS and not {18, 19} & YAW_PARAM4_COMMANDS


def test_a_loiter_ended_qgc_plan_uploads_to_an_arduplane(tmp_path, paper_plan_of, capsys):
    # Every loiter-ended .plan exited 2 ("ArduPilot would refuse it, param4 nan") before the fix.
    scenario, traj = paper_plan_of(2)
    mission = build_mission(scenario, traj, MissionOptions(end="loiter"))
    assert any(it.command == 17 for it in mission.items)
    path = tmp_path / "p2.plan"
    path.write_text(write_plan(mission))
    doc = json.loads(path.read_text())
    loiter = [it for it in doc["mission"]["items"] if it.get("command") == 17]
    assert loiter and loiter[0]["params"][3] is None
    with FakeVehicle.tcp(QUICK) as vehicle:
        code = main(["upload", str(path), "--to", vehicle.url, *FAST])
        assert code == 0, capsys.readouterr().err
        stored = [it for it in vehicle.mission if it.command == 17]
        assert stored and stored[0].param4 == 0.0


@pytest.mark.slow
def test_envelope_parm_airspeed_min_is_a_whole_number(tmp_path, capsys):
    # AIRSPEED_MIN is an AP_Int16 in ArduPlane 4.6: 11.5 read back 11 and every -fw upload with --set-params exited 7
    parm = tmp_path / "fw.parm"
    code = main(["export", str(fw_plan_json("paper-2-fw")), "--params", str(parm), "--quiet"])
    assert code == 0, capsys.readouterr().err
    values = dict(line.split()[:2] for line in parm.read_text().splitlines() if line and not line.startswith("#"))
    assert float(values["AIRSPEED_MIN"]).is_integer()
    assert float(values["AIRSPEED_MAX"]).is_integer()


def test_an_upload_to_a_vehicle_still_booting_waits_for_its_mission_storage(tmp_path, paper_plan_of, capsys):
    # SITL 4.6.2 just started: heartbeats, then MAV_MISSION_NO_SPACE to a 52-item count (AP_Mission::init had
    # not run); the same upload a few seconds later verified.  mavplan tries a NO_SPACE count once more.
    path = tmp_path / "p2.waypoints"
    path.write_text(write_waypoints(build_mission(*paper_plan_of(2))))
    with FakeVehicle.tcp(dataclasses.replace(QUICK, storage_ready_after_s=1.5)) as vehicle:
        assert main(["upload", str(path), "--to", vehicle.url, *FAST]) == 0
        assert "mission storage is ready" in capsys.readouterr().err
    with FakeVehicle.tcp(dataclasses.replace(QUICK, max_items=10)) as vehicle:   # a real NO_SPACE stays one
        assert main(["upload", str(path), "--to", vehicle.url, *FAST]) == 6
        assert "does not fit in the vehicle's mission storage" in capsys.readouterr().err.splitlines()[-1]
