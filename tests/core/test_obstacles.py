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
