"""How the fake vehicle turns a received MISSION_ITEM(_INT) into what it stores and reads back.

Both follow ArduPlane (``mavplan.link.ardupilot_storage`` for AP_Mission's rules; the legacy conversion
follows ``AP_Mission::convert_MISSION_ITEM_to_MISSION_ITEM_INT`` in ``libraries/AP_Mission/AP_Mission.cpp``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from mavplan.link import ardupilot_storage as aps
from mavplan.link.mission_protocol import item_from_message
from mavplan.mission.items import MISSION_TYPE_FENCE, MissionItem


def stored(item: MissionItem, seq: int) -> MissionItem:
    """The item as ArduPlane stores it and reads it back (``ardupilot_storage``); raises StorageError."""
    item = replace(item, seq=seq)
    if item.mission_type == MISSION_TYPE_FENCE:
        # fence items read back autocontinue 0 (observed in ArduPlane 4.6.2 SITL: vertices, circles, return point)
        return replace(aps.store_fence(item), autocontinue=0)
    try:
        return aps.load(aps.store(item), seq)
    except aps.NotModelled:
        raise aps.StorageError(3, f"command {item.command} is outside the fake's model") from None


def item_int(msg: Any) -> MissionItem:
    """A received MISSION_ITEM_INT, or a legacy MISSION_ITEM converted the way
    AP_Mission::convert_MISSION_ITEM_to_MISSION_ITEM_INT does (float32 degrees × 1e7f, truncated)."""
    item = item_from_message(msg)
    if msg.get_type() != "MISSION_ITEM":
        return item
    if not (abs(aps.f32(msg.x)) <= 90.0):
        raise aps.StorageError(aps.INVALID_PARAM5_X, f"latitude {msg.x} is beyond ±90°")
    if not (abs(aps.f32(msg.y)) <= 180.0):
        raise aps.StorageError(aps.INVALID_PARAM6_Y, f"longitude {msg.y} is beyond ±180°")
    x = aps.to_int(float(np.float32(msg.x) * np.float32(1e7)), 32, True)
    y = aps.to_int(float(np.float32(msg.y) * np.float32(1e7)), 32, True)
    return replace(item, x_lat_e7=x, y_lon_e7=y)
