"""Connection strings and the transports under them: UDP listen/out, TCP, serial (over a pty), memory."""

from __future__ import annotations

import os

import pytest

from mavplan.errors import InputError, LinkError
from mavplan.link import Timeouts, connect, upload_mission
from mavplan.link.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission
from mavplan.link.transport import (Endpoint, FdTransport, UdpOutTransport, free_port, open_transport,
                                    parse_url)
from mavplan.link.verify import compare_items

FAST = Timeouts(default_s=0.3, item_s=0.05, retries=3, attempts=1)
QUICK = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2)


@pytest.mark.parametrize("url, expected", [
    ("udp:127.0.0.1:14550", Endpoint("udpin", "127.0.0.1", 14550)),
    ("udpin:0.0.0.0:14550", Endpoint("udpin", "0.0.0.0", 14550)),
    ("udpout:10.0.0.2:14555", Endpoint("udpout", "10.0.0.2", 14555)),
    ("tcp:127.0.0.1:5760", Endpoint("tcp", "127.0.0.1", 5760)),
    ("/dev/ttyUSB0:57600", Endpoint("serial", device="/dev/ttyUSB0", baud=57600)),
    ("serial:/dev/ttyACM0:115200", Endpoint("serial", device="/dev/ttyACM0", baud=115200)),
    ("/dev/ttyUSB0", Endpoint("serial", device="/dev/ttyUSB0", baud=921600)),
])
def test_parse_url(url, expected):
    assert parse_url(url, baud=921600 if url == "/dev/ttyUSB0" else None) == expected


@pytest.mark.parametrize("url, what", [
    ("http://x:1", "unknown kind"), ("udp:14550", "missing HOST:PORT"), ("tcp:host:abc", "not a number"),
    ("udpout:127.0.0.1:70000", "out of range"), ("tcp:127.0.0.1:0", "out of range"), ("serial:", "missing"),
])
def test_bad_connection_strings_are_input_errors(url, what):
    with pytest.raises(InputError, match=what):
        parse_url(url)


def test_refused_tcp_and_missing_serial_are_link_errors():
    with pytest.raises(LinkError, match="cannot open tcp:127.0.0.1"):
        open_transport(f"tcp:127.0.0.1:{free_port(1)}")
    with pytest.raises(LinkError, match="cannot open /dev/mavplan-no-such-tty:57600"):
        open_transport("/dev/mavplan-no-such-tty:57600")


def _upload_through(url_for_gcs, vehicle):
    mission = sample_mission(25)
    link = connect(url_for_gcs, heartbeat_timeout_s=3)
    try:
        assert upload_mission(link, mission, FAST).verified == {"mission": 25}
    finally:
        link.close()
    assert compare_items(tuple(mission.items), vehicle.stored(), seq0_is_home=True).ok


def test_tcp_client_like_sitl_5760():
    with FakeVehicle.tcp(QUICK) as v:
        _upload_through(v.url, v)


def test_udp_listen_where_the_vehicle_sends_like_sitl_14550():
    port = free_port()
    with FakeVehicle(UdpOutTransport("127.0.0.1", port), QUICK) as v:
        _upload_through(f"udp:127.0.0.1:{port}", v)


def test_serial_device_with_baud_over_a_pty():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    with FakeVehicle(FdTransport(master, "pty"), QUICK) as v:
        _upload_through(f"{path}:57600", v)
    os.close(slave)
