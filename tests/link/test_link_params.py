"""Parameters: every value is checked before the first PARAM_SET, a link lost midway names what the vehicle
already took, the vehicle's values are compared with the mission's .parm before an upload (one warning
line), and --target-component picks the component."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from mavplan.cli import main
from mavplan.errors import InputError, LinkError
from mavplan.io.wpl import write_waypoints
from mavplan.link import Timeouts, connect
from mavplan.link.params import check_params, differences, read_onboard, set_params
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission

pytestmark = [pytest.mark.link, pytest.mark.slow]

QUICK = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2)
FAST = ["--timeout-s", "0.2", "--item-timeout-s", "0.05", "--retries", "3", "--heartbeat-timeout-s", "3"]
TIMEOUTS = Timeouts(default_s=0.3, item_s=0.05, retries=2, attempts=1)


@pytest.mark.parametrize("params, what", [
    ((("WP_RADIUS", 40.0), ("AIRSPEED_CRUISE", 1e39)), r"AIRSPEED_CRUISE = 1e\+39 does not fit the float32"),
    ((("WP_RADIUS", 40.0), ("TECS_SINK_MAX", math.nan)), "TECS_SINK_MAX = nan is not finite"),
    ((("WP_RADIUS", math.inf),), "WP_RADIUS = inf is not finite"),
    ((("wp_radius", 40.0),), "'wp_radius' is not an ArduPilot parameter name"),
    ((("A_NAME_LONGER_THAN_16", 1.0),), "not an ArduPilot parameter name"),
    ((("WP_RADIUS", 40.0), ("WP_RADIUS", 41.0)), "WP_RADIUS is given twice"),
])
def test_bad_values_are_refused_before_anything_is_sent(params, what):
    with FakeVehicle.udp(QUICK) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        try:
            with pytest.raises(InputError, match=what):
                set_params(link, params, TIMEOUTS)
        finally:
            link.close()
    assert v.params["WP_RADIUS"] == 90.0          # untouched: no PARAM_SET went out
    with pytest.raises(InputError, match="no parameter was sent"):
        check_params(params, "m.parm")


def test_a_link_lost_midway_names_the_parameters_already_taken():
    with FakeVehicle.tcp(QUICK) as v:
        taken: list[str] = []
        real = v._on_param_set

        def set_then_die(msg):
            real(msg)
            taken.append(msg.param_id)
            if len(taken) == 2:   # the vehicle goes away after the second PARAM_SET
                v.transport.close()

        v._on_param_set = set_then_die
        link = connect(v.url, heartbeat_timeout_s=3)
        try:
            with pytest.raises(LinkError) as info:
                set_params(link, (("WP_RADIUS", 40.0), ("AIRSPEED_CRUISE", 21.5), ("NAVL1_PERIOD", 15.0),
                                  ("TECS_SPDWEIGHT", 0.5)), TIMEOUTS)
        finally:
            link.close()
    text = str(info.value)
    assert "while setting NAVL1_PERIOD (whether it was taken is unknown)" in text
    assert "already taken WP_RADIUS, AIRSPEED_CRUISE; not sent: TECS_SPDWEIGHT" in text
    assert v.params["WP_RADIUS"] == 40 and v.params["NAVL1_PERIOD"] == 17.0


def test_read_onboard_and_differences():
    with FakeVehicle.udp(QUICK) as v:
        link = connect(v.url, heartbeat_timeout_s=3)
        try:
            onboard = read_onboard(link, ("WP_RADIUS", "AIRSPEED_CRUISE", "NO_SUCH_PARAM"), TIMEOUTS)
        finally:
            link.close()
    assert onboard == {"WP_RADIUS": 90.0, "AIRSPEED_CRUISE": 22.0, "NO_SUCH_PARAM": None}
    assert differences(onboard, (("WP_RADIUS", 90.0), ("AIRSPEED_CRUISE", 22.0))) == []
    assert differences(onboard, (("WP_RADIUS", 30.0), ("NO_SUCH_PARAM", 1.0))) == [
        "WP_RADIUS 90 (mission: 30)", "NO_SUCH_PARAM unknown to the vehicle (mission: 1)"]


@pytest.fixture
def mission_with_parm(tmp_path):
    wp = tmp_path / "e1.waypoints"
    wp.write_text(write_waypoints(replace(sample_mission(20, seed=5), params=())))
    (tmp_path / "e1.parm").write_text("WP_RADIUS 30\nAIRSPEED_CRUISE 22\n")
    return wp


def _warnings(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("mavplan: warning:")]


def test_upload_warns_once_when_the_vehicle_differs_from_the_sibling_parm(mission_with_parm, capsys):
    with FakeVehicle.udp(QUICK) as v:
        assert main(["upload", str(mission_with_parm), "--to", v.url, *FAST]) == 0
        err = capsys.readouterr().err
        assert v.params["WP_RADIUS"] == 90.0       # not set without --set-params
        assert main(["upload", str(mission_with_parm), "--to", v.url, *FAST, "--set-params"]) == 0
        err2 = capsys.readouterr().err
        assert v.params["WP_RADIUS"] == 30.0
        assert main(["upload", str(mission_with_parm), "--to", v.url, *FAST, "--quiet"]) == 0
        err3 = capsys.readouterr().err
    parm = str(mission_with_parm.with_suffix(".parm"))
    assert f"using {parm}, the .parm beside" in err
    (w,) = _warnings(err)
    assert f"1 of the vehicle's parameters differ from {parm}: WP_RADIUS 90 (mission: 30)" in w
    assert f"the mission assumes those settings: set them with --set-params {parm}" in w
    (w2,) = _warnings(err2)
    assert "--set-params sets them after the upload" in w2 and "2 parameters set and read back" in err2
    assert _warnings(err3) == [] and err3 == ""   # now the vehicle holds them; --quiet says nothing else


def test_a_bad_parm_is_exit_2_before_any_link(tmp_path, capsys):
    wp = tmp_path / "m.waypoints"
    wp.write_text(write_waypoints(sample_mission(10)))
    (tmp_path / "m.parm").write_text("WP_RADIUS 30\nAIRSPEED_CRUISE 1e39\n")
    with FakeVehicle.udp(QUICK) as v:
        assert main(["upload", str(wp), "--to", v.url, *FAST]) == 2
        assert main(["upload", str(wp), "--to", v.url, *FAST, "--set-params", str(tmp_path / "m.parm")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("mavplan: error:") and "AIRSPEED_CRUISE" in line for line in err)
    assert v.params["WP_RADIUS"] == 90.0 and len(v.stored()) == 1


def test_target_component(tmp_path, capsys):
    wp = tmp_path / "m.waypoints"
    wp.write_text(write_waypoints(replace(sample_mission(10), params=())))
    with FakeVehicle.udp(QUICK) as v:
        assert main(["upload", str(wp), "--to", v.url, *FAST, "--target-component", "1"]) == 0
        assert main(["upload", str(wp), "--to", v.url, *FAST, "--target-component", "2",
                     "--heartbeat-timeout-s", "1"]) == 6
    assert main(["upload", str(wp), "--to", "udpout:127.0.0.1:9", "--target-component", "0"]) == 2
    err = capsys.readouterr().err
    assert "component 1" in err and "verified by read-back: 10 mission items" in err
    assert "no heartbeat from any system component 2 in 1 s (heard autopilot system/component 1/1" in err
    assert "--target-component must be 1..255, got 0" in err
