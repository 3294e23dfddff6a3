"""``[[obstacles]]`` polygons and cylinders in a scenario: parsing, lat/lon, round trip, errors, plan checks."""

from __future__ import annotations

import numpy as np
import pytest

from mavplan.core.geodesy import enu_to_geodetic
from mavplan.core.obstacles import plan_problems
from mavplan.core.scenario import Origin, load_scenario, scenario_from_dict
from mavplan.core.shapes import Cylinder, PolygonPrism
from mavplan.errors import InputError

HEAD = """
name = "world"
[origin]
lat_deg = 47.397742
lon_deg = 8.545594
alt_amsl_m = 488.0
[vehicle]
v_max_m_s = 20.0
a_max_m_s2 = [2.0, 2.0, 2.0]
[start]
pos_m = [-60.0, 15.0, 10.0]
vel_m_s = [10.0, 0.0, 0.0]
[goal]
pos_m = [120.0, 15.0, 10.0]
[planner]
horizon_s = 20.0
dt_s = 0.5
safety_margin_m = 2.0
"""
ORIGIN = Origin(47.397742, 8.545594, 488.0)


def _write(tmp_path, body: str):  # noqa: ANN001, ANN202
    p = tmp_path / "s.toml"
    p.write_text(HEAD + body)
    return p


def test_polygons_cylinders_and_boxes_load_together(tmp_path) -> None:  # noqa: ANN001
    ll = enu_to_geodetic(ORIGIN, np.array([[60.0, 40.0, 0.0], [80.0, 40.0, 0.0], [70.0, 60.0, 0.0]]))
    tri = ", ".join(f"[{lat:.9f}, {lon:.9f}]" for lat, lon, _ in ll)
    c_ll = enu_to_geodetic(ORIGIN, np.array([[-20.0, -30.0, 0.0]]))[0]
    s = load_scenario(_write(tmp_path, f"""
[[obstacles]]
name = "U"
polygon_m = [[0, 0], [30, 0], [30, 30], [20, 30], [20, 10], [10, 10], [10, 30], [0, 30]]
z_min_m = 0.0
z_max_m = 35.0
[[obstacles]]
min_m = [90, -10, 0]
max_m = [95, -5, 5]
[[obstacles]]
polygon_lat_lon_deg = [{tri}]
z_max_m = 20.0
[[obstacles]]
name = "mast"
center_m = [50.0, -40.0]
radius_m = 12.0
z_min_m = 0.0
z_max_m = 60.0
[[obstacles]]
center_lat_lon_deg = [{c_ll[0]:.9f}, {c_ll[1]:.9f}]
radius_m = 3.0
z_max_m = 10.0
"""))
    assert len(s.obstacles) == 1
    u, tri_s, mast, c2 = s.solids
    assert isinstance(u, PolygonPrism) and len(u.pieces) == 3 and u.footprint.area == pytest.approx(700.0)
    assert isinstance(tri_s, PolygonPrism) and tri_s.z_min_m == 0.0
    assert np.allclose(sorted(tri_s.outline_m), sorted([(60, 40), (80, 40), (70, 60)]), atol=1e-3)
    assert isinstance(mast, Cylinder) and mast.radius_m == 12.0 and mast.name == "mast"
    assert np.allclose(c2.center_m, (-20.0, -30.0), atol=1e-3)
    again = scenario_from_dict(s.to_dict(), source="round trip")
    assert again.solids == s.solids and again.obstacles == s.obstacles


