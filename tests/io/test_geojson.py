"""GeoJSON: path, legs, waypoints and obstacles with their heights."""

from __future__ import annotations

import json

import pytest

from mavplan.io.geojson import write_geojson
from mavplan.mission import items as mi
from mavplan.mission.build import build_mission

from synthetic_mission import swerve


# ----------------------------------------------------------------------------------------- GeoJSON


def test_geojson_has_path_waypoints_and_obstacles_with_heights():
    scenario, traj = swerve()
    m = build_mission(scenario, traj)
    doc = json.loads(write_geojson(m, scenario, traj))
    assert doc["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("planned-path") == 1 and kinds.count("mission-legs") == 1
    n_pos = sum(1 for it in m.items[1:] if it.command in mi.NAV_COMMANDS_WITH_POSITION)
    assert kinds.count("waypoint") == n_pos
    (box,) = [f for f in doc["features"] if f["properties"]["kind"] == "obstacle"]
    assert box["properties"]["top_m"] == 50.0 and box["properties"]["height_m"] == 50.0
    ring = box["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) == 5
    first = next(f for f in doc["features"] if f["properties"]["kind"] == "waypoint")
    lon, lat, alt = first["geometry"]["coordinates"]  # GeoJSON order: longitude first
    assert lon == pytest.approx(scenario.origin.lon_deg, abs=1e-6) and lat == pytest.approx(scenario.origin.lat_deg, abs=1e-6)
    assert alt == pytest.approx(scenario.origin.alt_amsl_m + scenario.start_pos_m[2], abs=0.01)
    path = next(f for f in doc["features"] if f["properties"]["kind"] == "planned-path")
    assert len(path["geometry"]["coordinates"]) == traj.arrival_step + 1




def test_geojson_draws_polygon_and_cylinder_obstacles():
    import dataclasses

    from mavplan.core.geodesy import geodetic_to_enu
    from mavplan.core.shapes import cylinder, polygon_prism

    scenario, traj = swerve()
    tower = cylinder((150.0, 60.0), 12.0, 0.0, 40.0, name="tower")
    hall = polygon_prism([(-50.0, 60.0), (-20.0, 60.0), (-20.0, 90.0), (-50.0, 90.0)], 0.0, 25.0, name="hall")
    scenario = dataclasses.replace(scenario, solids=(tower, hall))
    doc = json.loads(write_geojson(build_mission(scenario, traj), scenario, traj))
    obstacles = {f["properties"]["name"]: f for f in doc["features"] if f["properties"]["kind"] == "obstacle"}
    assert obstacles["tower"]["properties"]["shape"] == "cylinder" and obstacles["tower"]["properties"]["top_m"] == 40
    assert obstacles["hall"]["properties"]["shape"] == "polygon" and obstacles["hall"]["properties"]["height_m"] == 25
    ring = obstacles["tower"]["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) == 33
    lon, lat = zip(*ring)
    enu = geodetic_to_enu(scenario.origin, list(lat), list(lon), [scenario.origin.alt_amsl_m] * len(lat))
    radius = ((enu[:, 0] - 150.0) ** 2 + (enu[:, 1] - 60.0) ** 2) ** 0.5
    assert radius == pytest.approx(12.0, abs=0.01)  # the footprint is where the scenario puts it
    hall_ring = obstacles["hall"]["geometry"]["coordinates"][0]
    assert len(hall_ring) == 5 and hall_ring[0] == hall_ring[-1]
