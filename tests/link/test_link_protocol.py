"""Mission upload/download against the project's ArduPilot-like fake vehicle, in memory and over UDP.

Each test checks what the vehicle really holds (``FakeVehicle.stored``), not only what mavplan reports.
"""

from __future__ import annotations

import contextlib
from dataclasses import replace

import pytest

from mavplan.errors import MissionMismatchError
from mavplan.mission.items import FRAME_GLOBAL_RELATIVE_ALT, MISSION_TYPE_FENCE
from mavplan.link import Timeouts, clear_mission, connect, download_mission, upload_mission
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission
from mavplan.link.testing.fault_proxy import FaultProxy
from mavplan.link.transport import memory_pair
from mavplan.link.verify import ardupilot_expected, compare_items

pytestmark = [pytest.mark.link, pytest.mark.slow]

FAST = Timeouts(default_s=0.2, item_s=0.05, retries=3, attempts=1)
QUICK_VEHICLE = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2)


@contextlib.contextmanager
def vehicle_link(config: FakeVehicleConfig = QUICK_VEHICLE, old=(), target_system=None, key=None):
    with FakeVehicle.udp(config, mission=old) as v:
        link = connect(v.url, target_system=target_system, signing_key=key, heartbeat_timeout_s=3)
        try:
            yield v, link
        finally:
            link.close()


def holds(vehicle: FakeVehicle, mission) -> bool:
    """The vehicle's own storage equals the mission (seq 0 is its home)."""
    cmp = compare_items(tuple(mission.items), vehicle.stored(), seq0_is_home=True,
                        rules=ardupilot_expected)
    return cmp.ok


def test_upload_200_items_over_memory_transport_is_verified_and_stored():
    gcs_side, vehicle_side = memory_pair()
    mission = sample_mission(200)
    with FakeVehicle(vehicle_side, FakeVehicleConfig()) as v:
        link = connect("", transport=gcs_side, heartbeat_timeout_s=3)
        report = upload_mission(link, mission)
    assert report.verified == {"mission": 200}
    assert holds(v, mission)
    assert v.uploads_completed == 1
    # ArduPilot reads seq 0 back as its own home, not the uploaded row
    assert report.home_onboard == (v.cfg.home_lat_e7, v.cfg.home_lon_e7, v.cfg.home_alt_m)


@pytest.mark.parametrize("legacy", [True, False], ids=["MISSION_REQUEST", "MISSION_REQUEST_INT"])
def test_upload_answers_both_request_kinds(legacy):
    mission = sample_mission(40)
    with vehicle_link(replace(QUICK_VEHICLE, legacy_request=legacy)) as (v, link):
        assert upload_mission(link, mission, FAST).verified == {"mission": 40}
    assert holds(v, mission)


def test_download_returns_what_ardupilot_stores():
    mission = sample_mission(12)
    with vehicle_link() as (v, link):
        upload_mission(link, mission, FAST)
        got = download_mission(link, FAST, fence=False)
    assert len(got.items) == 12
    assert got.items[0].x_lat_e7 == v.cfg.home_lat_e7            # home row
    # non-INT spelling for positions; no frame (0) for DO_CHANGE_SPEED, which ArduPilot stores without one
    assert all(it.frame == (FRAME_GLOBAL_RELATIVE_ALT if it.command != 178 else 0) for it in got.items[1:])
    assert got.items[2].command == 178 and mission.items[2].frame == 2 and (got.items[2].x_lat_e7, got.items[2].z_alt_m) == (0, 0)
    for sent, back in zip(mission.items[1:], got.items[1:]):
        assert (back.command, back.x_lat_e7, back.y_lon_e7) == (sent.command, sent.x_lat_e7, sent.y_lon_e7)
        assert abs(back.z_alt_m - sent.z_alt_m) <= 0.01


def test_fence_is_uploaded_verified_downloaded_and_cleared():
    mission = sample_mission(10, fence_vertices=6)
    with vehicle_link() as (v, link):
        report = upload_mission(link, mission, FAST)
        assert report.verified == {"mission": 10, "fence": 6}
        assert [it.x_lat_e7 for it in v.stored(MISSION_TYPE_FENCE)] == [it.x_lat_e7 for it in mission.fence]
        got = download_mission(link, FAST, fence=True)
        assert len(got.fence) == 6
        clear_mission(link, FAST, fence=True)
    assert len(v.stored()) == 1 and v.stored(MISSION_TYPE_FENCE) == ()


def test_altitude_off_by_more_than_a_centimetre_is_a_mismatch():
    """The verifier catches a vehicle that stores something else (here: altitudes rounded to metres)."""
    mission = sample_mission(20)

    class RoundingVehicle(FakeVehicle):
        def _on_item(self, msg, peer, mtype):
            msg.z = float(round(msg.z))
            super()._on_item(msg, peer, mtype)

    with RoundingVehicle.udp(QUICK_VEHICLE) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        with pytest.raises(MissionMismatchError, match="altitude"):
            upload_mission(link, mission, FAST)
        link.close()


def test_duplicated_and_reordered_packets_still_give_the_exact_mission():
    mission = sample_mission(120, seed=3)
    with FakeVehicle.udp(QUICK_VEHICLE) as v:
        port = int(v.url.rsplit(":", 1)[1])
        with FaultProxy(port, seed=11, duplicate=0.3, reorder=0.3) as proxy:
            link = connect(proxy.url, heartbeat_timeout_s=3)
            report = upload_mission(link, mission, Timeouts(0.2, 0.05, 10, 2))
            link.close()
        assert proxy.stats["up"].duplicated > 0 and proxy.stats["down"].reordered > 0
    assert report.verified == {"mission": 120}
    assert holds(v, mission)


def test_30_percent_loss_each_way_upload_is_verified_and_exact():
    mission = sample_mission(80, seed=5)
    with FakeVehicle.udp(replace(QUICK_VEHICLE, request_interval_s=0.02)) as v:
        port = int(v.url.rsplit(":", 1)[1])
        with FaultProxy(port, seed=2, drop_up=0.3, drop_down=0.3, duplicate=0.05, reorder=0.05) as proxy:
            link = connect(proxy.url, heartbeat_timeout_s=5)
            report = upload_mission(link, mission, Timeouts(0.1, 0.02, 30, 2))
            link.close()
        assert proxy.stats["up"].dropped > 10 and proxy.stats["down"].dropped > 10
    assert report.verified == {"mission": 80}
    assert holds(v, mission)
