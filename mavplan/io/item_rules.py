"""What every mission file shares: the checks an item must pass to be sent, and its frame in a text file.

Frames: a ``Mission`` holds MISSION_ITEM_INT frames (6 = GLOBAL_RELATIVE_ALT_INT); the text formats hold
float degrees, so they carry the non-INT spelling of the same frame (3 = GLOBAL_RELATIVE_ALT), as Mission
Planner and QGroundControl write it (``mavplan.mission.items.FRAME_CANONICAL`` is the map; readers take
its inverse, except that MAV_FRAME_GLOBAL stays 0: ArduPilot's home row is frame 0 in a ``Mission`` too).

NaN in param1–4 is MAVLink's "unset" (QGroundControl writes it as ``null``): it is read and written as
such.  Every other non-finite value, and lat/lon 0,0 on a waypoint, a loiter or the home row, is refused.
"""

from __future__ import annotations

import math

from mavplan.core.geodesy import deg_to_e7
from mavplan.errors import InputError
from mavplan.mission import items as mi
from mavplan.mission.home import AUTOPILOTS

#: MAV_AUTOPILOT numbers (MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_PX4), as .plan's firmwareType holds them.
FIRMWARE_TYPE = {"ardupilot": 3, "px4": 12}
MAV_TYPE_FIXED_WING = 1
#: Frames whose x/y are latitude/longitude (both spellings).
GLOBAL_FRAMES = frozenset(mi.FRAME_CANONICAL) | frozenset(mi.FRAME_CANONICAL.values())
_FROM_FILE_FRAME = {v: k for k, v in mi.FRAME_CANONICAL.items() if v != mi.FRAME_GLOBAL}
_NEEDS_POSITION = {mi.CMD_NAV_WAYPOINT, mi.CMD_NAV_LOITER_UNLIM}
_FRAME_MAX = 21  # MAV_FRAME_LOCAL_FLU, the highest MAV_FRAME value


def file_frame(frame: int) -> int:
    """The frame a text file writes for a ``Mission`` item's frame (6 → 3, 5 → 0, 11 → 10)."""
    return mi.FRAME_CANONICAL.get(frame, frame)


def mission_frame(frame: int) -> int:
    """The ``Mission`` frame of a frame read from a file (3 → 6, 10 → 11; others unchanged)."""
    return _FROM_FILE_FRAME.get(frame, frame)


def check_autopilot(autopilot: object) -> str:
    if autopilot not in AUTOPILOTS:
        raise InputError(f"autopilot must be one of {', '.join(AUTOPILOTS)}, got {autopilot!r}")
    return str(autopilot)


def check_item(item: mi.MissionItem, where: str) -> None:
    """Refuse values MISSION_ITEM_INT cannot carry.

    It carries command as uint16, frame/current/autocontinue as uint8, params and z as float32, x/y as
    int32: a value outside them cannot be sent (or is a different number once sent), and an unknown frame
    would make x/y be read as local metres instead of degrees.
    """
    if not 0 <= item.command <= 0xFFFF:
        raise InputError(f"{where}: command {item.command} is not a MAVLink command (0..65535)")
    if not 0 <= item.frame <= _FRAME_MAX:
        raise InputError(f"{where}: frame {item.frame} is not a MAV_FRAME (0..{_FRAME_MAX})")
    for name in ("current", "autocontinue"):
        if not 0 <= getattr(item, name) <= 0xFF:
            raise InputError(f"{where}: {name} {getattr(item, name)} is out of range (0..255)")
    for name in ("param1", "param2", "param3", "param4"):
        v = getattr(item, name)
        if math.isinf(v) or abs(v) > mi.FLOAT32_MAX:
            raise InputError(f"{where}: {name} {v} is infinite or beyond a float32")
    if not math.isfinite(item.z_alt_m) or abs(item.z_alt_m) > mi.FLOAT32_MAX:
        raise InputError(f"{where}: altitude {item.z_alt_m} is not finite or beyond a float32")
    for name in ("x_lat_e7", "y_lon_e7"):
        if not -mi.INT32_MAX - 1 <= getattr(item, name) <= mi.INT32_MAX:
            raise InputError(f"{where}: {name[0]} {getattr(item, name)} is beyond the int32 MISSION_ITEM_INT "
                             "carries")
    if file_frame(item.frame) in (mi.FRAME_GLOBAL, mi.FRAME_GLOBAL_RELATIVE_ALT, 10):
        if not (-900_000_000 <= item.x_lat_e7 <= 900_000_000 and -1_800_000_000 <= item.y_lon_e7 <= 1_800_000_000):
            raise InputError(f"{where}: lat/lon {item.lat_deg}, {item.lon_deg} out of range")
        if item.command in _NEEDS_POSITION and item.x_lat_e7 == 0 and item.y_lon_e7 == 0:
            raise InputError(f"{where}: lat/lon 0,0 is the autopilots' 'no position'")


