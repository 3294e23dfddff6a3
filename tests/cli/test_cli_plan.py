"""``mavplan plan``: outputs on success; on each bad input one line on stderr, the documented exit code, no
traceback and no output file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mavplan.cli import main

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
