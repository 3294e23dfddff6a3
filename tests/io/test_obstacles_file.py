"""``--obstacles FILE``: GeoJSON footprints (holes, MultiPolygons, shared walls) and QGC .plan geofences."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from mavplan.core.geodesy import enu_to_geodetic
from mavplan.core.scenario import Origin
from mavplan.core.shapes import Cylinder, PolygonPrism
from mavplan.errors import InputError
from mavplan.io.obstacles_file import load_obstacles

ORIGIN = Origin(47.397742, 8.545594, 488.0)


def _lonlat(xy: list) -> list:
    ll = enu_to_geodetic(ORIGIN, np.array([[x, y, 0.0] for x, y in xy]))
    ring = [[float(lon), float(lat)] for lat, lon, _ in ll]
    return ring + [ring[0]]  # GeoJSON rings are closed


def _feature(geom: dict, **props) -> dict:  # noqa: ANN003
    return {"type": "Feature", "geometry": geom, "properties": props}


def _write(tmp_path, doc, name="city.geojson"):  # noqa: ANN001, ANN202
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def test_geojson_footprints_with_holes_multipolygons_and_shared_walls(tmp_path) -> None:  # noqa: ANN001
    court = {"type": "Polygon", "coordinates": [_lonlat([(0, 0), (40, 0), (40, 40), (0, 40)]),
                                                 _lonlat([(10, 10), (10, 30), (30, 30), (30, 10)])]}
    # two terraced houses in one MultiPolygon sharing the wall x = 70 (invalid as OGC, as map tools write it)
    terrace = {"type": "MultiPolygon", "coordinates": [[_lonlat([(60, 0), (70, 0), (70, 10), (60, 10)])],
                                                       [_lonlat([(70, 0), (80, 0), (80, 10), (70, 10)])]]}
    # a neighbour sharing the wall y = 10 with the terrace, as its own feature with its own height
    shed = {"type": "Polygon", "coordinates": [_lonlat([(60, 10), (80, 10), (80, 15), (60, 15)])]}
    two_parts = {"type": "MultiPolygon", "coordinates": [[_lonlat([(100, 0), (110, 0), (110, 10)])],
                                                         [_lonlat([(120, 0), (130, 0), (130, 10)])]]}
    doc = {"type": "FeatureCollection", "features": [
        _feature(court, name="courtyard", height_m=20),
        _feature(terrace, z_max_m=12.5, z_min_m=0),
        _feature(shed, height_m="4 m", z_min_m=1.0),
        _feature(two_parts, z_max_m=8),
    ]}
    solids = load_obstacles(_write(tmp_path, doc), ORIGIN)
    assert [type(s) for s in solids] == [PolygonPrism] * 5
    c, terr, sh, p1, p2 = solids
    assert c.name == "courtyard" and (c.z_min_m, c.z_max_m) == (0.0, 20.0)
    assert c.footprint.area == pytest.approx(1600 - 400, rel=1e-6) and len(c.holes_m) == 1
    assert not c.contains(np.array([20.0, 20.0, 5.0]))[0] and c.contains(np.array([5.0, 20.0, 5.0]))[0]
    assert shapely.union_all([Polygon(p.xy_m) for p in c.pieces]).symmetric_difference(c.footprint).area < 1e-6
    assert terr.footprint.area == pytest.approx(200.0, rel=1e-6) and len(terr.pieces) == 1  # merged across the wall
    assert (sh.z_min_m, sh.z_max_m) == (1.0, 5.0)
    assert p1.name == p2.name == "feature 3" and p1.footprint.area == pytest.approx(50.0, rel=1e-6)


@pytest.mark.parametrize("feature, message", [
    (_feature({"type": "Polygon", "coordinates": [_lonlat([(0, 0), (10, 10), (10, 0), (0, 10)])]}, z_max_m=5,
              name="bow"), "city.geojson: feature 0 'bow': the polygon is not simple: self-intersection"),
    (_feature({"type": "Polygon", "coordinates": [_lonlat([(0, 0), (10, 10)])]}, z_max_m=5),
     "feature 0: the polygon has 2 distinct points"),
    (_feature({"type": "Polygon", "coordinates": [_lonlat([(0, 0), (10, 0), (0, 10)])]}, height_m=0),
     "feature 0: zero or negative height"),
    (_feature({"type": "Polygon", "coordinates": [_lonlat([(0, 0), (10, 0), (0, 10)])]}, name="shed"),
     "feature 0 'shed': no height: give the property z_max_m or height_m"),
    (_feature({"type": "Point", "coordinates": [8.5, 47.3]}, z_max_m=5), "feature 0: geometry Point"),
    (_feature({"type": "Polygon", "coordinates": [_lonlat([(0, 0), (10, 0), (0, 10)])]}, z_max_m="tall"),
     "feature 0: property z_max_m 'tall' is not a number of metres"),
])
def test_bad_features_get_one_line_naming_the_feature(tmp_path, feature, message) -> None:  # noqa: ANN001
    with pytest.raises(InputError) as exc:
        load_obstacles(_write(tmp_path, {"type": "FeatureCollection", "features": [feature]}), ORIGIN)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def _plan_doc(polygons: list, circles: list) -> dict:
    return {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"items": [], "plannedHomePosition": [ORIGIN.lat_deg, ORIGIN.lon_deg, ORIGIN.alt_amsl_m]},
            "geoFence": {"version": 2, "polygons": polygons, "circles": circles}, "rallyPoints": {"points": []}}


def test_qgc_geofence_exclusion_polygons_and_circles(tmp_path) -> None:  # noqa: ANN001
    poly_ll = [[lat, lon] for lon, lat in _lonlat([(0, 0), (30, 0), (30, 30)])[:-1]]
    c = enu_to_geodetic(ORIGIN, np.array([[100.0, 50.0, 0.0]]))[0]
    doc = _plan_doc([{"inclusion": False, "polygon": poly_ll, "version": 1},
                     {"inclusion": True, "polygon": [[47.0, 8.0], [47.1, 8.0], [47.1, 8.1]], "version": 1}],
                    [{"inclusion": False, "circle": {"center": [float(c[0]), float(c[1])], "radius": 25.0},
                      "version": 1}])
    path = _write(tmp_path, doc, "fence.plan")
    poly, circ = load_obstacles(path, ORIGIN, fence_ceiling_m=120.0)
    assert isinstance(poly, PolygonPrism) and poly.z_max_m == 120.0 and poly.footprint.area == pytest.approx(450, 1e-6)
    assert isinstance(circ, Cylinder) and np.allclose(circ.center_m, (100.0, 50.0), atol=1e-3)
    assert circ.radius_m == 25.0 and (circ.z_min_m, circ.z_max_m) == (0.0, 120.0)
    with pytest.raises(InputError, match="fence.plan: geoFence exclusion zones need a ceiling: give --fence-ceiling-m"):
        load_obstacles(path, ORIGIN)
    bad = _plan_doc([], [{"inclusion": False, "circle": {"center": [47.39, 8.54], "radius": 0}, "version": 1}])
    with pytest.raises(InputError, match=r"geoFence.circles\[0\]: radius_m must be > 0"):
        load_obstacles(_write(tmp_path, bad, "bad.plan"), ORIGIN, fence_ceiling_m=50.0)


def test_not_json_and_not_a_feature_collection(tmp_path) -> None:  # noqa: ANN001
    (tmp_path / "x.geojson").write_text("{nope")
    with pytest.raises(InputError, match="x.geojson: malformed JSON"):
        load_obstacles(tmp_path / "x.geojson", ORIGIN)
    with pytest.raises(InputError, match="expected a GeoJSON FeatureCollection"):
        load_obstacles(_write(tmp_path, {"type": "Topology"}), ORIGIN)
