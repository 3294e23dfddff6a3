"""MAVLink over a ``Transport``: packing, parsing, signing, and the ground station's view of one vehicle.

``MavConnection`` is symmetric (the fake vehicle uses it too): it packs messages with pymavlink's MAVLink 2
``common`` dialect, parses what arrives, and, given a 32-byte key, signs everything it sends and drops
everything whose signature does not verify.  ``VehicleLink`` is the ground station side: it waits for an
autopilot's HEARTBEAT, fixes the target system/component, sends its own 1 Hz GCS heartbeat, and hands the
mission protocol only messages from that target (everything from other systems is counted and ignored).

The signing key is never printed, logged or put in an error message.
"""

from __future__ import annotations

import os
import time
from collections import deque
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


class VehicleLink:
    """The ground station's link to one autopilot: target selection, GCS heartbeat, foreign-system filter.

    ``recv`` returns only messages from (``target_system``, ``target_component``); ``foreign_count``
    counts what was ignored.  ``is_ardupilot`` tells the verifier that seq 0 reads back as home.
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
        """The next message from the target within ``timeout_s``, else None."""
        deadline = time.monotonic() + max(0.0, timeout_s)
        while True:
            self._heartbeat()
            left = deadline - time.monotonic()
            msg = self.conn.recv(min(max(0.0, left), 0.5))
            if msg is not None:
                if msg.get_srcSystem() == self.target_system and msg.get_srcComponent() == self.target_component:
                    return msg
                self.foreign_count += 1
                continue
            if time.monotonic() >= deadline:
                return None

    def silence_hint(self) -> str:
        """Why the vehicle might be ignoring us, for timeout messages ('' if nothing is known)."""
        if self.conn.signed_count and not self.conn.signing:
            return " (the vehicle signs its messages and may be ignoring our unsigned ones: pass --signing-key)"
        if self.conn.bad_signature_count:
            return f" ({self.conn.bad_signature_count} packets failed signature checks: wrong --signing-key?)"
        return ""

    def close(self) -> None:
        self.conn.close()


def wait_for_autopilot(conn: MavConnection, timeout_s: float, target_system: int | None = None,
                       log: Callable[[str], None] | None = None) -> VehicleLink:
    """Wait for an autopilot HEARTBEAT (from ``target_system`` if given) and return its ``VehicleLink``.

    Raises LinkError naming what was heard instead (other systems, badly signed packets, signed traffic
    without a key) when no suitable heartbeat arrives within ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    seen: dict[int, int] = {}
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
        seen[sysid] = compid
        if target_system is None or sysid == target_system:
            link = VehicleLink(conn, sysid, compid, msg.autopilot, log)
            link._last_hb = last_hb
            return link
    where = conn.transport.description
    if conn.bad_signature_count:
        raise LinkError(f"{where}: {conn.bad_signature_count} packets arrived unsigned or with signatures that do "
                        f"not match --signing-key (wrong key?); no autopilot heartbeat accepted in {timeout_s:g} s")
    if seen:
        others = ", ".join(str(s) for s in sorted(seen))
        raise LinkError(f"{where}: no heartbeat from system {target_system} in {timeout_s:g} s "
                        f"(heard autopilot system(s) {others}; choose one with --target-system)")
    if conn.signed_count and not conn.signing:
        raise LinkError(f"{where}: the vehicle signs its messages but no --signing-key was given; "
                        f"no autopilot heartbeat accepted in {timeout_s:g} s")
    raise LinkError(f"{where}: no autopilot heartbeat in {timeout_s:g} s (is the vehicle on and is this "
                    f"the right connection string?)")


def connect(url: str, *, baud: int | None = None, target_system: int | None = None,
            signing_key: bytes | None = None, heartbeat_timeout_s: float = 5.0,
            log: Callable[[str], None] | None = None, transport: Transport | None = None) -> VehicleLink:
    """Open ``url`` (or use ``transport``) and wait for the autopilot: the one call the CLI makes."""
    if not heartbeat_timeout_s > 0:
        raise InputError(f"--heartbeat-timeout-s must be > 0, got {heartbeat_timeout_s}")
    tr = transport if transport is not None else open_transport(url, baud)
    conn = MavConnection(tr, GCS_SYSTEM_ID, GCS_COMPONENT_ID, signing_key,
                         link_id=os.getpid() & 0xFF)
    try:
        return wait_for_autopilot(conn, heartbeat_timeout_s, target_system, log)
    except BaseException:
        conn.close()
        raise
