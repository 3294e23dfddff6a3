"""``mavplan validate`` end to end: paper missions, a mission into a box, outputs, exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mavplan.cli import main
from mavplan.io.wpl import write_waypoints
from mavplan.core.trajectory import plan_to_json
from mavplan.mission.options import MissionOptions

from flight.test_flight import mission as straight_mission  # noqa: E402  (tests/ is on sys.path under pytest)
from flight.test_flight import scenario as flight_scenario
from conftest import MISSIONS, fw_plan_json, tower_leg_toml  # noqa: E402

pytestmark = [pytest.mark.sim, pytest.mark.slow]

SCENARIO_WITH_BOX = tower_leg_toml("into-a-box", (-10.0, 10.0), horizon_s=30.0, dt_s=0.15)


def _plan_file(tmp_path, paper_plan_of, n):
    scenario, traj = paper_plan_of(n)
    path = tmp_path / f"paper-{n}.json"
    path.write_text(plan_to_json(scenario, traj, MissionOptions().to_dict()))  # as `mavplan plan --json` writes it
    return path


@pytest.mark.parametrize("n", [1, 2])
def test_paper_missions_fly_clear_of_the_boxes_but_fail_the_point_mass_limits(tmp_path, paper_plan_of, n, capsys):
    """Issue Flyable §4, on purpose: the paper's point-mass optima fly clear of every box, but ArduPlane flies
    them with calm-air path accelerations beyond 1.25 x a_max (and paper-1 ends high), so the verdict is FAIL."""
    plan = _plan_file(tmp_path, paper_plan_of, n)
    report, track, plot = tmp_path / "r.json", tmp_path / "t.csv", tmp_path / "f.png"
    rc = main(["validate", str(plan), "--report", str(report), "--track", str(track), "--plot", str(plot)])
    out, err = capsys.readouterr()
    d = json.loads(report.read_text())
    assert rc == 8, err
    assert d["passed"] is False and d["end_reason"] == "goal" and d["acc_judged"] is True
    assert any("acceleration" in f for f in d["failures"])
    assert all("acceleration" in f or "misses the goal" in f for f in d["failures"]), d["failures"]
    assert d["min_clearance_m"] > 0.0
    assert len(d["max_abs_acc_m_s2"]) == 3 and d["goal_miss_m"] < 25.0
    lines = track.read_text().splitlines()
    assert lines[0] == "t_s,x_m,y_m,z_m"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert np.allclose(rows[0, 1:], paper_plan_of(n)[0].start_pos_m, atol=0.01)
    assert np.median(np.diff(rows[:, 0])) <= 1 / 50
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "min clearance" in out and "FAIL" in out               # the verdict on stdout ...
    assert err.count("\n") == 1 and "exit" not in out            # ... the one-line error on stderr


def test_paper_scenario_3_is_outside_the_envelope(tmp_path, paper_plan_of, capsys):
    plan = _plan_file(tmp_path, paper_plan_of, 3)
    rc = main(["validate", str(plan), "--report", str(tmp_path / "r.json")])
    err = capsys.readouterr().err
    assert rc == 9
    assert "outside the flight envelope" in err and "66°" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "r.json").exists()


def test_mission_flown_straight_into_a_box_is_caught(tmp_path, capsys):
    scen = tmp_path / "box.toml"
    scen.write_text(SCENARIO_WITH_BOX)
    sc = flight_scenario()
    wp = tmp_path / "into.waypoints"
    wp.write_text(write_waypoints(straight_mission(sc, [(0, 0, 40), (0, 200, 40), (0, 400, 40)])))
    report = tmp_path / "r.json"
    rc = main(["validate", str(wp), "--scenario", str(scen), "--report", str(report),
               "--params", str(_parm(tmp_path))])
    err = capsys.readouterr().err
    assert rc == 8
    assert "enters tower" in err
    d = json.loads(report.read_text())
    assert d["passed"] is False and d["min_clearance_m"] < -5.0


def _parm(tmp_path, wp_radius_m=10):
    p = tmp_path / f"m{wp_radius_m}.parm"
    p.write_text(f"NAVL1_PERIOD 8\nWP_RADIUS {wp_radius_m}\nAIRSPEED_CRUISE 17\n")
    return p


def test_wind_moves_the_track(tmp_path, capsys):
    scen = tmp_path / "clear.toml"
    scen.write_text(SCENARIO_WITH_BOX.split("[[obstacles]]")[0])
    sc = flight_scenario(goal=(300.0, 200.0, 40.0))
    scen.write_text(scen.read_text().replace("pos_m = [0.0, 400.0, 40.0]", "pos_m = [300.0, 200.0, 40.0]")
                    .replace("safety_margin_m = 2.0", "safety_margin_m = 6.0"))   # L1 settles ~4 m off the goal
    wp = tmp_path / "turn.waypoints"
    wp.write_text(write_waypoints(straight_mission(sc, [(0, 0, 40), (0, 200, 40), (300, 200, 40)])))
    tracks = []
    for k, wind in enumerate(("0", "6")):
        out = tmp_path / f"t{k}.csv"
        # the 90° turn at 17 m/s banks beyond 1.25 x a_max: warned, not failed (--acc-warn-only); WP_RADIUS 1
        # makes the flight end at the goal, within its (6 m) margin
        assert main(["validate", str(wp), "--scenario", str(scen), "--params", str(_parm(tmp_path, 1)),
                     "--wind", wind, "--wind-dir-deg", "270", "--track", str(out), "--quiet", "--acc-warn-only"]) == 0
        tracks.append(np.loadtxt(out, delimiter=",", skiprows=1))
    assert capsys.readouterr().err == ""
    calm, windy = tracks
    at = lambda track, t: track[np.searchsorted(track[:, 0], t)]  # noqa: E731
    assert at(windy, 20.0)[1] - at(calm, 20.0)[1] > 10.0  # the west wind carries it further east
    assert windy[-1, 0] < calm[-1, 0] - 2.0               # and it reaches the goal sooner


def test_refusals_come_before_flying(tmp_path, capsys):
    scen = tmp_path / "box.toml"
    scen.write_text(SCENARIO_WITH_BOX)
    existing = tmp_path / "r.json"
    existing.write_text("keep me")
    wp = tmp_path / "m.waypoints"
    wp.write_text(write_waypoints(straight_mission(flight_scenario(), [(0, 0, 40), (0, 400, 40)])))
    assert main(["validate", str(wp), "--scenario", str(scen), "--report", str(existing)]) == 2
    assert existing.read_text() == "keep me"
    assert main(["validate", str(wp)]) == 2                     # a mission file needs its scenario
    assert main(["validate", str(wp), "--scenario", str(scen), "--wind", "-3"]) == 2
    assert main(["validate", str(wp), "--scenario", str(scen), "--plot", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err
    assert "already exists" in err and "--scenario" in err and "Traceback" not in err


def test_scenario_file_is_planned_then_flown(tmp_path, capsys):
    report = tmp_path / "r.json"
    rc = main(["validate", str(MISSIONS / "paper-2.toml"), "--report", str(report), "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 8 and out == "" and err.count("\n") == 1, err   # fails on accelerations (Flyable §4, on purpose)
    d = json.loads(report.read_text())
    assert d["min_clearance_m"] > 0 and d["params"]["TECS_HDEM_TCONST"] < 3.0  # the mission's own parameters flown
    assert d["params_source"] == "the mission's own"


def test_bad_parameter_and_wind_messages_name_the_file_and_option(tmp_path, capsys):
    scen = tmp_path / "box.toml"
    scen.write_text(SCENARIO_WITH_BOX)
    wp = tmp_path / "into.waypoints"
    wp.write_text(write_waypoints(straight_mission(flight_scenario(), [(0, 0, 40), (0, 200, 40)])))
    bad = tmp_path / "bad.parm"
    bad.write_text("NAVL1_PERIOD -5\n")
    assert main(["validate", str(wp), "--scenario", str(scen), "--params", str(bad)]) == 2
    assert f"{bad}: parameter NAVL1_PERIOD must be > 0" in capsys.readouterr().err
    assert main(["validate", str(wp), "--scenario", str(scen), "--wind-dir-deg", "nan"]) == 2
    assert "--wind-dir-deg" in capsys.readouterr().err
    assert main(["validate", str(wp), "--scenario", str(scen), "--wind", "31"]) == 2
    assert "--wind" in capsys.readouterr().err


def test_the_parm_beside_a_mission_file_is_flown_and_said(tmp_path, capsys):
    """Issue Field §3: `validate X.waypoints` flies X.parm when there is one, and says which parameters it assumed."""
    scen = tmp_path / "clear.toml"
    scen.write_text(SCENARIO_WITH_BOX.split("[[obstacles]]")[0])
    wp = tmp_path / "line.waypoints"
    wp.write_text(write_waypoints(straight_mission(flight_scenario(), [(0, 0, 40), (0, 200, 40), (0, 400, 40)])))
    report = tmp_path / "r.json"
    rc = main(["validate", str(wp), "--scenario", str(scen), "--report", str(report)])
    out, err = capsys.readouterr()
    assert "no line.parm beside line.waypoints" in err and "ArduPlane's default parameters" in err
    assert json.loads(report.read_text())["params_source"] == "ArduPlane's defaults"
    assert json.loads(report.read_text())["params"]["WP_RADIUS"] == 50.0
    (tmp_path / "line.parm").write_text("WP_RADIUS 1\nNAVL1_PERIOD 8\nAIRSPEED_CRUISE 17\n")
    rc = main(["validate", str(wp), "--scenario", str(scen), "--report", str(report), "--force"])
    out, err = capsys.readouterr()
    assert f"flying with {tmp_path / 'line.parm'}" in err
    d = json.loads(report.read_text())
    assert d["params_source"] == str(tmp_path / "line.parm") and d["params"]["WP_RADIUS"] == 1.0
    assert rc == 0, out + err                       # a straight line flown to its goal passes ...
    assert "PASS" in out and d["goal_miss_m"] < 2.0 and d["acc_judged"] is True


def test_a_flight_into_a_box_is_marked_and_fails_under_turbulence_too(tmp_path, capsys):
    scen = tmp_path / "box.toml"
    scen.write_text(SCENARIO_WITH_BOX)
    wp = tmp_path / "into.waypoints"
    wp.write_text(write_waypoints(straight_mission(flight_scenario(), [(0, 0, 40), (0, 200, 40), (0, 400, 40)])))
    report, plot = tmp_path / "r.json", tmp_path / "f.svg"
    rc = main(["validate", str(wp), "--scenario", str(scen), "--params", str(_parm(tmp_path)), "--report",
               str(report), "--plot", str(plot), "--turbulence", "light", "--seed", "3", "--wind", "2"])
    out, err = capsys.readouterr()
    assert rc == 8 and "enters tower" in out
    d = json.loads(report.read_text())
    assert d["acc_judged"] is False and d["turbulence"] == "light" and d["seed"] == 3
    tower = d["obstacles"][0]
    assert tower["entry_pos_m"][1] == pytest.approx(190.0, abs=1.0) and tower["entry_t_s"] > 0
    svg = plot.read_text()
    assert "turbulence light" in svg and "seed 3" in svg and svg.count("enters tower") == 2   # both views


def test_an_envelope_scenario_says_where_its_plan_is_not_flyable_as_planned(tmp_path, capsys):
    """paper-2-fw's envelope without its along-track limit and with a_max 3 m/s² on x and y: the plan brakes into
    its first turn faster than TECS can slow the aircraft (issue Flyable §3), and turns there at what the weakest
    airframe holds at ROLL_LIMIT_DEG 22 (0.7 g tan 22° = 2.8 m/s²): `validate` says so on stderr, before its
    verdict; the flight stays clear of every box.  paper-2-fw itself (with the limit) keeps its speed: no note."""
    text = (MISSIONS / "paper-2-fw.toml").read_text()
    envelope = ("airspeed_min_m_s = 12.0\nairspeed_max_m_s = 22.0\nclimb_rate_max_m_s = 4.0\nsink_rate_max_m_s = 3.5\n"
                "bank_max_deg = 30.0\n")  # mpuav's envelope, without its along-track limit
    (tmp_path / "no-along.toml").write_text(text.replace('aircraft = "mpuav"', envelope, 1).replace(
        "a_max_m_s2 = [2.0, 2.0, 2.0]", "a_max_m_s2 = [3.0, 3.0, 2.0]"))
    rc = main(["validate", str(tmp_path / "no-along.toml"), "--time-limit", "20"])
    out, err = capsys.readouterr()
    assert "mavplan: note: flyability:" in err and "ROLL_LIMIT_DEG allows 2.8" in err
    assert "enters" not in out
    assert rc == (0 if ": PASS —" in out else 8)
    rc = main(["validate", str(fw_plan_json("paper-2-fw"))])
    out, err = capsys.readouterr()
    assert "flyability" not in err and "enters" not in out
