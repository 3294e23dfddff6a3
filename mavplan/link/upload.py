"""Upload a whole ``Mission`` (items, fence, parameters) and prove by read-back what the vehicle holds.

``upload_mission`` never reports success for a mission the vehicle does not hold: after every upload it
downloads the list again and compares it item by item (``mavplan.link.verify``).  A failed upload is
followed by a read-back too, so the error says whether the vehicle kept its old mission (exit 6), now
holds a MIXED or truncated new one (exit 7) or could not be read at all (exit 6, state unknown).  The
mission is first fitted to the vehicle's autopilot and checked (``vehicle_rules``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

from mavplan.errors import LinkError, MissionMismatchError
from mavplan.mission.items import (FRAME_CANONICAL, FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, MISSION_TYPE_FENCE,
                           MISSION_TYPE_MISSION, Mission, MissionItem)
from mavplan.link.connection import VehicleLink
from mavplan.link.mission_protocol import (MISSION_DENIED, MISSION_OPERATION_CANCELLED, MissionRefused, Progress,
                                           Timeouts, TransferFailed, clear_items, download_items, result_text,
                                           type_name, upload_items, with_attempts)
from mavplan.link.params import ParamOutcome, set_params
from mavplan.link.vehicle_rules import adapt_to_vehicle, autopilot_name, check_for_vehicle, terms_for
from mavplan.link.verify import Comparison, compare_items
from mavplan.link.wire import check_wire

Log = Callable[[str], None]
DENIED_WAIT_S = 10.0   # ArduPilot keeps a broken upload open (and refuses downloads) for 8 s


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
    """Download ``mission_type``; return what is on board and its comparison with ``items``, on the
    vehicle's terms (``vehicle_rules.terms_for``)."""
    legacy: set[int] = set()

    def fetch() -> tuple[MissionItem, ...]:
        legacy.clear()
        return download_items(link, mission_type, timeouts, progress, legacy)

    onboard = with_attempts(fetch, timeouts, log)
    t = terms_for(link, mission_type)
    cmp = compare_items(items, onboard, seq0_is_home=t.seq0_is_home, what=type_name(mission_type),
                        rules=t.rules, autocontinue=t.autocontinue, legacy=frozenset(legacy))
    return tuple(onboard), cmp


def _after_failure(link: VehicleLink, items: tuple[MissionItem, ...], mission_type: int, exc: LinkError,
                   timeouts: Timeouts) -> tuple[LinkError, bool]:
    """The error to raise after a failed upload, saying what the vehicle holds now, and whether the vehicle
    still answered (its read-back worked).  Exit 6 only when none of the new items are on board (the old
    mission stays); any new item on board (a MIXED or truncated new mission) is exit 7."""
    quick = Timeouts(timeouts.default_s, timeouts.item_s, timeouts.retries, 1)
    # the spec's way for a GCS to end a transfer; ArduPilot ignores it and keeps its upload open (answering a
    # download with DENIED) until its own 8 s timeout, then cancels it: a DENIED or CANCELLED read-back is retried
    link.send(link.mav.mission_ack_encode(link.target_system, link.target_component,
                                          MISSION_OPERATION_CANCELLED, mission_type))
    deadline = time.monotonic() + DENIED_WAIT_S
    try:
        while True:
            try:
                _, cmp = read_back(link, items, mission_type, quick)
                break
            except MissionRefused as denied:
                if denied.result not in (MISSION_DENIED, MISSION_OPERATION_CANCELLED) or time.monotonic() > deadline:
                    raise
                time.sleep(0.25)
    except LinkError as exc2:
        return LinkError(f"{exc}; then reading back failed too ({exc2}): what the vehicle holds is UNKNOWN and "
                         f"may be a mixed old/new {type_name(mission_type)} — check it before flying"), False
    if cmp.ok:
        return LinkError(f"{exc}; yet the read-back matches all {cmp.n_sent} items — the vehicle reported a "
                         f"failure, so treat the {type_name(mission_type)} as not accepted"), True
    first_real = 1 if cmp.seq0_is_home else 0
    if cmp.leading_matches > first_real:
        return MissionMismatchError(f"{exc}; now {cmp.describe()} — do not fly it"), True
    return LinkError(f"{exc}; now {cmp.describe()}"), True


