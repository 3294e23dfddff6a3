"""Every reader turns every malformed file into one line naming the file (InputError, exit 2), never another
exception: the cases issue 10 found (huge and 4,300-digit integers, 5,000-deep TOML arrays, JSON nested
100,000 deep, a number where an array belongs) and a seeded mutation loop over files mavplan writes."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from mavplan.cli import main
from mavplan.core.scenario import Origin, load_scenario
from mavplan.core.trajectory import load_plan, plan_to_json
from mavplan.errors import InputError
from mavplan.io.fuzzing import mutate, run_case
from mavplan.io.obstacles_file import load_obstacles
from mavplan.io.parm import read_params, write_params
from mavplan.io.qgc_plan import read_plan, write_plan
from mavplan.io.wpl import read_waypoints, write_waypoints
from mavplan.mission.build import build_mission
from mavplan.mission.options import MissionOptions

from synthetic_mission import swerve

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
PAPER1 = (ROOT / "missions" / "paper-1.toml").read_text()
HUGE = "9" * 400      # an integer too large for a float
LONG = "7" * 4400     # more digits than Python's int() takes
DEEP_JSON = "[" * 100_000 + "]" * 100_000


@pytest.fixture(scope="module")
def seeds():
    """(suffix, text, reader) of every file type mavplan reads, as mavplan writes them."""
    scenario, traj = swerve()
    m = build_mission(scenario, traj, MissionOptions(fence=True))
    return {
        "scenario": (".toml", PAPER1, load_scenario),
        "plan.json": (".json", plan_to_json(scenario, traj), load_plan),
        ".plan": (".plan", write_plan(m), read_plan),
        ".plan (QGC)": (".plan", (DATA / "qgc-saved-hku-uas.plan").read_text(), read_plan),
        ".waypoints": (".waypoints", write_waypoints(m), read_waypoints),
        ".parm": (".parm", write_params(m), read_params),
        "scenario with solids": (".toml", (DATA / "solids.toml").read_text(), load_scenario),
        "--obstacles GeoJSON": (".geojson", (DATA / "obstacles.geojson").read_text(), _obstacles),
        "--obstacles .plan": (".plan", (DATA / "qgc-saved-hku-uas.plan").read_text(), _obstacles),
    }


def _obstacles(path):
    return load_obstacles(path, Origin(38.1448, -76.4277, 10.0), fence_ceiling_m=60.0)


def _refused(tmp_path, name, text, reader, needle):
    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(InputError) as err:
        reader(f)
    msg = str(err.value)
    assert "\n" not in msg and str(f) in msg and needle in msg, msg


@pytest.mark.parametrize("old, new, needle", [
    ("v_max_m_s = 36.0", f"v_max_m_s = {HUGE}", "vehicle.v_max_m_s: must be finite"),
    ("v_max_m_s = 36.0", f"v_max_m_s = {LONG}", "malformed TOML"),
    ("a_max_m_s2 = [2.0, 2.0, 2.0]", "a_max_m_s2 = " + "[" * 5000 + "]" * 5000, "malformed TOML: nested too deeply"),
    ("pos_m = [0.0, 0.0, 5.0]", f"pos_m = [0.0, {HUGE}, 5.0]", "start.pos_m[1]: must be finite"),
])
def test_scenario_toml_numbers_and_nesting(tmp_path, old, new, needle):
    assert old in PAPER1
    _refused(tmp_path, "s.toml", PAPER1.replace(old, new, 1), load_scenario, needle)


def _plan_json_with(seeds, **fields):
    doc = json.loads(seeds["plan.json"][1])
    text = json.dumps({**doc, **{k: "@@" + k for k in fields}})
    for k, v in fields.items():
        text = text.replace(json.dumps("@@" + k), v)
    return text


@pytest.mark.parametrize("fields, needle", [
    ({"dt_s": HUGE}, "dt_s must be a finite number"),
    ({"dt_s": LONG}, "dt_s must be a finite number"),
    ({"pos_m": f"[[{HUGE}, 0, 0]]"}, "pos_m holds a non-finite value"),
    ({"acc_m_s2": "5"}, "acc_m_s2 must be an array"),
    ({"acc_m_s2": '"fast"'}, "acc_m_s2 must be an array"),
    ({"t_s": "[[1, 2], [3]]"}, "t_s must be a list of numbers"),
    ({"arrival_step": LONG}, "arrival_step must be a whole step number"),
    ({"arrival_step": "99999"}, "arrival_step 99999 is not a step of the plan"),
    ({"objective": "[1]"}, "objective must be a finite number"),
    ({"status": '"great"'}, "status must be one of"),
    ({"scenario": DEEP_JSON}, "JSON nested too deeply"),
])
def test_plan_json_fields(tmp_path, seeds, fields, needle):
    _refused(tmp_path, "p.json", _plan_json_with(seeds, **fields), load_plan, needle)


def _plan_with(seeds, path, value):
    doc = json.loads(seeds[".plan"][1])
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = "@@"
    return json.dumps(doc).replace('"@@"', value, 1)


@pytest.mark.parametrize("path, value, needle", [
    (("mission", "items", 1, "params", 4), HUGE, "mission.items[1].params[4]: expected a finite number"),
    (("mission", "items", 1, "params", 0), LONG, "mission.items[1].params[0]: expected a finite number"),
    (("mission", "items", 1, "command"), LONG, "mission.items[1].command: expected int"),
    (("mission", "items", 1, "frame"), "18446744073709551616", "frame 18446744073709551616 is not a MAV_FRAME"),
    (("mission", "plannedHomePosition", 2), HUGE, "mission.plannedHomePosition[2]: expected a finite number"),
    (("mission", "plannedHomePosition"), LONG, "mission.plannedHomePosition: expected list"),
    (("mission", "items", 1, "params", 4), "5e9", "mission.items[1]: lat/lon 5000000000.0"),
    (("mission", "items"), DEEP_JSON, "JSON nested too deeply"),
])
def test_qgc_plan_numbers_and_nesting(tmp_path, seeds, path, value, needle):
    _refused(tmp_path, "p.plan", _plan_with(seeds, path, value), read_plan, needle)


def test_waypoints_and_parm_numbers(tmp_path, seeds):
    rows = seeds[".waypoints"][1].split("\n")
    fields = rows[3].split("\t")
    for k, value, needle in [(9, LONG, "longitude"), (3, LONG, "command"), (10, "1e400", "altitude"),
                             (2, "1" + "0" * 30, "frame")]:
        bad = rows[:3] + ["\t".join(fields[:k] + [value] + fields[k + 1:])] + rows[4:]
        _refused(tmp_path, "w.waypoints", "\n".join(bad), read_waypoints, needle)
    _refused(tmp_path, "p.parm", "AIRSPEED_CRUISE 1e39\n", read_params, "beyond the float32")
    _refused(tmp_path, "p.parm", f"AIRSPEED_CRUISE {LONG}\n", read_params, "AIRSPEED_CRUISE: ")


def test_the_cli_says_exit_2_for_a_deep_plan_json(tmp_path, capsys, seeds):
    f = tmp_path / "p.json"
    f.write_text(_plan_json_with(seeds, pos_m=DEEP_JSON))
    code = main(["export", str(f), "--waypoints", str(tmp_path / "m.waypoints")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "nested too deeply" in err


@pytest.mark.slow
def test_mutated_files_are_read_or_refused_in_one_line(tmp_path, seeds):
    rng = random.Random(20261215)
    bugs = []
    for name, (suffix, text, reader) in seeds.items():
        for i in range(40):  # 360 cases: ~2 s; bench/fuzz.py runs thousands
            mutated = text
            for _ in range(rng.randrange(1, 3)):
                mutated = mutate(mutated, rng)
            f = tmp_path / f"case-{i}{suffix}"
            f.write_text(mutated, encoding="utf-8", errors="surrogatepass")
            outcome = run_case(reader, f)
            if outcome.kind == "bug":
                bugs.append(f"{name} #{i}: {outcome.detail}")
            f.unlink()
    assert bugs == []


def test_a_huge_integer_in_a_polygon_vertex_is_one_line(tmp_path):
    """Found by the mutation loop: core.obstacles raised OverflowError (exit 1) for it."""
    text = (DATA / "solids.toml").read_text()
    assert "polygon_m = [[0, 0]" in text
    _refused(tmp_path, "s.toml", text.replace("polygon_m = [[0, 0]", f"polygon_m = [[{HUGE}, 0]", 1), load_scenario,
             "obstacles[0]")
