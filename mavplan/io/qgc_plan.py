"""``.plan``: QGroundControl's JSON plan (mission, geoFence, rallyPoints), written the way QGC writes it.

The rules come from QGroundControl's loaders (src/MissionManager/): ``PlanMasterController.cc`` (top
level: fileType "Plan", version 1, the mission/geoFence/rallyPoints objects), ``MissionController.cc``
(``_loadJsonMissionFileV2``: version 2, plannedHomePosition and items required, firmwareType a number,
vehicleType/cruiseSpeed/hoverSpeed/globalPlanAltitudeMode optional numbers), ``MissionItem.cc`` (type
"SimpleItem", frame, command, autoContinue a bool, params exactly 7, param1–4 a number or null: NaN),
``SimpleMissionItem.cc`` (``load``: once one of AltitudeMode, Altitude, AMSLAltAboveTerrain is present,
all three must be; AltitudeMode is QGroundControlQmlGlobal::AltMode: 1 relative, 2 absolute, 3 computed
above terrain, 4 terrain frame), ``GeoFenceController.cc`` (version 2, circles and polygons arrays),
``QGCFencePolygon``/``QGCMapPolygon.cc`` (version 1, inclusion, polygon: [lat, lon] vertices),
``QGCFenceCircle``/``QGCMapCircle.cc`` (version 1, inclusion, circle: {center: [lat, lon], radius}) and
``RallyPointController.cc`` (version 2, points: [lat, lon, alt]).  ``qgc_problems`` checks a document
against those rules; every ``.plan`` mavplan writes passes it.

The ArduPilot home row is not an item in a ``.plan`` (QGC adds it when uploading, from
plannedHomePosition); ``read_plan`` puts it back.  Fence shapes become MISSION_TYPE_FENCE items
(polygon vertices 5001/5002 with the vertex count in param1, circles 5003/5004 with the radius in param1).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from mavplan.core.files import read_json
from mavplan.core.geodesy import deg_to_e7
from mavplan.errors import InputError
from mavplan.io.item_rules import (FIRMWARE_TYPE, GLOBAL_FRAMES, MAV_TYPE_FIXED_WING, check_autopilot,
                                   check_mission, file_frame, file_xy, item_from_fields)
from mavplan.mission import items as mi
from mavplan.mission.home import has_home_row, without_home_row

#: QGroundControlQmlGlobal::AltMode of a file frame (0 Mixed is the plan-wide "each item its own").
ALT_MODE = {mi.FRAME_GLOBAL_RELATIVE_ALT: 1, mi.FRAME_GLOBAL: 2, 10: 4}
ALT_MODE_MIXED = 0
_ALT_KEYS = ("AltitudeMode", "Altitude", "AMSLAltAboveTerrain")
_POLYGON = {True: mi.CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, False: mi.CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION}
_CIRCLE = {True: mi.CMD_NAV_FENCE_CIRCLE_INCLUSION, False: mi.CMD_NAV_FENCE_CIRCLE_EXCLUSION}
#: NAV commands whose param4 is a yaw angle that may be left unset (common.xml: WAYPOINT, LOITER_UNLIM, LAND,
#: TAKEOFF).  QGC writes an unset yaw as null (NaN); mavplan's fixed-wing missions command no yaw, so their 0.0
#: there is written as null too (0 would mean "face north" on a vehicle that honours it).  LOITER_TURNS (18) and
#: LOITER_TIME (19) are left as numbers: ArduPlane refuses a NaN param4 for them (MAV_MISSION_INVALID_PARAM4,
#: AP_Mission::sanity_check_params; seen in 4.6.2 SITL), while it takes one for 16, 17, 21 and 22.
YAW_PARAM4_COMMANDS = frozenset({16, 17, 21, 22})


@dataclass(frozen=True)
class RallyPoint:
    """A rally point as a ``.plan`` holds it (altitude above home)."""

    lat_deg: float
    lon_deg: float
    alt_rel_m: float


@dataclass(frozen=True)
class QgcPlan:
    """All a ``.plan`` holds that mavplan uses: the mission (with its fence), rally points, cruise speed."""

    mission: mi.Mission
    rally_points: tuple[RallyPoint, ...] = ()
    cruise_speed_m_s: float | None = None


# ------------------------------------------------------------------------------------------- writing


def _null(v: float) -> float | None:
    return None if math.isnan(v) else v


def _fence_json(fence: tuple[mi.MissionItem, ...]) -> dict[str, Any]:
    polygons, circles = [], []
    k = 0
    while k < len(fence):
        it = fence[k]
        if it.command in _CIRCLE.values():
            circles.append({"circle": {"center": [it.lat_deg, it.lon_deg], "radius": it.param1},
                            "inclusion": it.command == mi.CMD_NAV_FENCE_CIRCLE_INCLUSION, "version": 1})
            k += 1
            continue
        if it.command not in _POLYGON.values():
            raise InputError(f"mission: fence item {k}: command {it.command} is not a fence polygon or circle")
        n = int(it.param1) if math.isfinite(it.param1) else 0
        verts = fence[k: k + n]
        if n < 3 or len(verts) != n or any(v.command != it.command for v in verts):
            raise InputError(f"mission: fence item {k}: polygon of {it.param1} vertices does not fit the fence")
        polygons.append({"inclusion": it.command == mi.CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                         "polygon": [[v.lat_deg, v.lon_deg] for v in verts], "version": 1})
        k += n
    return {"circles": circles, "polygons": polygons, "version": 2}


def write_plan(mission: mi.Mission, rally_points: Iterable[tuple[float, float, float]] = (),
               cruise_speed_m_s: float | None = None) -> str:
    """QGroundControl ``.plan`` JSON text.  ``rally_points``: (lat_deg, lon_deg, alt_rel_m) triples."""
    check_mission(mission, "mission")
    items = []
    modes = set()
    for it in without_home_row(mission.items, mission.autopilot):
        frame = file_frame(it.frame)
        x, y = file_xy(it)
        entry: dict[str, Any] = {}
        if frame in ALT_MODE:  # QGC writes the three together, AMSLAltAboveTerrain null until terrain is known
            modes.add(ALT_MODE[frame])
            entry.update({"AMSLAltAboveTerrain": None, "Altitude": it.z_alt_m, "AltitudeMode": ALT_MODE[frame]})
        entry.update({"autoContinue": bool(it.autocontinue), "command": it.command, "doJumpId": len(items) + 1,
                      "frame": frame,
                      "params": [_null(it.param1), _null(it.param2), _null(it.param3),
                                 None if it.command in YAW_PARAM4_COMMANDS and it.param4 == 0.0 else _null(it.param4),
                                 x, y, it.z_alt_m],
                      "type": "SimpleItem"})
        items.append(entry)
    speed = cruise_speed_m_s
    if speed is None:
        speeds = [it.param2 for it in mission.items if it.command == mi.CMD_DO_CHANGE_SPEED]
        speed = speeds[0] if speeds else 15.0
    doc = {
        "fileType": "Plan",
        "geoFence": _fence_json(mission.fence),
        "groundStation": "mavplan",
        "mission": {
            "cruiseSpeed": speed,
            "firmwareType": FIRMWARE_TYPE[mission.autopilot],
            "globalPlanAltitudeMode": modes.pop() if len(modes) == 1 else (1 if not modes else ALT_MODE_MIXED),
            "hoverSpeed": 5,
            "items": items,
            "plannedHomePosition": [mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m],
            "vehicleType": MAV_TYPE_FIXED_WING,
            "version": 2,
        },
        "rallyPoints": {"points": [[float(a), float(b), float(c)] for a, b, c in rally_points], "version": 2},
        "version": 1,
    }
    problems = qgc_problems(doc)
    if problems:  # a bug, never a user's input: what mavplan writes must open in QGroundControl
        raise AssertionError(f"write_plan would write a .plan QGroundControl refuses: {problems[0]}")
    return json.dumps(doc, indent=4, allow_nan=False) + "\n"


# ------------------------------------------------------------------------------------- QGC's rules


def _is_num(v: Any, null: bool = False) -> bool:
    return (v is None and null) or (isinstance(v, (int, float)) and not isinstance(v, bool))


def qgc_problems(doc: Any) -> list[str]:
    """What QGroundControl's loaders would refuse in a ``.plan`` document (empty: QGC opens it)."""
    out: list[str] = []

    def need(obj: Any, where: str, key: str, test: Any, what: str, required: bool = True) -> Any:
        if not isinstance(obj, dict):
            out.append(f"{where}: not an object")
            return None
        if key not in obj:
            if required:
                out.append(f"{where}.{key}: missing")
            return None
        if not test(obj[key]):
            out.append(f"{where}.{key}: must be {what}")
            return None
        return obj[key]

    is_list, is_obj = (lambda v: isinstance(v, list)), (lambda v: isinstance(v, dict))
    if need(doc, "plan", "fileType", lambda v: v == "Plan", '"Plan"') is None or \
            need(doc, "plan", "version", lambda v: v == 1, "1") is None:
        return out
    m = need(doc, "plan", "mission", is_obj, "an object")
    if m is not None:
        need(m, "mission", "version", lambda v: v == 2, "2")
        need(m, "mission", "firmwareType", _is_num, "a number")
        for key in ("vehicleType", "cruiseSpeed", "hoverSpeed", "globalPlanAltitudeMode"):
            need(m, "mission", key, _is_num, "a number", required=False)
        home = need(m, "mission", "plannedHomePosition", is_list, "an array")
        if home is not None and (len(home) != 3 or not all(_is_num(v) for v in home)):
            out.append("mission.plannedHomePosition: must be [lat, lon, alt]")
        for k, it in enumerate(need(m, "mission", "items", is_list, "an array") or []):
            w = f"mission.items[{k}]"
            if need(it, w, "type", lambda v: v == "SimpleItem", '"SimpleItem"') is None:
                continue
            need(it, w, "frame", _is_num, "a number")
            need(it, w, "command", _is_num, "a number")
            need(it, w, "autoContinue", lambda v: isinstance(v, bool), "true or false")
            need(it, w, "doJumpId", _is_num, "a number", required=False)
            params = need(it, w, "params", lambda v: isinstance(v, list) and len(v) == 7, "7 values")
            if params is not None and not all(_is_num(v, null=True) for v in params[:4]):
                out.append(f"{w}.params: param1-4 must be numbers or null")
            if any(key in it for key in _ALT_KEYS):
                for key in _ALT_KEYS:
                    need(it, w, key, lambda v: _is_num(v, null=True), "a number or null")
    fence = need(doc, "plan", "geoFence", is_obj, "an object", required=False)
    if fence is not None and fence.get("version", 1) != 1:
        need(fence, "geoFence", "version", lambda v: v == 2, "2")
        for k, poly in enumerate(need(fence, "geoFence", "polygons", is_list, "an array") or []):
            w = f"geoFence.polygons[{k}]"
            need(poly, w, "version", lambda v: v == 1, "1")
            need(poly, w, "inclusion", lambda v: isinstance(v, bool), "true or false")
            need(poly, w, "polygon", lambda v: isinstance(v, list) and len(v) >= 3 and all(
                isinstance(c, list) and len(c) == 2 and all(_is_num(x) for x in c) for c in v),
                "3 or more [lat, lon]")
        for k, circ in enumerate(need(fence, "geoFence", "circles", is_list, "an array") or []):
            w = f"geoFence.circles[{k}]"
            need(circ, w, "version", lambda v: v == 1, "1")
            need(circ, w, "inclusion", lambda v: isinstance(v, bool), "true or false")
            c = need(circ, w, "circle", is_obj, "an object")
            if c is not None:
                need(c, f"{w}.circle", "center", lambda v: isinstance(v, list) and len(v) == 2 and all(
                    _is_num(x) for x in v), "[lat, lon]")
                need(c, f"{w}.circle", "radius", _is_num, "a number")
    rally = need(doc, "plan", "rallyPoints", is_obj, "an object", required=False)
    if rally is not None:
        need(rally, "rallyPoints", "version", lambda v: v == 2, "2")
        pts = need(rally, "rallyPoints", "points", is_list, "an array") or []
        if not all(isinstance(p, list) and len(p) == 3 and all(_is_num(x) for x in p) for p in pts):
            out.append("rallyPoints.points: each must be [lat, lon, alt]")
    return out


