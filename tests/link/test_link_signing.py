"""MAVLink 2 signing: the peer must prove it holds the key now (a signed TIMESYNC challenge), and only the
stream that answered counts.  A recording of a real signed upload, replayed later without vehicle or key,
is refused; a real signed vehicle, with or without a synced clock, passes."""

from __future__ import annotations

import select
import socket
import threading
import time
from dataclasses import replace

import pytest

from mavplan.cli import main
from mavplan.errors import LinkError
from mavplan.io.wpl import write_waypoints
from mavplan.link import Timeouts, connect, upload_mission
from mavplan.link import connection
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission
from mavplan.link.verify import ardupilot_expected, compare_items

pytestmark = [pytest.mark.link, pytest.mark.slow]

KEY = bytes(range(7, 39))
QUICK = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2, signing_key=KEY)
FAST = ["--timeout-s", "0.2", "--item-timeout-s", "0.05", "--retries", "3", "--heartbeat-timeout-s", "3"]
TIMEOUTS = Timeouts(default_s=0.3, item_s=0.05, retries=3, attempts=1)


class Recorder:
    """A UDP relay between a ground station (udpout: to ``url``) and a vehicle's port that records every
    datagram in order: ("up", bytes) from the ground station, ("down", bytes) from the vehicle."""

    def __init__(self, vehicle_port: int) -> None:
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.url = f"udpout:127.0.0.1:{self.front.getsockname()[1]}"
        self.events: list[tuple[str, bytes]] = []
        self.gcs: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.front, self.back], [], [], 0.05)
            for sock in ready:
                data, addr = sock.recvfrom(65535)
                if sock is self.front:
                    self.gcs = addr
                    self.events.append(("up", data))
                    self.back.sendto(data, self.vehicle)
                elif self.gcs is not None:
                    self.events.append(("down", data))
                    self.front.sendto(data, self.gcs)

    def __enter__(self) -> "Recorder":
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)
        self.front.close()
        self.back.close()


def _types(data: bytes) -> list[str]:
    mav = connection.mavlink_module().MAVLink(None)   # no key: signed frames parse, unchecked
    mav.robust_parsing = True
    return [m.get_type() for m in mav.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


class Replayer:
    """Plays the vehicle's recorded frames back to a new ground station, with no vehicle and no key: each
    recorded reply goes out once the ground station has sent the request that preceded it in the
    recording (heartbeats are not requests), so a protocol exchange unfolds as it did, byte for byte."""

    def __init__(self, events: list[tuple[str, bytes]]) -> None:
        self.steps: list[tuple[str | None, list[bytes]]] = [(None, [])]   # (request type, replies after it)
        for side, data in events:
            if side == "down":
                self.steps[-1][1].append(data)
                continue
            kinds = [k for k in _types(data) if k != "HEARTBEAT"]
            if kinds:
                self.steps.append((kinds[0], []))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.url = f"udpout:127.0.0.1:{self.sock.getsockname()[1]}"
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _emit(self, addr: tuple[str, int], step: int) -> None:
        for data in self.steps[step][1]:
            self.sock.sendto(data, addr)
            self.sent += 1
            time.sleep(0.0005)

    def _run(self) -> None:
        at = -1
        while not self._stop.is_set():
            if not select.select([self.sock], [], [], 0.05)[0]:
                continue
            data, addr = self.sock.recvfrom(65535)
            if at < 0:
                at = 0
                self._emit(addr, 0)        # the vehicle's heartbeats before any request
            for kind in _types(data):
                nxt = next((i for i in range(at + 1, len(self.steps)) if self.steps[i][0] == kind), None)
                if nxt is not None:
                    at = nxt
                    self._emit(addr, at)

    def __enter__(self) -> "Replayer":
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)
        self.sock.close()


@pytest.fixture
def wp_file(tmp_path):
    path = tmp_path / "m.waypoints"
    path.write_text(write_waypoints(sample_mission(28, seed=4)))
    return path


def _record_signed_upload(wp_file, key_arg, capsys):
    with FakeVehicle.udp(QUICK) as v, Recorder(int(v.url.rsplit(":", 1)[1])) as rec:
        assert main(["upload", str(wp_file), "--to", rec.url, *FAST, "--signing-key", key_arg]) == 0
    assert "verified by read-back: 28 mission items" in capsys.readouterr().err
    return rec.events


def test_a_replayed_signed_upload_is_refused_and_would_have_passed_without_the_challenge(
        wp_file, capsys, monkeypatch):
    events = _record_signed_upload(wp_file, KEY.hex(), capsys)
    assert any("TIMESYNC" in _types(d) for s, d in events if s == "down")
    # The same recording fools a ground station that only checks signatures (the attack) ...
    monkeypatch.setattr(connection, "prove_signing_session", lambda link, timeout_s: None)
    with Replayer(events) as rp:
        assert main(["upload", str(wp_file), "--to", rp.url, *FAST, "--signing-key", KEY.hex()]) == 0
    assert "verified by read-back: 28 mission items" in capsys.readouterr().err
    monkeypatch.undo()
    # ... and is refused by mavplan's challenge: its TIMESYNC answer echoes an old ts1.
    with Replayer(events) as rp:
        assert main(["upload", str(wp_file), "--to", rp.url, *FAST, "--signing-key", KEY.hex()]) == 6
        assert rp.sent > 0
    err = capsys.readouterr().err
    assert "did not answer the signed TIMESYNC challenge" in err and "verified" not in err
    assert err.count("\n") == 1 and KEY.hex() not in err


