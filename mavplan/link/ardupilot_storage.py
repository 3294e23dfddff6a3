"""How ArduPlane stores a mission item and what it sends back: the one place for AP_Mission's rules.

Written from ArduPilot's ``libraries/AP_Mission/AP_Mission.cpp`` (``sanity_check_params``,
``mavlink_int_to_mission_cmd``, ``mission_cmd_to_mavlink_int``, ``stored_in_location``,
``read_cmd_from_storage``), ``AP_Mission.h`` (the C types of each command's content) and
``libraries/GCS_MAVLink/MissionItemProtocol_Fence.cpp`` (fence items), checked against ArduPlane 4.6.2 SITL.  Nothing is copied; the rules are:

* an item becomes a ``Mission_Command``: a 16-bit ``p1`` and a few typed fields per command; every param
  the command does not keep reads back as 0, ``current`` as 0 and ``autocontinue`` as 1;
* integer fields take the float the way SITL on x86-64 converts it (truncation toward zero, then the low
  bits of the int32), e.g. NAV_WAYPOINT's acceptance radius (param2) is kept as a whole number <= 255;
* commands with a position keep lat/lon in degE7 and the altitude in whole centimetres (``z * 100.0f``
  truncated) with a relative/absolute/terrain flag, so frame 6 reads back as 3, 5 and 2 (MISSION) as 0;
* commands without a position (DO_CHANGE_SPEED, RTL, ...) keep no frame and no x/y/z: frame 0, x = y = z = 0;
* NaN is refused except in param4 of NAV_WAYPOINT/LOITER_UNLIM/LAND/TAKEOFF/VTOL_TAKEOFF (and param3 of VTOL_LAND),
  infinity always (MAV_MISSION_INVALID_PARAMn); lat beyond ±90°, lon beyond ±180°, a NaN altitude or one
  beyond ±83 km are refused; an unknown command is MAV_MISSION_UNSUPPORTED.

``readback(item)`` applies all of this to one item (what a download returns after uploading it);
``StorageError`` carries the MAV_MISSION_RESULT ArduPlane would answer instead.  The fake vehicle stores
through these functions and ``verify`` compares what was sent *on the vehicle's terms* through them.
Commands not listed here are outside the model: the fake refuses them (UNSUPPORTED) and ``readback``
raises ``NotModelled`` so the verifier falls back to comparing the item as sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from mavplan.mission.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MissionItem

INVALID, UNSUPPORTED_FRAME, UNSUPPORTED = 5, 2, 3
INVALID_PARAM1, INVALID_PARAM5_X, INVALID_PARAM6_Y, INVALID_PARAM7 = 6, 10, 11, 12
LOCATION_ALT_MAX_M = 83000.0

#: Commands whose content is a Location (AP_Mission::stored_in_location).
LOCATION_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 30, 31, 82, 92, 94, 179, 189, 191, 201, 84, 85})
#: param4 (bit 3) or param3 (bit 2) may be NaN for these commands (AP_Mission::sanity_check_params).
_NAN_OK = {16: {4}, 17: {4}, 21: {4}, 22: {4}, 84: {4}, 85: {3, 4}}  # 17: SITL 4.6.2 takes a NaN yaw too
#: Commands that keep params as plain typed fields: command -> C type of param1..4 ('p1' = the uint16 p1,
#: None = not kept).  The special cases (16, 17, 18, 19, 21, 31) are handled in code.
_PLAIN: dict[int, tuple[str | None, ...]] = {
    20: (), 22: ("p1",), 30: ("p1",), 84: (), 85: ("p1",), 92: ("p1",), 93: ("f32", "i8", "i8", "i8"),
    112: ("f32",), 114: ("f32",), 115: ("f32", "f32", "i8", "u8"), 177: ("u16", "i16"),
    178: ("u8", "f32", "f32"), 179: ("p1",), 181: ("u8", "u8"), 182: ("u8", "i16", "f32"), 183: ("u8", "u16"),
    184: ("u8", "u16", "i16", "f32"), 189: (), 191: (), 193: ("p1",), 194: ("p1",), 201: ("p1",),
    205: ("f32", "f32", "f32"), 206: ("f32", None, "u8"), 207: ("p1",), 208: ("p1",), 210: ("p1",),
    211: ("u8", "u8"), 212: ("p1",), 215: ("p1",), 216: ("p1",), 222: ("p1", "f32", "f32", "f32"),
    3000: ("u8",),
}
_SPECIAL = frozenset({16, 17, 18, 19, 21, 31})
FENCE_FRAMES = frozenset({0, 5, 3, 6, 10, 11})


class StorageError(ValueError):
    """ArduPlane would refuse the item with MAV_MISSION_RESULT ``result``; ``what`` says why."""

    def __init__(self, result: int, what: str) -> None:
        super().__init__(what)
        self.result = result


class NotModelled(LookupError):
    """The command is not one whose storage this module knows."""


def f32(x: float) -> float:
    """``x`` as the float32 the wire and ArduPilot's floats carry (values beyond float32 become ±inf)."""
    with np.errstate(over="ignore"):
        return float(np.float32(x))


