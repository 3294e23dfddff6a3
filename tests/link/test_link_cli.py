"""``mavplan upload`` / ``download`` / ``clear`` end to end against the fake vehicle: exit codes and files."""

from __future__ import annotations

from dataclasses import replace

import pytest

from mavplan.cli import main
from mavplan.io.wpl import read_waypoints, write_waypoints
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission
from mavplan.link.mission_protocol import _shortest
from mavplan.link.verify import ardupilot_expected, compare_items

pytestmark = [pytest.mark.link, pytest.mark.slow]

QUICK = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2)
FAST = ["--timeout-s", "0.2", "--item-timeout-s", "0.05", "--retries", "3", "--heartbeat-timeout-s", "3"]
KEY = bytes(range(1, 33))


@pytest.fixture
def wp_file(tmp_path):
    path = tmp_path / "m.waypoints"
    path.write_text(write_waypoints(sample_mission(40, seed=8)))
    return path


def test_upload_then_download_round_trip(tmp_path, wp_file, capsys):
    with FakeVehicle.udp(QUICK) as v:
        assert main(["upload", str(wp_file), "--to", v.url, *FAST]) == 0
        out = tmp_path / "onboard.waypoints"
        assert main(["download", "--from", v.url, "--out", str(out), *FAST]) == 0
        assert main(["download", "--from", v.url, "--out", str(out), *FAST]) == 2   # exists: no --force
    err = capsys.readouterr().err
    assert "verified by read-back: 40 mission items" in err
    assert "already exists" in err
    sent, back = read_waypoints(wp_file), read_waypoints(out)
    assert compare_items(sent.items, back.items, seq0_is_home=True, rules=ardupilot_expected).ok


def test_mixed_mission_after_a_nack_exits_7(wp_file, capsys):
    old = sample_mission(40, seed=77, alt_m=250.0)
    with FakeVehicle.udp(replace(QUICK, nack_result=5, nack_at_seq=20), mission=old.items) as v:
        assert main(["upload", str(wp_file), "--to", v.url, *FAST]) == 7
    err = capsys.readouterr().err
    assert "MAV_MISSION_INVALID" in err and "MIXED" in err
    assert err.count("\n") <= 3 and "Traceback" not in err


def test_silent_vehicle_exits_6(wp_file, capsys):
    with FakeVehicle.udp(replace(QUICK, silent_after_items=3)) as v:
        assert main(["upload", str(wp_file), "--to", v.url, *FAST, "--quiet"]) == 6
    err = capsys.readouterr().err
    assert err.startswith("mavplan: error:") and "went silent" in err


def test_signing_key_from_file_and_never_printed(tmp_path, wp_file, capsys):
    key_file = tmp_path / "key.hex"
    key_file.write_text(KEY.hex() + "\n")
    with FakeVehicle.udp(replace(QUICK, signing_key=KEY)) as v:
        assert main(["upload", str(wp_file), "--to", v.url, *FAST, "--signing-key", str(key_file)]) == 0
        wrong = bytes(32).hex()
        assert main(["upload", str(wp_file), "--to", v.url, *FAST, "--signing-key", wrong,
                     "--heartbeat-timeout-s", "1"]) == 6
    err = capsys.readouterr().err
    assert KEY.hex() not in err and wrong not in err
    assert "wrong key" in err


