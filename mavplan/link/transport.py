"""Byte transports between mavplan and a vehicle: the seam under the MAVLink mission protocol.

A ``Transport`` moves raw bytes and knows nothing of MAVLink::

    write(data: bytes) -> None        send (one datagram on UDP)
    read(timeout_s: float) -> bytes   whatever arrived within timeout_s, b"" if nothing
    close() -> None

Real links are pymavlink's own connections: ``open_transport`` checks the string (``parse_url``: a bad
one is an InputError naming it), opens it with ``mavutil.mavlink_connection`` and wraps the resulting
mavfile in ``MavutilTransport``, which only moves bytes (mavplan's ``connection`` module packs, parses
and signs them).  What each string opens, and what pymavlink does with it:

=====================  ===================================================================
``udp:HOST:PORT``      listen on HOST:PORT (where autopilots and SITL send, e.g. 14550);
                       ``udpin:`` is the same.  pymavlink answers every address it has heard
                       from in the last ``UDP_PEER_TIMEOUT_S`` seconds (always at least the
                       latest one); nothing is sent before a vehicle has been heard
``udpout:HOST:PORT``   send to HOST:PORT, receive the answers on an ephemeral port
``tcp:HOST:PORT``      connect to a TCP server (SITL's 5760): one attempt, bounded by
                       ``connect_timeout_s``; ``tcpin:HOST:PORT`` accepts one client
``/dev/ttyUSB0:57600`` a serial device with its baud, through pyserial (or
                       ``serial:/dev/ttyUSB0:57600``; the baud may instead come from ``--baud``)
=====================  ===================================================================

Opening never hangs (it runs with a deadline) and an OS refusal is a one-line LinkError; a TCP peer
closing the connection is a LinkError on the next read or write.  pymavlink sets the environment
variables MAVLINK20 and MAVLINK_DIALECT when it is first imported; ``_mavutil`` sets them to MAVLink 2
``common`` (what ``connection`` packs with) just for that import and puts the caller's values back.

``memory_pair()`` gives two connected in-memory transports for tests (like httpx's MockTransport), and
``FdTransport`` wraps an open byte-stream descriptor (the master side of a pty in the serial test).
"""

from __future__ import annotations

import os
import queue
import select
import socket
import threading
from dataclasses import dataclass
from typing import Any, Protocol

from mavplan.errors import InputError, LinkError

UDP_PEER_TIMEOUT_S = 5.0   # pymavlink's udp_timeout for udpin: peers silent this long are no longer answered
_READ_MAX = 65535


class Transport(Protocol):
    """Raw bytes to and from one peer (see the module docstring)."""

    description: str

    def write(self, data: bytes) -> None: ...

    def read(self, timeout_s: float) -> bytes: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class Endpoint:
    """A parsed connection string: ``kind`` is udpin, udpout, tcp, tcpin or serial."""

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"{self.device}:{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


_KINDS = {"udp": "udpin", "udpin": "udpin", "udpout": "udpout", "tcp": "tcp", "tcpin": "tcpin"}
_HELP = "expected udp:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a serial device like /dev/ttyUSB0:57600"


def parse_url(url: str, baud: int | None = None) -> Endpoint:
    """Parse a pymavlink/MAVProxy connection string; raise InputError naming what is wrong."""
    text = url.strip()
    head, sep, rest = text.partition(":")
    if head.lower() in _KINDS and sep:
        host, sep2, port_s = rest.rpartition(":")
        if not sep2 or not host:
            raise InputError(f"connection {url!r}: missing HOST:PORT; {_HELP}")
        try:
            port = int(port_s)
        except ValueError:
            raise InputError(f"connection {url!r}: port {port_s!r} is not a number") from None
        if not 0 <= port <= 65535 or (port == 0 and _KINDS[head.lower()] in ("udpout", "tcp")):
            raise InputError(f"connection {url!r}: port {port} is out of range 1..65535")
        return Endpoint(_KINDS[head.lower()], host=host, port=port)
    if head.lower() == "serial" and sep:
        text = rest
    elif not (text.startswith("/") or text.upper().startswith("COM")):
        raise InputError(f"connection {url!r}: unknown kind; {_HELP}")
    device, sep, baud_s = text.rpartition(":")
    if sep and baud_s.isdigit():
        baud_val = int(baud_s)
    else:
        device, baud_val = text, (baud or 57600)
    if not device:
        raise InputError(f"connection {url!r}: missing serial device; {_HELP}")
    if ":" in device:  # mavutil would take DEVICE:X for a UDP address
        raise InputError(f"connection {url!r}: serial device {device!r} contains ':' (the baud must be digits)")
    if baud_val <= 0:
        raise InputError(f"connection {url!r}: baud {baud_val} must be > 0")
    return Endpoint("serial", device=device, baud=baud_val)



