"""``mavplan plan SCEN --obstacles FILE``: map footprints and QGC geofences join the scenario; bad files exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mavplan.cli import main
from mavplan.core.geodesy import enu_to_geodetic
from mavplan.core.scenario import Origin

ORIGIN = Origin(47.397742, 8.545594, 488.0)
SCEN = """name = "base"
[origin]
lat_deg = 47.397742
lon_deg = 8.545594
alt_amsl_m = 488.0
[vehicle]
v_max_m_s = 20.0
a_max_m_s2 = [3.0, 3.0, 2.0]
[start]
pos_m = [-40.0, 15.0, 10.0]
vel_m_s = [12.0, 0.0, 0.0]
[goal]
pos_m = [110.0, 15.0, 10.0]
[planner]
horizon_s = 14.0
dt_s = 1.0
safety_margin_m = 2.0
ceiling_z_m = 50.0
"""


def _ring(xy: list) -> list:
    ll = enu_to_geodetic(ORIGIN, np.array([[x, y, 0.0] for x, y in xy]))
    r = [[float(lon), float(lat)] for lat, lon, _ in ll]
    return r + [r[0]]


def _files(tmp_path, features):  # noqa: ANN001, ANN202
    (tmp_path / "s.toml").write_text(SCEN)
    (tmp_path / "city.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return str(tmp_path / "s.toml"), str(tmp_path / "city.geojson")


@pytest.mark.slow
def test_plan_goes_around_a_building_from_a_geojson_file(tmp_path, capsys) -> None:  # noqa: ANN001
    block = {"type": "Feature", "properties": {"name": "block", "height_m": 35},
             "geometry": {"type": "Polygon", "coordinates": [_ring([(20, 0), (40, 0), (40, 30), (20, 30)])]}}
    scen, city = _files(tmp_path, [block])
    out = tmp_path / "plan.json"
    code = main(["plan", scen, "--obstacles", city, "--json", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    doc = json.loads(out.read_text())
    saved = doc["scenario"]["obstacles"]
    assert len(saved) == 1 and saved[0]["name"] == "block" and saved[0]["z_max_m"] == 35.0
    pos = np.asarray(doc["pos_m"])
    inside = (pos[:, 0] > 18.01) & (pos[:, 0] < 41.99) & (pos[:, 1] > -1.99) & (pos[:, 1] < 31.99)
    assert not inside.any()  # every step outside the footprint grown by the 2 m margin


@pytest.mark.parametrize("props, ring, message", [
    ({"name": "tower"}, [(20, 0), (40, 0), (40, 30)], "city.geojson: feature 0 'tower': no height"),
    ({"height_m": 20}, [(-45, 10), (-35, 10), (-35, 20), (-45, 20)],
     "city.geojson: start.pos_m [-40.0, 15.0, 10.0] is inside obstacle 0 'feature 0' grown by the safety margin"),
])
def test_bad_obstacle_files_exit_2_with_one_line(tmp_path, capsys, props, ring, message) -> None:  # noqa: ANN001
    scen, city = _files(tmp_path, [{"type": "Feature", "properties": props,
                                    "geometry": {"type": "Polygon", "coordinates": [_ring(ring)]}}])
    code = main(["plan", scen, "--obstacles", city, "--json", str(tmp_path / "p.json"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1
    assert not (tmp_path / "p.json").exists()
