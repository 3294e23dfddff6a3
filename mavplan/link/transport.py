"""Byte transports between mavplan and a vehicle: the seam under the MAVLink mission protocol.

A ``Transport`` moves raw bytes and knows nothing of MAVLink::

    write(data: bytes) -> None        send (one datagram on UDP)
    read(timeout_s: float) -> bytes   whatever arrived within timeout_s, b"" if nothing
    close() -> None

Connection strings are those pymavlink and MAVProxy take (see ``parse_url``):

=====================  ===================================================================
``udp:HOST:PORT``      listen on HOST:PORT (where autopilots and SITL send, e.g. 14550) and
                       answer the address the vehicle last sent from (``udpin:`` is the same)
``udpout:HOST:PORT``   send to HOST:PORT, listen on an ephemeral port for the answers
``tcp:HOST:PORT``      connect to a TCP server (SITL's 5760); ``tcpin:HOST:PORT`` listens
``/dev/ttyUSB0:57600`` a serial device with its baud (or ``serial:/dev/ttyUSB0:57600``; the
                       baud may instead come from ``--baud``)
=====================  ===================================================================

``memory_pair()`` gives two connected in-memory transports for tests (like httpx's MockTransport).
Everything here is the standard library: sockets, ``select`` and ``termios`` (no pyserial).
"""

from __future__ import annotations

import os
import queue
import select
import socket
import time
from dataclasses import dataclass
from typing import Protocol

from mavplan.errors import InputError, LinkError

_UDP_MAX = 65535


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
    return Endpoint("serial", device=device, baud=baud_val)


def open_transport(url: str, baud: int | None = None, connect_timeout_s: float = 5.0) -> Transport:
    """Open the transport a connection string names (LinkError if the OS refuses)."""
    ep = parse_url(url, baud)
    try:
        if ep.kind == "udpin":
            return UdpListenTransport(ep.host, ep.port)
        if ep.kind == "udpout":
            return UdpOutTransport(ep.host, ep.port)
        if ep.kind == "tcp":
            return TcpClientTransport(ep.host, ep.port, connect_timeout_s)
        if ep.kind == "tcpin":
            return TcpServerTransport(ep.host, ep.port)
        return SerialTransport(ep.device, ep.baud)
    except OSError as exc:
        raise LinkError(f"cannot open {ep}: {exc.strerror or exc}") from None


def _wait_readable(fd: int, timeout_s: float) -> bool:
    try:
        r, _, _ = select.select([fd], [], [], max(0.0, timeout_s))
    except (OSError, ValueError):
        return False
    return bool(r)


