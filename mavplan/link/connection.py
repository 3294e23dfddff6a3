"""MAVLink over a ``Transport``: packing, parsing, signing, and the ground station's view of one vehicle.

``MavConnection`` is symmetric (the fake vehicle uses it too): it packs messages with pymavlink's MAVLink 2
``common`` dialect, parses what arrives, and, given a 32-byte key, signs everything it sends and drops
everything whose signature does not verify.  ``VehicleLink`` is the ground station side: it waits for an
autopilot's HEARTBEAT, fixes the target system/component, sends its own 1 Hz GCS heartbeat, and hands the
mission protocol only messages from that target (everything from other systems is counted and ignored).

With a signing key, a valid signature is not enough: pymavlink (``check_signature`` in the dialect module)
accepts a *new* signing stream whose timestamps are up to a minute old, so a recording of a vehicle's signed
replies could pass for the vehicle.  ``connect`` therefore makes the peer prove it holds the key now: it sends
a signed TIMESYNC with a random ``ts1`` (tc1 = 0) and waits for a signed TIMESYNC from the target that echoes
that ``ts1`` with tc1 != 0 -- what ArduPilot's ``GCS_MAVLINK::handle_timesync`` (GCS_Common.cpp) answers to
every request, and PX4 too.  The answer's signing stream (link id, system, component) and timestamp become the
``SigningSession``; from then on ``VehicleLink.recv`` passes only signed frames of that stream that are newer
than the answer, so an earlier stream replayed, a second stream, or a restarted one count for nothing.  The
vehicle's own clock is never compared with ours (tc1 is its boot time), so a vehicle without GPS time passes.

The signing key is never printed, logged or put in an error message.
"""

from __future__ import annotations

import os
import secrets
import struct
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from mavplan.errors import InputError, LinkError
from mavplan.link.transport import Transport, open_transport

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190           # MAV_COMP_ID_MISSIONPLANNER
MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
_SIGNING_EPOCH_S = 1420070400    # MAVLink 2 signing timestamps count 10 µs units from 2015-01-01


def mavlink_module() -> Any:
    """pymavlink's generated MAVLink 2 ``common`` dialect (imported here, not at mavplan import)."""
    from pymavlink.dialects.v20 import common

    return common


def load_signing_key(value: str) -> bytes:
    """A 32-byte MAVLink 2 signing key from a file (64 hex digits or 32 raw bytes) or from 64 hex digits.

    Errors never contain the key or the value given.
    """
    path = Path(value).expanduser()
    try:
        is_file = path.is_file()
    except OSError:
        is_file = False
    if is_file:
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise InputError(f"--signing-key: cannot read key file {path}: {exc.strerror}") from None
        text = raw.strip()
        try:
            if len(text) == 64:
                return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
        if len(raw) == 32:
            return raw
        raise InputError(f"--signing-key: key file {path} holds neither 64 hex digits nor 32 raw bytes")
    text_s = value.strip()
    if len(text_s) == 64:
        try:
            return bytes.fromhex(text_s)
        except ValueError:
            pass
    raise InputError("--signing-key: not a readable key file and not 64 hex digits (the value is not shown)")