# ------------------------------------------------------------------------------------------- reading


def _field(d: Any, key: str, where: str, kind: type | tuple[type, ...], required: bool = True) -> Any:
    if not isinstance(d, dict):
        raise InputError(f"{where}: expected an object")
    if key not in d:
        if not required:
            return None
        raise InputError(f"{where}.{key}: missing")
    v = d[key]
    if not isinstance(v, kind) or (isinstance(v, bool) and kind in (int, float, (int, float))):
        name = getattr(kind, "__name__", "a number")
        raise InputError(f"{where}.{key}: expected {name}, got {type(v).__name__}")
    return v


def _number(v: Any, where: str, allow_null: bool = False) -> float:
    if v is None and allow_null:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{where}: expected a finite number, got {type(v).__name__}")
    x = float(v)  # JSON integers are bounded by read_json, so this cannot overflow
    if not math.isfinite(x):
        raise InputError(f"{where}: expected a finite number, got {v!r} (too large?)")
    return x


def _lat_lon(v: Any, where: str, n: int = 2) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise InputError(f"{where}: expected [lat, lon{', alt' if n == 3 else ''}]")
    c = tuple(_number(x, f"{where}[{i}]") for i, x in enumerate(v))
    if not (-90 <= c[0] <= 90 and -180 <= c[1] <= 180):
        raise InputError(f"{where}: lat/lon {c[0]}, {c[1]} out of range")
    return c


