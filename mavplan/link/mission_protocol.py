"""The MAVLink mission protocol, ground-station side: upload, download and clear one mission type.

Upload: MISSION_COUNT → the vehicle requests each item with MISSION_REQUEST_INT or (ArduPilot) the legacy
MISSION_REQUEST → we answer every request, duplicate or out of order, with MISSION_ITEM_INT → MISSION_ACK.
Download: MISSION_REQUEST_LIST → MISSION_COUNT → MISSION_REQUEST_INT per item → MISSION_ITEM_INT → our ACK.

Timeouts follow the protocol's recommendation (1500 ms, 250 ms for items, 5 retries; see ``Timeouts``).
The side that waits for items uses the item timeout: in a download we re-request an item after 250 ms.  An
upload is driven by the vehicle's requests, so we wait 1500 ms for each one (resending COUNT or the last
item), plus up to ``retries`` early resends of the last item 250 ms apart in case only it was lost.
A retry is spent only by silence: any answer from the vehicle in the transaction (a request, an item, an
INVALID_SEQUENCE ack) restarts the count, because the spec makes out-of-sequence traffic recoverable.  A
MISSION_ACK with any other error ends the operation with that result's own message (``MISSION_RESULTS``),
except once the last item has been *re-sent* (on a timeout, for a duplicate request, or duplicated by the link,
so any MAV_MISSION_ERROR for it): the vehicle may have closed the transfer already (its final ACK lost), and
ArduPilot answers any item outside a transfer with MAV_MISSION_ERROR
(``GCS_MAVLINK::handle_mission_item`` in ``libraries/GCS_MAVLink/GCS_Common.cpp``), so such a NACK is not a
refusal: the upload ends unacknowledged and the read-back decides (``UploadOutcome.late_nack``).

Everything that goes on the wire is checked before MISSION_COUNT (``check_wire``); a send that still fails
after it is a ``SendFailed`` (a LinkError), which the caller follows with a read-back.
"""

from __future__ import annotations

import math
import struct
import time
from dataclasses import dataclass
from typing import Any, Callable

from mavplan.errors import InputError, LinkError
from mavplan.mission.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MISSION_TYPE_RALLY, MissionItem
from mavplan.link.connection import VehicleLink
from mavplan.link.wire import check_wire

Progress = Callable[[str, int, int], None]
"""progress(phase, done, total): called as items move; phase is e.g. 'upload mission'."""

MISSION_ACCEPTED = 0
MISSION_ERROR = 1
MISSION_INVALID_SEQUENCE = 13
MISSION_DENIED = 14
MISSION_OPERATION_CANCELLED = 15
MISSION_NO_SPACE = 4
BOOT_WAIT_S = 3.0
"""ArduPilot answers every MISSION_COUNT with MAV_MISSION_NO_SPACE until ``AP_Mission::init`` has run (the item
limit of ``MissionItemProtocol::handle_mission_count`` is 0 before): seen in ArduPlane 4.6.2 SITL, whose heartbeat
starts while its boot still waits for the GCS connection.  A NO_SPACE to the count is tried once more after this
long before it counts as the vehicle's answer."""

#: MAV_MISSION_RESULT → (name, what it means for the user).  Every result has its own message.
MISSION_RESULTS: dict[int, tuple[str, str]] = {
    0: ("MAV_MISSION_ACCEPTED", "accepted"),
    1: ("MAV_MISSION_ERROR", "the vehicle reported a generic mission error"),
    2: ("MAV_MISSION_UNSUPPORTED_FRAME", "the vehicle does not support the coordinate frame of an item"),
    3: ("MAV_MISSION_UNSUPPORTED", "the vehicle does not support a command or this mission type"),
    4: ("MAV_MISSION_NO_SPACE", "the mission does not fit in the vehicle's mission storage"),
    5: ("MAV_MISSION_INVALID", "an item has an invalid parameter value"),
    6: ("MAV_MISSION_INVALID_PARAM1", "an item's param1 is invalid for its command"),
    7: ("MAV_MISSION_INVALID_PARAM2", "an item's param2 is invalid for its command"),
    8: ("MAV_MISSION_INVALID_PARAM3", "an item's param3 is invalid for its command"),
    9: ("MAV_MISSION_INVALID_PARAM4", "an item's param4 is invalid for its command"),
    10: ("MAV_MISSION_INVALID_PARAM5_X", "an item's x / latitude (param5) is invalid"),
    11: ("MAV_MISSION_INVALID_PARAM6_Y", "an item's y / longitude (param6) is invalid"),
    12: ("MAV_MISSION_INVALID_PARAM7", "an item's z / altitude (param7) is invalid"),
    13: ("MAV_MISSION_INVALID_SEQUENCE", "an item arrived out of sequence"),
    14: ("MAV_MISSION_DENIED", "the vehicle is not accepting mission commands from us (another upload in "
                               "progress, or the mission is read-only)"),
    15: ("MAV_MISSION_OPERATION_CANCELLED", "the vehicle cancelled the transfer (it waited too long for an item)"),
}

