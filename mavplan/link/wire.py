"""What MISSION_ITEM_INT can carry, checked before MISSION_COUNT (issue 10: a local-frame x of 1e15 once
crashed an upload half way, leaving a mixed mission): ``check_wire``."""

from __future__ import annotations

import math

from mavplan.errors import InputError
from mavplan.link.connection import mavlink_module
from mavplan.mission.items import FLOAT32_MAX as _FLOAT32_MAX
from mavplan.mission.items import INT32_MAX, MissionItem

_INT32 = (-INT32_MAX - 1, INT32_MAX)


def _valid_frames() -> frozenset[int]:
    frames = mavlink_module().enums["MAV_FRAME"]
    return frozenset(k for k, e in frames.items() if not e.name.endswith("ENUM_END"))


def check_wire(items: tuple[MissionItem, ...], mission_type: int, what: str) -> None:
    """Refuse (InputError naming the item and field) anything MISSION_ITEM_INT cannot carry: seq/command
    beyond uint16, a frame that is no MAV_FRAME, current/autocontinue beyond uint8, x/y not int32, params or
    z infinite or beyond float32 (NaN is allowed on the wire), another mission type."""
    frames = _valid_frames()
    if len(items) > 0xFFFF:
        raise InputError(f"{what}: {len(items)} items do not fit MISSION_COUNT (at most 65535)")
    for i, it in enumerate(items):
        where = f"{what}: item {i}"
        if it.seq != i:
            raise InputError(f"{where} has seq {it.seq}; items must be numbered 0..{len(items) - 1}")
        if not isinstance(it.command, int) or not 0 <= it.command <= 0xFFFF:
            raise InputError(f"{where}: command {it.command} is not a MAV_CMD (uint16)")
        if it.frame not in frames:
            raise InputError(f"{where}: frame {it.frame} is not a MAV_FRAME (0..{max(frames)})")
        for name in ("current", "autocontinue"):
            v = getattr(it, name)
            if not isinstance(v, int) or not 0 <= v <= 255:
                raise InputError(f"{where}: {name} {v} is not a uint8")
        for name in ("x_lat_e7", "y_lon_e7"):
            v = getattr(it, name)
            if not isinstance(v, int) or not _INT32[0] <= v <= _INT32[1]:
                raise InputError(f"{where}: {name} {v} does not fit MISSION_ITEM_INT's int32")
        for name in ("param1", "param2", "param3", "param4", "z_alt_m"):
            v = float(getattr(it, name))
            if math.isinf(v) or (math.isfinite(v) and abs(v) > _FLOAT32_MAX):
                raise InputError(f"{where}: {name} {v:g} is infinite or beyond a float32")
        if it.mission_type != mission_type:
            raise InputError(f"{where}: mission type {it.mission_type} in an upload of mission type {mission_type}")
