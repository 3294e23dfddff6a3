"""A seeded UDP fault proxy on 127.0.0.1 that drops, duplicates and reorders datagrams (netem-free).

    ground station --udpout:127.0.0.1:<proxy.port>--> proxy --> vehicle (a UDP listener)

Each direction has its own ``random.Random`` seeded from ``seed``, so a run's fault pattern depends only
on the seed and the order of the packets.  A reordered datagram is held back and released after the next
one in the same direction (or after ``hold_s`` if none follows).  MAVLink over UDP sends one packet per
datagram, so a dropped datagram is a lost message.

It uses plain UDP sockets, not pymavlink's connections, because it must see and act on each raw datagram
in both directions (drop, duplicate, hold back); it never parses MAVLink.
"""

from __future__ import annotations

import random
import select
import socket
import threading
import time
from dataclasses import dataclass, field


@dataclass
class DirectionStats:
    """Counts for one direction ('up' = ground to vehicle, 'down' = vehicle to ground)."""

    packets: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0


@dataclass
class _Direction:
    rng: random.Random
    drop: float
    stats: DirectionStats = field(default_factory=DirectionStats)
    held: tuple[bytes, float] | None = None


class FaultProxy:
    """Forward UDP between a ground station and ``vehicle_port`` with seeded faults; ``url`` for the GCS."""

    def __init__(self, vehicle_port: int, *, seed: int = 0, drop_up: float = 0.0, drop_down: float = 0.0,
                 duplicate: float = 0.0, reorder: float = 0.0, hold_s: float = 0.02,
                 host: str = "127.0.0.1") -> None:
        for name, p in (("drop_up", drop_up), ("drop_down", drop_down), ("duplicate", duplicate),
                        ("reorder", reorder)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {p}")
        self.vehicle = (host, vehicle_port)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind((host, 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind((host, 0))
        self.port = int(self.front.getsockname()[1])
        self.url = f"udpout:{host}:{self.port}"
        self.duplicate, self.reorder, self.hold_s = duplicate, reorder, hold_s
        self.up = _Direction(random.Random(f"{seed}-up"), drop_up)
        self.down = _Direction(random.Random(f"{seed}-down"), drop_down)
        self.gcs: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> "FaultProxy":
        self._thread = threading.Thread(target=self._run, name="fault-proxy", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self.front.close()
        self.back.close()

    def __enter__(self) -> "FaultProxy":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _emit(self, d: _Direction, data: bytes) -> None:
        if d is self.up:
            self.back.sendto(data, self.vehicle)
        elif self.gcs is not None:
            self.front.sendto(data, self.gcs)

    def _forward(self, d: _Direction, data: bytes) -> None:
        d.stats.packets += 1
        if d.rng.random() < d.drop:
            d.stats.dropped += 1
            return
        copies = 1
        if d.rng.random() < self.duplicate:
            copies = 2
            d.stats.duplicated += 1
        if d.held is None and d.rng.random() < self.reorder:
            d.stats.reordered += 1
            d.held = (data, time.monotonic() + self.hold_s)
            return
        for _ in range(copies):
            self._emit(d, data)
        if d.held is not None:
            self._emit(d, d.held[0])
            d.held = None

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self.front, self.back], [], [], 0.005)
            except (OSError, ValueError):
                return
            now = time.monotonic()
            for d in (self.up, self.down):
                if d.held is not None and now >= d.held[1]:
                    self._emit(d, d.held[0])
                    d.held = None
            for sock in ready:
                try:
                    data, addr = sock.recvfrom(65535)
                except OSError:
                    continue
                if sock is self.front:
                    self.gcs = addr
                    self._forward(self.up, data)
                else:
                    self._forward(self.down, data)

    @property
    def stats(self) -> dict[str, DirectionStats]:
        return {"up": self.up.stats, "down": self.down.stats}
