"""``mavplan plan``: outputs on success; on each bad input one line on stderr, the documented exit code, no
traceback and no output file."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from mavplan.cli import main
from mavplan.io.qgc_plan import qgc_problems

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
PAPER1 = (MISSIONS / "paper-1.toml").read_text(encoding="utf-8")


def run(capsys, args):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_writes_json_and_plot(tmp_path, capsys):
    js, png = tmp_path / "plan.json", tmp_path / "plan.png"
    code, out, err = run(capsys, ["plan", str(MISSIONS / "paper-3.toml"), "--json", str(js), "--plot", str(png)])
    assert code == 0, err
    doc = json.loads(js.read_text())
    for key in ("status", "objective", "mip_gap", "solve_time_s", "dt_s", "arrival_step", "t_s", "pos_m",
                "vel_m_s", "acc_m_s2"):
        assert key in doc
    assert doc["status"] == "optimal" and len(doc["pos_m"]) == 134 and len(doc["acc_m_s2"]) == 133
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "incumbent" in err  # progress on stderr without --quiet
    assert sorted(tmp_path.iterdir()) == sorted([js, png])  # no temporary files left behind


def edited(old: str, new: str) -> str:
    assert old in PAPER1, old
    return PAPER1.replace(old, new, 1)


BAD_INPUTS = {
    "malformed TOML": (edited("[vehicle]", "[vehicle"), 2, "malformed TOML"),
    "missing key": (edited("v_max_m_s = 36.0\n", ""), 2, "vehicle.v_max_m_s: missing required key"),
    "unknown key": (edited("v_max_m_s = 36.0", "v_max_m_s = 36.0\nv_maxx = 3"), 2, "vehicle.v_maxx: unknown key"),
    "wrong type": (edited("dt_s = 0.15", 'dt_s = "fast"'), 2, "planner.dt_s: expected a number"),
    "wrong length": (edited("a_max_m_s2 = [2.0, 2.0, 2.0]", "a_max_m_s2 = [2.0, 2.0]"), 2, "vehicle.a_max_m_s2"),
    "NaN": (edited("pos_m = [0.0, 0.0, 5.0]", "pos_m = [nan, 0.0, 5.0]"), 2, "start.pos_m[0]: must be finite"),
    "inf": (edited("v_max_m_s = 36.0", "v_max_m_s = inf"), 2, "vehicle.v_max_m_s: must be finite"),
    "zero dt": (edited("dt_s = 0.15", "dt_s = 0.0"), 2, "planner.dt_s: must be > 0"),
    "negative a_max": (edited("a_max_m_s2 = [2.0, 2.0, 2.0]", "a_max_m_s2 = [2.0, -2.0, 2.0]"), 2,
                       "vehicle.a_max_m_s2[1]: must be > 0"),
    "inverted box": (edited("max_m = [135.0, 140.0, 20.0]", "max_m = [95.0, 140.0, 20.0]"), 2, "inverted"),
    "latitude": (edited("lat_deg = -35.363261", "lat_deg = -95.0"), 2, "origin.lat_deg"),
    "start in box": (edited("pos_m = [0.0, 0.0, 5.0]", "pos_m = [110.0, 100.0, 5.0]"), 2,
                     "start.pos_m: [110.0, 100.0, 5.0] is inside obstacles[0]"),
    "goal in margin": (edited("pos_m = [200.0, 150.0, 20.0]", "pos_m = [136.0, 100.0, 5.0]"), 2,
                       "goal.pos_m"),
    "horizon too short": (edited("horizon_s = 20.0", "horizon_s = 5.0"), 3, "cannot be reached within the horizon"),
    "walled off": (edited("horizon_s = 20.0\ndt_s = 0.15", "horizon_s = 20.0\ndt_s = 1.0\nceiling_z_m = 100.0")
                   + "\n[[obstacles]]\nmin_m = [-1000.0, 60.0, -10.0]\nmax_m = [1000.0, 100.0, 200.0]\n",
                   3, "proved infeasible"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS), ids=list(BAD_INPUTS))
def test_bad_input_one_line_exit_code_no_output(tmp_path, capsys, case):
    text, code_expected, needle = BAD_INPUTS[case]
    src = tmp_path / "bad.toml"
    src.write_text(text, encoding="utf-8")
    js = tmp_path / "out.json"
    code, out, err = run(capsys, ["plan", str(src), "--json", str(js), "--quiet", "--time-limit", "30"])
    assert code == code_expected, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("mavplan: error: ") and needle in lines[0], lines[0]
    assert "Traceback" not in err
    assert not js.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_no_solution_in_time_exit_4(tmp_path, capsys):
    js = tmp_path / "out.json"
    code, out, err = run(capsys, ["plan", str(MISSIONS / "paper-1.toml"), "--json", str(js), "--quiet",
                                  "--time-limit", "0.0001"])
    assert code == 4
    assert len(err.strip().splitlines()) == 1 and "time limit" in err
    assert not js.exists()


@pytest.mark.parametrize("args, needle", [
    (["--time-limit", "0"], "--time-limit must be > 0"),
    (["--plot", "{tmp}/plan.gif"], "unsupported picture format"),
    (["--json", "{tmp}/exists.json/plan.json"], "is not a folder"),
    (["--json", "{tmp}/exists.json"], "already exists"),
    # the later output used to replace the earlier one silently
    (["--json", "{tmp}/p.json", "--waypoints", "{tmp}/./p.json"], "two outputs name the same file"),
    (["--plot", "{tmp}/p.png", "--geojson", "{tmp}/p.png"], "two outputs name the same file"),
])
def test_bad_options_are_refused_before_solving(tmp_path, capsys, args, needle):
    (tmp_path / "exists.json").write_text("keep me")
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    code, out, err = run(capsys, ["plan", str(MISSIONS / "paper-1.toml"), "--quiet"] + args)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and needle in err
    assert (tmp_path / "exists.json").read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exists.json"]


def test_missing_scenario_file(tmp_path, capsys):
    code, out, err = run(capsys, ["plan", str(tmp_path / "nope.toml"), "--quiet"])
    assert code == 2 and "no such scenario file" in err and len(err.strip().splitlines()) == 1


GOAL_BY_A_WALL = """name = "goal-by-a-wall"
[origin]
lat_deg = 47.4
lon_deg = 8.5
alt_amsl_m = 400.0
[vehicle]
v_max_m_s = 30.0
a_max_m_s2 = [3.0, 3.0, 2.0]
[start]
pos_m = [0.0, 0.0, 10.0]
vel_m_s = [20.0, 0.0, 0.0]
[goal]
pos_m = [200.0, 0.0, 20.0]
[planner]
horizon_s = 20.0
dt_s = 0.5
safety_margin_m = 2.0
[[obstacles]]
min_m = [205.5, -10.0, 0.0]
max_m = [220.0, 10.0, 40.0]
"""


def test_a_mission_that_cannot_be_built_leaves_no_plan_or_picture(tmp_path, capsys):
    # The plan solves, but no loiter circle fits at the goal: the command fails (exit 5) after the solve.  It used
    # to have written plan.json and plan.png already, so a failed command left outputs behind.
    src = tmp_path / "wall.toml"
    src.write_text(GOAL_BY_A_WALL, encoding="utf-8")
    outs = [tmp_path / n for n in ("plan.json", "plan.png", "m.waypoints", "m.plan")]
    code, out, err = run(capsys, ["plan", str(src), "--quiet", "--json", str(outs[0]), "--plot", str(outs[1]),
                                  "--waypoints", str(outs[2]), "--plan", str(outs[3])])
    assert code == 5, err
    assert "loiter" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wall.toml"]
    # With an end that fits, the same command writes all four.
    code, out, err = run(capsys, ["plan", str(src), "--quiet", "--end", "rtl", "--json", str(outs[0]),
                                  "--plot", str(outs[1]), "--waypoints", str(outs[2]), "--plan", str(outs[3])])
    assert code == 0, err
    assert all(p.stat().st_size > 0 for p in outs)


# ------------------------------------------------------------------------ outputs: together or not at all


def test_plan_writes_into_a_new_folder_and_prints_its_result_on_stdout(tmp_path, capsys):
    js, wp, qgc = (tmp_path / "out" / f"p3.{ext}" for ext in ("json", "waypoints", "plan"))
    code, out, err = run(capsys, ["plan", str(MISSIONS / "paper-3.toml"), "--json", str(js), "--waypoints", str(wp),
                                  "--plan", str(qgc), "--fence"])
    assert code == 0, err
    assert js.is_file() and wp.read_text().startswith("QGC WPL 110\n0\t1\t0\t16\t")  # Mission Planner's home row
    assert qgc_problems(json.loads(qgc.read_text())) == []  # QGroundControl's loaders accept it
    plan_line, mission_line = out.splitlines()  # the results: stdout
    assert plan_line.startswith("paper-3: optimal, objective") and "mission of" in mission_line
    assert "incumbent" in err and "wrote" in err and "optimal" not in err and "mission of" not in err  # progress
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["p3.json", "p3.plan", "p3.waypoints"]


def test_a_file_created_during_the_solve_stops_every_output(tmp_path, capsys, monkeypatch):
    from mavplan.plan import solve

    js, wp, pl = tmp_path / "p.json", tmp_path / "p.waypoints", tmp_path / "p.plan"
    real_plan = solve.plan

    def plan_then_someone_writes(*a, **k):
        traj = real_plan(*a, **k)
        pl.write_text("written by another process during the solve")
        return traj

    monkeypatch.setattr(solve, "plan", plan_then_someone_writes)
    code, out, err = run(capsys, ["plan", str(MISSIONS / "paper-3.toml"), "--quiet", "--json", str(js),
                                  "--waypoints", str(wp), "--plan", str(pl)])
    assert code == 2 and "p.plan: already exists" in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.plan"]  # not p.json, not p.waypoints
    assert pl.read_text().startswith("written by another process")


_PLAN_UNDER_SIGNAL = """
import os, sys, time
real_fsync = os.fsync
def slow_fsync(fd):  # each output takes a while to reach the disk: the signal comes while they are written
    real_fsync(fd)
    print("writing", flush=True)
    time.sleep(0.5)
