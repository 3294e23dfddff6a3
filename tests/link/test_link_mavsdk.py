"""Against a real third-party vehicle-side implementation: MAVSDK's MissionRawServer (PyPI ``mavsdk``).

The cmavsdk library runs in-process as an autopilot component listening on UDP 127.0.0.1; mavplan
connects with ``udpout:``.  It only sends MISSION_REQUEST_INT, accepts anything, and wedges after an upload
of count 0, so these tests never send an empty mission.
"""

from __future__ import annotations

import threading

import pytest

from mavplan.link import Timeouts, connect, download_mission, upload_mission
from mavplan.link.testing.fake_vehicle import sample_mission
from mavplan.link.transport import free_port

import mavsdk  # the test extra installs it; a missing mavsdk is a failure, not a skip

pytestmark = [pytest.mark.link, pytest.mark.slow]


class MavsdkVehicle:
    """An autopilot-typed MAVSDK instance with a MissionRawServer, recording each incoming mission."""

    def __init__(self) -> None:
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw_server import MissionRawServer

        mavsdk.log_subscribe(lambda *a: True)   # keep its console logging out of the test output
        self.port = free_port()
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        result = self.sdk.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        assert int(result) == 0, result
        self.server = MissionRawServer(self.sdk.server_component())
        self.missions: list[list] = []
        self.got = threading.Event()
        self.server.subscribe_incoming_mission(self._incoming)
        self.url = f"udpout:127.0.0.1:{self.port}"

    def _incoming(self, result, plan, _user) -> None:
        self.missions.append([(it.seq, it.command, it.frame, it.x, it.y, it.z, it.param1, it.param2, it.param3,
                               it.mission_type) for it in plan.mission_items])
        self.got.set()

    def close(self) -> None:
        self.sdk.destroy()


@pytest.fixture
def mavsdk_vehicle():
    v = MavsdkVehicle()
    yield v
    v.close()


def _expected(mission):
    return [(it.seq, it.command, it.frame, it.x_lat_e7, it.y_lon_e7, pytest.approx(it.z_alt_m, abs=1e-4),
             it.param1, it.param2, it.param3, 0) for it in mission.items]


def test_upload_200_items_to_mavsdk_is_verified_and_mavsdk_holds_them(mavsdk_vehicle):
    mission = sample_mission(200, seed=4)
    link = connect(mavsdk_vehicle.url, heartbeat_timeout_s=5)
    try:
        assert not link.is_ardupilot   # MAVSDK says MAV_AUTOPILOT_GENERIC: seq 0 is compared like any item
        report = upload_mission(link, mission, Timeouts())
    finally:
        link.close()
    assert report.verified == {"mission": 200}
    assert mavsdk_vehicle.got.wait(5)
    assert mavsdk_vehicle.missions[-1] == _expected(mission)


def test_download_from_mavsdk_and_replace_its_mission(mavsdk_vehicle):
    first, second = sample_mission(30, seed=1), sample_mission(12, seed=2)
    link = connect(mavsdk_vehicle.url, heartbeat_timeout_s=5)
    try:
        upload_mission(link, first)
        assert upload_mission(link, second).verified == {"mission": 12}
        got = download_mission(link, fence=False)
    finally:
        link.close()
    assert [(i.command, i.x_lat_e7, i.y_lon_e7) for i in got.items] == \
           [(i.command, i.x_lat_e7, i.y_lon_e7) for i in second.items]
    assert len(mavsdk_vehicle.missions) == 2
