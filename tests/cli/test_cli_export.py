"""``mavplan export`` and the mission options: files written atomically, existing files kept, one-line errors."""

from __future__ import annotations

import dataclasses
import json

import pytest

from mavplan.io.mission_file import read_mission
from mavplan.io.parm import read_params
from mavplan.cli import main
from mavplan.core.scenario import Box
from mavplan.core.trajectory import plan_to_json

from conftest import MISSIONS
from synthetic_mission import swerve


@pytest.fixture
def plan_file(tmp_path):
    scenario, traj = swerve()
    f = tmp_path / "plan.json"
    f.write_text(plan_to_json(scenario, traj))
    return f


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.err


def test_export_writes_all_four_files(tmp_path, plan_file, capsys):
    outs = {k: tmp_path / f"m.{k}" for k in ("waypoints", "plan", "geojson", "parm")}
    code = main([str(a) for a in ("export", plan_file, "--waypoints", outs["waypoints"], "--plan", outs["plan"],
                                  "--geojson", outs["geojson"], "--params", outs["parm"])])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "mission of" in captured.out and "mission of" not in captured.err  # the result on stdout
    w = read_mission(outs["waypoints"])
    p = read_mission(outs["plan"])
    no_yaw = [dataclasses.replace(it, param4=0.0) for it in p.items]  # .plan: an unset yaw is QGC's null
    assert w.items == tuple(no_yaw) and len(w.items) > 10
    assert json.loads(outs["geojson"].read_text())["type"] == "FeatureCollection"
    params = dict(read_params(outs["parm"]))
    assert {"AIRSPEED_CRUISE", "WP_RADIUS", "NAVL1_PERIOD", "TECS_HDEM_TCONST", "TECS_SPDWEIGHT"} <= set(params)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["plan.json"] + [o.name for o in outs.values()])


def test_export_options_change_the_mission(tmp_path, plan_file, capsys):
    a, b = tmp_path / "a.waypoints", tmp_path / "b.waypoints"
    assert _run(capsys, "export", plan_file, "--waypoints", a, "--quiet")[0] == 0
    code, _ = _run(capsys, "export", plan_file, "--waypoints", b, "--quiet", "--autopilot", "px4", "--end", "land",
                   "--takeoff", "--spacing-s", "0")
    assert code == 0
    ma, mb = read_mission(a), read_mission(b, autopilot="px4")
    assert mb.items[0].command == 22 and mb.items[-1].command == 21  # NAV_TAKEOFF ... NAV_LAND
    assert ma.items[-1].command == 17  # NAV_LOITER_UNLIM
    assert sum(it.command == 16 for it in mb.items) < sum(it.command == 16 for it in ma.items)


def test_existing_output_is_kept_without_force(tmp_path, plan_file, capsys):
    out = tmp_path / "m.waypoints"
    out.write_text("precious\n")
    other = tmp_path / "m.plan"
    code, err = _run(capsys, "export", plan_file, "--plan", other, "--waypoints", out)
    assert code == 2 and "already exists; pass --force" in err and err.count("\n") == 1
    assert out.read_text() == "precious\n" and not other.exists()  # refused before anything was written
    assert _run(capsys, "export", plan_file, "--waypoints", out, "--force")[0] == 0
    assert out.read_text().startswith("QGC WPL 110\n")


@pytest.mark.parametrize("args, code, match", [
    ([], 2, "nothing to write"),
    (["--waypoints", "{d}/a.waypoints", "--tolerance-m", "-1"], 2, "--tolerance-m must be"),
    (["--waypoints", "{d}/a.waypoints", "--max-items", "5"], 2, "more than the limit of 5"),
    (["--params", "{d}/a.parm", "--autopilot", "px4"], 2, "--params writes ArduPilot parameters"),
    (["--waypoints", "{d}/a.waypoints", "--plan", "{d}/a.waypoints"], 2, "same file"),
    (["--waypoints", "{d}/plan.json/a.waypoints"], 2, "is not a folder"),
    (["--waypoints", "{d}/a.waypoints", "--end", "rtl"], 5, "RTL from the goal"),
])
def test_bad_requests_fail_with_one_line_and_write_nothing(tmp_path, plan_file, capsys, args, code, match):
    got, err = _run(capsys, "export", plan_file, *[a.format(d=tmp_path) for a in args])
    assert got == code and match in err and err.count("\n") == 1 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_bad_plan_file(tmp_path, capsys):
    f = tmp_path / "plan.json"
    f.write_text("{}")
    code, err = _run(capsys, "export", f, "--waypoints", tmp_path / "a.waypoints")
    assert code == 2 and "not a mavplan plan file" in err


def test_fence_note_names_the_box_left_out(tmp_path, capsys):
    scenario, traj = swerve()
    low = Box((150.0, -5.0, -10.0), (160.0, 5.0, 4.0), "low-shed")
    f = tmp_path / "plan.json"
    f.write_text(plan_to_json(dataclasses.replace(scenario, obstacles=scenario.obstacles + (low,)), traj))
    out = tmp_path / "m.plan"
    code, err = _run(capsys, "export", f, "--plan", out, "--fence")
    assert code == 0
    assert "obstacles[1] (low-shed) left out" in err
    assert len(json.loads(out.read_text())["geoFence"]["polygons"]) == 1