_TYPE_NAMES = {MISSION_TYPE_MISSION: "mission", MISSION_TYPE_FENCE: "fence", MISSION_TYPE_RALLY: "rally"}


def type_name(mission_type: int) -> str:
    return _TYPE_NAMES.get(mission_type, f"mission type {mission_type}")


def result_text(result: int) -> str:
    name, meaning = MISSION_RESULTS.get(result, (f"MAV_MISSION_RESULT {result}", "an unknown mission result"))
    return f"{meaning} ({name})"


@dataclass(frozen=True)
class Timeouts:
    """Protocol timing: ``default_s`` for COUNT/REQUEST_LIST/CLEAR/acks, ``item_s`` per item, ``retries``
    resends after silence, ``attempts`` whole transfers (a fresh MISSION_COUNT or REQUEST_LIST) before
    giving up on a link that keeps failing.  Defaults are the mission protocol's recommendations."""

    default_s: float = 1.5
    item_s: float = 0.25
    retries: int = 5
    attempts: int = 2

    def __post_init__(self) -> None:
        if not (self.default_s > 0 and self.item_s > 0):
            raise InputError(f"timeouts must be > 0 s, got {self.default_s} and {self.item_s}")
        if self.retries < 0 or self.attempts < 1:
            raise InputError(f"retries must be >= 0 and attempts >= 1, got {self.retries} and {self.attempts}")

    @property
    def stall_s(self) -> float:
        """Give up when nothing moves forward for this long, even if the vehicle keeps talking."""
        return self.default_s * (self.retries + 1)


class TransferFailed(LinkError):
    """Internal: a transfer ran out of retries (worth another attempt), as opposed to a NACK."""


class SendFailed(LinkError):
    """Internal: a message could not be packed or sent after MISSION_COUNT (the vehicle may hold part of it)."""


class MissionRefused(LinkError):
    """Internal: the vehicle answered with an error MISSION_ACK (``result``)."""

    def __init__(self, message: str, result: int, at_count: bool = False) -> None:
        super().__init__(message)
        self.result = result
        self.at_count = at_count   # the answer to MISSION_COUNT, before any item was requested


@dataclass(frozen=True)
class UploadOutcome:
    """How an upload ended: ``acked`` False means every item was requested but the final ACK never came
    (the read-back decides); ``late_nack`` is the MAV_MISSION_RESULT that answered a re-sent last item
    (None if none); ``resends`` counts our timeout resends; ``requests`` all requests answered."""

    acked: bool
    resends: int
    requests: int
    duration_s: float
    late_nack: int | None = None


def item_message(link: VehicleLink, item: MissionItem, seq: int | None = None) -> Any:
    """MISSION_ITEM_INT for ``item`` addressed to the link's target."""
    return link.mav.mission_item_int_encode(
        link.target_system, link.target_component, item.seq if seq is None else seq, item.frame, item.command,
        item.current, item.autocontinue, item.param1, item.param2, item.param3, item.param4,
        int(item.x_lat_e7), int(item.y_lon_e7), float(item.z_alt_m), item.mission_type)


