"""Against a real third-party vehicle-side implementation: MAVSDK's MissionRawServer (PyPI ``mavsdk``).

The cmavsdk library runs in-process as an autopilot component listening on UDP 127.0.0.1; mavplan
connects with ``udpout:``.  It only sends MISSION_REQUEST_INT, accepts anything, and wedges after an upload
of count 0, so these tests never send an empty mission.
"""

from __future__ import annotations

import threading

import pytest

from mavplan.cli import main
from mavplan.io.wpl import read_waypoints, write_waypoints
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
    """What a vehicle without a home row must hold: the ArduPilot mission's items after its home row,
    renumbered from 0 (the home row is never flown)."""
    return [(k, it.command, it.frame, it.x_lat_e7, it.y_lon_e7, pytest.approx(it.z_alt_m, abs=1e-4),
             it.param1, it.param2, it.param3, 0) for k, it in enumerate(mission.items[1:])]


def test_upload_200_items_to_mavsdk_is_verified_and_mavsdk_holds_them_without_the_home_row(mavsdk_vehicle):
    mission = sample_mission(200, seed=4)
    link = connect(mavsdk_vehicle.url, heartbeat_timeout_s=5)
    try:
        assert not link.is_ardupilot   # MAVSDK says MAV_AUTOPILOT_GENERIC: no home row in its mission
        report = upload_mission(link, mission, Timeouts())
    finally:
        link.close()
    assert report.verified == {"mission": 199}
    assert any("not sent" in n and "numbered from 0" in n for n in report.notes)
    assert mavsdk_vehicle.got.wait(5)
    held = mavsdk_vehicle.missions[-1]
    assert held == _expected(mission)
    assert held[0][1] == 22 and held[0][0] == 0      # its first item is the take-off, not the home row


def test_cli_upload_of_a_waypoints_file_to_mavsdk_does_not_send_the_home_row(mavsdk_vehicle, tmp_path, capsys):
    """`mavplan upload p.waypoints --to <MAVSDK>`: the vehicle's first item is the first real item."""
    path = tmp_path / "p.waypoints"
    mission = sample_mission(28, seed=6)
    path.write_text(write_waypoints(mission))
    assert main(["upload", str(path), "--to", mavsdk_vehicle.url, "--heartbeat-timeout-s", "5"]) == 0
    assert mavsdk_vehicle.got.wait(5)
    held = mavsdk_vehicle.missions[-1]
    assert len(held) == 27 and held == _expected(read_waypoints(path))
    assert (held[0][1], held[0][2]) == (22, 6)       # NAV_TAKEOFF relative-alt, not the home row (frame 0)
    assert not any(it[2] == 0 and it[1] == 16 for it in held)  # no absolute-altitude home waypoint at all
    assert "verified by read-back: 27 mission items" in capsys.readouterr().err


def test_download_from_mavsdk_and_replace_its_mission(mavsdk_vehicle):
    first, second = sample_mission(30, seed=1), sample_mission(12, seed=2)
    link = connect(mavsdk_vehicle.url, heartbeat_timeout_s=5)
    try:
        upload_mission(link, first)
        assert upload_mission(link, second).verified == {"mission": 11}
        got = download_mission(link, fence=False)
    finally:
        link.close()
    assert [(i.command, i.x_lat_e7, i.y_lon_e7) for i in got.items] == \
           [(i.command, i.x_lat_e7, i.y_lon_e7) for i in second.items[1:]]
    assert len(mavsdk_vehicle.missions) == 2
