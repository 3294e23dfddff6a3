"""Faults: every MAV_MISSION_RESULT nack, a silent vehicle, a reboot mid-upload, a foreign system id,
MAVLink 2 signing, refused and changed parameters, and the mixed old/new mission they leave behind."""

from __future__ import annotations

import contextlib
import time
from dataclasses import replace

import pytest

from mavplan.errors import LinkError, MissionMismatchError
from mavplan.link import Timeouts, connect, upload_mission
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission
from mavplan.link.mission_protocol import MISSION_RESULTS
from mavplan.link.verify import ardupilot_expected, compare_items

pytestmark = [pytest.mark.link, pytest.mark.slow]

FAST = Timeouts(default_s=0.2, item_s=0.05, retries=3, attempts=1)
QUICK = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2)
OLD = sample_mission(30, seed=99, alt_m=300.0)   # what the vehicle held before
NEW = sample_mission(30, seed=1)
KEY = bytes(range(32))


@contextlib.contextmanager
def vehicle_link(config=QUICK, old=OLD.items, **connect_kw):
    with FakeVehicle.udp(config, mission=old) as v:
        link = connect(v.url, heartbeat_timeout_s=connect_kw.pop("heartbeat_timeout_s", 3), **connect_kw)
        try:
            yield v, link
        finally:
            link.close()


def onboard_vs(vehicle, mission):
    return compare_items(tuple(mission.items), vehicle.stored(), seq0_is_home=True,
                        rules=ardupilot_expected)


NACKS = [r for r in MISSION_RESULTS if r not in (0, 13)]


@pytest.mark.parametrize("result", NACKS, ids=[MISSION_RESULTS[r][0] for r in NACKS])
def test_each_nack_at_the_count_is_its_own_clear_error_and_the_old_mission_stays(result):
    with vehicle_link(replace(QUICK, nack_result=result, nack_at_seq=-1)) as (v, link):
        with pytest.raises(LinkError) as info:
            upload_mission(link, NEW, FAST)
    msg = str(info.value)
    assert type(info.value) is LinkError          # nothing changed on board: not a mismatch (exit 6)
    assert MISSION_RESULTS[result][0] in msg and MISSION_RESULTS[result][1] in msg
    assert "none of the 29 items sent are on board" in msg
    assert onboard_vs(v, OLD).ok                  # the old mission is still there


def test_nack_messages_are_distinct():
    texts = {MISSION_RESULTS[r][1] for r in MISSION_RESULTS}
    assert len(texts) == len(MISSION_RESULTS) == 16


@pytest.mark.parametrize("result", [1, 5, 12, 15])
def test_nack_mid_upload_reports_the_mixed_mission_it_left(result):
    with vehicle_link(replace(QUICK, nack_result=result, nack_at_seq=10)) as (v, link):
        with pytest.raises(MissionMismatchError) as info:
            upload_mission(link, NEW, FAST)
    msg = str(info.value)
    assert MISSION_RESULTS[result][0] in msg
    assert "MIXED" in msg and "items 1..9 are the new ones" in msg and "do not fly it" in msg
    truth = onboard_vs(v, NEW)
    assert truth.mixed and truth.leading_matches == 10   # it really is mixed on board


def test_invalid_sequence_ack_is_recoverable_not_an_error():
    """ArduPilot answers an out-of-sequence item with INVALID_SEQUENCE and carries on: so must we."""
    class Jumpy(FakeVehicle):
        sent_bad = False

        def _request(self):
            if self.request_i == 5 and not self.sent_bad:   # ack a bogus INVALID_SEQUENCE once
                self.sent_bad = True
                self._ack(self.rx_peer, 13, self.rx_type)
            super()._request()

    with Jumpy.udp(QUICK) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        assert upload_mission(link, NEW, FAST).verified == {"mission": 30}
        link.close()
    assert v.sent_bad and onboard_vs(v, NEW).ok


def test_silent_vehicle_is_a_link_error_with_unknown_state():
    with vehicle_link(replace(QUICK, silent_after_items=7)) as (v, link):
        t0 = time.monotonic()
        with pytest.raises(LinkError) as info:
            upload_mission(link, NEW, FAST)
    msg = str(info.value)
    assert "went silent" in msg and "UNKNOWN" in msg
    assert type(info.value) is LinkError
    assert time.monotonic() - t0 < 30  # it gives up; it does not hang


def test_no_heartbeat_is_a_clear_error():
    from mavplan.link.transport import free_port

    with pytest.raises(LinkError, match="no autopilot heartbeat in 0.5 s"):
        connect(f"udpout:127.0.0.1:{free_port()}", heartbeat_timeout_s=0.5)


