"""Regressions from the field (issues 14, 9 and 10): a lost final ACK, missions as real ArduPlane stores
them, parameters after a failed mission, what goes on the wire, legacy read-backs, a NaN from the vehicle."""

from __future__ import annotations

import contextlib
import struct
from dataclasses import replace

import pytest

from mavplan.cli import main
from mavplan.errors import InputError, LinkError, MissionMismatchError
from mavplan.io.wpl import write_waypoints
from mavplan.link import Timeouts, connect, upload_mission
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission
from mavplan.link.transport import memory_pair
from mavplan.link.verify import ardupilot_expected, compare_items
from mavplan.mission.items import Mission, MissionItem, home_item

pytestmark = [pytest.mark.link, pytest.mark.slow]

FAST = Timeouts(default_s=0.2, item_s=0.05, retries=3, attempts=1)
QUICK = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2)
CLI_FAST = ["--timeout-s", "0.2", "--item-timeout-s", "0.05", "--retries", "3", "--heartbeat-timeout-s", "3"]
OLD = sample_mission(30, seed=99, alt_m=300.0)
NEW = sample_mission(30, seed=1)


@contextlib.contextmanager
def vehicle_link(config=QUICK, old=OLD.items):
    with FakeVehicle.udp(config, mission=old) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        try:
            yield v, link
        finally:
            link.close()


def holds(v, mission) -> bool:
    return compare_items(tuple(mission.items), v.stored(), seq0_is_home=True, rules=ardupilot_expected).ok


def test_lost_final_ack_is_a_verified_upload_with_exit_0(tmp_path, capsys):
    """Issue 14: only the final MISSION_ACK is lost; the re-sent last item meets a closed transfer and
    ArduPilot's MAV_MISSION_ERROR; the read-back shows the whole mission: exit 0."""
    path = tmp_path / "m.waypoints"
    path.write_text(write_waypoints(NEW))
    with FakeVehicle.udp(replace(QUICK, lose_final_acks=1), mission=OLD.items) as v:
        assert main(["upload", str(path), "--to", v.url, *CLI_FAST]) == 0
    err = capsys.readouterr().err
    assert v.final_acks_lost == 1 and v.errors_outside_transfer >= 1 and v.uploads_completed == 1
    assert "MAV_MISSION_ERROR" in err and "read-back decides" in err
    assert "verified by read-back: 30 mission items" in err
    assert holds(v, NEW)


def test_lost_final_ack_and_a_different_mission_on_board_is_still_a_mismatch():
    """The late NACK is not taken for success either: if the vehicle then holds something else, exit 7."""
    class Forgetful(FakeVehicle):
        def _on_item(self, msg, peer, mtype):
            super()._on_item(msg, peer, mtype)
            if not self.receiving and self.final_acks_lost == 1 and len(self.mission) > 5:
                self.mission = self.mission[:5]    # the vehicle lost items after it stopped answering

    with Forgetful.udp(replace(QUICK, lose_final_acks=1), mission=OLD.items) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        with pytest.raises(MissionMismatchError, match="MAV_MISSION_ERROR.*only the first 5 of the 30"):
            upload_mission(link, NEW, FAST)
        link.close()


def _mavplan_like_mission() -> Mission:
    """What `mavplan plan` writes: DO_CHANGE_SPEED in MAV_FRAME_MISSION, a landing with param4 0."""
    lat, lon = -353632610, 1491652300
    rows = [home_item(lat / 1e7, lon / 1e7, 584.0),
            MissionItem(1, 22, 6, param1=15.0, x_lat_e7=lat, y_lon_e7=lon, z_alt_m=30.0),
            MissionItem(2, 178, 2, param1=0.0, param2=17.3, param3=-1.0),
            MissionItem(3, 16, 6, param2=12.0, x_lat_e7=lat + 900, y_lon_e7=lon + 700, z_alt_m=40.123),
            MissionItem(4, 178, 2, param1=0.0, param2=19.1, param3=-1.0),
            MissionItem(5, 16, 6, param2=9.0, x_lat_e7=lat + 1900, y_lon_e7=lon + 900, z_alt_m=80.95),
            MissionItem(6, 189, 6, x_lat_e7=lat + 3000, y_lon_e7=lon, z_alt_m=0.0),
            MissionItem(7, 16, 6, param2=20.0, x_lat_e7=lat + 2500, y_lon_e7=lon, z_alt_m=15.0),
            MissionItem(8, 21, 6, x_lat_e7=lat + 3000, y_lon_e7=lon, z_alt_m=0.0)]
    return Mission(tuple(rows), lat / 1e7, lon / 1e7, 584.0,
                   params=(("WP_RADIUS", 20.0), ("AIRSPEED_CRUISE", 17.0)))


