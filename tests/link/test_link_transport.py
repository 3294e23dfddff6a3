"""Connection strings and the pymavlink (mavutil) links under them: UDP listen/out, TCP, serial over a pty."""

from __future__ import annotations

import os
import socket
import subprocess
import sys

import pytest

from mavplan.errors import InputError, LinkError
from mavplan.link import Timeouts, connect, upload_mission
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission
from mavplan.link.transport import Endpoint, FdTransport, free_port, open_transport, parse_url
from mavplan.link.verify import ardupilot_expected, compare_items

pytestmark = pytest.mark.link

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
    ("serial:/dev/ttyUSB0:fast", "contains ':'"), ("/dev/ttyUSB0:0", "baud 0 must be > 0"),
])
def test_bad_connection_strings_are_input_errors(url, what):
    with pytest.raises(InputError, match=what):
        parse_url(url)


def test_refused_tcp_and_missing_serial_are_link_errors():
    with pytest.raises(LinkError, match="cannot open tcp:127.0.0.1"):
        open_transport(f"tcp:127.0.0.1:{free_port(1)}")
    with pytest.raises(LinkError, match="cannot open /dev/mavplan-no-such-tty:57600"):
        open_transport("/dev/mavplan-no-such-tty:57600")


def test_a_regular_file_is_not_taken_for_a_serial_device(tmp_path):
    log = tmp_path / "flight.tlog"
    log.write_bytes(b"")
    with pytest.raises(InputError, match="regular file, not a serial device"):
        open_transport(f"{log}:57600")


def test_tcp_connect_that_gets_no_answer_is_a_link_error_not_a_hang():
    with socket.socket() as listener:  # a full accept queue: further SYNs are ignored, connect() would block
        listener.bind(("127.0.0.1", 0))
        listener.listen(0)
        port = listener.getsockname()[1]
        fillers = []
        try:
            for _ in range(4):
                s = socket.socket()
                s.setblocking(False)
                s.connect_ex(("127.0.0.1", port))
                fillers.append(s)
            with pytest.raises(LinkError, match=f"cannot open tcp:127.0.0.1:{port}: no answer within 0.5 s"):
                open_transport(f"tcp:127.0.0.1:{port}", connect_timeout_s=0.5)
        finally:
            for s in fillers:
                s.close()


def test_tcp_peer_closing_is_a_link_error_on_read():
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)
        tr = open_transport(f"tcp:127.0.0.1:{listener.getsockname()[1]}")
        try:
            peer, _ = listener.accept()
            peer.sendall(b"\xfd")
            assert tr.read(1.0) == b"\xfd"
            peer.close()
            with pytest.raises(LinkError, match="closed by the other end"):
                tr.read(1.0)
        finally:
            tr.close()


def test_mavutil_import_leaves_the_environment_as_it_was():
    code = ("import os; from mavplan.link.transport import open_transport; t = open_transport('udpin:127.0.0.1:0'); "
            "from pymavlink import mavutil; t.close(); "
            "print(os.environ.get('MAVLINK20'), os.environ.get('MAVLINK_DIALECT'), mavutil.current_dialect, "
            "mavutil.mavlink.WIRE_PROTOCOL_VERSION)")
    env = {k: v for k, v in os.environ.items() if k not in ("MAVLINK20", "MAVLINK_DIALECT")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["None", "None", "common", "2.0"]


def _upload_through(url_for_gcs, vehicle, mavfile_class):
    from pymavlink import mavutil

    mission = sample_mission(25)
    link = connect(url_for_gcs, heartbeat_timeout_s=3)
    try:
        assert isinstance(link.conn.transport.mavfile, getattr(mavutil, mavfile_class))
        assert upload_mission(link, mission, FAST).verified == {"mission": 25}
    finally:
        link.close()
    assert compare_items(tuple(mission.items), vehicle.stored(), seq0_is_home=True, rules=ardupilot_expected).ok


def test_tcp_client_like_sitl_5760():
    with FakeVehicle.tcp(QUICK) as v:
        _upload_through(v.url, v, "mavtcp")


def test_udp_listen_where_the_vehicle_sends_like_sitl_14550():
    port = free_port()
    with FakeVehicle(open_transport(f"udpout:127.0.0.1:{port}"), QUICK) as v:
        _upload_through(f"udp:127.0.0.1:{port}", v, "mavudp")


def test_serial_device_with_baud_over_a_pty():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    with FakeVehicle(FdTransport(master, "pty"), QUICK) as v:
        _upload_through(f"{path}:57600", v, "mavserial")
    os.close(slave)


def test_a_tcp_server_accepts_the_next_client_after_one_leaves_like_sitl_5760():
    """A fake (or any tcpin: end) keeps serving: upload, disconnect, connect again, upload again."""
    with FakeVehicle.tcp(QUICK) as v:
        for _ in range(3):
            _upload_through(v.url, v, "mavtcp")