class UdpListenTransport:
    """``udp:HOST:PORT``: bind there and answer whoever sent last (a vehicle or SITL sending to us)."""

    def __init__(self, host: str, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.peer: tuple[str, int] | None = None
        self.description = f"udp:{host}:{self.sock.getsockname()[1]}"

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    def write(self, data: bytes) -> None:
        if self.peer is not None:  # nobody to answer yet: like pymavlink, the bytes go nowhere
            try:
                self.sock.sendto(data, self.peer)
            except OSError:
                pass

    def read(self, timeout_s: float) -> bytes:
        if not _wait_readable(self.sock.fileno(), timeout_s):
            return b""
        out = bytearray()
        while True:
            try:
                data, addr = self.sock.recvfrom(_UDP_MAX)
            except (BlockingIOError, ConnectionRefusedError):
                break
            except OSError:
                break
            self.peer = addr
            out += data
        return bytes(out)

    def close(self) -> None:
        self.sock.close()


class UdpOutTransport:
    """``udpout:HOST:PORT``: send to a fixed address, receive the answers on an ephemeral port."""

    def __init__(self, host: str, port: int) -> None:
        self.addr = (socket.gethostbyname(host), port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("0.0.0.0" if self.addr[0] != "127.0.0.1" else "127.0.0.1", 0))
        self.sock.setblocking(False)
        self.description = f"udpout:{host}:{port}"

    def write(self, data: bytes) -> None:
        try:
            self.sock.sendto(data, self.addr)
        except OSError:  # e.g. ECONNREFUSED from an earlier ICMP: the vehicle is not there (yet)
            pass

    def read(self, timeout_s: float) -> bytes:
        if not _wait_readable(self.sock.fileno(), timeout_s):
            return b""
        out = bytearray()
        while True:
            try:
                data, _addr = self.sock.recvfrom(_UDP_MAX)
            except (BlockingIOError, ConnectionRefusedError):
                break
            except OSError:
                break
            out += data
        return bytes(out)

    def close(self) -> None:
        self.sock.close()


class _StreamTransport:
    """Shared by TCP and serial: a non-blocking file descriptor carrying a byte stream."""

    description = ""

    def _fd(self) -> int | None:
        raise NotImplementedError

    def _recv(self, fd: int) -> bytes:
        return os.read(fd, _UDP_MAX)

    def _send(self, fd: int, data: bytes) -> int:
        return os.write(fd, data)

    def read(self, timeout_s: float) -> bytes:
        fd = self._fd()
        if fd is None:
            time.sleep(max(0.0, min(timeout_s, 0.01)))
            return b""
        if not _wait_readable(fd, timeout_s):
            return b""
        try:
            data = self._recv(fd)
        except BlockingIOError:
            return b""
        except OSError as exc:
            raise LinkError(f"{self.description}: read failed: {exc.strerror or exc}") from None
        if not data:
            self._eof()
        return data

    def _eof(self) -> None:
        raise LinkError(f"{self.description}: the connection was closed by the other end")

    def write(self, data: bytes) -> None:
        fd = self._fd()
        if fd is None:
            return
        view = memoryview(data)
        deadline = time.monotonic() + 1.0
        while view:
            try:
                n = self._send(fd, bytes(view))
                view = view[n:]
            except BlockingIOError:
                if time.monotonic() > deadline:
                    return  # a stuck link loses bytes, like a radio would; the protocol retries
                select.select([], [fd], [], 0.05)
            except OSError as exc:
                raise LinkError(f"{self.description}: write failed: {exc.strerror or exc}") from None


class TcpClientTransport(_StreamTransport):
    """``tcp:HOST:PORT``: a TCP client (ArduPilot SITL serves MAVLink on tcp:127.0.0.1:5760)."""

    def __init__(self, host: str, port: int, connect_timeout_s: float = 5.0) -> None:
        self.description = f"tcp:{host}:{port}"
        self.sock = socket.create_connection((host, port), timeout=connect_timeout_s)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.setblocking(False)

    def _fd(self) -> int | None:
        return self.sock.fileno()

    def _recv(self, fd: int) -> bytes:
        return self.sock.recv(_UDP_MAX)

    def _send(self, fd: int, data: bytes) -> int:
        return self.sock.send(data)

    def close(self) -> None:
        self.sock.close()


class TcpServerTransport(_StreamTransport):
    """``tcpin:HOST:PORT``: accept one TCP client at a time (the fake vehicle's side of ``tcp:``)."""

    def __init__(self, host: str, port: int) -> None:
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.bind((host, port))
        self.listener.listen(1)
        self.listener.setblocking(False)
        self.conn: socket.socket | None = None
        self.description = f"tcpin:{host}:{self.port}"

    @property
    def port(self) -> int:
        return int(self.listener.getsockname()[1])

    def _fd(self) -> int | None:
        if self.conn is None:
            try:
                self.conn, _ = self.listener.accept()
                self.conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self.conn.setblocking(False)
            except (BlockingIOError, OSError):
                return None
        return self.conn.fileno()

    def _recv(self, fd: int) -> bytes:
        assert self.conn is not None
        return self.conn.recv(_UDP_MAX)

    def _send(self, fd: int, data: bytes) -> int:
        assert self.conn is not None
        return self.conn.send(data)

    def _eof(self) -> None:  # the client left: wait for the next one
        if self.conn is not None:
            self.conn.close()
        self.conn = None

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
        self.listener.close()


class SerialTransport(_StreamTransport):
    """A serial device (``/dev/ttyUSB0:57600``) in raw 8N1 mode at the given baud, via termios."""

    def __init__(self, device: str, baud: int) -> None:
        import termios
        import tty

        self.description = f"{device}:{baud}"
        speed = getattr(termios, f"B{baud}", None)
        if speed is None:
            raise InputError(f"connection {device}:{baud}: {baud} is not a baud rate this system supports")
        self.fd = os.open(device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            tty.setraw(self.fd)
            attrs = termios.tcgetattr(self.fd)
            attrs[4] = attrs[5] = speed  # ispeed, ospeed
            attrs[2] = (attrs[2] | termios.CLOCAL | termios.CREAD) & ~termios.CRTSCTS
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        except termios.error as exc:
            os.close(self.fd)
            raise LinkError(f"cannot configure serial device {device}: {exc}") from None

    def _fd(self) -> int | None:
        return self.fd

    def close(self) -> None:
        try:
            os.close(self.fd)
        except OSError:
            pass


class FdTransport(_StreamTransport):
    """An already open byte-stream file descriptor (e.g. the master side of a pty in tests)."""

    def __init__(self, fd: int, description: str = "fd") -> None:
        self.fd, self.description = fd, description
        os.set_blocking(fd, False)

    def _fd(self) -> int | None:
        return self.fd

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


__all__ = ["Transport", "Endpoint", "parse_url", "open_transport", "UdpListenTransport", "UdpOutTransport",
           "TcpClientTransport", "TcpServerTransport", "SerialTransport", "FdTransport", "MemoryTransport", "memory_pair",
           "free_port"]