def check_mission(mission: mi.Mission, what: str) -> None:
    """Everything a writer needs before it writes: autopilot, a real home, items in seq order and sendable."""
    if mission.autopilot not in FIRMWARE_TYPE:
        raise InputError(f"{what}: unknown autopilot {mission.autopilot!r}")
    for name in ("home_lat_deg", "home_lon_deg", "home_alt_amsl_m"):
        if not math.isfinite(getattr(mission, name)):
            raise InputError(f"{what}: {name} is not finite")
    if deg_to_e7(mission.home_lat_deg) == 0 and deg_to_e7(mission.home_lon_deg) == 0:
        raise InputError(f"{what}: home at lat/lon 0,0 is the autopilots' 'no position'")
    for k, item in enumerate(mission.items):
        if item.seq != k:
            raise InputError(f"{what}: item {k} has seq {item.seq}")
        check_item(item, f"{what}: item {k}")


def file_xy(item: mi.MissionItem) -> tuple[float, float]:
    """x/y as a text file writes them: degrees in a global frame, else the item's own numbers."""
    if item.frame in GLOBAL_FRAMES:
        return item.x_lat_e7 / 1e7, item.y_lon_e7 / 1e7
    return float(item.x_lat_e7), float(item.y_lon_e7)


def item_from_fields(seq: int, current: int, frame: int, command: int, params: list[float], x: float, y: float,
                     z: float, autocontinue: int, where: str,
                     mission_type: int = mi.MISSION_TYPE_MISSION) -> mi.MissionItem:
    """A checked ``MissionItem`` from a file's fields (frame in the file's spelling, x/y in degrees if global)."""
    if frame in GLOBAL_FRAMES:
        if not (-90.0 <= x <= 90.0 and -180.0 <= y <= 180.0):
            raise InputError(f"{where}: lat/lon {x}, {y} out of range")
        xi, yi = deg_to_e7(x), deg_to_e7(y)
    else:
        if not (abs(x) <= mi.INT32_MAX and abs(y) <= mi.INT32_MAX):
            raise InputError(f"{where}: x/y {x}, {y} beyond the int32 MISSION_ITEM_INT carries")
        xi, yi = int(round(x)), int(round(y))
    item = mi.MissionItem(seq=seq, command=command, frame=mission_frame(frame), current=current,
                          autocontinue=autocontinue, param1=params[0], param2=params[1], param3=params[2],
                          param4=params[3], x_lat_e7=xi, y_lon_e7=yi, z_alt_m=z, mission_type=mission_type)
    check_item(item, where)
    return item


def parse_number(text: str, where: str, *, integer: bool = False, allow_nan: bool = False) -> float:
    """One number of a text file; ``InputError`` naming ``where`` when it is not one (or not finite)."""
    try:
        v = int(text) if integer else float(text)
    except ValueError:
        what = "an integer" if integer else "a number"
        if len(text) > 4300:
            what += " of at most 4,300 digits"
        raise InputError(f"{where}: {text[:40]!r}{'...' if len(text) > 40 else ''} is not {what}") from None
    if not integer and not math.isfinite(v) and not (allow_nan and math.isnan(v)):
        raise InputError(f"{where}: {text[:40]!r} is not finite")
    return v


def reseq(item: mi.MissionItem, seq: int) -> mi.MissionItem:
    return mi.MissionItem(**{**item.__dict__, "seq": seq})