def test_a_mavplan_mission_verifies_on_arduplanes_terms_and_its_parameters_are_set():
    """Issue 9 point 0: ArduPlane reads DO_CHANGE_SPEED back in frame 0 and NAV_LAND's param4 as 1."""
    mission = _mavplan_like_mission()
    with vehicle_link() as (v, link):
        report = upload_mission(link, mission, FAST, send_params=True)
    assert report.verified == {"mission": 9}
    assert [p.status for p in report.params] == ["ok", "ok"] and v.params["WP_RADIUS"] == 20.0
    stored = v.stored()
    assert (stored[2].frame, stored[4].frame, stored[8].param4) == (0, 0, 1.0)
    assert stored[5].z_alt_m == pytest.approx(80.94, abs=1e-5)           # whole centimetres, truncated
    as_sent = compare_items(mission.items, stored, seq0_is_home=True)   # the old comparison: exit 7
    assert not as_sent.ok and "frame 2 sent, 0 on board" in as_sent.describe()


def test_parameters_are_set_even_when_the_mission_does_not_verify_and_the_error_says_so():
    class RoundingVehicle(FakeVehicle):
        def _on_item(self, msg, peer, mtype):
            msg.z = float(round(msg.z))
            super()._on_item(msg, peer, mtype)

    with RoundingVehicle.udp(QUICK) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        with pytest.raises(MissionMismatchError) as info:
            upload_mission(link, NEW, FAST, send_params=True)
        link.close()
    msg = str(info.value)
    assert "altitude" in msg and "parameters set anyway although the mission is NOT verified" in msg
    assert "0 parameter(s) refused and 0 changed (2 set as sent)" in msg
    assert v.params["WP_RADIUS"] == 30.0 and v.params["AIRSPEED_CRUISE"] == 22.5


def test_truncated_new_mission_after_a_failed_upload_exits_7():
    """The old mission was shorter: a NACK at item 10 leaves only new items 0..9: a different mission."""
    short_old = sample_mission(5, seed=42, alt_m=300.0)
    with vehicle_link(replace(QUICK, nack_result=5, nack_at_seq=10), old=short_old.items) as (v, link):
        with pytest.raises(MissionMismatchError, match="only the first 10 of the 30"):
            upload_mission(link, NEW, FAST)
    assert len(v.stored()) == 10


@pytest.mark.parametrize("bad, what", [
    (MissionItem(5, 16, 1, x_lat_e7=10 ** 15, y_lon_e7=0, z_alt_m=10.0), "does not fit MISSION_ITEM_INT's int32"),
    (MissionItem(5, 16, 6, x_lat_e7=1, y_lon_e7=1, z_alt_m=1e39), "beyond a float32"),
    (MissionItem(5, 70000, 2), "is not a MAV_CMD"),
    (MissionItem(5, 16, 40, x_lat_e7=1, y_lon_e7=1), "is not a MAV_FRAME"),
    (MissionItem(5, 18, 6, param1=2.0, param4=float("nan"), x_lat_e7=1, y_lon_e7=1),   # LOITER_TURNS: no NaN yaw
         "ArduPilot would refuse it"),
    (MissionItem(5, 177, 2, param1=99.0, param2=1.0), "DO_JUMP to item 99"),
    (MissionItem(5, 16, 6, current=2, x_lat_e7=1, y_lon_e7=1), "guided-mode command"),
])
def test_everything_on_the_wire_is_checked_before_mission_count(bad, what):
    mission = replace(NEW, items=NEW.items[:5] + (bad,) + tuple(replace(it, seq=it.seq + 1) for it in NEW.items[5:]))
    with vehicle_link() as (v, link):
        with pytest.raises(InputError, match=what):
            upload_mission(link, mission, FAST)
    assert v.items_received == 0 and holds(v, OLD)     # no MISSION_COUNT went out: nothing changed


def test_a_send_that_fails_after_mission_count_is_read_back_and_reported():
    with vehicle_link() as (v, link):
        real_send = link.send

        def send(msg):
            if msg.get_type() == "MISSION_ITEM_INT" and msg.seq == 10:
                raise struct.error("'i' format requires -2147483648 <= number <= 2147483647")
            real_send(msg)

        link.send = send
        with pytest.raises(MissionMismatchError) as info:
            upload_mission(link, NEW, FAST)
    msg = str(info.value)
    assert "could not send item 10/30 after MISSION_COUNT" in msg and "MIXED" in msg and "items 1..9" in msg