def test_a_real_signed_vehicle_passes_and_the_session_is_its_stream(wp_file):
    mission = sample_mission(20, seed=2)
    with FakeVehicle.udp(replace(QUICK, foreign_system_id=9)) as v:
        link = connect(v.url, signing_key=KEY, heartbeat_timeout_s=3)
        try:
            assert link.session is not None
            assert (link.session.system_id, link.session.component_id, link.session.link_id) == (1, 1, 0)
            assert upload_mission(link, mission, TIMEOUTS).verified == {"mission": 20}
        finally:
            link.close()
    assert compare_items(mission.items, v.stored(), seq0_is_home=True, rules=ardupilot_expected).ok


def test_a_vehicle_whose_clock_is_not_synced_still_passes(wp_file, capsys):
    """No GPS time: its signing timestamps start from an old stored value (here 40 days behind), and its
    TIMESYNC tc1 is its boot time; neither is compared with our clock."""
    with FakeVehicle.udp(QUICK) as v:
        v.mav.signing.timestamp -= 40 * 86400 * 100_000
        assert main(["upload", str(wp_file), "--to", v.url, *FAST, "--signing-key", KEY.hex()]) == 0
    assert "verified by read-back: 28 mission items" in capsys.readouterr().err


def test_frames_outside_the_session_do_not_count():
    """Once bound, a frame of another stream of the same vehicle (another link id: a replayed or restarted
    stream) and an unsigned one are ignored, counted, and named in the timeout hint."""
    with FakeVehicle.udp(QUICK) as v:
        link = connect(v.url, signing_key=KEY, heartbeat_timeout_s=3)
        try:
            session = link.session
            assert session is not None
            other = replace(session, link_id=session.link_id + 1)
            link.session = other
            assert link.recv(0.6) is None          # the vehicle's heartbeats are on link id 0, not 1
            assert link.outside_session_count >= 1
            assert "outside the proved signing session" in link.silence_hint()
            link.session = session
            assert link.recv(1.0) is not None
        finally:
            link.close()


def test_a_signed_peer_that_never_answers_timesync_is_refused():
    with FakeVehicle.udp(QUICK) as v:
        v._on_timesync = lambda msg: None
        with pytest.raises(LinkError, match="did not answer the signed TIMESYNC challenge within 1 s"):
            connect(v.url, signing_key=KEY, heartbeat_timeout_s=1)


def test_a_stream_restarted_after_the_challenge_counts_for_nothing():
    """The vehicle's signing stream changes link id after the session was proved (a restarted stream, or
    someone else's): none of its frames reach the mission protocol, and the error says why."""
    with FakeVehicle.udp(QUICK) as v:
        link = connect(v.url, signing_key=KEY, heartbeat_timeout_s=3)
        try:
            with v.lock:
                v.mav.signing.link_id = 7
            with pytest.raises(LinkError, match="outside the proved signing session were ignored"):
                upload_mission(link, sample_mission(10), TIMEOUTS)
            assert link.outside_session_count > 0
        finally:
            link.close()


def test_no_key_for_a_signing_vehicle_fails_fast(wp_file, capsys):
    """Without --signing-key a signing vehicle's heartbeats still parse, but it ignores us: one unsigned
    TIMESYNC tells, and the error says so at once instead of after every protocol retry."""
    with FakeVehicle.udp(QUICK) as v:
        t0 = time.monotonic()
        assert main(["upload", str(wp_file), "--to", v.url, *FAST, "--quiet"]) == 6
        assert time.monotonic() - t0 < 8
    err = capsys.readouterr().err
    assert "signs its messages (MAVLink 2 signing) and did not answer our unsigned TIMESYNC" in err
    assert "pass --signing-key" in err and err.count("\n") == 1


def test_a_signing_vehicle_that_takes_unsigned_messages_still_works_without_a_key(wp_file, capsys):
    """ArduPilot accepts unsigned messages on channel 0 even with signing on (accept_unsigned_callback,
    GCS_Signing.cpp: USB, or SITL's tcp:5760): there the unsigned TIMESYNC is answered and the upload goes on."""
    with FakeVehicle.udp(QUICK) as v:
        v.mav.signing.allow_unsigned_callback = lambda mav, msg_id: True
        assert main(["upload", str(wp_file), "--to", v.url, *FAST]) == 0
    assert "verified by read-back: 28 mission items" in capsys.readouterr().err