os.fsync = slow_fsync
from mavplan.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_while_plan_writes_leaves_nothing(tmp_path, signum):
    out = tmp_path / "out"
    args = ["plan", str(MISSIONS / "paper-3.toml"), "--quiet"] + [
        a for ext, opt in (("json", "--json"), ("waypoints", "--waypoints"), ("plan", "--plan"),
                           ("geojson", "--geojson"), ("parm", "--params")) for a in (opt, str(out / f"o.{ext}"))]
    proc = subprocess.Popen([sys.executable, "-c", _PLAN_UNDER_SIGNAL, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    while line and line != "writing\n":  # the result line comes first, then the first output is written
        line = proc.stdout.readline()
    assert line == "writing\n", proc.communicate()[1]
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    if signum == signal.SIGINT:
        assert proc.returncode == 130 and "interrupted" in err  # KeyboardInterrupt: the CLI's one line
    else:
        assert proc.returncode == -signal.SIGTERM
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file, not even the folder


@pytest.mark.slow
@pytest.mark.link
def test_a_failed_upload_keeps_the_files_it_was_planned_with(tmp_path, capsys):
    from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig

    js, wp = tmp_path / "p.json", tmp_path / "p.waypoints"
    nacks = FakeVehicleConfig(request_interval_s=0.05, heartbeat_interval_s=0.2, nack_result=1, nack_at_seq=3)
    with FakeVehicle.udp(nacks) as v:
        code, out, err = run(capsys, ["plan", str(MISSIONS / "paper-3.toml"), "--quiet", "--json", str(js),
                                      "--waypoints", str(wp), "--upload", v.url, "--timeout-s", "0.3",
                                      "--heartbeat-timeout-s", "3"])
    assert code in (6, 7) and "refused item 3" in err, err  # 7: the vehicle now holds a truncated mission
    assert js.is_file() and wp.is_file()  # the plan stays: retry with `mavplan upload p.waypoints` (docs/files.md)
    assert out.startswith("paper-3: optimal")