def test_bad_options_are_one_line_input_errors(wp_file, capsys):
    assert main(["upload", str(wp_file), "--to", "bogus:1"]) == 2
    assert main(["upload", str(wp_file), "--to", "udpout:127.0.0.1:9", "--signing-key", "abc"]) == 2
    assert main(["upload", str(wp_file), "--to", "udpout:127.0.0.1:9", "--set-params"]) == 2
    assert main(["upload", str(wp_file), "--to", "udpout:127.0.0.1:9", "--target-system", "300"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("mavplan: error:") for line in err)
    assert "abc" not in err[1]


def test_set_params_from_a_parm_file(tmp_path, wp_file, capsys):
    parm = tmp_path / "m.parm"
    parm.write_text("WP_RADIUS 40\nAIRSPEED_CRUISE 21.5\n")
    with FakeVehicle.udp(QUICK) as v:
        assert main(["upload", str(wp_file), "--to", v.url, *FAST, "--set-params", str(parm)]) == 0
    assert v.params["WP_RADIUS"] == 40 and v.params["AIRSPEED_CRUISE"] == 21.5
    assert "2 parameters set and read back" in capsys.readouterr().err


def test_clear(wp_file):
    with FakeVehicle.udp(QUICK, mission=sample_mission(10).items) as v:
        assert main(["clear", "--to", v.url, *FAST, "--quiet"]) == 0
    assert len(v.stored()) == 1   # only ArduPilot's home row is left


def test_plan_upload_option_sends_a_planned_mission_with_its_params(paper_plan_of, capsys):
    """``mavplan plan ... --upload URL --set-params``: the path cli/plan.py takes after solving."""
    from mavplan.cli import build_parser
    from mavplan.cli.upload import upload_from_args
    from mavplan.mission.build import build_mission

    scenario, traj = paper_plan_of(1)
    mission = build_mission(scenario, traj)
    assert mission.params
    with FakeVehicle.udp(QUICK) as v:
        args = build_parser().parse_args(["plan", "x.toml", "--upload", v.url, *FAST, "--set-params"])
        upload_from_args(args, mission)
    assert compare_items(mission.items, v.stored(), seq0_is_home=True, rules=ardupilot_expected).ok
    assert all(abs(v.params[n] - value) < 1e-4 for n, value in mission.params)
    assert f"{len(mission.params)} parameters set and read back" in capsys.readouterr().err


def test_download_from_a_px4_vehicle_whose_first_item_is_a_do_command(tmp_path, capsys):
    """PX4 holds no home row: its seq 0 may be DO_CHANGE_SPEED at 0,0.  The download must still write the
    file (home row from the first waypoint) and reading it as PX4 must give back exactly what is on board."""
    from mavplan.io.mission_file import read_mission
    from mavplan.mission.items import MissionItem

    px4 = sample_mission(12, seed=3)
    speed = MissionItem(0, 178, 2, param2=13.0, param3=-1.0)
    held = [speed] + [replace(it, seq=i + 1) for i, it in enumerate(px4.items[1:])]
    with FakeVehicle.udp(replace(QUICK, autopilot=12)) as v:
        with v.lock:
            v.mission = list(held)
        out = tmp_path / "px4.waypoints"
        assert main(["download", "--from", v.url, "--out", str(out), *FAST]) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err and "holds no home row" in err
    back = read_mission(out, "px4")
    assert back.autopilot == "px4"
    assert compare_items(tuple(held), back.items, seq0_is_home=False).ok


def test_download_from_an_ardupilot_without_home_says_so(tmp_path, capsys):
    with FakeVehicle.udp(replace(QUICK, home_lat_e7=0, home_lon_e7=0), mission=sample_mission(5).items) as v:
        out = tmp_path / "nohome.waypoints"
        assert main(["download", "--from", v.url, "--out", str(out), *FAST]) == 6
    err = capsys.readouterr().err
    assert "no home position yet" in err and "Traceback" not in err
    assert not out.exists()


def test_downloaded_file_shows_the_values_uploaded_not_their_float32_widening(tmp_path, wp_file, capsys):
    with FakeVehicle.udp(QUICK) as v:
        assert main(["upload", str(wp_file), "--to", v.url, *FAST, "--quiet"]) == 0
        out = tmp_path / "onboard.waypoints"
        assert main(["download", "--from", v.url, "--out", str(out), *FAST, "--quiet"]) == 0
    m = read_waypoints(wp_file)   # what ArduPlane keeps of it (frame 0 for DO_ commands, whole cm), as decimals
    kept = [replace(e, z_alt_m=_shortest(e.z_alt_m), **{f"param{k}": _shortest(getattr(e, f"param{k}")) for k in
                                                          (1, 2, 3, 4)}) for e in map(ardupilot_expected, m.items)]
    sent = write_waypoints(replace(m, items=tuple(kept))).splitlines()[2:]   # after the header and the home row
    back = out.read_text().splitlines()[2:]
    assert back == sent      # e.g. 101.37000000, not 101.37000274658203
