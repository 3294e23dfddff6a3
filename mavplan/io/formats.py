"""Mission files: ``.waypoints`` (QGC WPL 110), ``.plan`` (QGroundControl JSON), GeoJSON, ArduPilot ``.parm``.

Writers return text (callers write it with ``mavplan.core.files.write_atomic``); readers take a path and raise
``InputError`` naming the file and the line or field.  Reading a file this module wrote gives back the
same ``Mission``.

Frames: the ``Mission`` holds MISSION_ITEM_INT frames (6 = GLOBAL_RELATIVE_ALT_INT); the text formats hold
float degrees, so they carry the non-INT spelling of the same frame (3 = GLOBAL_RELATIVE_ALT), as Mission
Planner and QGroundControl write it.  Readers map 3 → 6 and 10 → 11 back.

NaN in param1–4 is MAVLink's "unset" (QGroundControl writes it as ``null``): it is read and written as
such.  Every other non-finite value, and lat/lon 0,0 on a waypoint, a loiter or the home row, is refused.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, Iterable

from mavplan.mission import items as mi
from mavplan.mission.items import fence_polygon_items, fence_polygons, home_item
from mavplan.errors import InputError
from mavplan.core.files import read_text
from mavplan.core.geodesy import deg_to_e7

WPL_HEADER = "QGC WPL 110"
_GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}
_TO_FILE_FRAME = {mi.FRAME_GLOBAL_RELATIVE_ALT_INT: mi.FRAME_GLOBAL_RELATIVE_ALT, mi.FRAME_GLOBAL_INT: mi.FRAME_GLOBAL,
                  11: 10}
_FROM_FILE_FRAME = {mi.FRAME_GLOBAL_RELATIVE_ALT: mi.FRAME_GLOBAL_RELATIVE_ALT_INT, 10: 11}
_NEEDS_POSITION = {mi.CMD_NAV_WAYPOINT, mi.CMD_NAV_LOITER_UNLIM}
_FIRMWARE = {"ardupilot": 3, "px4": 12}  # MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_PX4
MAV_TYPE_FIXED_WING = 1


# --------------------------------------------------------------------------------------- shared items


def _fmt(v: float) -> str:
    """At least 8 decimals, more if needed to give back exactly the same float."""
    if math.isnan(v):
        return "nan"
    s = f"{v:.8f}"
    return s if float(s) == v else repr(float(v))


_FLOAT32_MAX = 3.4028234663852886e38
_FRAME_MAX = 21  # MAV_FRAME_LOCAL_FLU, the highest MAV_FRAME value


def _check_item(item: mi.MissionItem, where: str) -> None:
    # MISSION_ITEM_INT carries command as uint16, frame/current/autocontinue as uint8, params and z as float32:
    # a value outside them cannot be sent (or is a different number once sent), and an unknown frame would make
    # x/y be read as local metres instead of degrees.
    if not 0 <= item.command <= 0xFFFF:
        raise InputError(f"{where}: command {item.command} is not a MAVLink command (0..65535)")
    if not 0 <= item.frame <= _FRAME_MAX:
        raise InputError(f"{where}: frame {item.frame} is not a MAV_FRAME (0..{_FRAME_MAX})")
    for name in ("current", "autocontinue"):
        if not 0 <= getattr(item, name) <= 0xFF:
            raise InputError(f"{where}: {name} {getattr(item, name)} is out of range (0..255)")
    for name in ("param1", "param2", "param3", "param4"):
        v = getattr(item, name)
        if math.isinf(v) or abs(v) > _FLOAT32_MAX:
            raise InputError(f"{where}: {name} {v} is infinite or beyond a float32")
    if not math.isfinite(item.z_alt_m) or abs(item.z_alt_m) > _FLOAT32_MAX:
        raise InputError(f"{where}: altitude {item.z_alt_m} is not finite or beyond a float32")
    canonical = mi.FRAME_CANONICAL.get(item.frame, item.frame)
    if canonical in (mi.FRAME_GLOBAL, mi.FRAME_GLOBAL_RELATIVE_ALT, 10):
        if not (-900_000_000 <= item.x_lat_e7 <= 900_000_000 and -1_800_000_000 <= item.y_lon_e7 <= 1_800_000_000):
            raise InputError(f"{where}: lat/lon {item.lat_deg}, {item.lon_deg} out of range")
        if item.command in _NEEDS_POSITION and item.x_lat_e7 == 0 and item.y_lon_e7 == 0:
            raise InputError(f"{where}: lat/lon 0,0 is the autopilots' 'no position'")


def _check_mission(mission: mi.Mission, what: str) -> None:
    if mission.autopilot not in _FIRMWARE:
        raise InputError(f"{what}: unknown autopilot {mission.autopilot!r}")
    for name in ("home_lat_deg", "home_lon_deg", "home_alt_amsl_m"):
        if not math.isfinite(getattr(mission, name)):
            raise InputError(f"{what}: {name} is not finite")
    if deg_to_e7(mission.home_lat_deg) == 0 and deg_to_e7(mission.home_lon_deg) == 0:
        raise InputError(f"{what}: home at lat/lon 0,0 is the autopilots' 'no position'")
    for k, item in enumerate(mission.items):
        if item.seq != k:
            raise InputError(f"{what}: item {k} has seq {item.seq}")
        _check_item(item, f"{what}: item {k}")


# ------------------------------------------------------------------------------------------ .waypoints


def write_waypoints(mission: mi.Mission) -> str:
    """QGC WPL 110 text: header, then one row per item (home row first), 12 TAB-separated fields, LF.

    For PX4 (no home row in the mission) the home row is written from ``mission.home_*``.
    """
    _check_mission(mission, "mission")
    rows = list(mission.items)
    if mission.autopilot == "px4":
        home = home_item(mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m)
        rows = [home] + [_reseq(it, it.seq + 1) for it in rows]
    lines = [WPL_HEADER]
    for it in rows:
        frame = _TO_FILE_FRAME.get(it.frame, it.frame)
        if it.frame in _GLOBAL_FRAMES:
            x, y = _fmt(it.x_lat_e7 / 1e7), _fmt(it.y_lon_e7 / 1e7)
        else:
            x, y = _fmt(float(it.x_lat_e7)), _fmt(float(it.y_lon_e7))
        fields = [str(it.seq), str(it.current), str(frame), str(it.command), _fmt(it.param1), _fmt(it.param2),
                  _fmt(it.param3), _fmt(it.param4), x, y, _fmt(it.z_alt_m), str(it.autocontinue)]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"


def _reseq(item: mi.MissionItem, seq: int) -> mi.MissionItem:
    return mi.MissionItem(**{**item.__dict__, "seq": seq})


def _num(text: str, where: str, *, integer: bool = False, allow_nan: bool = False) -> float:
    try:
        v = int(text) if integer else float(text)
    except ValueError:
        raise InputError(f"{where}: {text!r} is not {'an integer' if integer else 'a number'}") from None
    if not integer and not math.isfinite(v) and not (allow_nan and math.isnan(v)):
        raise InputError(f"{where}: {text!r} is not finite")
    return v


def _item_from_fields(seq: int, current: int, frame: int, command: int, params: list[float], x: float, y: float,
                      z: float, autocontinue: int, where: str,
                      mission_type: int = mi.MISSION_TYPE_MISSION) -> mi.MissionItem:
    if frame in _GLOBAL_FRAMES:
        if not (-90.0 <= x <= 90.0 and -180.0 <= y <= 180.0):
            raise InputError(f"{where}: lat/lon {x}, {y} out of range")
        xi, yi = deg_to_e7(x), deg_to_e7(y)
    else:
        xi, yi = int(round(x)), int(round(y))
    item = mi.MissionItem(seq=seq, command=command, frame=_FROM_FILE_FRAME.get(frame, frame), current=current,
                          autocontinue=autocontinue, param1=params[0], param2=params[1], param3=params[2],
                          param4=params[3], x_lat_e7=xi, y_lon_e7=yi, z_alt_m=z, mission_type=mission_type)
    _check_item(item, where)
    return item


def read_waypoints(path: str | Path, autopilot: str = "ardupilot") -> mi.Mission:
    """Read a QGC WPL 110 file.  Its first row is home: for ArduPilot it stays item 0, for PX4 it is removed."""
    path = Path(path)
    if autopilot not in _FIRMWARE:
        raise InputError(f"autopilot must be one of {', '.join(_FIRMWARE)}, got {autopilot!r}")
    text = read_text(path, "waypoints")
    lines = text.splitlines()
    if not lines or lines[0].strip() != WPL_HEADER:
        first = lines[0].strip()[:40] if lines else ""
        raise InputError(f"{path}: line 1: expected the header {WPL_HEADER!r}, got {first!r}")
    rows: list[mi.MissionItem] = []
    for n, line in enumerate(lines[1:], start=2):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        where = f"{path}: line {n}"
        f = s.split()
        if len(f) != 12:
            raise InputError(f"{where}: expected 12 fields, got {len(f)}")
        seq, current, frame, command = (int(_num(v, where, integer=True)) for v in f[:4])
        params = [_num(v, f"{where}: param{i + 1}", allow_nan=True) for i, v in enumerate(f[4:8])]
        x, y, z = (_num(v, f"{where}: {name}") for v, name in zip(f[8:11], ("latitude", "longitude", "altitude")))
        autocontinue = int(_num(f[11], where, integer=True))
        if seq != len(rows):
            raise InputError(f"{where}: seq {seq} out of order (expected {len(rows)})")
        if seq == 0 and command == 0:
            command = mi.CMD_NAV_WAYPOINT  # Mission Planner writes its home row with command 0
        if seq == 0 and x == 0.0 and y == 0.0:
            raise InputError(f"{where}: home at lat/lon 0,0 is the autopilots' 'no position'")
        rows.append(_item_from_fields(seq, current, frame, command, params, x, y, z, autocontinue, where))
    if not rows:
        raise InputError(f"{path}: no home row")
    home = rows[0]
    home_alt = home.z_alt_m if mi.FRAME_CANONICAL.get(home.frame, home.frame) == mi.FRAME_GLOBAL else math.nan
    if not math.isfinite(home_alt):
        raise InputError(f"{path}: line 2: the home row must be in MAV_FRAME_GLOBAL (0), altitude AMSL; "
                         f"got frame {home.frame}")
    items = tuple(rows) if autopilot == "ardupilot" else tuple(_reseq(it, it.seq - 1) for it in rows[1:])
    return mi.Mission(items=items, home_lat_deg=home.lat_deg, home_lon_deg=home.lon_deg, home_alt_amsl_m=home_alt,
                      autopilot=autopilot)


# ---------------------------------------------------------------------------------------------- .plan


def _json_num(v: float) -> float | None:
    return None if math.isnan(v) else v


def write_plan(mission: mi.Mission, rally_points: Iterable[tuple[float, float, float]] = (),
               cruise_speed_m_s: float | None = None) -> str:
    """QGroundControl ``.plan`` JSON: mission (home as ``plannedHomePosition``), geoFence, rallyPoints.

    ``rally_points``: (lat_deg, lon_deg, alt_rel_m) triples.  The ArduPilot home row is not an item in a
    ``.plan`` (QGroundControl adds it when uploading); ``read_plan`` puts it back.
    """
    _check_mission(mission, "mission")
    rows = mission.items[1:] if mission.autopilot == "ardupilot" else mission.items
    items = []
    for it in rows:
        frame = _TO_FILE_FRAME.get(it.frame, it.frame)
        glob = it.frame in _GLOBAL_FRAMES
        x = it.x_lat_e7 / 1e7 if glob else float(it.x_lat_e7)
        y = it.y_lon_e7 / 1e7 if glob else float(it.y_lon_e7)
        entry: dict[str, Any] = {
            "autoContinue": bool(it.autocontinue),
            "command": it.command,
            "doJumpId": len(items) + 1,
            "frame": frame,
            "params": [_json_num(it.param1), _json_num(it.param2), _json_num(it.param3), _json_num(it.param4),
                       x, y, it.z_alt_m],
            "type": "SimpleItem",
        }
        if glob:
            entry["Altitude"] = it.z_alt_m
            entry["AltitudeMode"] = 2 if mi.FRAME_CANONICAL.get(it.frame, it.frame) == mi.FRAME_GLOBAL else 1
        if it.current:
            entry["current"] = it.current
        items.append(entry)
    polygons = [{"inclusion": False, "polygon": [[lat / 1e7, lon / 1e7] for lat, lon in poly], "version": 1}
                for poly in fence_polygons(mission)]
    speed = cruise_speed_m_s
    if speed is None:
        speeds = [it.param2 for it in mission.items if it.command == mi.CMD_DO_CHANGE_SPEED]
        speed = speeds[0] if speeds else 15.0
    doc = {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": polygons, "version": 2},
        "groundStation": "mavplan",
        "mission": {
            "cruiseSpeed": speed,
            "firmwareType": _FIRMWARE[mission.autopilot],
            "hoverSpeed": 5,
            "items": items,
            "plannedHomePosition": [mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m],
            "vehicleType": MAV_TYPE_FIXED_WING,
            "version": 2,
        },
        "rallyPoints": {"points": [[float(a), float(b), float(c)] for a, b, c in rally_points], "version": 2},
        "version": 1,
    }
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def _field(d: Any, key: str, where: str, kind: type | tuple[type, ...]) -> Any:
    if not isinstance(d, dict):
        raise InputError(f"{where}: expected an object")
    if key not in d:
        raise InputError(f"{where}.{key}: missing")
    v = d[key]
    if not isinstance(v, kind) or (isinstance(v, bool) and kind in (int, float, (int, float))):
        raise InputError(f"{where}.{key}: expected {getattr(kind, '__name__', 'a number')}, got {type(v).__name__}")
    return v


def _plan_number(v: Any, where: str, allow_null: bool) -> float:
    if v is None and allow_null:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def read_plan(path: str | Path, autopilot: str | None = None) -> mi.Mission:
    """Read a QGroundControl ``.plan``; the autopilot comes from ``firmwareType`` (3 ArduPilot, 12 PX4)."""
    path = Path(path)
    src = str(path)
    try:
        doc = json.loads(read_text(path, "plan"))
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: malformed JSON at line {exc.lineno}: {exc.msg}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise InputError(f"{path}: not a QGroundControl plan (fileType 'Plan' expected)")
    m = _field(doc, "mission", src, dict)
    home = _field(m, "plannedHomePosition", f"{src}: mission", list)
    if len(home) != 3:
        raise InputError(f"{src}: mission.plannedHomePosition: expected [lat, lon, alt]")
    hlat, hlon, halt = (_plan_number(v, f"{src}: mission.plannedHomePosition[{i}]", False) for i, v in enumerate(home))
    if not (-90 <= hlat <= 90 and -180 <= hlon <= 180):
        raise InputError(f"{src}: mission.plannedHomePosition: lat/lon {hlat}, {hlon} out of range")
    if deg_to_e7(hlat) == 0 and deg_to_e7(hlon) == 0:
        raise InputError(f"{src}: mission.plannedHomePosition: lat/lon 0,0 is the autopilots' 'no position'")
    fw = m.get("firmwareType")
    if autopilot is None:
        autopilot = {3: "ardupilot", 12: "px4"}.get(fw, "ardupilot") if isinstance(fw, int) else "ardupilot"
    if autopilot not in _FIRMWARE:
        raise InputError(f"autopilot must be one of {', '.join(_FIRMWARE)}, got {autopilot!r}")
    rows: list[mi.MissionItem] = []
    if autopilot == "ardupilot":
        rows.append(home_item(hlat, hlon, halt))
    for k, raw in enumerate(_field(m, "items", f"{src}: mission", list)):
        where = f"{src}: mission.items[{k}]"
        kind = _field(raw, "type", where, str)
        if kind != "SimpleItem":
            raise InputError(f"{where}: {kind} items (surveys, patterns) are not supported; only SimpleItem")
        params = _field(raw, "params", where, list)
        if len(params) != 7:
            raise InputError(f"{where}.params: expected 7 values, got {len(params)}")
        command = _field(raw, "command", where, int)
        frame = _field(raw, "frame", where, int)
        p = [_plan_number(v, f"{where}.params[{i}]", True) for i, v in enumerate(params[:4])]
        glob = frame in _GLOBAL_FRAMES
        xyz = [_plan_number(v, f"{where}.params[{i}]", not glob) for i, v in enumerate(params[4:], start=4)]
        xyz = [0.0 if math.isnan(v) else v for v in xyz]
        auto = raw.get("autoContinue", True)
        if not isinstance(auto, bool):
            raise InputError(f"{where}.autoContinue: expected true or false")
        current = raw.get("current", 0)
        if not isinstance(current, int) or isinstance(current, bool):
            raise InputError(f"{where}.current: expected an integer")
        rows.append(_item_from_fields(len(rows), current, frame, command, p, *xyz, int(auto), where))
    fence = _read_fence(doc, src)
    return mi.Mission(items=tuple(rows), home_lat_deg=hlat, home_lon_deg=hlon, home_alt_amsl_m=halt,
                      autopilot=autopilot, fence=fence)


def _read_fence(doc: dict[str, Any], src: str) -> tuple[mi.MissionItem, ...]:
    gf = doc.get("geoFence")
    if gf is None:
        return ()
    polys = []
    for k, poly in enumerate(_field(gf, "polygons", f"{src}: geoFence", list)) if isinstance(gf, dict) else ():
        where = f"{src}: geoFence.polygons[{k}]"
        if _field(poly, "inclusion", where, bool):
            raise InputError(f"{where}: inclusion fences are not supported; only exclusion polygons")
        verts = []
        for i, v in enumerate(_field(poly, "polygon", where, list)):
            if not isinstance(v, list) or len(v) != 2:
                raise InputError(f"{where}.polygon[{i}]: expected [lat, lon]")
            lat, lon = (_plan_number(c, f"{where}.polygon[{i}]", False) for c in v)
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                raise InputError(f"{where}.polygon[{i}]: lat/lon {lat}, {lon} out of range")
            verts.append((deg_to_e7(lat), deg_to_e7(lon)))
        if len(verts) < 3:
            raise InputError(f"{where}: a polygon needs at least 3 vertices")
        polys.append(verts)
    if isinstance(gf, dict) and gf.get("circles"):
        raise InputError(f"{src}: geoFence.circles: circular fences are not supported")
    return fence_polygon_items(polys)


def read_mission(path: str | Path, autopilot: str | None = None) -> mi.Mission:
    """Read a mission file by its suffix: ``.waypoints``/``.txt`` (QGC WPL 110), ``.plan``, or ``.json``
    (a ``mavplan plan --json`` plan, turned into a mission with the default options)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".waypoints", ".txt"):
        return read_waypoints(path, autopilot or "ardupilot")
    if suffix == ".plan":
        return read_plan(path, autopilot)
    if suffix == ".json":
        from mavplan.mission.build import MissionOptions, mission_from_plan_file

        return mission_from_plan_file(path, MissionOptions(autopilot=autopilot or "ardupilot"))
    raise InputError(f"{path}: unknown mission file type {path.suffix!r} (expected .waypoints, .plan or .json)")


