"""ArduPlane's storage rules (``mavplan.link.ardupilot_storage``, written from AP_Mission.cpp): what a
download returns after an upload, and what ArduPlane refuses."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from mavplan.link import ardupilot_storage as aps
from mavplan.link.verify import ardupilot_expected, compare_items, item_differences
from mavplan.mission.items import MissionItem

POS = dict(x_lat_e7=-353632610, y_lon_e7=1491652300)
WP = MissionItem(3, 16, 6, param2=15.0, z_alt_m=100.0, **POS)


def test_do_change_speed_keeps_no_frame_and_no_position():
    sent = MissionItem(2, 178, 2, param1=0.0, param2=17.3, param3=-1.0, param4=4.0)
    back = aps.readback(sent)
    assert (back.frame, back.x_lat_e7, back.y_lon_e7, back.z_alt_m) == (0, 0, 0, 0.0)
    assert (back.param1, back.param2, back.param3, back.param4) == (0.0, aps.f32(17.3), -1.0, 0.0)
    # the bug of issue 9: compared as sent, frame 2 vs 0 is a mismatch; on ArduPilot's terms it is not
    assert item_differences(sent, back) == ("frame 2 sent, 0 on board", "param4 4 sent, 0 on board")
    assert compare_items((MissionItem(0, 16, 0), sent), (MissionItem(0, 16, 0), back), True,
                         rules=ardupilot_expected).ok


def test_plane_waypoint_keeps_whole_radius_and_passby_up_to_255_and_drops_param1():
    back = aps.readback(replace(WP, param1=5.0, param2=15.7, param3=300.0, param4=float("nan")))
    assert (back.param1, back.param2, back.param3, back.param4) == (0.0, 15.0, 255.0, 0.0)
    assert back.frame == 3 and (back.x_lat_e7, back.y_lon_e7) == (WP.x_lat_e7, WP.y_lon_e7)


def test_land_reads_param4_back_as_a_direction_and_loiter_keeps_a_signed_whole_radius():
    land = MissionItem(9, 21, 6, param1=12.6, z_alt_m=0.0, **POS)
    assert aps.readback(land).param4 == 1.0 and aps.readback(land).param1 == 12.0
    assert aps.readback(replace(land, param4=-1.0)).param4 == -1.0
    assert aps.readback(replace(land, param4=float("nan"))).param4 == 1.0
    loiter = MissionItem(9, 17, 6, param3=-80.6, z_alt_m=50.0, **POS)
    assert aps.readback(loiter).param3 == -80.0


def test_altitude_is_whole_centimetres_truncated_and_frames_read_back_as_arduplane_stores_them():
    assert aps.readback(replace(WP, z_alt_m=80.95)).z_alt_m == pytest.approx(80.94, abs=1e-5)  # 8094.9995 cm
    assert aps.readback(replace(WP, z_alt_m=100.07)).z_alt_m == pytest.approx(100.07, abs=1e-5)
    assert aps.readback(replace(WP, z_alt_m=-0.015)).z_alt_m == pytest.approx(-0.01, abs=1e-6)
    assert [aps.readback(replace(WP, frame=f)).frame for f in (0, 2, 3, 5, 6, 10, 11)] == [0, 0, 3, 0, 3, 10, 10]


@pytest.mark.parametrize("item, result", [
    (MissionItem(5, 19, 6, param4=float("nan"), **POS), 9),            # NaN only where AP_Mission allows it
    (MissionItem(5, 18, 6, param4=float("nan"), **POS), 9),            # (LOITER_TIME/TURNS refused in 4.6.2 SITL)
    (MissionItem(5, 16, 6, param2=float("inf"), **POS), 7),
    (MissionItem(5, 16, 6, x_lat_e7=900000001, y_lon_e7=0), 10),
    (MissionItem(5, 16, 6, x_lat_e7=1, y_lon_e7=-1800000001), 11),
    (MissionItem(5, 16, 6, z_alt_m=float("nan"), **POS), 12),
    (MissionItem(5, 16, 6, z_alt_m=83000.0, **POS), 12),
    (MissionItem(5, 16, 1, **POS), 2),                                  # MAV_FRAME_LOCAL_NED
    (MissionItem(5, 82, 6, **POS), 3),                                  # spline: not on Plane
    (MissionItem(5, 1, 2), 5),
    (MissionItem(0, 5002, 0, param1=300.0, mission_type=1, **POS), 6),
])
def test_what_arduplane_refuses(item, result):
    with pytest.raises(aps.StorageError) as info:
        aps.readback(item)
    assert info.value.result == result


def test_unknown_command_is_outside_the_model_and_compared_as_sent():
    odd = MissionItem(4, 31000, 2, param1=3.5)
    with pytest.raises(aps.NotModelled):
        aps.readback(odd)
    assert ardupilot_expected(odd) is odd


def test_fence_vertex_reads_back_in_frame_0_with_its_count_only():
    v = MissionItem(2, 5002, 5, param1=4.0, param2=9.0, z_alt_m=30.0, mission_type=1, **POS)
    back = aps.readback(v)
    assert (back.frame, back.param1, back.param2, back.z_alt_m, back.x_lat_e7) == (0, 4.0, 0.0, 0.0, POS["x_lat_e7"])


def test_float_to_integer_conversion_is_x86_sitls():
    assert aps.to_int(15.99, 16, False) == 15 and aps.to_int(-5.0, 16, False) == 65531
    assert aps.to_int(1e12, 16, False) == 0 and aps.to_int(math.nan, 8, False) == 0
    assert aps.to_int(-3.7, 8, True) == -3


def test_values_arduplane_keeps_differently_are_told_and_refusals_stop_the_upload():
    from types import SimpleNamespace

    from mavplan.errors import InputError
    from mavplan.link.vehicle_rules import check_for_vehicle

    ardupilot, other = SimpleNamespace(is_ardupilot=True), SimpleNamespace(is_ardupilot=False)
    items = (MissionItem(0, 16, 0, **POS), replace(WP, seq=1, param2=300.0), MissionItem(2, 178, 2, param2=20.0))
    (note,) = check_for_vehicle(ardupilot, items, "upload mission")
    assert "item 1 param2 300 as 255" in note and "item 2" not in note
    assert check_for_vehicle(other, items, "upload mission") == ()
    bad = items + (MissionItem(3, 19, 6, param4=float("nan"), **POS),)
    with pytest.raises(InputError, match=r"item 3 \(command 19\): ArduPilot would refuse it.*INVALID_PARAM4"):
        check_for_vehicle(ardupilot, bad, "upload mission")