def _mavutil() -> Any:
    """pymavlink's ``mavutil``, imported with MAVLink 2 and the ``common`` dialect chosen on purpose.

    mavutil reads MAVLINK20/MAVLINK_DIALECT when first imported (and would default to the large ``all``
    dialect); they are set for that import only and the caller's environment is restored afterwards, so
    child processes (SITL, MAVProxy) do not inherit them.  Only the mavfile's socket/serial handling is used:
    packing, parsing and signing stay in ``mavplan.link.connection``.
    """
    import sys

    if "pymavlink.mavutil" not in sys.modules:
        saved = {k: os.environ.get(k) for k in ("MAVLINK20", "MAVLINK_DIALECT")}
        os.environ["MAVLINK20"], os.environ["MAVLINK_DIALECT"] = "1", "common"
        try:
            from pymavlink import mavutil  # noqa: F401
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    from pymavlink import mavutil

    return mavutil


def _os_reason(exc: BaseException) -> str:
    """The OS's own words for an error (pyserial wraps them in a longer message)."""
    errno_ = getattr(exc, "errno", None)
    if isinstance(errno_, int) and errno_ > 0:
        return os.strerror(errno_)
    return str(getattr(exc, "strerror", None) or exc)


def open_transport(url: str, baud: int | None = None, connect_timeout_s: float = 5.0) -> "MavutilTransport":
    """Open the link a connection string names with ``mavutil.mavlink_connection``.

    InputError for a string that is not a connection; LinkError, naming the string, if the OS refuses or
    nothing answers within ``connect_timeout_s`` seconds.
    """
    ep = parse_url(url, baud)
    if ep.kind == "serial" and os.path.isfile(ep.device):  # mavutil would replay a regular file as a log
        raise InputError(f"connection {url!r}: {ep.device} is a regular file, not a serial device")
    if not connect_timeout_s > 0:
        raise InputError(f"connect timeout must be > 0 s, got {connect_timeout_s}")
    return MavutilTransport(ep, connect_timeout_s)


class MavutilTransport:
    """A pymavlink mavfile (udpin, udpout, tcp, tcpin or serial) seen as a byte ``Transport``.

    ``write`` hands bytes to the mavfile's ``write``; ``read`` waits on the mavfile's file descriptor and
    drains its ``recv``.  ``mavfile`` is the pymavlink object; ``port`` is the bound port of a listening
    kind (udpin, tcpin), e.g. after asking for port 0.
    """

    def __init__(self, endpoint: Endpoint, connect_timeout_s: float = 5.0) -> None:
        self.endpoint = endpoint
        self.description = str(endpoint)
        self._stream = endpoint.kind in ("tcp", "tcpin", "serial")
        self.mavfile = self._open(connect_timeout_s)
        if endpoint.kind == "tcp":
            # mavtcp's own EOF/reset handlers print and (without autoreconnect) carry on reading nothing;
            # mavplan cannot continue a transfer on a dead link, so they raise instead.
            self.mavfile.handle_eof = self._peer_closed
            self.mavfile.handle_disconnect = self._peer_closed

    def _device(self) -> tuple[str, dict[str, Any]]:
        ep = self.endpoint
        if ep.kind == "serial":
            return ep.device, {"baud": ep.baud}
        extra: dict[str, Any] = {"udp_timeout": UDP_PEER_TIMEOUT_S} if ep.kind == "udpin" else {}
        return f"{ep.kind}:{ep.host}:{ep.port}", extra

    def _open(self, timeout_s: float) -> Any:
        """``mavlink_connection`` in a helper thread, so a blocking connect or open cannot hang the caller."""
        mavutil = _mavutil()
        device, extra = self._device()
        if self.endpoint.kind == "udpout":
            try:  # mavutil would resolve the name on every send and drop the error silently
                socket.getaddrinfo(self.endpoint.host, self.endpoint.port, socket.AF_INET, socket.SOCK_DGRAM)
            except OSError as exc:
                raise LinkError(f"cannot open {self.description}: unknown host {self.endpoint.host!r} "
                                f"({_os_reason(exc)})") from None
        box: dict[str, Any] = {}
        lock = threading.Lock()
        done = threading.Event()

        def run() -> None:
            try:
                mf = mavutil.mavlink_connection(device, source_system=255, source_component=190,
                                                retries=0, autoreconnect=False, **extra)
            except BaseException as exc:  # reported to the caller below
                box["error"] = exc
            else:
                with lock:
                    if box.get("abandoned"):
                        mf.close()
                    else:
                        box["mavfile"] = mf
            done.set()

        threading.Thread(target=run, name=f"open {self.description}", daemon=True).start()
        if not done.wait(timeout_s):
            with lock:
                box["abandoned"] = True
                if "mavfile" not in box:
                    raise LinkError(f"cannot open {self.description}: no answer within {timeout_s:g} s")
        exc = box.get("error")
        if exc is None:
            return box["mavfile"]
        if isinstance(exc, ImportError):
            raise LinkError(f"cannot open {self.description}: serial links need pyserial "
                            f"(pip install pyserial): {exc}") from None
        if isinstance(exc, OSError):  # socket errors, pyserial's SerialException
            raise LinkError(f"cannot open {self.description}: {_os_reason(exc)}") from None
        if isinstance(exc, ValueError):
            raise InputError(f"connection {self.description}: {exc}") from None
        raise LinkError(f"cannot open {self.description}: {exc}") from None

    @property
    def port(self) -> int:
        sock = getattr(self.mavfile, "listen", None) or self.mavfile.port  # tcpin listens, udpin binds
        return int(sock.getsockname()[1])

    def _peer_closed(self) -> None:
        raise LinkError(f"{self.description}: the connection was closed by the other end")

    def write(self, data: bytes) -> None:
        try:
            result = self.mavfile.write(bytes(data))
        except OSError as exc:
            raise LinkError(f"{self.description}: write failed: {_os_reason(exc)}") from None
        if result == -1:  # mavserial's way of saying the device is gone
            raise LinkError(f"{self.description}: write failed: the device is gone")

    def read(self, timeout_s: float) -> bytes:
        fd = self.mavfile.fd
        if fd is None or not _wait_readable(fd, timeout_s):
            return b""
        out = bytearray()
        while True:  # drain: one datagram per recv on UDP, up to _READ_MAX bytes on a stream
            try:
                data = self.mavfile.recv(_READ_MAX)
            except LinkError:
                raise
            except OSError as exc:
                raise LinkError(f"{self.description}: read failed: {_os_reason(exc)}") from None
            if not data:  # mavutil returns "" or b"" when nothing is waiting
                break
            out += data if isinstance(data, bytes) else bytes(data, "latin-1")
            if self._stream and len(data) < _READ_MAX:
                break
        if not out and self.endpoint.kind == "tcpin" and self.mavfile.fd == fd and fd != self.mavfile.listen.fileno():
            # readable, yet nothing to read: the client left (mavtcpin does not notice).  Go back to listening,
            # as SITL's TCP port does, so the next client is accepted; this one's transfer has ended.
            self._drop_tcp_client()
            self._peer_closed()
        return bytes(out)

    def _drop_tcp_client(self) -> None:
        mf = self.mavfile
        try:
            mf.port.close()
        except (OSError, AttributeError):
            pass
        mf.port, mf.fd = None, mf.listen.fileno()

    def close(self) -> None:
        try:
            self.mavfile.close()
        except (OSError, AttributeError):  # already closed (mavtcp drops its socket after an error)
            pass