def test_reboot_mid_upload_is_survived_by_starting_over():
    cfg = replace(QUICK, reboot_at_seq=12, reboot_downtime_s=0.6)
    with vehicle_link(cfg) as (v, link):
        notes = []
        report = upload_mission(link, NEW, replace(FAST, attempts=3), log=notes.append)
    assert v.reboots == 1
    assert report.verified == {"mission": 30} and onboard_vs(v, NEW).ok
    assert any("starting over" in n for n in notes)


def test_reboot_mid_upload_without_retry_reports_the_mixed_mission():
    cfg = replace(QUICK, reboot_at_seq=12, reboot_downtime_s=0.6)
    with vehicle_link(cfg) as (v, link):
        with pytest.raises(MissionMismatchError, match="MIXED.*items 1..12 are the new ones"):
            upload_mission(link, NEW, FAST)
    assert onboard_vs(v, NEW).mixed


def test_foreign_system_traffic_is_ignored():
    with vehicle_link(replace(QUICK, foreign_system_id=42), target_system=1) as (v, link):
        report = upload_mission(link, NEW, FAST, send_params=True)
        assert link.foreign_count > 10
    assert report.verified == {"mission": 30} and onboard_vs(v, NEW).ok
    assert [p.status for p in report.params] == ["ok", "ok"]


def test_target_system_not_present_names_who_was_heard():
    with pytest.raises(LinkError, match=r"no heartbeat from system 7 .*heard autopilot system\(s\) 1"):
        with vehicle_link(replace(QUICK, foreign_system_id=42), target_system=7, heartbeat_timeout_s=1):
            pass


def test_signed_link_with_the_right_key_works():
    with vehicle_link(replace(QUICK, signing_key=KEY), signing_key=KEY) as (v, link):
        assert upload_mission(link, NEW, FAST).verified == {"mission": 30}
        assert link.conn.bad_signature_count == 0
    assert onboard_vs(v, NEW).ok


def test_wrong_signing_key_is_refused_and_never_shown():
    wrong = bytes(31 - i for i in range(32))
    with pytest.raises(LinkError) as info:
        with vehicle_link(replace(QUICK, signing_key=KEY), signing_key=wrong, heartbeat_timeout_s=1):
            pass
    msg = str(info.value)
    assert "signing-key" in msg and "wrong key" in msg
    for k in (KEY, wrong):
        assert k.hex() not in msg and k.hex().upper() not in msg


def test_unsigned_ground_station_talking_to_a_signing_vehicle_is_told_so():
    with FakeVehicle.udp(replace(QUICK, signing_key=KEY), mission=OLD.items) as v:
        with pytest.raises(LinkError, match="pass --signing-key"):   # at connect: no unsigned TIMESYNC answer
            with connect(v.url, heartbeat_timeout_s=3) as link:
                upload_mission(link, NEW, FAST)
    assert onboard_vs(v, OLD).ok   # our unsigned messages changed nothing


def test_params_refused_and_changed_are_each_reported():
    # AP_Param::set_float truncates (observed in ArduPlane 4.6.2 SITL: an AP_Int16 11.5 reads back 11)
    mission = replace(NEW, params=(("WP_RADIUS", 55.5), ("NO_SUCH_PARAM", 1.0), ("AIRSPEED_CRUISE", 23.0)))
    with vehicle_link() as (v, link):
        with pytest.raises(LinkError) as info:
            upload_mission(link, mission, replace(FAST, retries=1), send_params=True)
    msg = str(info.value)
    assert "1 parameter(s) refused and 1 changed (1 set as sent)" in msg
    assert "NO_SUCH_PARAM" in msg and "WP_RADIUS: 55.5 sent, the vehicle holds 55" in msg
    assert v.params["AIRSPEED_CRUISE"] == 23.0 and v.params["WP_RADIUS"] == 55.0


def test_changed_param_alone_is_a_mismatch():
    mission = replace(NEW, params=(("FENCE_ENABLE", 300.0),))   # an int8 on ArduPilot: saturates at 127
    with vehicle_link() as (v, link):
        with pytest.raises(MissionMismatchError, match="FENCE_ENABLE: 300 sent, the vehicle holds 127"):
            upload_mission(link, mission, FAST, send_params=True)


def test_px4_mission_is_refused_by_an_ardupilot_vehicle_before_anything_is_sent():
    from mavplan.errors import InputError

    with vehicle_link() as (v, link):
        with pytest.raises(InputError, match="built for PX4"):
            upload_mission(link, replace(NEW, autopilot="px4"), FAST)
    assert onboard_vs(v, OLD).ok and v.uploads_completed == 0
