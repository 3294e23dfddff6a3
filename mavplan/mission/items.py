"""MAVLink mission data, free of pymavlink: ``MissionItem`` (one MISSION_ITEM_INT) and ``Mission``.

This is the common currency of ``mission`` (builds it), ``formats`` (files), ``link`` (the vehicle) and
``flight`` (the simulator).  Numbers are MAVLink's own (common.xml); only the few used are named here.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Iterable

from mavplan.core.geodesy import deg_to_e7
from mavplan.errors import InputError
from mavplan.mission.home import Autopilot

# MAV_FRAME
FRAME_GLOBAL = 0                    # MAV_FRAME_GLOBAL (altitude AMSL), used for ArduPilot's home row
FRAME_MISSION = 2                   # MAV_FRAME_MISSION (no position: DO_ commands)
FRAME_GLOBAL_RELATIVE_ALT = 3       # MAV_FRAME_GLOBAL_RELATIVE_ALT (altitude above home)
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
#: The non-INT and INT spellings of one frame are the same frame (MAVLink: x/y scaled by 1e7 in INT).
FRAME_CANONICAL = {FRAME_GLOBAL_INT: FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT_INT: FRAME_GLOBAL_RELATIVE_ALT,
                   11: 10}  # 11 MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 10 MAV_FRAME_GLOBAL_TERRAIN_ALT

#: MISSION_ITEM_INT carries param1-4 and z as float32, x/y as int32: the largest magnitudes that fit.
FLOAT32_MAX = 3.4028234663852886e38
INT32_MAX = 2**31 - 1


def f32(x: float) -> float:
    """``x`` as the float32 the wire carries (``OverflowError`` beyond ``FLOAT32_MAX``)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


# MAV_CMD
CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_UNLIM = 17
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_DO_LAND_START = 189
CMD_DO_CHANGE_SPEED = 178
CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
CMD_NAV_FENCE_CIRCLE_INCLUSION = 5003
CMD_NAV_FENCE_CIRCLE_EXCLUSION = 5004
CMD_NAV_RALLY_POINT = 5100

# MAV_MISSION_TYPE
MISSION_TYPE_MISSION = 0
MISSION_TYPE_FENCE = 1
MISSION_TYPE_RALLY = 2

NAV_COMMANDS_WITH_POSITION = {CMD_NAV_WAYPOINT, CMD_NAV_LOITER_UNLIM, CMD_NAV_LAND, CMD_NAV_TAKEOFF}


@dataclass(frozen=True)
class MissionItem:
    """One mission item as MISSION_ITEM_INT carries it.

    ``x_lat_e7`` / ``y_lon_e7`` are latitude/longitude in degrees × 1e7 (rounded integers) for global
    frames and 0 otherwise; ``z_alt_m`` is the altitude in metres in ``frame``'s reference (relative to
    home for MAV_FRAME_GLOBAL_RELATIVE_ALT_INT).  ``seq`` counts from 0 within its ``mission_type``.
    """

    seq: int
    command: int
    frame: int = FRAME_GLOBAL_RELATIVE_ALT_INT
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x_lat_e7: int = 0
    y_lon_e7: int = 0
    z_alt_m: float = 0.0
    mission_type: int = MISSION_TYPE_MISSION

    @property
    def lat_deg(self) -> float:
        return self.x_lat_e7 / 1e7

    @property
    def lon_deg(self) -> float:
        return self.y_lon_e7 / 1e7


@dataclass(frozen=True)
class Mission:
    """A whole mission as it is uploaded.

    ``items``: the MISSION_TYPE_MISSION list exactly as sent, seq 0 first (for ArduPilot seq 0 is the home
    row, for PX4 there is none).  ``fence``: MISSION_TYPE_FENCE items (may be empty).  ``home_*``: the
    planned home (the scenario origin).  ``params``: ArduPilot parameters the mission needs, in order.
    ``autopilot``: ``"ardupilot"`` or ``"px4"``.
    """

    items: tuple[MissionItem, ...]
    home_lat_deg: float
    home_lon_deg: float
    home_alt_amsl_m: float
    autopilot: Autopilot = "ardupilot"
    fence: tuple[MissionItem, ...] = field(default_factory=tuple)
    params: tuple[tuple[str, float], ...] = field(default_factory=tuple)


def home_item(lat_deg: float, lon_deg: float, alt_amsl_m: float) -> MissionItem:
    """ArduPilot's home row (seq 0): NAV_WAYPOINT in MAV_FRAME_GLOBAL, altitude AMSL."""
    return MissionItem(seq=0, command=CMD_NAV_WAYPOINT, frame=FRAME_GLOBAL,
                          x_lat_e7=deg_to_e7(lat_deg), y_lon_e7=deg_to_e7(lon_deg), z_alt_m=float(alt_amsl_m))


def fence_polygon_items(polygons: Iterable[list[tuple[int, int]]]) -> tuple[MissionItem, ...]:
    """MISSION_TYPE_FENCE items for exclusion polygons given as lists of (lat_e7, lon_e7) vertices."""
    out: list[MissionItem] = []
    for poly in polygons:
        if len(poly) < 3:
            raise InputError(f"a fence polygon needs at least 3 vertices, got {len(poly)}")
        for lat_e7, lon_e7 in poly:
            out.append(MissionItem(seq=len(out), command=CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                                      frame=FRAME_GLOBAL, param1=float(len(poly)), x_lat_e7=int(lat_e7),
                                      y_lon_e7=int(lon_e7), mission_type=MISSION_TYPE_FENCE))
    return tuple(out)


def fence_polygons(mission: Mission) -> list[list[tuple[int, int]]]:
    """The exclusion polygons of ``mission.fence`` as lists of (lat_e7, lon_e7)."""
    polys: list[list[tuple[int, int]]] = []
    k = 0
    fence = mission.fence
    while k < len(fence):
        item = fence[k]
        if item.command != CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION:
            raise InputError(f"fence item {k}: command {item.command} is not an exclusion polygon vertex")
        n = int(item.param1)
        if n < 3 or k + n > len(fence):
            raise InputError(f"fence item {k}: polygon of {item.param1} vertices does not fit the fence")
        polys.append([(it.x_lat_e7, it.y_lon_e7) for it in fence[k : k + n]])
        k += n
    return polys