def _altitude(raw: dict[str, Any], frame: int, z: float, where: str) -> None:
    """SimpleMissionItem::load: the three altitude keys come together; they must agree with params[6]."""
    present = [k for k in _ALT_KEYS if k in raw]
    if not present:
        return
    for k in _ALT_KEYS:
        if k not in raw:
            raise InputError(f"{where}.{k}: missing (QGroundControl needs {', '.join(_ALT_KEYS)} together)")
    mode = raw["AltitudeMode"]
    if isinstance(mode, bool) or not isinstance(mode, int) or not 0 <= mode <= 5:
        raise InputError(f"{where}.AltitudeMode: expected 1 (relative), 2 (absolute), 3 or 4 (terrain), got {mode!r}")
    alt = _number(raw["Altitude"], f"{where}.Altitude", allow_null=True)
    _number(raw["AMSLAltAboveTerrain"], f"{where}.AMSLAltAboveTerrain", allow_null=True)
    if ALT_MODE.get(frame) == mode and math.isfinite(alt) and abs(alt - z) > 1e-6:
        raise InputError(f"{where}: Altitude {alt} differs from params[6] {z}; which one is meant?")


def _read_fence(doc: dict[str, Any], src: str) -> tuple[mi.MissionItem, ...]:
    gf = doc.get("geoFence")
    if gf is None:
        return ()
    if not isinstance(gf, dict):
        raise InputError(f"{src}: geoFence: expected an object")
    if gf.get("version", 1) == 1:
        return ()  # GeoFenceController ignores version 1 (and unversioned) fences
    version = _field(gf, "version", f"{src}: geoFence", int)
    if version != 2:
        raise InputError(f"{src}: geoFence.version: {version} is not supported (2 expected)")
    out: list[mi.MissionItem] = []

    def add(command: int, param1: float, lat: float, lon: float) -> None:
        out.append(mi.MissionItem(seq=len(out), command=command, frame=mi.FRAME_GLOBAL, param1=param1,
                                  x_lat_e7=deg_to_e7(lat), y_lon_e7=deg_to_e7(lon),
                                  mission_type=mi.MISSION_TYPE_FENCE))

    for k, poly in enumerate(_field(gf, "polygons", f"{src}: geoFence", list)):
        where = f"{src}: geoFence.polygons[{k}]"
        inclusion = _field(poly, "inclusion", where, bool)
        verts = [_lat_lon(v, f"{where}.polygon[{i}]") for i, v in enumerate(_field(poly, "polygon", where, list))]
        if len(verts) < 3:
            raise InputError(f"{where}: a polygon needs at least 3 vertices")
        for lat, lon in verts:
            add(_POLYGON[inclusion], float(len(verts)), lat, lon)
    for k, circ in enumerate(_field(gf, "circles", f"{src}: geoFence", list)):
        where = f"{src}: geoFence.circles[{k}]"
        inclusion = _field(circ, "inclusion", where, bool)
        c = _field(circ, "circle", where, dict)
        lat, lon = _lat_lon(_field(c, "center", f"{where}.circle", list), f"{where}.circle.center")
        radius = _number(_field(c, "radius", f"{where}.circle", (int, float)), f"{where}.circle.radius")
        if not 0 < radius <= mi.FLOAT32_MAX:
            raise InputError(f"{where}.circle.radius: must be > 0 m, got {radius}")
        add(_CIRCLE[inclusion], radius, lat, lon)
    return tuple(out)