@pytest.mark.parametrize("body, message", [
    ('polygon_m = [[0, 0], [10, 10], [10, 0], [0, 10]]\nz_max_m = 5.0\nname = "bow"',
     "s.toml: obstacles[0] 'bow': the polygon is not simple: self-intersection near (5.00, 5.00)"),
    ("polygon_m = [[0, 0], [10, 10]]\nz_max_m = 5.0", "obstacles[0]: the polygon has 2 distinct points"),
    ("polygon_m = [[0, 0], [10, 0], [0, 10]]\nz_min_m = 5.0\nz_max_m = 5.0", "obstacles[0]: zero or negative height"),
    ("polygon_m = [[0, 0], [10, 0], [0, 10]]", "obstacles[0].z_max_m: missing required key"),
    ("polygon_m = [[0, 0], [10, 0], [0, 10]]\nz_max_m = 5.0\nmax_m = [1, 2, 3]", "obstacles[0].max_m: unknown key"),
    ("center_m = [0, 0]\ncenter_lat_lon_deg = [47.39, 8.54]\nradius_m = 2.0\nz_max_m = 5.0",
     "give exactly one of center_lat_lon_deg or center_m"),
    ("center_m = [0, 0]\nradius_m = -2.0\nz_max_m = 5.0", "obstacles[0]: radius_m must be > 0"),
    ('name = "mast"\ncenter_m = [-58, 14]\nradius_m = 1.0\nz_max_m = 50.0',
     "start.pos_m [-60.0, 15.0, 10.0] is inside obstacles[0] 'mast' grown by the safety margin"),
    ('polygon_m = [[118, 10], [130, 10], [130, 20], [118, 20]]\nz_max_m = 50.0',
     "goal.pos_m [120.0, 15.0, 10.0] is inside obstacles[0]"),
    ("polygon_lat_lon_deg = [[95, 8], [47, 8], [47, 9]]\nz_max_m = 5.0", "latitude must be within [-90, 90]"),
    ("center_m = [50, 0]\nradius_m = 2.0\nz_max_m = 5.0\nmargin_m = -0.5",
     "s.toml: obstacles[0].margin_m: must be >= 0, got -0.5"),
    ("polygon_m = [[0, 0], [10, 0], [0, 10]]\nz_max_m = 5.0\nmargin_m = nan",
     "s.toml: obstacles[0].margin_m: expected a finite number, got nan"),
    ('polygon_m = [[0, 0], [10, 0], [0, 10]]\nz_max_m = 5.0\nmargin_m = "3 m"', "obstacles[0].margin_m: expected a"),
    ('name = "mast"\ncenter_m = [-50, 15]\nradius_m = 1.0\nz_max_m = 50.0\nmargin_m = 9.5',  # 10 m from the start
     "start.pos_m [-60.0, 15.0, 10.0] is inside obstacles[0] 'mast' grown by the safety margin"),
])
def test_bad_obstacles_get_one_line_naming_the_obstacle(tmp_path, body, message) -> None:  # noqa: ANN001
    with pytest.raises(InputError) as exc:
        load_scenario(_write(tmp_path, "[[obstacles]]\n" + body + "\n"))
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_plan_problems_use_the_real_circle_and_the_grown_pieces() -> None:
    mast = Cylinder((0.0, 0.0), 10.0, 0.0, 30.0, "mast")
    dt = 1.0
    # a straight pass at y = 11.5 m: the steps are outside the grown (margin 1 m) polygon, the chord outside the circle
    pos = np.array([[-30.0 + 10 * k, 11.5, 5.0] for k in range(7)])
    vel = np.tile([10.0, 0.0, 0.0], (7, 1))
    acc = np.zeros((6, 3))
    assert plan_problems((mast,), 1.0, pos, vel, acc, dt) == ([], [])
    # steps far apart either side of the mast, whose chord passes through the circle
    pos2 = np.array([[-40.0, 5.0, 5.0], [40.0, 5.0, 5.0]])
    problems, cuts = plan_problems((mast,), 1.0, pos2, np.array([[80.0, 0, 0]] * 2), np.zeros((1, 3)), dt,
                                   first_index=2)
    assert problems == ["the segment and arc from step 0 to 1 cuts obstacle 2 'mast'"] and cuts == [(0, 0, 0)]
    problems, _ = plan_problems((mast,), 2.0, pos, vel, acc, dt)
    assert problems == ["step 3 at [0.0, 11.5, 5.0] is inside obstacle 0 'mast' grown by the margin"]


def test_a_solid_s_own_margin_round_trips_and_grows_only_it(tmp_path) -> None:  # noqa: ANN001
    s = load_scenario(_write(tmp_path, """
[[obstacles]]
name = "mast"
center_m = [-50, 15]
radius_m = 1.0
z_max_m = 50.0
margin_m = 8.5
[[obstacles]]
min_m = [90, -10, 0]
max_m = [95, -5, 5]
[[obstacles]]
polygon_m = [[0, 30], [10, 30], [0, 40]]
z_max_m = 5.0
"""))
    mast, tri = s.solids
    assert (mast.margin_m, tri.margin_m) == (8.5, None)
    assert [s.margin_of(b) for b in range(3)] == [2.0, 8.5, 2.0]  # the box first, then the solids
    assert (s.solid_margin_of(0), s.solid_margin_of(1)) == (8.5, 2.0)
    table = s.to_dict()["obstacles"]
    assert table[1]["margin_m"] == 8.5 and "margin_m" not in table[2] and "margin_m" not in table[0]
    assert scenario_from_dict(s.to_dict(), source=s.source) == s
    grown = s.with_margins({2: 3.1})
    assert grown.solids[1].margin_m == 3.1 and grown.solids[1].pieces == tri.pieces and s.solids[1].margin_m is None
    assert scenario_from_dict(grown.to_dict()).solid_margin_of(1) == 3.1
    with pytest.raises(InputError, match=r"with_margins: solids\[1\] margin must be >= 0 m"):
        s.with_margins({2: -1.0})
    with pytest.raises(InputError, match="no obstacle 3 \\(the scenario has 3\\)"):
        s.with_margins({3: 1.0})


def test_a_bad_solid_margin_exits_2_with_one_line_from_mavplan_plan(tmp_path, capsys) -> None:  # noqa: ANN001
    from mavplan.cli import main

    path = _write(tmp_path, "[[obstacles]]\ncenter_m = [50, 0]\nradius_m = 2.0\nz_max_m = 5.0\nmargin_m = -1\n")
    assert main(["plan", str(path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"mavplan: error: {path}: obstacles[0].margin_m: must be >= 0, got -1"]


def test_plan_problems_grow_each_solid_by_its_own_margin() -> None:
    near = Cylinder((0.0, 0.0), 10.0, 0.0, 30.0, "near")
    far = Cylinder((0.0, 100.0), 10.0, 0.0, 30.0, "far")
    pos = np.array([[-30.0 + 10 * k, 11.5, 5.0] for k in range(7)])  # 11.5 m from near's axis, 88.5 from far's
    vel, acc = np.tile([10.0, 0.0, 0.0], (7, 1)), np.zeros((6, 3))
    assert plan_problems((near, far), [1.0, 50.0], pos, vel, acc, 1.0) == ([], [])
    problems, _ = plan_problems((near, far), [2.0, 1.0], pos, vel, acc, 1.0)
    assert problems == ["step 3 at [0.0, 11.5, 5.0] is inside obstacle 0 'near' grown by the margin"]
