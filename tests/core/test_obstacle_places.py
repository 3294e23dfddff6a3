"""Messages and reports name an unnamed obstacle by its index in the file's ``[[obstacles]]`` (``Scenario.place_of``),
whatever its kind: the planner keeps boxes first, then polygons and cylinders, and an independent judge read
"obstacles[0]" for a file's third entry."""

from __future__ import annotations

from mavplan.core.scenario import load_scenario, scenario_from_dict
from mavplan.mission.legs import box_label, solid_label
from mavplan.validate import obstacle_names

MIXED = """
name = "mixed"
[origin]
lat_deg = -35.363261
lon_deg = 149.165230
alt_amsl_m = 584.0
[vehicle]
v_max_m_s = 30.0
a_max_m_s2 = [2.0, 2.0, 2.0]
[start]
pos_m = [0.0, 0.0, 30.0]
vel_m_s = [15.0, 0.0, 0.0]
[goal]
pos_m = [300.0, 0.0, 30.0]
[planner]
horizon_s = 30.0
dt_s = 0.5
safety_margin_m = 2.0
[[obstacles]]
polygon_m = [[100.0, 20.0], [120.0, 20.0], [120.0, 40.0], [100.0, 40.0]]
z_min_m = 0.0
z_max_m = 50.0
[[obstacles]]
center_m = [150.0, -30.0]
radius_m = 5.0
z_min_m = 0.0
z_max_m = 50.0
[[obstacles]]
min_m = [200.0, 20.0, 0.0]
max_m = [210.0, 30.0, 50.0]
name = "shed"
[[obstacles]]
min_m = [230.0, -40.0, 0.0]
max_m = [240.0, -30.0, 50.0]
"""


def test_unnamed_obstacles_are_named_by_their_index_in_the_file(tmp_path):
    path = tmp_path / "mixed.toml"
    path.write_text(MIXED)
    s = load_scenario(path)
    assert [box_label(s, b) for b in range(2)] == ["obstacles[2] (shed)", "obstacles[3]"]
    assert [solid_label(s, k) for k in range(2)] == ["obstacles[0]", "obstacles[1]"]
    assert obstacle_names(s) == ["shed", "obstacles[3]", "obstacles[0]", "obstacles[1]"]
    grown = s.with_margins({1: 4.0})   # a changed margin keeps the places
    assert box_label(grown, 1) == "obstacles[3]"
    again = scenario_from_dict(s.to_dict())   # a plan.json holds the boxes first: its own places
    assert again.obstacles == s.obstacles
    assert obstacle_names(again) == ["shed", "obstacles[1]", "obstacles[2]", "obstacles[3]"]
