"""Where a mission's items are, in the scenario's ENU metres: what the validator and the file writers fly."""

from __future__ import annotations

import numpy as np

from mavplan.core.geodesy import geodetic_to_enu
from mavplan.core.scenario import Origin
from mavplan.errors import InputError
from mavplan.mission import items as mi
from mavplan.mission.home import first_item_seq


def positional_items(mission: mi.Mission) -> tuple[mi.MissionItem, ...]:
    """The items with a position the aircraft flies to, in order (ArduPilot's home row and 0,0 excluded)."""
    out = []
    for item in mission.items[first_item_seq(mission.autopilot):]:  # the home row is not flown
        if item.command not in mi.NAV_COMMANDS_WITH_POSITION:
            continue
        if item.x_lat_e7 == 0 and item.y_lon_e7 == 0:
            continue  # "here" (e.g. a take-off or landing without a position)
        if mi.FRAME_CANONICAL.get(item.frame, item.frame) not in (mi.FRAME_GLOBAL, mi.FRAME_GLOBAL_RELATIVE_ALT):
            raise InputError(f"mission item {item.seq}: frame {item.frame} is not a global frame mavplan handles")
        out.append(item)
    return tuple(out)


def mission_enu(mission: mi.Mission, origin: Origin | None = None) -> np.ndarray:
    """ENU positions (M, 3) about ``origin`` (default: the mission's home) of ``positional_items(mission)``.

    Relative-altitude items are above ``mission.home_alt_amsl_m``; MAV_FRAME_GLOBAL items are AMSL.
    """
    if origin is None:
        origin = Origin(mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m)
    pos = positional_items(mission)
    if not pos:
        return np.zeros((0, 3))
    lat = np.array([it.lat_deg for it in pos])
    lon = np.array([it.lon_deg for it in pos])
    alt = np.array([it.z_alt_m + (mission.home_alt_amsl_m if mi.FRAME_CANONICAL.get(it.frame, it.frame)
                                  == mi.FRAME_GLOBAL_RELATIVE_ALT else 0.0) for it in pos])
    return geodetic_to_enu(origin, lat, lon, alt)


def flown_from_mission(mission: mi.Mission, origin: Origin) -> np.ndarray:
    """ENU corners (F, 3) of the legs the mission flies, from its rounded items (loiter centre excluded).

    A NAV_TAKEOFF starts on the ground at home; one without a position ("here") climbs there to its
    altitude (ArduPlane's ``Plane::do_takeoff``, commands_logic.cpp, ignores the item's lat/lon).  An RTL
    ends at home at the height of the last corner.
    """
    at = {item.seq: p for item, p in zip(positional_items(mission), mission_enu(mission, origin))}
    pts: list[np.ndarray] = []
    for item in mission.items[first_item_seq(mission.autopilot):]:
        if item.command == mi.CMD_NAV_TAKEOFF:
            pts.append(np.zeros(3))
            if item.seq not in at:
                pts.append(np.array([0.0, 0.0, item.z_alt_m]))
        if item.seq in at and item.command != mi.CMD_NAV_LOITER_UNLIM:
            pts.append(at[item.seq])
    if pts and mission.items and mission.items[-1].command == mi.CMD_NAV_RETURN_TO_LAUNCH:
        pts.append(np.array([0.0, 0.0, pts[-1][2]]))
    return np.array(pts)
