"""``mavplan fake-vehicle``: a separate process the README's upload example talks to.  Upload to it, download
the mission back (identical), list its parameters (PARAM_REQUEST_LIST returns every one, each index once),
set one as MAVProxy's ``param set`` does, and stop it with Ctrl-C (exit 0, no traceback)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from mavplan.cli import main
from mavplan.cli.fake_vehicle import fake_side
from mavplan.link import connect
from mavplan.link.testing.fake_params import ARDUPLANE_PARAMS
from mavplan.link.transport import free_port

pytestmark = [pytest.mark.link, pytest.mark.slow]

FAST = ["--timeout-s", "0.5", "--item-timeout-s", "0.1", "--retries", "5", "--heartbeat-timeout-s", "10"]
HOME = "0\t1\t0\t16\t0\t0\t0\t0\t-35.363261\t149.165230\t584.000000\t1"


def _mission_text(n: int) -> str:
    rows = ["QGC WPL 110", HOME]
    for i in range(1, n):
        rows.append(f"{i}\t0\t3\t16\t0.00000000\t{15 * (i % 3)}.00000000\t0.00000000\t0.00000000\t"
                    f"{-35.363261 + i * 1.3e-4:.8f}\t{149.165230 + i * 2.1e-4:.8f}\t{60 + i * 0.25:.8f}\t1")
    return "\n".join(rows) + "\n"


@pytest.fixture
def fake_process():
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k not in ("MAVLINK20", "MAVLINK_DIALECT")}
    proc = subprocess.Popen([sys.executable, "-m", "mavplan", "fake-vehicle", "--listen", f"udp:127.0.0.1:{port}"],
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        yield proc, f"udp:127.0.0.1:{port}"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


def test_the_same_string_serves_both_ends():
    assert fake_side("udp:127.0.0.1:14550") == "udpout:127.0.0.1:14550"
    assert fake_side("udpout:10.0.0.2:14555") == "udpin:10.0.0.2:14555"
    assert fake_side("tcp:127.0.0.1:5760") == "tcpin:127.0.0.1:5760"


def test_upload_download_params_and_ctrl_c(tmp_path, fake_process):
    proc, url = fake_process
    sent = tmp_path / "m.waypoints"
    sent.write_text(_mission_text(25))
    up = subprocess.run([sys.executable, "-m", "mavplan", "upload", str(sent), "--to", url, *FAST],
                        capture_output=True, text=True, timeout=60)   # as the README runs it: its own process
    assert up.returncode == 0, up.stderr
    assert "verified by read-back: 25 mission items" in up.stderr
    back = tmp_path / "back.waypoints"
    assert main(["download", "--from", url, "--out", str(back), *FAST]) == 0
    assert back.read_text().splitlines()[2:] == sent.read_text().splitlines()[2:]

    link = connect(url, heartbeat_timeout_s=10)
    try:
        link.send(link.mav.param_request_list_encode(link.target_system, link.target_component))
        seen: dict[int, str] = {}
        total = None
        deadline = time.monotonic() + 20
        while (total is None or len(seen) < total) and time.monotonic() < deadline:
            msg = link.recv(1.0)
            if msg is not None and msg.get_type() == "PARAM_VALUE":
                total = msg.param_count
                seen[msg.param_index] = msg.param_id
        assert total == len(ARDUPLANE_PARAMS) and sorted(seen) == list(range(total))
        assert set(seen.values()) == set(ARDUPLANE_PARAMS)
        # MAVProxy's `param set WP_RADIUS 45.7`: PARAM_SET with the type it was listed with; an int16
        # truncates, as AP_Param::set_float does (observed in ArduPlane 4.6.2 SITL: AIRSPEED_MIN 11.5 reads back 11)
        link.send(link.mav.param_set_encode(link.target_system, link.target_component, b"WP_RADIUS", 45.7, 4))
        deadline = time.monotonic() + 5
        value = None
        while value is None and time.monotonic() < deadline:
            msg = link.recv(1.0)
            if msg is not None and msg.get_type() == "PARAM_VALUE" and msg.param_id == "WP_RADIUS":
                value = msg.param_value
        assert value == 45.0
    finally:
        link.close()

    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=15)
    assert proc.returncode == 0
    assert "Traceback" not in err and "fake vehicle stopped" in err
    assert f"{len(ARDUPLANE_PARAMS)} parameters" in err