def test_a_legacy_float_read_back_differing_by_float32_rounding_is_verified():
    """A vehicle that answers MISSION_REQUEST_INT with legacy MISSION_ITEM: lat/lon come back as float32
    degrees (±40 degE7 here); that is not a MIXED mission."""
    class LegacyVehicle(FakeVehicle):
        def _on_request(self, msg, peer, mtype, legacy):
            super()._on_request(msg, peer, mtype, legacy=True)

    with LegacyVehicle.udp(QUICK, mission=OLD.items) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        report = upload_mission(link, NEW, FAST)
        link.close()
    assert report.verified == {"mission": 30}


def test_nan_altitude_from_the_vehicle_on_download_names_the_vehicle_and_item(tmp_path, capsys):
    gcs, veh = memory_pair()
    mission = sample_mission(8)
    with FakeVehicle.udp(QUICK, mission=mission.items) as v:
        with v.lock:
            v.mission[5] = replace(v.mission[5], z_alt_m=float("nan"))
        out = tmp_path / "o.waypoints"
        assert main(["download", "--from", v.url, "--out", str(out), *CLI_FAST]) == 6
    err = capsys.readouterr().err
    assert "the vehicle (system 1, ArduPilot) sent item 5" in err and "altitude nan" in err
    assert "mission: item 5" not in err and not out.exists()
    gcs.close(), veh.close()


def test_fake_answers_an_item_outside_a_transfer_with_mav_mission_error():
    with vehicle_link() as (v, link):
        link.send(link.mav.mission_item_int_encode(1, 1, 3, 6, 16, 0, 1, 0, 0, 0, 0, 1, 1, 10.0, 0))
        while (msg := link.recv(2.0)) is not None and msg.get_type() != "MISSION_ACK":
            pass
    assert msg is not None and msg.type == 1 and v.errors_outside_transfer == 1
    assert holds(v, OLD)


def test_a_late_error_ack_arriving_before_the_read_backs_count_does_not_fail_it():
    """A second MAV_MISSION_ERROR for a re-sent last item (a duplicate) can arrive when the read-back has
    just asked for the list: ArduPilot never answers MISSION_REQUEST_LIST with ERROR, so it is stale."""
    class LateError(FakeVehicle):
        sent = 0

        def _handle(self, msg):
            if msg.get_type() == "MISSION_REQUEST_LIST" and self.sent == 0:
                self.sent += 1
                self._ack((msg.get_srcSystem(), msg.get_srcComponent()), 1, 0)
            super()._handle(msg)

    with LateError.udp(replace(QUICK, lose_final_acks=1), mission=OLD.items) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        report = upload_mission(link, NEW, FAST)
        link.close()
    assert v.sent == 1 and report.verified == {"mission": 30}


def test_lost_final_ack_when_the_last_item_went_out_twice_for_a_duplicated_request():
    """The re-sent last item can also be the answer to a duplicated request (seen at 10 % loss, seed 53)."""
    class Doubling(FakeVehicle):
        def _request(self):
            super()._request()
            if self.request_i == self.rx_count - 1:
                super()._request()

    with Doubling.udp(replace(QUICK, lose_final_acks=1), mission=OLD.items) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        report = upload_mission(link, NEW, replace(FAST, item_s=5.0))   # no timeout resend: only the duplicate
        link.close()
    assert report.verified == {"mission": 30} and v.errors_outside_transfer >= 1
    assert any("re-sent last item" in n for n in report.notes)


def test_lost_final_ack_when_the_link_duplicated_the_last_item():
    """A link that duplicates a datagram re-sends the last item for us: its MAV_MISSION_ERROR is no refusal
    (seen at 30 % loss, seed 45), while another NACK of a single send still is (test_link_faults)."""
    class Echo(FakeVehicle):
        def _on_item(self, msg, peer, mtype):
            super()._on_item(msg, peer, mtype)
            if int(msg.seq) == self.rx_count - 1 and self.final_acks_lost == 1 and self.errors_outside_transfer == 0:
                super()._on_item(msg, peer, mtype)    # the same datagram again

    with Echo.udp(replace(QUICK, lose_final_acks=1), mission=OLD.items) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        report = upload_mission(link, NEW, replace(FAST, item_s=5.0))
        link.close()
    assert report.verified == {"mission": 30} and v.errors_outside_transfer == 1
