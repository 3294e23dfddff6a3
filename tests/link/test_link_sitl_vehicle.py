"""Fake vs real vehicle, from a real ArduPlane 4.6.2 SITL check: a fence left
on board by an earlier upload is reported, undecoded ArduPilot-dialect frames are not "other systems",
fence items read back autocontinue 0, and the fake's parameters carry 4.6's names and storage types."""

from __future__ import annotations

import struct
from dataclasses import replace

import pytest

from mavplan.cli import main
from mavplan.io.wpl import write_waypoints
from mavplan.link import Timeouts, connect, upload_mission
from mavplan.link.connection import MavConnection, VehicleLink
from mavplan.link.testing.arduplane_params import arduplane_params
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission
from mavplan.link.transport import memory_pair

pytestmark = [pytest.mark.link, pytest.mark.slow]

QUICK = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2)
FAST = Timeouts(default_s=0.2, item_s=0.05, retries=3, attempts=1)
CLI_FAST = ["--timeout-s", "0.2", "--item-timeout-s", "0.05", "--retries", "3", "--heartbeat-timeout-s", "3"]
FENCED = sample_mission(10, seed=3, fence_vertices=6)
PLAIN = replace(sample_mission(12, seed=4), fence=(), params=())


def _stale(notes) -> list[str]:
    return [n for n in notes if "still holds" in n and "fence" in n]


def test_a_fence_left_from_an_earlier_upload_is_reported_and_exit_stays_0(tmp_path, capsys):
    wp = tmp_path / "plain.waypoints"
    wp.write_text(write_waypoints(PLAIN))
    with FakeVehicle.udp(QUICK) as v:
        with connect(v.url, heartbeat_timeout_s=3) as link:
            report = upload_mission(link, FENCED, FAST)
        assert report.verified == {"mission": 10, "fence": 6} and len(v.fence) == 6
        with connect(v.url, heartbeat_timeout_s=3) as link:
            report = upload_mission(link, PLAIN, FAST)
        assert report.verified == {"mission": 12}
        (note,) = _stale(report.notes)
        assert "6-item fence from before" in note and "mavplan clear --to URL --fence" in note
        capsys.readouterr()
        assert main(["upload", str(wp), "--to", v.url, *CLI_FAST]) == 0
        err = capsys.readouterr().err
    (line,) = [ln for ln in err.splitlines() if "fence from before" in ln]
    assert line.startswith("mavplan: warning:") and "6-item fence" in line


@pytest.mark.parametrize("fences", [True, False], ids=["fresh", "no-fence-support"])
def test_no_fence_warning_for_a_vehicle_without_one(fences):
    config = QUICK if fences else replace(QUICK, fences=False)   # False: it answers MAV_MISSION_UNSUPPORTED
    with FakeVehicle.udp(config) as v:
        with connect(v.url, heartbeat_timeout_s=3) as link:
            report = upload_mission(link, PLAIN, FAST)
    assert report.verified == {"mission": 12} and _stale(report.notes) == []


def _frame_v2(msgid: int, payload: bytes, sysid: int = 1, compid: int = 1) -> bytes:
    """A MAVLink 2 frame of an id the common dialect does not know (CRC unchecked for unknown ids)."""
    return struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, 0, sysid, compid, msgid & 0xFFFF, msgid >> 16) \
        + payload + b"\x00\x00"


def test_undecoded_ardupilot_dialect_frames_are_not_counted_as_other_systems():
    gcs, vehicle = memory_pair()
    peer = MavConnection(vehicle, 1, 1)
    link = VehicleLink(MavConnection(gcs, 255, 190), 1, 1, 3)
    for msgid in (152, 163, 11030):   # MEMINFO, AHRS, ESC_TELEMETRY_1_TO_4 of ardupilotmega.xml
        vehicle.write(_frame_v2(msgid, bytes(12)))
    peer.send(peer.mav.heartbeat_encode(1, 3, 0, 0, 0))
    msg = link.recv(1.0)
    assert msg is not None and msg.get_type() == "HEARTBEAT"
    assert link.foreign_count == 0 and link.undecoded_count == 3


def test_fence_items_read_back_autocontinue_0_and_still_verify():
    with FakeVehicle.udp(QUICK) as v:
        with connect(v.url, heartbeat_timeout_s=3) as link:
            report = upload_mission(link, FENCED, FAST)
    assert report.verified["fence"] == 6
    assert [it.autocontinue for it in v.fence] == [0] * 6   # observed in ArduPlane 4.6.2 SITL


def test_int16_airspeed_min_truncates_like_arduplane_and_is_reported_changed(tmp_path, capsys):
    # observed in ArduPlane 4.6.2 SITL: AIRSPEED_MIN is an AP_Int16 (PARAM_VALUE type 4), 11.5 reads back 11
    wp = tmp_path / "m.waypoints"
    wp.write_text(write_waypoints(PLAIN))
    parm = tmp_path / "set.parm"
    parm.write_text("AIRSPEED_MIN 11.5\n")
    assert FakeVehicleConfig().params["AIRSPEED_MIN"][1] == "int16"
    assert arduplane_params()["AIRSPEED_MIN"][1] == arduplane_params()["AIRSPEED_MAX"][1] == "int16"
    with FakeVehicle.udp(QUICK) as v:
        assert main(["upload", str(wp), "--to", v.url, *CLI_FAST, "--set-params", str(parm)]) == 7
        assert v.params["AIRSPEED_MIN"] == 11.0
    assert "AIRSPEED_MIN: 11.5 sent, the vehicle holds 11" in capsys.readouterr().err


def test_fake_parameters_are_arduplane_4_6_names_and_types():
    """Observed in ArduPlane 4.6.2 SITL's parameter list."""
    assert not {"TRIM_ARSPD_CM", "ALT_HOLD_RTL"} & set(FakeVehicleConfig().params)
    table = arduplane_params()
    gone = {"ALT_SLOPE_MIN", "ALT_SLOPE_MAXHGT", "TKOFF_THR_IDLE", "FWD_BAT_THR_CUT", "ARSPD_ENABLE",
            "COMPASS_TYPEMASK", "GPS_TYPE", "GPS_TYPE2", "GPS_MIN_DGPS", "GPS_GNSS_MODE", "GPS_RATE_MS",
            "BRD_SER1_RTSCTS", "SERIAL0_OPTIONS"}
    assert not gone & set(table)
    for name in ("GLIDE_SLOPE_MIN", "GLIDE_SLOPE_THR", "GPS1_TYPE", "GPS2_TYPE", "GPS1_GNSS_MODE", "GPS1_RATE_MS",
                 "COMPASS_DISBLMSK", "SERIAL1_OPTIONS", "SCR_ENABLE"):
        assert name in table
    types = {"USE_REV_THRUST": "int32", "FBWB_CLIMB_RATE": "int8", "THR_SLEWRATE": "int8", "TKOFF_ALT": "int16",
             "TKOFF_DIST": "int16", "TKOFF_LVL_ALT": "int16", "ARSPD_WIND_MAX": "float", "ARSPD_WIND_WARN": "float",
             "ARSPD_OFF_PCNT": "int8", "LAND_OPTIONS": "int16", "LAND_WIND_COMP": "float", "BARO_OPTIONS": "int16",
             "RELAY1_PIN": "int16", "AIRSPEED_MIN": "int16", "AIRSPEED_MAX": "int16"}
    assert {n: table[n][1] for n in types} == types