# -------------------------------------------------------------------------------------------- GeoJSON


def write_geojson(mission: mi.Mission, scenario: Any = None, traj: Any = None) -> str:
    """GeoJSON FeatureCollection (RFC 7946, [lon, lat, alt AMSL]) for geojson.io or QGIS.

    Features: the planned path (``traj``, up to its arrival), the mission's flown legs, each positional
    waypoint (seq, command, acceptance radius, height above home), and each obstacle footprint (from
    ``scenario``) with its bottom, top and height in metres above home.
    """
    from mavplan.core.geodesy import enu_to_geodetic
    from mavplan.mission.build import mission_enu, positional_items
    from mavplan.core.scenario import Origin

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
                                        "safety_margin_m": scenario.planner.safety_margin_m},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}})
    return json.dumps({"type": "FeatureCollection", "features": features}, indent=1, allow_nan=False) + "\n"


# ------------------------------------------------------------------------------------- .parm (ArduPilot)

_PARAM_NAME = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")


def write_params(mission: mi.Mission, comment: str = "") -> str:
    """ArduPilot parameter file: ``NAME VALUE`` per line, ``#`` comments (MAVProxy ``param load``, Mission Planner)."""
    if not mission.params:
        raise InputError("the mission carries no ArduPilot parameters (PX4 missions have none)")
    lines = ["# ArduPlane 4.5+ parameters for this mission, derived by mavplan (see docs/mission.md)"]
    if comment:
        lines += [f"# {c}" for c in comment.splitlines()]
    seen = set()
    for name, value in mission.params:
        if not _PARAM_NAME.match(name):
            raise InputError(f"parameter name {name!r} is not an ArduPilot name (A-Z, 0-9, _, at most 16)")
        if name in seen:
            raise InputError(f"parameter {name} given twice")
        if not math.isfinite(value):
            raise InputError(f"parameter {name} = {value} is not finite")
        seen.add(name)
        text = f"{value:.6f}".rstrip("0").rstrip(".")
        if float(text) != value:
            text = repr(float(value))
        lines.append(f"{name} {'0' if text == '-0' else text}")
    return "\n".join(lines) + "\n"


def read_params(path: str | Path) -> tuple[tuple[str, float], ...]:
    """Read an ArduPilot parameter file (``NAME VALUE`` or ``NAME,VALUE`` per line, ``#`` comments)."""
    path = Path(path)
    text = read_text(path, "parameter")
    out: list[tuple[str, float]] = []
    seen: set[str] = set()
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        f = [v for v in re.split(r"[,\s]+", s) if v]
        where = f"{path}: line {n}"
        if len(f) != 2:
            raise InputError(f"{where}: expected 'NAME VALUE', got {len(f)} fields")
        name = f[0]
        if not _PARAM_NAME.match(name):
            raise InputError(f"{where}: {name!r} is not an ArduPilot parameter name")
        if name in seen:
            raise InputError(f"{where}: {name} given twice")
        seen.add(name)
        out.append((name, _num(f[1], f"{where}: {name}")))
    if not out:
        raise InputError(f"{path}: no parameters")
    return tuple(out)