def held_fence_count(link: VehicleLink, timeouts: Timeouts) -> int | None:
    """How many fence items the vehicle holds (MISSION_REQUEST_LIST for the fence -> MISSION_COUNT), or None
    when it does not say: a MISSION_ACK (MAV_MISSION_UNSUPPORTED from a vehicle without fences, DENIED, ...)
    or no answer within the item timeout (asked twice).  Nothing is downloaded."""
    request = link.mav.mission_request_list_encode(link.target_system, link.target_component, MISSION_TYPE_FENCE)
    for _ in range(2):
        link.send(request)
        deadline = time.monotonic() + timeouts.item_s
        while (left := deadline - time.monotonic()) > 0:
            msg = link.recv(left)
            if msg is None or int(getattr(msg, "mission_type", 0) or 0) != MISSION_TYPE_FENCE:
                continue
            if msg.get_type() == "MISSION_COUNT":
                return int(msg.count)
            if msg.get_type() == "MISSION_ACK":
                return None
    return None


def _stale_fence_note(link: VehicleLink, timeouts: Timeouts) -> str | None:
    """A warning when a mission without a fence leaves the vehicle's earlier fence in place (observed in
    ArduPlane 4.6.2 SITL: the old fence and FENCE_ENABLE stay after such an upload)."""
    n = held_fence_count(link, timeouts)
    if not n:
        return None
    return (f"warning: the mission has no fence, but the vehicle still holds a {n}-item fence from before "
            f"(uploading a mission leaves the fence as it was); `mavplan clear --to URL --fence` removes it")


def _params_text(outcomes: tuple[ParamOutcome, ...]) -> tuple[str, bool, bool]:
    refused = [o for o in outcomes if o.status == "refused"]
    changed = [o for o in outcomes if o.status == "changed"]
    ok = len(outcomes) - len(refused) - len(changed)
    text = f"{len(refused)} parameter(s) refused and {len(changed)} changed ({ok} set as sent)"
    if refused or changed:
        text += ": " + "; ".join(o.describe() for o in refused + changed)
    return text, bool(refused), bool(changed)


