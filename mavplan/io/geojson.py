"""GeoJSON (RFC 7946): the planned path, the mission's legs, its waypoints and the obstacles (boxes,
polygon prisms, cylinders as 32-gons), for geojson.io or QGIS.  Coordinates are [lon, lat, alt AMSL]; heights in the properties are metres above home."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from mavplan.core.geodesy import enu_to_geodetic
from mavplan.core.scenario import Origin
from mavplan.core.shapes import Cylinder
from mavplan.mission import items as mi
from mavplan.mission.enu import mission_enu, positional_items


def write_geojson(mission: mi.Mission, scenario: Any = None, traj: Any = None) -> str:
    """GeoJSON FeatureCollection (RFC 7946, [lon, lat, alt AMSL]) for geojson.io or QGIS.

    Features: the planned path (``traj``, up to its arrival), the mission's flown legs, each positional
    waypoint (seq, command, acceptance radius, height above home), and each obstacle footprint (from
    ``scenario``) with its bottom, top and height in metres above home.
    """
    origin = scenario.origin if scenario is not None else Origin(mission.home_lat_deg, mission.home_lon_deg,
                                                                 mission.home_alt_amsl_m)

    def coords(enu: Any) -> list[list[float]]:
        geo = enu_to_geodetic(origin, enu)
        return [[round(float(lon), 8), round(float(lat), 8), round(float(alt), 3)] for lat, lon, alt in geo]

    features: list[dict[str, Any]] = []
    if traj is not None:
        features.append({"type": "Feature", "properties": {"kind": "planned-path", "dt_s": traj.dt_s},
                         "geometry": {"type": "LineString",
                                      "coordinates": coords(traj.pos_m[: traj.arrival_step + 1])}})
    pos_items = positional_items(mission)
    enu = mission_enu(mission, origin)
    if len(enu) >= 2:
        features.append({"type": "Feature", "properties": {"kind": "mission-legs"},
                         "geometry": {"type": "LineString", "coordinates": coords(enu)}})
    names = {mi.CMD_NAV_WAYPOINT: "NAV_WAYPOINT", mi.CMD_NAV_LOITER_UNLIM: "NAV_LOITER_UNLIM",
             mi.CMD_NAV_LAND: "NAV_LAND", mi.CMD_NAV_TAKEOFF: "NAV_TAKEOFF"}
    for item, c in zip(pos_items, coords(enu) if len(enu) else []):
        features.append({"type": "Feature",
                         "properties": {"kind": "waypoint", "seq": item.seq, "command": names.get(item.command,
                                        str(item.command)), "acceptance_radius_m": item.param2,
                                        "alt_rel_m": item.z_alt_m},
                         "geometry": {"type": "Point", "coordinates": c}})
    for i, box in enumerate(scenario.obstacles if scenario is not None else ()):
        x0, y0, z0 = box.min_m
        x1, y1, z1 = box.max_m
        ring = coords([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0], [x0, y0, 0.0]])
        ring = [c[:2] for c in ring]
        features.append({"type": "Feature",
                         "properties": {"kind": "obstacle", "index": i, "name": box.name, "bottom_m": z0,
                                        "top_m": z1, "height_m": z1 - max(z0, 0.0),
                                        "top_amsl_m": origin.alt_amsl_m + z1,
                                        "safety_margin_m": scenario.margin_of(i)},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}})
    for i, solid in enumerate(scenario.solids if scenario is not None else ()):
        if isinstance(solid, Cylinder):
            cx, cy = solid.center_m
            angles = np.linspace(0.0, 2 * np.pi, 33)
            rings = [[[cx + solid.radius_m * np.cos(a), cy + solid.radius_m * np.sin(a)] for a in angles]]
        else:
            rings = [list(solid.outline_m) + [solid.outline_m[0]]] + [list(h) + [h[0]] for h in solid.holes_m]
        z0, z1 = solid.z_min_m, solid.z_max_m
        features.append({"type": "Feature",
                         "properties": {"kind": "obstacle", "index": len(scenario.obstacles) + i, "name": solid.name,
                                        "shape": "cylinder" if isinstance(solid, Cylinder) else "polygon",
                                        "bottom_m": z0, "top_m": z1, "height_m": z1 - max(z0, 0.0),
                                        "top_amsl_m": origin.alt_amsl_m + z1,
                                        "safety_margin_m": scenario.solid_margin_of(i)},
                         "geometry": {"type": "Polygon", "coordinates": [
                             [c[:2] for c in coords([[x, y, 0.0] for x, y in ring])] for ring in rings]}})
    return json.dumps({"type": "FeatureCollection", "features": features}, indent=1, allow_nan=False) + "\n"
