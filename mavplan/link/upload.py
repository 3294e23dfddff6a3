"""Upload a whole ``Mission`` (items, fence, parameters) and prove by read-back what the vehicle holds.

``upload_mission`` never reports success for a mission the vehicle does not hold: after every upload it
downloads the list again and compares it item by item (``mavplan.link.verify``).  A failed upload is
followed by a read-back too, so the error says whether the vehicle kept its old mission or now holds a
MIXED one (exit 7) or could not be read at all (exit 6, state unknown).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from mavplan.errors import InputError, LinkError, MissionMismatchError
from mavplan.mission.items import (FRAME_CANONICAL, FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, MISSION_TYPE_FENCE,
                           MISSION_TYPE_MISSION, Mission, MissionItem)
from mavplan.link.connection import VehicleLink
from mavplan.link.mission_protocol import (Progress, Timeouts, TransferFailed, clear_items, download_items,
                                           type_name, upload_items, with_attempts)
from mavplan.link.params import ParamOutcome, set_params
from mavplan.link.verify import Comparison, compare_items

Log = Callable[[str], None]
MAV_AUTOPILOT_PX4 = 12


@dataclass(frozen=True)
class UploadReport:
    """What was uploaded and verified: ``verified`` per mission type name, ``params`` outcomes,
    ``notes`` (retries, missing final ACKs), ``duration_s`` wall time including the read-backs."""

    verified: dict[str, int]
    params: tuple[ParamOutcome, ...] = ()
    notes: tuple[str, ...] = ()
    duration_s: float = 0.0
    resends: int = 0
    home_onboard: tuple[int, int, float] | None = field(default=None)


def read_back(link: VehicleLink, items: tuple[MissionItem, ...], mission_type: int, timeouts: Timeouts,
              progress: Progress | None = None, log: Log | None = None
              ) -> tuple[tuple[MissionItem, ...], Comparison]:
    """Download ``mission_type``; return what is on board and its comparison with ``items``."""
    onboard = with_attempts(lambda: download_items(link, mission_type, timeouts, progress), timeouts, log)
    cmp = compare_items(items, onboard, seq0_is_home=(link.is_ardupilot and mission_type == MISSION_TYPE_MISSION),
                        what=type_name(mission_type))
    return tuple(onboard), cmp


def _after_failure(link: VehicleLink, items: tuple[MissionItem, ...], mission_type: int, exc: LinkError,
                   timeouts: Timeouts) -> LinkError:
    """The error to raise after a failed upload, saying what the vehicle holds now."""
    quick = Timeouts(timeouts.default_s, timeouts.item_s, timeouts.retries, 1)
    try:
        _, cmp = read_back(link, items, mission_type, quick)
    except LinkError as exc2:
        return LinkError(f"{exc}; then reading back failed too ({exc2}): what the vehicle holds is UNKNOWN and "
                         f"may be a mixed old/new {type_name(mission_type)} — check it before flying")
    if cmp.ok:
        return LinkError(f"{exc}; yet the read-back matches all {cmp.n_sent} items — the vehicle reported a "
                         f"failure, so treat the {type_name(mission_type)} as not accepted")
    if cmp.mixed:
        return MissionMismatchError(f"{exc}; now {cmp.describe()} — do not fly it")
    return LinkError(f"{exc}; now {cmp.describe()}")


def check_autopilot(link: VehicleLink, mission: Mission) -> None:
    """Refuse a mission whose home-row convention does not match the vehicle's firmware."""
    if link.is_ardupilot and mission.autopilot == "px4":
        raise InputError("the mission was built for PX4 (no home row) but the vehicle is ArduPilot, which takes "
                         "seq 0 as home: rebuild it with --autopilot ardupilot")
    if link.autopilot == MAV_AUTOPILOT_PX4 and mission.autopilot == "ardupilot":
        raise InputError("the mission was built for ArduPilot (home row at seq 0) but the vehicle is PX4, which "
                         "would fly to it: rebuild it with --autopilot px4")