def _wait_readable(fd: int, timeout_s: float) -> bool:
    try:
        r, _, _ = select.select([fd], [], [], max(0.0, timeout_s))
    except (OSError, ValueError):
        return False
    return bool(r)


class FdTransport:
    """An already open byte-stream file descriptor (e.g. the master side of a pty in tests)."""

    def __init__(self, fd: int, description: str = "fd") -> None:
        self.fd, self.description = fd, description
        os.set_blocking(fd, False)

    def write(self, data: bytes) -> None:
        view = memoryview(bytes(data))
        while view:
            try:
                view = view[os.write(self.fd, view):]
            except BlockingIOError:
                if not select.select([], [self.fd], [], 1.0)[1]:
                    return  # a stuck link loses bytes, like a radio would; the protocol retries
            except OSError as exc:
                raise LinkError(f"{self.description}: write failed: {exc.strerror or exc}") from None

    def read(self, timeout_s: float) -> bytes:
        if not _wait_readable(self.fd, timeout_s):
            return b""
        try:
            data = os.read(self.fd, _READ_MAX)
        except BlockingIOError:
            return b""
        except OSError as exc:
            raise LinkError(f"{self.description}: read failed: {exc.strerror or exc}") from None
        if not data:
            raise LinkError(f"{self.description}: the other end closed")
        return data

    def close(self) -> None:
        try:
            os.close(self.fd)
        except OSError:
            pass


class MemoryTransport:
    """One end of an in-memory link (see ``memory_pair``); bytes written arrive at the other end."""

    def __init__(self, inbox: queue.Queue[bytes], outbox: queue.Queue[bytes], description: str) -> None:
        self.inbox, self.outbox, self.description = inbox, outbox, description
        self.closed = False

    def write(self, data: bytes) -> None:
        if not self.closed:
            self.outbox.put(bytes(data))

    def read(self, timeout_s: float) -> bytes:
        try:
            out = bytearray(self.inbox.get(timeout=max(0.0, timeout_s)) if timeout_s > 0 else self.inbox.get_nowait())
        except queue.Empty:
            return b""
        while True:
            try:
                out += self.inbox.get_nowait()
            except queue.Empty:
                return bytes(out)

    def close(self) -> None:
        self.closed = True


def memory_pair() -> tuple[MemoryTransport, MemoryTransport]:
    """Two connected in-memory transports: (ground side, vehicle side)."""
    a: queue.Queue[bytes] = queue.Queue()
    b: queue.Queue[bytes] = queue.Queue()
    return MemoryTransport(a, b, "memory:gcs"), MemoryTransport(b, a, "memory:vehicle")


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port on 127.0.0.1 that was free a moment ago (for tests that must name a port up front)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


__all__ = ["Transport", "Endpoint", "parse_url", "open_transport", "MavutilTransport", "FdTransport",
           "MemoryTransport", "memory_pair", "free_port", "UDP_PEER_TIMEOUT_S"]