def _read_rally(doc: dict[str, Any], src: str) -> tuple[RallyPoint, ...]:
    rp = doc.get("rallyPoints")
    if rp is None:
        return ()
    pts = _field(rp, "points", f"{src}: rallyPoints", list)
    return tuple(RallyPoint(*_lat_lon(p, f"{src}: rallyPoints.points[{i}]", 3)) for i, p in enumerate(pts))


def read_qgc_plan(path: str | Path, autopilot: str | None = None) -> QgcPlan:
    """Read a QGroundControl ``.plan``; the autopilot comes from ``firmwareType`` (3 ArduPilot, 12 PX4)."""
    path = Path(path)
    src = str(path)
    doc = read_json(path, "plan")
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise InputError(f"{path}: not a QGroundControl plan (fileType 'Plan' expected)")
    m = _field(doc, "mission", src, dict)
    hlat, hlon, halt = _lat_lon(_field(m, "plannedHomePosition", f"{src}: mission", list),
                                f"{src}: mission.plannedHomePosition", 3)
    if deg_to_e7(hlat) == 0 and deg_to_e7(hlon) == 0:
        raise InputError(f"{src}: mission.plannedHomePosition: lat/lon 0,0 is the autopilots' 'no position'")
    if autopilot is None:
        fw = m.get("firmwareType")
        by_number = {n: name for name, n in FIRMWARE_TYPE.items()}
        autopilot = by_number.get(fw, "ardupilot") if isinstance(fw, int) else "ardupilot"
    check_autopilot(autopilot)
    rows: list[mi.MissionItem] = []
    if has_home_row(autopilot):
        rows.append(mi.home_item(hlat, hlon, halt))
    for k, raw in enumerate(_field(m, "items", f"{src}: mission", list)):
        where = f"{src}: mission.items[{k}]"
        kind = _field(raw, "type", where, str)
        if kind != "SimpleItem":
            shown = kind[:40] if kind.isidentifier() else repr(kind[:40])  # a type holding a newline: one line still
            raise InputError(f"{where}: {shown} items (surveys, patterns) are not supported; only SimpleItem")
        params = _field(raw, "params", where, list)
        if len(params) != 7:
            raise InputError(f"{where}.params: expected 7 values, got {len(params)}")
        command = _field(raw, "command", where, int)
        frame = _field(raw, "frame", where, int)
        p = [_number(v, f"{where}.params[{i}]", allow_null=True) for i, v in enumerate(params[:4])]
        glob = frame in GLOBAL_FRAMES
        xyz = [_number(v, f"{where}.params[{i}]", allow_null=not glob) for i, v in enumerate(params[4:], start=4)]
        xyz = [0.0 if math.isnan(v) else v for v in xyz]
        _altitude(raw, frame, xyz[2], where)
        auto = _field(raw, "autoContinue", where, bool, required=False)
        current = _field(raw, "current", where, int, required=False) or 0
        rows.append(item_from_fields(len(rows), current, frame, command, p, *xyz, int(auto is not False), where))
    speed = m.get("cruiseSpeed")
    speed = _number(speed, f"{src}: mission.cruiseSpeed") if speed is not None else None
    mission = mi.Mission(items=tuple(rows), home_lat_deg=hlat, home_lon_deg=hlon, home_alt_amsl_m=halt,
                         autopilot=autopilot, fence=_read_fence(doc, src))
    return QgcPlan(mission=mission, rally_points=_read_rally(doc, src), cruise_speed_m_s=speed)


def read_plan(path: str | Path, autopilot: str | None = None) -> mi.Mission:
    """The mission (and fence) of a QGroundControl ``.plan`` (``read_qgc_plan`` also gives rally points)."""
    return read_qgc_plan(path, autopilot).mission
