"""``--obstacles FILE``: obstacles from a GeoJSON FeatureCollection or from a QGroundControl ``.plan`` geofence.

GeoJSON (RFC 7946, coordinates ``[lon, lat]``): every ``Polygon`` / ``MultiPolygon`` feature becomes prisms,
from the ``z_min_m`` property (default 0) up to ``z_max_m``, or up to ``z_min_m + height_m`` (heights in metres
relative to the scenario's home).  Holes (courtyards) stay holes.  A MultiPolygon whose parts share walls (map
tools write these; they are invalid as OGC geometry) is merged into the polygons it covers.  Two features that
share a wall stay two solids: their pieces touch, and the union is closed.  Features of other types (Point,
LineString, ...) are refused, naming them.

QGroundControl ``.plan``: its ``geoFence`` exclusion polygons and circles become prisms and cylinders from
``z_min_m = 0`` up to a ceiling the caller gives (``--fence-ceiling-m``); inclusion fences are not obstacles and
are left out.  Every problem is one ``InputError`` line naming the file and the feature.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import shapely
from shapely.geometry import MultiPolygon, Polygon

from mavplan.core.files import read_json
from mavplan.core.geodesy import Origin
from mavplan.core.obstacles import check_name, latlon_to_xy
from mavplan.core.shapes import Solid, cylinder, polygon_prism
from mavplan.errors import InputError


def load_obstacles(path: str | Path, origin: Origin, fence_ceiling_m: float | None = None) -> tuple[Solid, ...]:
    """Read ``path`` (GeoJSON, or a QGC ``.plan`` when it holds a ``geoFence``) into solids in ENU metres."""
    path = Path(path)
    doc = read_json(path, "obstacles")  # nesting too deep, huge integers: one InputError naming the file
    if isinstance(doc, dict) and doc.get("fileType") == "Plan":
        return fence_obstacles(doc, origin, fence_ceiling_m, str(path))
    return geojson_obstacles(doc, origin, str(path))


def _feature_name(feat: dict[str, Any]) -> str:
    """The feature's ``name`` property, else its ``id``, else ''."""
    props = feat.get("properties") or {}
    name = props.get("name") if isinstance(props, dict) else None
    fid = feat.get("id")
    return name if isinstance(name, str) and name else (str(fid) if fid is not None else "")


def _feature_label(i: int, feat: dict[str, Any]) -> str:
    tag = _feature_name(feat)
    return f"feature {i} {tag!r}" if tag else f"feature {i}"


def _height(props: dict[str, Any], where: str) -> tuple[float, float]:
    def num(key: str) -> float:
        v = props[key]
        if isinstance(v, str):
            try:
                v = float(v.strip().removesuffix("m").strip())  # OSM-style "12" or "12 m"
            except ValueError:
                raise InputError(f"{where}: property {key} {props[key]!r} is not a number of metres") from None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{where}: property {key} must be a finite number of metres, got {v!r}")
        return float(v)

    z_min = num("z_min_m") if "z_min_m" in props else 0.0
    if "z_max_m" in props:
        return z_min, num("z_max_m")
    if "height_m" in props:
        return z_min, z_min + num("height_m")
    raise InputError(f"{where}: no height: give the property z_max_m or height_m (metres)")


def _num(v: Any) -> float:
    """A coordinate or radius: a JSON number, not a string ("8.5") or a boolean (``true`` is not 1 degree)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError(f"not a number: {v!r}")
    return float(v)


def _rings(coords: Any, where: str) -> list[list[tuple[float, float]]]:
    """A GeoJSON Polygon's rings as [lat, lon] lists (GeoJSON stores [lon, lat, (alt)])."""
    if not isinstance(coords, list) or not coords:
        raise InputError(f"{where}: a Polygon needs a list of rings")
    out = []
    for r, ring in enumerate(coords):
        if not isinstance(ring, list) or not all(isinstance(p, list) and len(p) >= 2 for p in ring):
            raise InputError(f"{where}: ring {r} is not a list of [lon, lat] positions")
        try:
            out.append([(_num(p[1]), _num(p[0])) for p in ring])
        except (TypeError, ValueError):
            raise InputError(f"{where}: ring {r} holds a position that is not numbers") from None
    return out