def to_int(x: float, bits: int, signed: bool) -> int:
    """C's float -> (u)intN conversion as gcc on x86-64 does it: cvttss2si (truncate toward zero; NaN and
    values outside int32 give INT32_MIN), then the low ``bits`` bits."""
    x = f32(x)
    t = -(1 << 31) if not math.isfinite(x) or not -(2.0 ** 31) <= math.trunc(x) < 2.0 ** 31 else math.trunc(x)
    t &= (1 << bits) - 1
    return t - (1 << bits) if signed and t >= 1 << (bits - 1) else t


def _cast(x: float, ctype: str) -> float:
    if ctype == "f32":
        return f32(x)
    bits, signed = {"u8": (8, False), "i8": (8, True), "u16": (16, False), "i16": (16, True),
                    "p1": (16, False)}[ctype]
    return float(to_int(x, bits, signed))


@dataclass(frozen=True)
class Stored:
    """One AP_Mission::Mission_Command, reduced to what comes back: ``params`` read back (param1..4),
    the location (``lat_e7``, ``lon_e7``, ``alt_cm``, ``relative``, ``terrain``) if the command has one."""

    command: int
    params: tuple[float, float, float, float]
    has_location: bool = False
    lat_e7: int = 0
    lon_e7: int = 0
    alt_cm: int = 0
    relative: bool = False
    terrain: bool = False


def _sanity(item: MissionItem) -> None:
    ok = _NAN_OK.get(item.command, set())
    for k in (1, 2, 3, 4):
        v = f32(getattr(item, f"param{k}"))
        if math.isinf(v) or (math.isnan(v) and k not in ok):
            raise StorageError(5 + k, f"param{k} {v} is not accepted by ArduPilot for command {item.command}")


def _special(item: MissionItem) -> tuple[float, float, float, float]:
    c, p1, p2, p3, p4 = item.command, f32(item.param1), f32(item.param2), f32(item.param3), f32(item.param4)
    if c == 16:      # Plane: p1 = passby << 8 | acceptance radius, each at most 255 m; param1 (delay) is lost
        acp, passby = min(255, to_int(p2, 16, False)), min(255, to_int(p3, 16, False))
        return 0.0, float(acp), float(passby), 0.0
    if c == 17:      # radius in p1, direction in loiter_ccw
        r = float(to_int(abs(p3), 16, False))
        return 0.0, 0.0, -r if p3 < 0 else r, 0.0
    if c == 18:      # turns in the low byte, radius in the high byte (÷10 above 255 m), xtrack flag
        low = to_int(min(255.0, p1), 16, False)
        big = abs(p3) > 255
        radius = to_int(min(255.0, abs(p3) * 0.1) if big else abs(p3), 8, False)
        word = (low | (radius << 8)) & 0xFFFF
        r = float(word >> 8) * (-1.0 if p3 < 0 else 1.0) * (10.0 if big else 1.0)
        return float(word & 0xFF), 0.0, r, 1.0 if p4 > 0 else 0.0
    if c == 19:      # seconds in p1; param3/param4 only as direction and xtrack flags
        return float(to_int(p1, 16, False)), 0.0, -1.0 if p3 < 0 else 1.0, 1.0 if p4 > 0 else 0.0
    if c == 21:      # abort altitude in p1; param4 only as its sign (is_negative: <= -FLT_EPSILON)
        ccw = not math.isnan(p4) and p4 <= -1.1920929e-07
        return float(to_int(p1, 16, False)), 0.0, 0.0, -1.0 if ccw else 1.0
    # c == 31: radius in p1, sign in loiter_ccw, xtrack flag
    r = float(to_int(abs(p2), 16, False))
    return 0.0, -r if p2 < 0 else r, 0.0, 1.0 if p4 > 0 else 0.0