def upload_mission(link: VehicleLink, mission: Mission, timeouts: Timeouts = Timeouts(), *,
                   send_params: bool = False, progress: Progress | None = None, log: Log | None = None,
                   ) -> UploadReport:
    """Upload the mission items, then the fence (if the mission has one), verify each by read-back, then
    (``send_params``) set ``mission.params`` — also when the mission failed, as long as the vehicle still
    answers, and the error says which happened.  Raises LinkError / MissionMismatchError; returns only
    when the vehicle holds everything as sent (on its own storage terms)."""
    mission, adapt_notes = adapt_to_vehicle(link, mission)
    t0 = time.monotonic()
    notes: list[str] = list(adapt_notes)
    verified: dict[str, int] = {}
    resends = 0
    home = None
    parts = [(MISSION_TYPE_MISSION, tuple(mission.items))]
    if mission.fence:
        parts.append((MISSION_TYPE_FENCE, tuple(mission.fence)))
    for mission_type, items in parts:   # everything that goes on the wire is checked before MISSION_COUNT
        check_wire(items, mission_type, f"upload {type_name(mission_type)}")
        notes += check_for_vehicle(link, items, f"upload {type_name(mission_type)}")
    failure: LinkError | None = None
    reachable = True
    for mission_type, items in parts:
        name = type_name(mission_type)
        try:
            outcome = with_attempts(lambda: upload_items(link, items, mission_type, timeouts, progress),
                                    timeouts, log)
        except LinkError as exc:
            failure, reachable = _after_failure(link, items, mission_type, exc, timeouts)
            break
        resends += outcome.resends
        late = ""
        if outcome.late_nack is not None:
            late = (f"the vehicle answered the re-sent last item with {result_text(outcome.late_nack)}, as "
                    f"ArduPilot answers an item after its transfer has closed (its final MISSION_ACK was lost)")
            notes.append(f"{name}: {late}; the read-back decides")
        elif not outcome.acked:
            notes.append(f"{name}: the vehicle requested every item but its final MISSION_ACK never arrived; "
                         f"the read-back decides")
        try:
            onboard, cmp = read_back(link, items, mission_type, timeouts, progress, log)
        except LinkError as exc:
            failure, reachable = LinkError(f"{name} uploaded{' and acknowledged' if outcome.acked else ''}, but "
                                           f"reading it back failed: {exc} — not verified"), False
            break
        if not cmp.ok:
            said = "acknowledged it" if outcome.acked else "requested every item"
            failure = MissionMismatchError(f"{name} read-back does not match although the vehicle {said}"
                                           f"{' (' + late + ')' if late else ''}: {cmp.describe()}")
            break
        if link.is_ardupilot and mission_type == MISSION_TYPE_MISSION and onboard:
            home = (onboard[0].x_lat_e7, onboard[0].y_lon_e7, onboard[0].z_alt_m)
        verified[name] = len(items)
    if failure is None and not mission.fence and link.is_ardupilot:
        # ArduPilot only: MAVSDK's MissionRawServer (tests/link/test_link_mavsdk.py) reports a phantom empty
        # incoming mission after a fence MISSION_REQUEST_LIST, so other autopilots are not asked
        stale = _stale_fence_note(link, timeouts)
        if stale:
            notes.append(stale)
    if failure is not None and log:
        for note in notes:   # the report that would carry them is not returned
            log(note)
    outcomes: tuple[ParamOutcome, ...] = ()
    if send_params and not mission.params:
        notes.append("--set-params: the mission carries no parameters")
    elif send_params and failure is not None and not reachable:
        raise type(failure)(f"{failure}; parameters NOT set (the vehicle stopped answering)")
    elif send_params:
        outcomes = set_params(link, tuple(mission.params), timeouts)
        text, refused, changed = _params_text(outcomes)
        if failure is not None:
            raise type(failure)(f"{failure}; parameters set anyway although the mission is NOT verified: {text}")
        if refused or changed:
            if log:
                for note in notes:   # the report that would carry them is not returned
                    log(note)
            cls = LinkError if refused else MissionMismatchError
            raise cls(f"mission verified ({', '.join(f'{v} {k} items' for k, v in verified.items())}), "
                      f"but {text}")
    if failure is not None:
        raise failure
    return UploadReport(verified, outcomes, tuple(notes), time.monotonic() - t0, resends, home)


def _check_downloaded(link: VehicleLink, items: tuple[MissionItem, ...], what: str) -> None:
    """A value no mission file can hold is the vehicle's (or the link's) fault: say so, naming the item."""
    who = f"{what}: the vehicle (system {link.target_system}, {autopilot_name(link)}) sent item"
    for it in items:
        if not math.isfinite(float(it.z_alt_m)):
            raise LinkError(f"{who} {it.seq} (command {it.command}) with altitude {it.z_alt_m}; nothing written")
        for k in (1, 2, 3, 4):
            if math.isinf(float(getattr(it, f"param{k}"))):
                raise LinkError(f"{who} {it.seq} (command {it.command}) with param{k} "
                                f"{getattr(it, f'param{k}')}; nothing written")
        if abs(it.x_lat_e7) > 900000000 or abs(it.y_lon_e7) > 1800000000:
            raise LinkError(f"{who} {it.seq} (command {it.command}) at lat/lon {it.lat_deg}, {it.lon_deg}, "
                            f"beyond ±90°/±180°; nothing written")


def download_mission(link: VehicleLink, timeouts: Timeouts = Timeouts(), *, fence: bool = True,
                     progress: Progress | None = None, log: Log | None = None) -> Mission:
    """Read the vehicle's mission (and fence) into a ``Mission``; home is taken from seq 0."""
    items = with_attempts(lambda: download_items(link, MISSION_TYPE_MISSION, timeouts, progress), timeouts, log)
    _check_downloaded(link, items, "download mission")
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
        _check_downloaded(link, fence_items, "download fence")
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