def geojson_obstacles(doc: Any, origin: Origin, source: str) -> tuple[Solid, ...]:
    """A GeoJSON FeatureCollection (or one Feature) of Polygon / MultiPolygon footprints → solids."""
    if isinstance(doc, dict) and doc.get("type") == "Feature":
        doc = {"type": "FeatureCollection", "features": [doc]}
    if not (isinstance(doc, dict) and doc.get("type") == "FeatureCollection" and isinstance(doc.get("features"), list)):
        raise InputError(f"{source}: expected a GeoJSON FeatureCollection (or a QGroundControl .plan)")
    solids: list[Solid] = []
    for i, feat in enumerate(doc["features"]):
        if not isinstance(feat, dict):
            raise InputError(f"{source}: feature {i}: expected a GeoJSON Feature object")
        where = f"{source}: {_feature_label(i, feat)}"
        geom = feat.get("geometry")
        gtype = geom.get("type") if isinstance(geom, dict) else None
        if gtype not in ("Polygon", "MultiPolygon"):
            plain = isinstance(gtype, str) and gtype.isidentifier()  # a name with a newline stays one line
            shown = gtype if plain else repr(gtype)[:40] if gtype else "missing"
            raise InputError(f"{where}: geometry {shown}; only Polygon and MultiPolygon are obstacles")
        props = feat.get("properties") or {}
        if not isinstance(props, dict):
            raise InputError(f"{where}: properties must be an object")
        z_min, z_max = _height(props, where)
        name = check_name(_feature_name(feat), f"{where}: name") or f"feature {i}"
        parts = [geom.get("coordinates")] if gtype == "Polygon" else geom.get("coordinates")
        if not isinstance(parts, list) or not parts:
            raise InputError(f"{where}: a MultiPolygon needs a list of polygons")
        polys: list[tuple[list, list]] = []
        for j, part in enumerate(parts):
            pw = where if gtype == "Polygon" else f"{where} part {j}"
            rings = _rings(part, pw)
            xy = [latlon_to_xy(origin, r, pw) for r in rings]
            polys.append((xy[0], xy[1:]))
        for j, (outline, holes) in enumerate(_merge_shared_walls(polys, where)):
            pw = where if len(polys) == 1 else f"{where} part {j}"
            solids.append(polygon_prism(outline, z_min, z_max, holes, name, where=pw))
    return tuple(solids)


def _merge_shared_walls(polys: list[tuple[list, list]], where: str) -> list[tuple[list, list]]:
    """A MultiPolygon's parts; when they share walls (touch along an edge) or overlap, the polygons of their union."""
    if len(polys) == 1:
        return polys
    try:
        shp = [Polygon(o, h) for o, h in polys]
    except (ValueError, shapely.errors.GEOSException):
        return polys  # the per-part checks name the broken part
    if not all(p.is_valid for p in shp) or MultiPolygon(shp).is_valid:
        return polys
    union = shapely.union_all(shp)
    geoms = [union] if union.geom_type == "Polygon" else list(getattr(union, "geoms", []))
    return [(list(g.exterior.coords), [list(h.coords) for h in g.interiors]) for g in geoms if g.area > 0]


def fence_obstacles(doc: dict[str, Any], origin: Origin, ceiling_m: float | None, source: str) -> tuple[Solid, ...]:
    """A QGC ``.plan``'s exclusion polygons and circles → prisms and cylinders from 0 up to ``ceiling_m``."""
    gf = doc.get("geoFence")
    if gf is None:
        return ()
    if not isinstance(gf, dict):
        raise InputError(f"{source}: geoFence must be an object")
    polygons, circles = gf.get("polygons", []), gf.get("circles", [])
    if not isinstance(polygons, list) or not isinstance(circles, list):
        raise InputError(f"{source}: geoFence.polygons and geoFence.circles must be lists")
    excl = [(k, p) for k, p in enumerate(polygons) if isinstance(p, dict) and p.get("inclusion") is False]
    excl_c = [(k, c) for k, c in enumerate(circles) if isinstance(c, dict) and c.get("inclusion") is False]
    for kind, items in (("polygons", polygons), ("circles", circles)):
        for k, it in enumerate(items):
            if not isinstance(it, dict) or not isinstance(it.get("inclusion"), bool):
                raise InputError(f"{source}: geoFence.{kind}[{k}]: expected an object with inclusion true/false")
    if (excl or excl_c) and ceiling_m is None:
        raise InputError(f"{source}: geoFence exclusion zones need a ceiling: give --fence-ceiling-m METRES "
                         "(height above home up to which each zone is an obstacle)")
    if ceiling_m is not None and not (math.isfinite(ceiling_m) and ceiling_m > 0):
        raise InputError(f"--fence-ceiling-m must be a finite height > 0 m, got {ceiling_m}")
    solids: list[Solid] = []
    for k, p in excl:
        where = f"{source}: geoFence.polygons[{k}]"
        pts = p.get("polygon")
        if not isinstance(pts, list) or not all(isinstance(v, list) and len(v) == 2 for v in pts):
            raise InputError(f"{where}: polygon must be a list of [lat, lon] pairs")
        try:
            ll = [(_num(a), _num(b)) for a, b in pts]
        except (TypeError, ValueError):
            raise InputError(f"{where}: polygon holds a vertex that is not numbers") from None
        solids.append(polygon_prism(latlon_to_xy(origin, ll, where) if len(ll) else [], 0.0, float(ceiling_m or 0),
                                    (), f"fence polygon {k}", where=where))
    for k, c in excl_c:
        where = f"{source}: geoFence.circles[{k}]"
        circ = c.get("circle")
        centre = circ.get("center") if isinstance(circ, dict) else None
        radius = circ.get("radius") if isinstance(circ, dict) else None
        try:
            if not (isinstance(centre, list) and len(centre) == 2):
                raise TypeError("no centre")
            lat, lon, r = _num(centre[0]), _num(centre[1]), _num(radius)
        except TypeError:
            raise InputError(f"{where}: expected circle: {{center: [lat, lon], radius: metres}} (numbers)") from None
        xy = latlon_to_xy(origin, [(lat, lon)], where)[0]
        solids.append(cylinder(xy, r, 0.0, float(ceiling_m or 0), f"fence circle {k}", where=where))
    return tuple(solids)