def store(item: MissionItem) -> Stored:
    """``item`` as ArduPlane's AP_Mission keeps it; raises StorageError / NotModelled."""
    c = item.command
    if c in (0, 1):
        raise StorageError(INVALID, f"command {c} is reserved")
    if c == 82:
        raise StorageError(UNSUPPORTED, "ArduPlane does not support NAV_SPLINE_WAYPOINT (82)")
    if c not in _PLAIN and c not in _SPECIAL:
        raise NotModelled(c)
    _sanity(item)
    if c in _SPECIAL:
        params = _special(item)
    else:
        kept = [_cast(getattr(item, f"param{k + 1}"), t) if t else 0.0 for k, t in enumerate(_PLAIN[c])]
        params = tuple(kept + [0.0] * (4 - len(kept)))  # type: ignore[assignment]
    if c not in LOCATION_COMMANDS:
        return Stored(c, params)  # type: ignore[arg-type]
    if abs(item.x_lat_e7) > 900000000:
        raise StorageError(INVALID_PARAM5_X, f"latitude {item.x_lat_e7} degE7 is beyond ±90°")
    if abs(item.y_lon_e7) > 1800000000:
        raise StorageError(INVALID_PARAM6_Y, f"longitude {item.y_lon_e7} degE7 is beyond ±180°")
    z = f32(item.z_alt_m)
    if math.isnan(z) or abs(z) >= LOCATION_ALT_MAX_M:
        raise StorageError(INVALID_PARAM7, f"altitude {item.z_alt_m} m is NaN or beyond ±83 km")
    if item.frame in (0, 2, 5):
        relative = terrain = False
    elif item.frame in (3, 6):
        relative, terrain = True, False
    elif item.frame in (10, 11):
        relative = terrain = True
    else:
        raise StorageError(UNSUPPORTED_FRAME, f"frame {item.frame} is not one ArduPilot takes for a position")
    with np.errstate(over="ignore"):
        alt_cm = to_int(float(np.float32(z) * np.float32(100.0)), 32, True)
    return Stored(c, params, True, int(item.x_lat_e7), int(item.y_lon_e7), alt_cm,  # type: ignore[arg-type]
                  relative, terrain)


def load(cmd: Stored, seq: int) -> MissionItem:
    """The MISSION_ITEM_INT ArduPlane sends for ``cmd`` at ``seq`` (``mission_cmd_to_mavlink_int``)."""
    p1, p2, p3, p4 = cmd.params
    if not cmd.has_location:
        return MissionItem(seq, cmd.command, 0, 0, 1, p1, p2, p3, p4, 0, 0, 0.0, MISSION_TYPE_MISSION)
    frame = 10 if cmd.terrain else (3 if cmd.relative else 0)
    z = float(np.float32(cmd.alt_cm) * np.float32(0.01))
    return MissionItem(seq, cmd.command, frame, 0, 1, p1, p2, p3, p4, cmd.lat_e7, cmd.lon_e7, z,
                       MISSION_TYPE_MISSION)


def store_fence(item: MissionItem) -> MissionItem:
    """A fence item as MissionItemProtocol_Fence keeps and returns it: frame 0, z 0, param1 the vertex
    count (<= 255) or circle radius, other params 0.  Raises StorageError."""
    if item.frame not in FENCE_FRAMES:
        raise StorageError(UNSUPPORTED_FRAME, f"frame {item.frame} is not a global frame")
    c = item.command
    if c in (5001, 5002):
        if f32(item.param1) > 255:
            raise StorageError(INVALID_PARAM1, f"a polygon of {item.param1:g} vertices (at most 255)")
        p1 = float(to_int(item.param1, 8, False))
    elif c in (5003, 5004):
        p1 = f32(item.param1)
    elif c == 5000:
        p1 = 0.0
    else:
        raise StorageError(UNSUPPORTED, f"command {c} is not a fence item")
    # autocontinue reads back 0 for fence items (observed in ArduPlane 4.6.2 SITL)
    return MissionItem(item.seq, c, 0, 0, 0, p1, 0.0, 0.0, 0.0, int(item.x_lat_e7), int(item.y_lon_e7), 0.0,
                       MISSION_TYPE_FENCE)


def readback(item: MissionItem) -> MissionItem:
    """What ArduPlane returns on download after ``item`` was uploaded; raises StorageError / NotModelled."""
    if item.mission_type == MISSION_TYPE_FENCE:
        return replace(store_fence(item), seq=item.seq)
    if item.mission_type != MISSION_TYPE_MISSION:
        raise NotModelled(item.command)
    return load(store(item), item.seq)