def test_plan_refuses_an_existing_mission_output_before_solving(tmp_path, capsys, monkeypatch):
    import mavplan.plan.solve

    def no_solve(*a, **k):
        raise AssertionError("solved although the output was refused")

    monkeypatch.setattr(mavplan.plan.solve, "plan", no_solve)
    out = tmp_path / "m.waypoints"
    out.write_text("keep\n")
    code, err = _run(capsys, "plan", MISSIONS / "paper-1.toml", "--waypoints", out)
    assert code == 2 and "already exists" in err and out.read_text() == "keep\n"


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["pos_m"][5].__setitem__(0, d["pos_m"][5][0] + 1000.0), "dynamics broken"),
    (lambda d: d.__setitem__("acc_m_s2", [[0.0, 0.0, 0.0]] * len(d["acc_m_s2"])), "dynamics broken"),
    (lambda d: d.__setitem__("dt_s", -1.0), "steps of -1.0 s"),
    (lambda d: d["scenario"]["obstacles"].append({"min_m": [p - 1.0 for p in d["pos_m"][3]],
                                                  "max_m": [p + 1.0 for p in d["pos_m"][3]]}), "inside obstacle"),
])
def test_an_edited_plan_that_is_no_longer_safe_is_refused(tmp_path, plan_file, capsys, edit, match):
    # export used to turn any readable plan.json into a mission: a step moved 1 km, zeroed accelerations, a
    # negative dt or a box added over the path all exported with exit 0.
    doc = json.loads(plan_file.read_text())
    edit(doc)
    plan_file.write_text(json.dumps(doc))
    out = tmp_path / "m.waypoints"
    code, err = _run(capsys, "export", plan_file, "--waypoints", out, "--quiet")
    assert code == 5, err
    line, = err.strip().splitlines()
    assert line.startswith(f"mavplan: error: {plan_file}: ") and "plan fails the safety verification" in line
    assert match in line
    assert not out.exists()


def test_export_json_carries_the_options_and_validate_flies_that_mission(tmp_path, plan_file, capsys, monkeypatch):
    # validate (and upload) given a plan.json used to rebuild the mission with the default options: a mission
    # exported with --end land was flown as the loiter mission.
    land_json, wp = tmp_path / "land.json", tmp_path / "land.waypoints"
    code, err = _run(capsys, "export", plan_file, "--end", "land", "--spacing-s", "2", "--json", land_json,
                     "--waypoints", wp, "--quiet")
    assert code == 0, err
    assert json.loads(land_json.read_text())["mission_options"]["end"] == "land"
    exported = read_mission(wp)
    assert exported.items[-1].command == 21  # NAV_LAND
    assert read_mission(land_json).items == exported.items  # upload's reader builds the same mission
    # export again without options: the file's options (not the defaults) give the same mission
    again = tmp_path / "again.waypoints"
    assert _run(capsys, "export", land_json, "--waypoints", again, "--quiet")[0] == 0
    assert read_mission(again).items == exported.items

    import mavplan.cli.validate
    import mavplan.flight.fly

    flown = []

    def fly_mission(scenario, mission, *a, **k):
        flown.append(mission)
        raise KeyboardInterrupt  # stop before the flight: what matters is the mission handed to it

    for module in (mavplan.flight.fly, mavplan.cli.validate):  # wherever validate takes it from
        monkeypatch.setattr(module, "fly_mission", fly_mission, raising=False)
    main(["validate", str(land_json)])  # (the CLI reports the interruption)
    capsys.readouterr()
    assert flown[0].items == exported.items


def test_validate_refuses_a_plan_json_without_mission_options(tmp_path, plan_file, capsys):
    code, err = _run(capsys, "validate", plan_file)
    assert code == 2 and "carries no mission_options" in err and err.count("\n") == 1


def test_parm_comment_gives_the_reason_for_a_value_below_the_documented_range(tmp_path, capsys):
    from mission.test_mission import _climb

    f = tmp_path / "climb.json"
    f.write_text(plan_to_json(*_climb(margin_m=2.0, climb_m_s=3.0)))
    parm = tmp_path / "m.parm"
    assert _run(capsys, "export", f, "--params", parm, "--quiet")[0] == 0
    text = parm.read_text()
    assert "TECS_HDEM_TCONST 0.5\n" in text
    assert any(line.startswith("# TECS_HDEM_TCONST 0.5 is below ArduPilot's documented 1.0-5.0 s")
               for line in text.splitlines())
    assert dict(read_params(parm))["TECS_HDEM_TCONST"] == 0.5  # the comment does not disturb the reader


def test_fence_parameters_and_a_note_when_the_fence_protects_nothing(tmp_path, plan_file, capsys):
    parm = tmp_path / "f.parm"
    code, err = _run(capsys, "export", plan_file, "--params", parm, "--fence", "--quiet")
    assert code == 0 and err == ""
    p = dict(read_params(parm))
    assert (p["FENCE_ENABLE"], p["FENCE_TYPE"], p["FENCE_ACTION"]) == (1, 4, 1)
    scenario, traj = swerve()
    low = Box((150.0, -5.0, -10.0), (160.0, 5.0, 4.0), "low-shed")
    f = tmp_path / "low.json"
    f.write_text(plan_to_json(dataclasses.replace(scenario, obstacles=(low,)), traj))
    code, err = _run(capsys, "export", f, "--params", tmp_path / "g.parm", "--fence", "--quiet")
    assert code == 0 and "left out" in err and err.count("fence: protects nothing") == 1
    assert "FENCE_ENABLE" not in dict(read_params(tmp_path / "g.parm"))