class MavConnection:
    """Pack/parse/sign MAVLink 2 over a transport, as system ``system_id`` component ``component_id``."""

    def __init__(self, transport: Transport, system_id: int, component_id: int,
                 signing_key: bytes | None = None, link_id: int = 0) -> None:
        mavlink = mavlink_module()
        self.transport = transport
        self.mav = mavlink.MAVLink(transport, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True
        self._pending: deque[Any] = deque()
        self.bad_signature_count = 0
        self.signed_count = 0
        if signing_key is not None:
            if len(signing_key) != 32:
                raise InputError("--signing-key: a MAVLink 2 signing key has 32 bytes")
            self.mav.signing.secret_key = signing_key
            self.mav.signing.link_id = link_id
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = int((max(time.time(), _SIGNING_EPOCH_S) - _SIGNING_EPOCH_S) * 1e5)

    @property
    def signing(self) -> bool:
        return self.mav.signing.secret_key is not None

    def send(self, msg: Any) -> None:
        self.mav.send(msg)

    def recv(self, timeout_s: float) -> Any | None:
        """The next good message within ``timeout_s`` seconds, else None (bad packets are skipped)."""
        deadline = time.monotonic() + max(0.0, timeout_s)
        while True:
            while self._pending:
                msg = self._pending.popleft()
                if msg.get_type() == "BAD_DATA":
                    if "signature" in str(getattr(msg, "reason", "")).lower():
                        self.bad_signature_count += 1
                    continue
                header = getattr(msg, "_header", None)
                if header is not None and getattr(header, "incompat_flags", 0) & 1:
                    self.signed_count += 1
                return msg
            left = deadline - time.monotonic()
            data = self.transport.read(max(0.0, left))
            if data:
                msgs = self.mav.parse_buffer(data)
                if msgs:
                    self._pending.extend(msgs)
                continue
            if time.monotonic() >= deadline:
                return None

    def close(self) -> None:
        self.transport.close()


def signature_timestamp(msg: Any) -> int | None:
    """The signing timestamp (10 µs units since 2015) of a signed message, else None."""
    if not msg.get_signed():
        return None
    buf = msg.get_msgbuf()
    tlow, thigh = struct.unpack("<IH", bytes(buf[-12:-6]))
    return tlow + (thigh << 32)


@dataclass(frozen=True)
class SigningSession:
    """The signing stream that answered the TIMESYNC challenge: only its later frames count."""

    link_id: int
    system_id: int
    component_id: int
    since_timestamp: int      # the answer's signing timestamp, in 10 µs units since 2015-01-01

    def admits(self, msg: Any) -> bool:
        stamp = signature_timestamp(msg)
        return (stamp is not None and stamp > self.since_timestamp and msg.get_link_id() == self.link_id
                and msg.get_srcSystem() == self.system_id and msg.get_srcComponent() == self.component_id)


class VehicleLink:
    """The ground station's link to one autopilot: target selection, GCS heartbeat, foreign-system filter.

    ``recv`` returns only messages from (``target_system``, ``target_component``) and, once a signed
    ``session`` is proved (see the module docstring), only frames of that session; ``foreign_count`` counts
    messages from others, ``outside_session_count`` signed frames of the target outside the session,
    ``undecoded_count`` frames pymavlink could not decode (UNKNOWN_<id>, BAD_DATA): those are not counted as
    foreign, since an undecoded frame reads as from system 0/0 whoever sent it -- observed in ArduPlane 4.6.2
    SITL, whose ArduPilot-dialect messages (ids 152, 163, 164, 168, 178, 193, 11020, 11030) the common dialect
    parses as UNKNOWN.
    ``is_ardupilot`` tells the verifier that seq 0 reads back as home.
    """

    def __init__(self, conn: MavConnection, target_system: int, target_component: int, autopilot: int,
                 log: Callable[[str], None] | None = None) -> None:
        self.conn = conn
        self.mav = conn.mav
        self.target_system = target_system
        self.target_component = target_component
        self.autopilot = autopilot
        self.log = log or (lambda _m: None)
        self.foreign_count = 0
        self.outside_session_count = 0
        self.undecoded_count = 0
        self.session: SigningSession | None = None
        self._last_hb = 0.0

    @property
    def is_ardupilot(self) -> bool:
        return self.autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA

    def send(self, msg: Any) -> None:
        self._heartbeat()
        self.conn.send(msg)

    def _heartbeat(self) -> None:
        now = time.monotonic()
        if now - self._last_hb >= 1.0:
            self._last_hb = now
            self.conn.send(self.mav.heartbeat_encode(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0))

    def recv(self, timeout_s: float) -> Any | None:
        """The next message from the target (and its signed session, once proved) within ``timeout_s``."""
        deadline = time.monotonic() + max(0.0, timeout_s)
        while True:
            self._heartbeat()
            left = deadline - time.monotonic()
            msg = self.conn.recv(min(max(0.0, left), 0.5))
            if msg is not None:
                if msg.get_type().startswith(("UNKNOWN", "BAD_DATA")):
                    self.undecoded_count += 1   # not from another system: its source is not known
                elif msg.get_srcSystem() != self.target_system or msg.get_srcComponent() != self.target_component:
                    self.foreign_count += 1
                elif self.session is not None and not self.session.admits(msg):
                    self.outside_session_count += 1
                else:
                    return msg
                continue
            if time.monotonic() >= deadline:
                return None

    def silence_hint(self) -> str:
        """Why the vehicle might be ignoring us, for timeout messages ('' if nothing is known)."""
        if self.conn.signed_count and not self.conn.signing:
            return " (the vehicle signs its messages and may be ignoring our unsigned ones: pass --signing-key)"
        if self.outside_session_count:
            return (f" ({self.outside_session_count} signed frames from outside the proved signing session were "
                    f"ignored: a replay or a restarted stream?)")
        if self.conn.bad_signature_count:
            return f" ({self.conn.bad_signature_count} packets failed signature checks: wrong --signing-key?)"
        return ""

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> "VehicleLink":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _timesync_answer(link: VehicleLink, timeout_s: float, resend_s: float, signed: bool) -> Any | None:
    """Send TIMESYNC(tc1=0, random ts1) every ``resend_s`` and return the target's answer echoing ts1
    (signed, if ``signed``) within ``timeout_s``, else None.  ArduPilot answers every request
    (``GCS_MAVLINK::handle_timesync``, GCS_Common.cpp); a recording cannot, since ts1 is new."""
    nonce = secrets.randbits(62) + 1          # tc1 = 0 marks a request; ts1 is ours to choose
    request = link.mav.timesync_encode(0, nonce)
    deadline = time.monotonic() + timeout_s
    next_send = 0.0
    while (now := time.monotonic()) < deadline:
        if now >= next_send:
            link.send(request)
            next_send = now + resend_s
        msg = link.recv(min(deadline, next_send) - now)
        if (msg is not None and msg.get_type() == "TIMESYNC" and msg.tc1 != 0 and msg.ts1 == nonce
                and (msg.get_signed() or not signed)):
            return msg
    return None


def prove_signing_session(link: VehicleLink, timeout_s: float, resend_s: float = 1.0) -> SigningSession:
    """Challenge the target with a signed TIMESYNC (random ts1) and bind ``link`` to the stream that answers.

    Raises LinkError when no signed answer echoing ts1 arrives within ``timeout_s`` (resent every
    ``resend_s``): whatever else the peer sends may be a recording.
    """
    msg = _timesync_answer(link, timeout_s, resend_s, signed=True)
    if msg is None:
        raise LinkError(f"{link.conn.transport.description}: system {link.target_system} did not answer the "
                        f"signed TIMESYNC challenge within {timeout_s:g} s, so nothing it sends can be proved to "
                        f"come from a peer holding the key now (a replayed recording, or an autopilot that does "
                        f"not answer TIMESYNC); no mission or parameter was sent")
    stamp = signature_timestamp(msg)
    assert stamp is not None
    link.session = SigningSession(msg.get_link_id(), msg.get_srcSystem(), msg.get_srcComponent(), stamp)
    return link.session


def check_unsigned_is_heard(link: VehicleLink, timeout_s: float, resend_s: float = 1.0) -> None:
    """The vehicle signs but we have no key: does it still answer us?  ArduPilot accepts unsigned messages
    on channel 0 (``accept_unsigned_callback``, GCS_Signing.cpp: USB on a board, tcp:5760 in SITL) and on no
    other.  If its TIMESYNC answer does not come, fail now rather than after every protocol retry."""
    if _timesync_answer(link, timeout_s, resend_s, signed=False) is None:
        raise LinkError(f"{link.conn.transport.description}: system {link.target_system} signs its messages "
                        f"(MAVLink 2 signing) and did not answer our unsigned TIMESYNC within {timeout_s:g} s: it "
                        f"ignores unsigned messages; pass --signing-key")


def wait_for_autopilot(conn: MavConnection, timeout_s: float, target_system: int | None = None,
                       log: Callable[[str], None] | None = None,
                       target_component: int | None = None) -> VehicleLink:
    """Wait for an autopilot HEARTBEAT (from ``target_system``/``target_component`` if given) and return
    its ``VehicleLink``.

    Raises LinkError naming what was heard instead (other systems or components, badly signed packets,
    signed traffic without a key) when no suitable heartbeat arrives within ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    seen: dict[int, set[int]] = {}
    last_hb = 0.0
    while True:
        now = time.monotonic()
        if now - last_hb >= 1.0:  # our heartbeat lets udpin-style vehicles (and MAVSDK) learn our address
            last_hb = now
            conn.send(conn.mav.heartbeat_encode(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0))
        left = deadline - time.monotonic()
        if left <= 0:
            break
        msg = conn.recv(min(left, 0.25))
        if msg is None or msg.get_type() != "HEARTBEAT":
            continue
        if msg.autopilot == MAV_AUTOPILOT_INVALID or msg.type == MAV_TYPE_GCS:
            continue  # another ground station, a camera, ...
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        seen.setdefault(sysid, set()).add(compid)
        if (target_system is None or sysid == target_system) and (target_component is None
                                                                  or compid == target_component):
            link = VehicleLink(conn, sysid, compid, msg.autopilot, log)
            link._last_hb = last_hb
            return link
    where = conn.transport.description
    if conn.bad_signature_count:
        raise LinkError(f"{where}: {conn.bad_signature_count} packets arrived unsigned or with signatures that do "
                        f"not match --signing-key (wrong key?); no autopilot heartbeat accepted in {timeout_s:g} s")
    if seen:
        if target_component is None:
            others = ", ".join(str(s) for s in sorted(seen))
            raise LinkError(f"{where}: no heartbeat from system {target_system} in {timeout_s:g} s "
                            f"(heard autopilot system(s) {others}; choose one with --target-system)")
        heard = ", ".join(f"{s}/{c}" for s in sorted(seen) for c in sorted(seen[s]))
        wanted = f"{'any system' if target_system is None else f'system {target_system}'} component {target_component}"
        raise LinkError(f"{where}: no heartbeat from {wanted} in {timeout_s:g} s (heard autopilot "
                        f"system/component {heard}; choose with --target-system and --target-component)")
    if conn.signed_count and not conn.signing:
        raise LinkError(f"{where}: the vehicle signs its messages but no --signing-key was given; "
                        f"no autopilot heartbeat accepted in {timeout_s:g} s")
    raise LinkError(f"{where}: no autopilot heartbeat in {timeout_s:g} s (is the vehicle on and is this "
                    f"the right connection string?)")


def connect(url: str, *, baud: int | None = None, target_system: int | None = None,
            target_component: int | None = None, signing_key: bytes | None = None,
            heartbeat_timeout_s: float = 5.0, log: Callable[[str], None] | None = None,
            transport: Transport | None = None) -> VehicleLink:
    """Open ``url`` (or use ``transport``), wait for the autopilot and, with a signing key, prove the
    signing session (``prove_signing_session``, up to ``heartbeat_timeout_s``); without one, a vehicle that
    signs must still answer an unsigned TIMESYNC (``check_unsigned_is_heard``): the one call the CLI makes."""
    if not heartbeat_timeout_s > 0:
        raise InputError(f"--heartbeat-timeout-s must be > 0, got {heartbeat_timeout_s}")
    tr = transport if transport is not None else open_transport(url, baud)
    conn = MavConnection(tr, GCS_SYSTEM_ID, GCS_COMPONENT_ID, signing_key,
                         link_id=os.getpid() & 0xFF)
    try:
        link = wait_for_autopilot(conn, heartbeat_timeout_s, target_system, log, target_component)
        if signing_key is not None:
            prove_signing_session(link, heartbeat_timeout_s)
        elif conn.signed_count:
            check_unsigned_is_heard(link, min(heartbeat_timeout_s, 3.0))
        return link
    except BaseException:
        conn.close()
        raise