def item_from_message(msg: Any) -> MissionItem:
    """A MissionItem from MISSION_ITEM_INT (or legacy float MISSION_ITEM, degrees rounded to 1e-7)."""
    if msg.get_type() == "MISSION_ITEM":
        x, y = (round(msg.x * 1e7), round(msg.y * 1e7)) if math.isfinite(msg.x) and math.isfinite(msg.y) else (0, 0)
    else:
        x, y = int(msg.x), int(msg.y)
    return MissionItem(seq=msg.seq, command=msg.command, frame=msg.frame, current=msg.current,
                       autocontinue=msg.autocontinue, param1=_shortest(msg.param1), param2=_shortest(msg.param2),
                       param3=_shortest(msg.param3), param4=_shortest(msg.param4), x_lat_e7=x, y_lon_e7=y,
                       z_alt_m=_shortest(msg.z), mission_type=getattr(msg, "mission_type", 0))


def _shortest(x: float) -> float:
    """The float32 ``x`` the wire carried as the shortest decimal that packs to the same float32
    (6.392, not 6.392000198364258), so a downloaded file shows the values that were uploaded."""
    import numpy as np

    if not math.isfinite(x):
        return float(x)
    return float(np.format_float_positional(np.float32(x), unique=True, trim="-"))


def _mtype(msg: Any) -> int:
    return int(getattr(msg, "mission_type", 0) or 0)


def _nack(what: str, result: int, where: str, at_count: bool = False) -> MissionRefused:
    return MissionRefused(f"{what}: the vehicle refused {where}: {result_text(result)}", result, at_count)


def _send(link: VehicleLink, msg: Any, what: str, where: str) -> None:
    try:
        link.send(msg)
    except (struct.error, OverflowError, ValueError, TypeError) as exc:
        raise SendFailed(f"{what}: could not send {where} after MISSION_COUNT: {exc}") from None


def upload_items(link: VehicleLink, items: tuple[MissionItem, ...], mission_type: int,
                 timeouts: Timeouts = Timeouts(), progress: Progress | None = None) -> UploadOutcome:
    """Upload ``items`` (seq 0..n-1) as ``mission_type``; return when the vehicle ACKs them.

    Raises MissionRefused for an error ACK, TransferFailed when the vehicle goes silent.
    """
    n = len(items)
    what = f"upload {type_name(mission_type)}"
    if n == 0:
        raise InputError(f"{what}: nothing to upload (use clear to empty the vehicle)")
    check_wire(items, mission_type, what)
    msgs = [item_message(link, it) for it in items]
    t0 = time.monotonic()
    count_msg = link.mav.mission_count_encode(link.target_system, link.target_component, n, mission_type)
    link.send(count_msg)
    highest = -1           # highest seq the vehicle asked for
    last_sent = -1
    last_sends = 0         # how often the last item went out (answers to duplicate requests, timeouts)
    resent_now = False     # the latest item we sent was a timeout resend, not an answer to a request
    retries = resends = requests = quick = 0
    now = time.monotonic()
    silence_deadline = now + timeouts.default_s   # the vehicle drives an upload: wait default_s for it
    quick_deadline = float("inf")                 # an early resend of the last item, item_s after sending it
    last_progress = now
    while True:
        now = time.monotonic()
        if now - last_progress > timeouts.stall_s:
            raise TransferFailed(f"{what}: no progress for {timeouts.stall_s:g} s at item {highest + 1}/{n}"
                                 f"{link.silence_hint()}")
        msg = link.recv(min(silence_deadline, quick_deadline) - now)
        if msg is None:
            now = time.monotonic()
            if now >= silence_deadline:
                retries += 1
                if retries > timeouts.retries:
                    if highest == n - 1:
                        return UploadOutcome(False, resends, requests, time.monotonic() - t0)
                    stage = "the first item request" if highest < 0 else f"a request for item {highest + 1}/{n}"
                    raise TransferFailed(f"{what}: the vehicle went silent: nothing for {timeouts.retries} "
                                         f"resends {timeouts.default_s:g} s apart while waiting for {stage}"
                                         f"{link.silence_hint()}")
                silence_deadline = now + timeouts.default_s
            elif quick < timeouts.retries:
                quick += 1
                quick_deadline = now + timeouts.item_s
            else:
                quick_deadline = float("inf")
                continue
            resends += 1
            if highest < 0:
                link.send(count_msg)
            else:
                last_sends += last_sent == n - 1
                resent_now = True
                _send(link, msgs[last_sent], what, f"item {last_sent}/{n}")
            continue
        mtype = msg.get_type()
        if mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if _mtype(msg) != mission_type:
                continue
            seq = int(msg.seq)
            if not 0 <= seq < n:
                continue  # not a request this upload can answer; the vehicle will re-request
            _send(link, msgs[seq], what, f"item {seq}/{n}")
            requests += 1
            last_sent = seq
            last_sends += seq == n - 1
            resent_now = False
            retries = quick = 0
            now = time.monotonic()
            silence_deadline = now + timeouts.default_s
            quick_deadline = now + timeouts.item_s
            if seq > highest:
                highest = seq
                last_progress = now
                if progress:
                    progress(what, seq, n)
        elif mtype == "MISSION_ACK":
            if _mtype(msg) != mission_type:
                continue
            result = int(msg.type)
            if result == MISSION_ACCEPTED:
                if highest == n - 1:
                    if progress:
                        progress(what, n, n)
                    return UploadOutcome(True, resends, requests, time.monotonic() - t0)
                continue  # an old or duplicated ACK: this upload is not done yet
            if result == MISSION_INVALID_SEQUENCE:
                retries = 0   # recoverable (spec): the vehicle heard us and will re-request
                silence_deadline = time.monotonic() + timeouts.default_s
                continue
            if highest == n - 1 and (last_sends > 1 or result == MISSION_ERROR):
                # the vehicle may have closed the transfer (its final ACK lost) and refuses the re-sent item
                # as one outside any transfer (ArduPilot: MAV_MISSION_ERROR) -- re-sent by us, or duplicated
                # by the link: not a refusal; read back
                return UploadOutcome(False, resends, requests, time.monotonic() - t0, late_nack=result)
            if resent_now and result == MISSION_ERROR:
                # the same rule mid-upload: the vehicle holds no transfer any more (rebooted, or cancelled
                # with an ACK we lost), so this is worth a fresh MISSION_COUNT, not a refusal of the item
                raise TransferFailed(f"{what}: the vehicle answered re-sent item {last_sent}/{n} with "
                                     f"{result_text(result)}: it has no upload open any more (rebooted or "
                                     f"timed out)")
            where = "the item count" if highest < 0 else f"item {max(highest, 0)}/{n}"
            raise _nack(what, result, where, at_count=highest < 0)


