"""Fit a mission to the vehicle the HEARTBEAT names, before anything is sent, and say how it will be stored.

* Home row (``mavplan.mission.home``): ArduPilot takes seq 0 as its home, so an ArduPilot vehicle gets the
  mission with its home row; PX4 and every other autopilot (MAVSDK's MissionRawServer says
  MAV_AUTOPILOT_GENERIC) keep home apart and would *fly* a home row, so it is stripped and the items are
  renumbered from 0.  A mission without a home row (built for PX4) is refused by an ArduPilot vehicle.
* Storage (``mavplan.link.ardupilot_storage``): an item ArduPlane would refuse (NaN where it takes none,
  an unsupported frame, a latitude beyond ±90°, ...) is an InputError naming the item before
  MISSION_COUNT; a value ArduPlane keeps differently (a radius above 255 m, a param it drops) is a note.
* Comparison terms (``VehicleTerms``): ArduPilot's read-back rules, and ``autocontinue`` is compared for
  vehicles that are not ArduPilot (ArduPilot always reads it back as 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from mavplan.errors import InputError
from mavplan.link import ardupilot_storage as aps
from mavplan.link.connection import VehicleLink
from mavplan.link.mission_protocol import MISSION_RESULTS
from mavplan.link.verify import Rules, ardupilot_expected
from mavplan.mission.home import has_home_row, without_home_row
from mavplan.mission.items import MISSION_TYPE_MISSION, Mission, MissionItem

MAV_AUTOPILOT_NAMES = {0: "generic (MAV_AUTOPILOT_GENERIC)", 3: "ArduPilot", 12: "PX4"}


def vehicle_layout(link: VehicleLink) -> str:
    """The mission layout the vehicle uses: ``"ardupilot"`` (home row) or ``"px4"`` (none; PX4, generic...)."""
    return "ardupilot" if link.is_ardupilot else "px4"


def autopilot_name(link: VehicleLink) -> str:
    return MAV_AUTOPILOT_NAMES.get(link.autopilot, f"MAV_AUTOPILOT {link.autopilot}")


@dataclass(frozen=True)
class VehicleTerms:
    """How the vehicle's read-back is compared: ``rules`` (None: as sent), ``autocontinue`` compared,
    ``seq0_is_home`` for the mission list."""

    rules: Rules | None
    autocontinue: bool
    seq0_is_home: bool


def terms_for(link: VehicleLink, mission_type: int) -> VehicleTerms:
    if link.is_ardupilot:
        return VehicleTerms(ardupilot_expected, False, mission_type == MISSION_TYPE_MISSION)
    return VehicleTerms(None, True, False)


def adapt_to_vehicle(link: VehicleLink, mission: Mission) -> tuple[Mission, tuple[str, ...]]:
    """The mission laid out for the vehicle's autopilot (see the module docstring), and a note if changed."""
    want = vehicle_layout(link)
    if has_home_row(want) == has_home_row(mission.autopilot):
        return mission, ()
    if has_home_row(want):
        raise InputError(f"the mission has no home row (it was built for PX4) but the vehicle is ArduPilot, "
                         f"which takes seq 0 as home: rebuild it with --autopilot ardupilot")
    rows = without_home_row(mission.items, mission.autopilot)
    if not rows:
        raise InputError("the mission holds only its home row: nothing to upload to a vehicle that keeps no "
                         "home row in its mission")
    items = tuple(replace(it, seq=i) for i, it in enumerate(rows))
    note = (f"the vehicle is {autopilot_name(link)}, not ArduPilot: its mission holds no home row, so the "
            f"file's home row (seq 0) is not sent and the {len(items)} items are numbered from 0")
    return replace(mission, items=items, autopilot=want), (note,)


def check_for_vehicle(link: VehicleLink, items: tuple[MissionItem, ...], what: str) -> tuple[str, ...]:
    """Refuse what an ArduPilot vehicle would refuse; return notes on values it keeps differently."""
    if not link.is_ardupilot:
        return ()
    changed: list[str] = []
    first = 1 if items and items[0].mission_type == MISSION_TYPE_MISSION else 0
    for it in items[first:]:
        if it.current in (2, 3):
            raise InputError(f"{what}: item {it.seq} has current = {it.current}, which ArduPilot takes as a guided-"
                             f"mode command, not a mission item (GCS_MAVLINK::handle_mission_item); nothing sent")
        if it.command == 177 and not 0 < aps.to_int(it.param1, 16, False) < len(items):
            raise InputError(f"{what}: item {it.seq}: DO_JUMP to item {it.param1:g}, which the mission does not "
                             f"have; ArduPilot would refuse it (MAV_MISSION_ERROR); nothing sent")
        try:
            back = aps.readback(it)
        except aps.NotModelled:
            continue
        except aps.StorageError as exc:
            name = MISSION_RESULTS.get(exc.result, (f"MAV_MISSION_RESULT {exc.result}", ""))[0]
            raise InputError(f"{what}: item {it.seq} (command {it.command}): ArduPilot would refuse it, {exc} "
                             f"({name}); nothing sent") from None
        for k in (1, 2, 3, 4):
            a, b = float(getattr(it, f"param{k}")), float(getattr(back, f"param{k}"))
            if math.isfinite(a) and a != 0.0 and aps.f32(a) != aps.f32(b):
                changed.append(f"item {it.seq} param{k} {a:g} as {b:g}")
        if it.command not in aps.LOCATION_COMMANDS and (it.x_lat_e7, it.y_lon_e7, it.z_alt_m) != (0, 0, 0.0):
            changed.append(f"item {it.seq} without its x/y/z (command {it.command} has no position)")
    if not changed:
        return ()
    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
    return (f"{what}: ArduPilot keeps {'; '.join(changed[:3])}{more} (its storage rules; the read-back is "
            f"compared on those terms)",)