def upload_mission(link: VehicleLink, mission: Mission, timeouts: Timeouts = Timeouts(), *,
                   send_params: bool = False, progress: Progress | None = None, log: Log | None = None,
                   ) -> UploadReport:
    """Upload the mission items, then the fence (if the mission has one), verify each by read-back, then
    (``send_params``) set ``mission.params``.  Raises LinkError / MissionMismatchError; returns only when
    the vehicle holds everything as sent."""
    check_autopilot(link, mission)
    t0 = time.monotonic()
    notes: list[str] = []
    verified: dict[str, int] = {}
    resends = 0
    home = None
    parts = [(MISSION_TYPE_MISSION, tuple(mission.items))]
    if mission.fence:
        parts.append((MISSION_TYPE_FENCE, tuple(mission.fence)))
    for mission_type, items in parts:
        name = type_name(mission_type)
        try:
            outcome = with_attempts(lambda: upload_items(link, items, mission_type, timeouts, progress),
                                    timeouts, log)
        except LinkError as exc:
            raise _after_failure(link, items, mission_type, exc, timeouts) from None
        resends += outcome.resends
        if not outcome.acked:
            notes.append(f"{name}: the vehicle requested every item but its final MISSION_ACK never arrived; "
                         f"the read-back decides")
        try:
            onboard, cmp = read_back(link, items, mission_type, timeouts, progress, log)
        except LinkError as exc:
            raise LinkError(f"{name} uploaded{' and acknowledged' if outcome.acked else ''}, but reading it back "
                            f"failed: {exc} — not verified") from None
        if not cmp.ok:
            said = "acknowledged it" if outcome.acked else "requested every item"
            raise MissionMismatchError(f"{name} read-back does not match although the vehicle {said}: "
                                       f"{cmp.describe()}")
        if link.is_ardupilot and mission_type == MISSION_TYPE_MISSION and onboard:
            home = (onboard[0].x_lat_e7, onboard[0].y_lon_e7, onboard[0].z_alt_m)
        verified[name] = len(items)
    outcomes: tuple[ParamOutcome, ...] = ()
    if send_params and mission.params:
        outcomes = set_params(link, tuple(mission.params), timeouts)
        refused = [o for o in outcomes if o.status == "refused"]
        changed = [o for o in outcomes if o.status == "changed"]
        if refused or changed:
            text = "; ".join(o.describe() for o in refused + changed)
            ok = len(outcomes) - len(refused) - len(changed)
            cls = LinkError if refused else MissionMismatchError
            raise cls(f"mission verified ({', '.join(f'{v} {k} items' for k, v in verified.items())}), but "
                      f"{len(refused)} parameter(s) refused and {len(changed)} changed ({ok} set as sent): {text}")
    elif send_params:
        notes.append("--set-params: the mission carries no parameters")
    return UploadReport(verified, outcomes, tuple(notes), time.monotonic() - t0, resends, home)


def download_mission(link: VehicleLink, timeouts: Timeouts = Timeouts(), *, fence: bool = True,
                     progress: Progress | None = None, log: Log | None = None) -> Mission:
    """Read the vehicle's mission (and fence) into a ``Mission``; home is taken from seq 0."""
    items = with_attempts(lambda: download_items(link, MISSION_TYPE_MISSION, timeouts, progress), timeouts, log)
    fence_items: tuple[MissionItem, ...] = ()
    if fence:
        try:
            fence_items = with_attempts(lambda: download_items(link, MISSION_TYPE_FENCE, timeouts, progress),
                                        timeouts, log)
        except TransferFailed:
            raise
        except LinkError as exc:  # e.g. UNSUPPORTED: a vehicle without fences
            if log:
                log(f"no fence read: {exc}")
    home_lat, home_lon, home_alt = 0.0, 0.0, 0.0
    if link.is_ardupilot and items:
        if items[0].x_lat_e7 == 0 and items[0].y_lon_e7 == 0:
            raise LinkError(f"download mission: the vehicle's home row (seq 0) is at lat/lon 0,0: it has no home "
                            f"position yet (no GPS fix?); {len(items)} items read, nothing written")
        home_lat, home_lon, home_alt = items[0].lat_deg, items[0].lon_deg, float(items[0].z_alt_m)
    elif items:
        # PX4 keeps no home row in its mission: the file's home row is only a reference (PX4 and QGC do
        # not upload it), taken from the first item with a position, at that item's altitude.
        first = next((it for it in items if (it.x_lat_e7, it.y_lon_e7) != (0, 0)
                      and FRAME_CANONICAL.get(it.frame, it.frame) in (FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT)),
                     None)
        if first is None:
            raise LinkError(f"download mission: none of the {len(items)} items on board has a position to "
                            f"write as the .waypoints home row; nothing written")
        home_lat, home_lon, home_alt = first.lat_deg, first.lon_deg, float(first.z_alt_m)
        if log:
            log("the vehicle is not ArduPilot and holds no home row: the file's home row (seq 0, not uploaded "
                "for PX4) is the first waypoint's position and altitude, not the vehicle's home")
    return Mission(items=items, home_lat_deg=home_lat, home_lon_deg=home_lon, home_alt_amsl_m=home_alt,
                   autopilot="ardupilot" if link.is_ardupilot else "px4", fence=fence_items)


def clear_mission(link: VehicleLink, timeouts: Timeouts = Timeouts(), *, fence: bool = False) -> None:
    """Clear the vehicle's mission (and fence); ArduPilot keeps its home row."""
    with_attempts(lambda: clear_items(link, MISSION_TYPE_MISSION, timeouts), timeouts)
    if fence:
        with_attempts(lambda: clear_items(link, MISSION_TYPE_FENCE, timeouts), timeouts)