def download_items(link: VehicleLink, mission_type: int, timeouts: Timeouts = Timeouts(),
                   progress: Progress | None = None, legacy: set[int] | None = None) -> tuple[MissionItem, ...]:
    """Read the vehicle's ``mission_type`` list; raise MissionRefused / TransferFailed.  The seqs the vehicle
    sent as legacy float MISSION_ITEM are added to ``legacy`` (their lat/lon carry float32 degrees)."""
    what = f"download {type_name(mission_type)}"
    req_list = link.mav.mission_request_list_encode(link.target_system, link.target_component, mission_type)
    link.send(req_list)
    retries = 0
    deadline = time.monotonic() + timeouts.default_s
    count = -1
    errors = 0      # MAV_MISSION_ERROR answers since the last progress
    items: list[MissionItem] = []
    last_progress = time.monotonic()

    def request(i: int) -> None:
        link.send(link.mav.mission_request_int_encode(link.target_system, link.target_component, i, mission_type))

    while True:
        now = time.monotonic()
        if now - last_progress > timeouts.stall_s:
            raise TransferFailed(f"{what}: no progress for {timeouts.stall_s:g} s at item {len(items)}/{count}"
                                 f"{link.silence_hint()}")
        msg = link.recv(deadline - now)
        if msg is None:
            retries += 1
            if retries > timeouts.retries:
                stage = "MISSION_COUNT" if count < 0 else f"item {len(items)}/{count}"
                raise TransferFailed(f"{what}: the vehicle went silent: no {stage} after {timeouts.retries} "
                                     f"resends{link.silence_hint()}")
            if count < 0:
                link.send(req_list)
                deadline = time.monotonic() + timeouts.default_s
            else:
                request(len(items))
                deadline = time.monotonic() + timeouts.item_s
            continue
        mtype = msg.get_type()
        if mtype == "MISSION_COUNT" and _mtype(msg) == mission_type:
            if count >= 0:
                continue  # a duplicate answer to a resent REQUEST_LIST
            count = int(msg.count)
            errors = 0
            retries = 0
            last_progress = time.monotonic()
            if count == 0:
                break
            request(0)
            deadline = time.monotonic() + timeouts.item_s
        elif mtype in ("MISSION_ITEM_INT", "MISSION_ITEM") and _mtype(msg) == mission_type and count >= 0:
            retries = 0
            if int(msg.seq) != len(items):
                continue  # out of sequence: dropped; the right one is re-requested on timeout
            items.append(item_from_message(msg))
            errors = 0
            if legacy is not None and mtype == "MISSION_ITEM":
                legacy.add(len(items) - 1)
            last_progress = time.monotonic()
            if progress:
                progress(what, len(items), count)
            if len(items) == count:
                break
            request(len(items))
            deadline = time.monotonic() + timeouts.item_s
        elif mtype == "MISSION_ACK" and _mtype(msg) == mission_type:
            result = int(msg.type)
            if result in (MISSION_ACCEPTED, MISSION_INVALID_SEQUENCE):
                continue  # stale, or recoverable: re-requested on timeout
            if result == MISSION_ERROR and count < 0:
                continue  # ArduPilot never answers REQUEST_LIST so: late answers to re-sent/duplicated items
            if result == MISSION_ERROR and errors < 2:
                # likely such a late answer too (ArduPilot answers ERROR for items outside a transfer); ask
                # again at once, and believe only a third ERROR in a row
                errors += 1
                request(len(items))
                continue
            where = "the mission list" if count < 0 else f"item {len(items)}/{count}"
            raise _nack(what, result, where)
    link.send(link.mav.mission_ack_encode(link.target_system, link.target_component, MISSION_ACCEPTED,
                                          mission_type))
    return tuple(items)


