"""``mavplan plan SCEN --validate`` with polygons and cylinders: a flight too close to one grows that solid's own
margin (issues 11 and 13), the saved plan carries it, and the final mission's flights keep the floor."""

from __future__ import annotations

import json

import pytest

from conftest import refly_clear, tower_leg_toml
from mavplan.cli import main
from mavplan.core.scenario import load_scenario
from mavplan.mission.build import build_mission
from mavplan.sweep.until_safe import _margins_text, plan_until_safe

FLOOR = 3.0
_LEG = tower_leg_toml("side-mast", (3.0, 23.0), horizon_s=24.0, dt_s=0.3).split("[[obstacles]]")[0]
# The straight 400 m leg passes 3 m beside a 10 m mast (axis 13 m off): its flights keep about 2.75 m from it
SIDE_MAST = _LEG + '[[obstacles]]\nname = "mast"\ncenter_m = [13.0, 200.0]\nradius_m = 10.0\nz_max_m = 60.0\n'
# ... or 3 m beside the 30 m face of a wedge, with a shed 60 m away that no flight comes near
SIDE_WEDGE = _LEG + """[[obstacles]]
name = "wedge"
polygon_m = [[3.0, 185.0], [25.0, 200.0], [3.0, 215.0]]
z_max_m = 60.0
[[obstacles]]
name = "shed"
center_m = [-60.0, 300.0]
radius_m = 5.0
z_max_m = 60.0
"""


@pytest.mark.slow
@pytest.mark.sim
def test_validate_grows_a_cylinder_s_margin_and_the_saved_plan_keeps_it(tmp_path, capsys):
    scenario = tmp_path / "side-mast.toml"
    scenario.write_text(SIDE_MAST)
    out = tmp_path / "out"
    out.mkdir()
    assert main(["plan", str(scenario), "--validate", "--wind", "4", "--turbulence", "light", "--seeds", "4",
                 "--clearance-floor-m", f"{FLOOR:g}", "--scheduler", "serial", "--waypoints", str(out / "m.waypoints"),
                 "--params", str(out / "m.parm"), "--json", str(out / "plan.json")]) == 0
    err = capsys.readouterr().err
    rounds = [line for line in err.splitlines() if "validation round" in line]
    assert len(rounds) >= 2 and "margins mast 2.00 m" in rounds[0] and "mast 2.00 m" not in rounds[-1]
    assert "flown-safe after" in err and "mast 2.00 m" not in err.splitlines()[-1]
    saved = json.loads((out / "plan.json").read_text())
    grown = saved["scenario"]["obstacles"][0]["margin_m"]
    assert grown > 2.0 and load_scenario(scenario).solids[0].margin_m is None
    # the written mission, flown again by `mavplan validate` in every validation weather, keeps the floor
    refly_clear(out, scenario, 4.0, "light", 4, FLOOR)
    # `mavplan export` re-verifies the plan against the saved per-solid margin: it passes with the grown one and
    # refuses the same plan once that margin is larger than the plan keeps
    assert main(["export", str(out / "plan.json"), "--waypoints", str(out / "again.waypoints"), "--quiet"]) == 0
    saved["scenario"]["obstacles"][0]["margin_m"] = grown + 5.0
    (out / "wider.json").write_text(json.dumps(saved))
    capsys.readouterr()
    assert main(["export", str(out / "wider.json"), "--waypoints", str(out / "wider.waypoints"), "--quiet"]) == 5
    assert "'mast' grown by the margin" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.sim
def test_only_the_polygon_the_flights_come_close_to_grows(tmp_path):
    path = tmp_path / "side-wedge.toml"
    path.write_text(SIDE_WEDGE)
    scenario = load_scenario(path)
    res = plan_until_safe(scenario, lambda s, t: build_mission(s, t), wind_m_s=4.0, turbulence="light", seeds=4,
                          floor_m=FLOOR, scheduler="serial", time_limit_s=20.0, quiet=True)
    first, last = res.rounds[0], res.rounds[-1]
    assert not first.passed and first.min_clearance_m[0] < FLOOR and first.margins_m == (2.0, 2.0)
    assert last.passed and min(last.min_clearance_m) >= FLOOR and len(res.rounds) >= 2
    wedge, shed = res.scenario.solids
    assert wedge.margin_m == last.margins_m[0] > 2.0 and shed.margin_m is None and last.margins_m[1] == 2.0
    assert wedge.margin_m == round(wedge.margin_m, 1)  # grown in whole 0.1 m steps


def test_the_margins_line_of_a_city_names_only_the_grown_obstacles():
    assert _margins_text(["tower", "mast"], (2.0, 3.1)) == "tower 2.00 m, mast 3.10 m"
    names = [f"solids[{i}]" for i in range(200)]
    assert _margins_text(names, (2.0,) * 200) == "all 200 2.00 m"
    assert _margins_text(names, (2.0,) * 17 + (4.5,) + (2.0,) * 182) == "solids[17] 4.50 m, and 199 others 2.00 m"