def clear_items(link: VehicleLink, mission_type: int, timeouts: Timeouts = Timeouts()) -> None:
    """MISSION_CLEAR_ALL for ``mission_type``, resent on timeout, until the vehicle ACKs it."""
    what = f"clear {type_name(mission_type)}"
    msg_out = link.mav.mission_clear_all_encode(link.target_system, link.target_component, mission_type)
    for _ in range(timeouts.retries + 1):
        link.send(msg_out)
        deadline = time.monotonic() + timeouts.default_s
        while (left := deadline - time.monotonic()) > 0:
            msg = link.recv(left)
            if msg is None or msg.get_type() != "MISSION_ACK" or _mtype(msg) != mission_type:
                continue
            if int(msg.type) == MISSION_ACCEPTED:
                return
            if int(msg.type) == MISSION_INVALID_SEQUENCE:
                continue
            raise _nack(what, int(msg.type), "the clear")
    raise TransferFailed(f"{what}: no MISSION_ACK after {timeouts.retries} resends{link.silence_hint()}")


def with_attempts(fn: Callable[[], Any], timeouts: Timeouts, log: Callable[[str], None] | None = None) -> Any:
    """Run a transfer up to ``timeouts.attempts`` times while it fails by silence or the vehicle's own
    timeout (OPERATION_CANCELLED); a NO_SPACE to the item count once more after ``BOOT_WAIT_S`` (a vehicle still
    booting); any other NACK is final."""
    waited = False
    attempt = 1
    while True:
        try:
            return fn()
        except (TransferFailed, MissionRefused) as exc:
            if isinstance(exc, MissionRefused) and exc.result == MISSION_NO_SPACE and exc.at_count and not waited:
                waited = True
                if log:
                    log(f"{exc}; ArduPilot answers so until its mission storage is ready after a boot: trying "
                        f"again in {BOOT_WAIT_S:g} s")
                time.sleep(BOOT_WAIT_S)
                continue
            if isinstance(exc, MissionRefused) and exc.result != MISSION_OPERATION_CANCELLED:
                raise
            if attempt >= timeouts.attempts:
                raise
            if log:
                log(f"{exc}; starting over (attempt {attempt + 1}/{timeouts.attempts})")
            attempt += 1
