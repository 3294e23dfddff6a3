"""An ArduPilot-like fake vehicle for tests and benchmarks, written from ArduPilot's sources.

Behaviour written from ArduPilot's ``libraries/GCS_MAVLink/MissionItemProtocol.cpp``,
``MissionItemProtocol_Waypoints.cpp``, ``MissionItemProtocol_Fence.cpp``, ``GCS_Common.cpp``
(``GCS_MAVLINK::handle_mission_item``) and ``libraries/AP_Mission/AP_Mission.cpp`` (not copied):

* it requests items with the legacy MISSION_REQUEST (``legacy_request``), re-requests the expected item
  every ``request_interval_s`` (1 s) and cancels with OPERATION_CANCELLED after ``cancel_after_s`` (8 s)
  without an in-sequence item;
* an item out of sequence gets a MISSION_ACK INVALID_SEQUENCE and is dropped;
* MISSION_COUNT truncates the stored mission to the new count and items are written in place as they
  arrive, so an interrupted upload leaves a mixed old/new mission (the fence is committed only when
  complete, as ArduPilot's fence protocol does);
* seq 0 is home: whatever is uploaded there, it reads back as the vehicle's home (frame GLOBAL, AMSL);
* every item is stored and read back through ``mavplan.link.ardupilot_storage`` (AP_Mission's rules: which
  params each command keeps and as what type, no frame and no x/y/z for commands without a position,
  altitude in whole centimetres, frames 3/0/10); an item those rules refuse is NACKed with their result
  and ends the transfer, as ``MissionItemProtocol::handle_mission_item`` does;
* an item that arrives when no transfer is open is answered with MAV_MISSION_ERROR
  (``GCS_MAVLINK::handle_mission_item``: ``if (!prot->receiving)``) — e.g. an item re-sent after the
  final ACK was lost; a legacy MISSION_ITEM is converted to INT first (degrees × 1e7f, truncated);
* a request beyond the list (other than seq 0) gets MISSION_COUNT, then MAV_MISSION_ERROR
  (``MissionItemProtocol_Waypoints::get_item``); a legacy MISSION_REQUEST is answered with MISSION_ITEM
  (degE7 × 1e-7f as float32);
* downloads are refused (DENIED) while an upload is in progress; unknown PARAM_SET names get no answer.

Faults (``FakeVehicleConfig``): NACK ``nack_result`` at item ``nack_at_seq`` (-1: at MISSION_COUNT), lose
the first ``lose_final_acks`` final MISSION_ACKs, go silent after some items, reboot mid-upload, also emit
traffic from a foreign system id, require MAVLink 2 signing.  ``request_interval_s=0.02`` gives the fast
re-requesting vehicle of the benchmark.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mavplan.mission.items import (CMD_NAV_WAYPOINT, FRAME_GLOBAL, MISSION_TYPE_FENCE,
                           MISSION_TYPE_MISSION, MissionItem)
from mavplan.link.connection import MavConnection
from mavplan.link import ardupilot_storage as aps
from mavplan.link.testing.fake_store import item_int as _item_int, stored as _stored
from mavplan.link.testing.fake_params import TimesyncAndParamList
from mavplan.link.testing.sample import sample_mission  # noqa: F401  (re-exported for tests and benchmarks)
from mavplan.link.transport import Transport, open_transport

ACCEPTED, ERROR, NO_SPACE, INVALID_SEQUENCE, DENIED, CANCELLED = 0, 1, 4, 13, 14, 15


@dataclass(frozen=True)
class FakeVehicleConfig:
    """How the fake behaves; the defaults are ArduPlane's timing and a clean link."""

    system_id: int = 1
    component_id: int = 1
    autopilot: int = 3                    # MAV_AUTOPILOT_ARDUPILOTMEGA
    vehicle_type: int = 1                 # MAV_TYPE_FIXED_WING
    home_lat_e7: int = -353632610         # ArduPilot SITL's default home (CMAC)
    home_lon_e7: int = 1491652300
    home_alt_m: float = 584.0
    heartbeat_interval_s: float = 1.0
    request_interval_s: float = 1.0
    cancel_after_s: float = 8.0
    legacy_request: bool = True
    max_items: int = 724
    storage_ready_after_s: float = 0.0   # NO_SPACE to every count until then (ArduPlane 4.6.2 SITL just booted)
    nack_result: int | None = None
    nack_at_seq: int = 0
    nack_mission_type: int = MISSION_TYPE_MISSION
    lose_final_acks: int = 0                 # this many final MISSION_ACK ACCEPTED are never sent
    silent_after_items: int | None = None   # stop answering anything (heartbeats too) after this many items
    reboot_at_seq: int | None = None         # after writing this item: drop the upload and stay down a while
    reboot_downtime_s: float = 2.0
    foreign_system_id: int | None = None     # also talk as this system: heartbeats and bogus mission traffic
    signing_key: bytes | None = None
    fences: bool = True                      # False: a vehicle without fences (MAV_MISSION_UNSUPPORTED)
    params: dict[str, tuple[float, str]] = field(default_factory=lambda: {
        "WP_RADIUS": (90.0, "int16"), "WP_LOITER_RAD": (60.0, "int16"), "AIRSPEED_CRUISE": (22.0, "float"),
        "AIRSPEED_MIN": (10.0, "int16"), "AIRSPEED_MAX": (30.0, "int16"), "NAVL1_PERIOD": (17.0, "float"),
        "TECS_HDEM_TCONST": (3.0, "float"),
        "TECS_SPDWEIGHT": (1.0, "float"), "TECS_CLMB_MAX": (5.0, "float"), "TECS_SINK_MAX": (5.0, "float"),
        "TECS_PITCH_MAX": (15.0, "int8"), "PTCH_LIM_MAX_DEG": (20.0, "float"),
        "RTL_ALTITUDE": (100.0, "float"),
        "FENCE_ENABLE": (0.0, "int8"), "FENCE_ACTION": (1.0, "int8"),
    })
    """name → (initial value, ArduPilot storage type), ArduPlane 4.6 names and types (no TRIM_ARSPD_CM or
    ALT_HOLD_RTL: observed in ArduPlane 4.6.2 SITL, which has AIRSPEED_CRUISE and RTL_ALTITUDE instead, and
    AIRSPEED_MIN / AIRSPEED_MAX as AP_Int16).  PARAM_SET converts to the type as ArduPilot's
    ``AP_Param::set_float`` does; it does not enforce the documented ranges."""


class FakeVehicle(TimesyncAndParamList):
    """Runs the fake on ``transport`` in a background thread: ``start()``, ``stop()``, or use ``with``.

    ``mission`` (seq 0 = home placeholder) and ``fence`` are the stored lists; ``stored(mission_type)``
    is what a read-back returns (the ground truth for benchmarks).
    """

    def __init__(self, transport: Transport, config: FakeVehicleConfig = FakeVehicleConfig(),
                 mission: tuple[MissionItem, ...] = (), url: str = "") -> None:
        self.transport = transport
        self.cfg = config
        self.url = url
        self.conn = MavConnection(transport, config.system_id, config.component_id, config.signing_key)
        self.mav = self.conn.mav
        self.foreign = (MavConnection(transport, config.foreign_system_id, 1)
                        if config.foreign_system_id is not None else None)
        home = MissionItem(0, CMD_NAV_WAYPOINT, FRAME_GLOBAL, x_lat_e7=config.home_lat_e7,
                           y_lon_e7=config.home_lon_e7, z_alt_m=config.home_alt_m)
        self.home = home
        self.mission: list[MissionItem] = [home] + [_stored(it, i + 1) for i, it in enumerate(mission[1:])]
        self.final_acks_lost = 0
        self.errors_outside_transfer = 0
        self.fence: list[MissionItem] = []
        self.params = {k: v[0] for k, v in config.params.items()}
        self.lock = threading.Lock()
        self.receiving = False
        self.rx_type = MISSION_TYPE_MISSION
        self.rx_count = 0
        self.request_i = 0
        self.rx_peer = (0, 0)
        self.rx_buffer: list[MissionItem] = []
        self.items_received = 0
        self.last_receive = self.last_request = 0.0
        self.down_until = 0.0
        self.silent = False
        self.reboots = 0
        self.cancelled = 0
        self.nacks_sent = 0
        self.uploads_completed = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_hb = 0.0
        self._boot = time.monotonic()
        self.param_queue: list[str] = []   # PARAM_REQUEST_LIST: names still to stream

    # ---- life cycle -------------------------------------------------------------------------------
    @classmethod
    def udp(cls, config: FakeVehicleConfig = FakeVehicleConfig(), mission: tuple[MissionItem, ...] = ()
            ) -> "FakeVehicle":
        """A fake listening on a free UDP port of 127.0.0.1 (pymavlink's ``udpin:``); connect with
        ``self.url`` (udpout:...)."""
        tr = open_transport("udpin:127.0.0.1:0")
        return cls(tr, config, mission, url=f"udpout:127.0.0.1:{tr.port}")

    @classmethod
    def tcp(cls, config: FakeVehicleConfig = FakeVehicleConfig(), mission: tuple[MissionItem, ...] = ()
            ) -> "FakeVehicle":
        """A fake TCP server on a free port of 127.0.0.1 (pymavlink's ``tcpin:``, like SITL's 5760);
        ``self.url`` is tcp:..."""
        tr = open_transport("tcpin:127.0.0.1:0")
        return cls(tr, config, mission, url=f"tcp:127.0.0.1:{tr.port}")

    def start(self) -> "FakeVehicle":
        self._thread = threading.Thread(target=self._run, name="fake-vehicle", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self.transport.close()

    def __enter__(self) -> "FakeVehicle":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stored(self, mission_type: int = MISSION_TYPE_MISSION) -> tuple[MissionItem, ...]:
        """What a read-back returns now (seq 0 of the mission is home)."""
        with self.lock:
            return tuple(self.mission if mission_type == MISSION_TYPE_MISSION else self.fence)

    # ---- main loop ---------------------------------------------------------------------------------
    def _run(self) -> None:
        while not self._stop.is_set():
            now = time.monotonic()
            wait = 0.005 if self.param_queue else 0.05
            if self.receiving:
                wait = min(wait, max(0.0, self.last_request + self.cfg.request_interval_s - now))
            try:
                msg = self.conn.recv(wait)
            except Exception:  # a closed transport at shutdown, a TCP client leaving
                if self._stop.is_set():
                    return
                time.sleep(0.01)
                continue
            now = time.monotonic()
            if self.silent or now < self.down_until:
                continue
            if now - self._last_hb >= self.cfg.heartbeat_interval_s:
                self._last_hb = now
                self._send(self.mav.heartbeat_encode(self.cfg.vehicle_type, self.cfg.autopilot, 0, 0, 4))
                if self.foreign is not None:
                    self.foreign.send(self.foreign.mav.heartbeat_encode(1, 3, 0, 0, 4))
            if msg is not None:
                with self.lock:
                    self._handle(msg)
            with self.lock:
                self._update(time.monotonic())
                self._stream_params()

    def _send(self, msg: Any) -> None:
        self.conn.send(msg)

    def _ack(self, peer: tuple[int, int], result: int, mission_type: int) -> None:
        self._send(self.mav.mission_ack_encode(peer[0], peer[1], result, mission_type))

    def _request(self) -> None:
        peer = self.rx_peer
        if self.cfg.legacy_request:
            self._send(self.mav.mission_request_encode(peer[0], peer[1], self.request_i, self.rx_type))
        else:
            self._send(self.mav.mission_request_int_encode(peer[0], peer[1], self.request_i, self.rx_type))
        self.last_request = time.monotonic()

    def _update(self, now: float) -> None:
        if not self.receiving:
            return
        if now - self.last_receive > self.cfg.cancel_after_s:
            self.receiving = False
            self.cancelled += 1
            self._ack(self.rx_peer, CANCELLED, self.rx_type)
            return
        if now - self.last_request > self.cfg.request_interval_s:
            self._request()

    def _spoof(self, msg: Any) -> None:
        """The foreign system answers too, with traffic that would wreck the transfer if believed."""
        f = self.foreign
        if f is None:
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.get_type()
        if kind in ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_CLEAR_ALL"):
            f.send(f.mav.mission_ack_encode(src[0], src[1], ERROR, getattr(msg, "mission_type", 0)))
            f.send(f.mav.mission_request_int_encode(src[0], src[1], 0, getattr(msg, "mission_type", 0)))
        elif kind == "MISSION_REQUEST_LIST":
            f.send(f.mav.mission_count_encode(src[0], src[1], 3, msg.mission_type))
        elif kind == "MISSION_REQUEST_INT":
            f.send(f.mav.mission_item_int_encode(src[0], src[1], msg.seq, 6, 16, 0, 1, 0, 0, 0, 0,
                                                 123456789, 12345678, 1234.0, msg.mission_type))
        elif kind == "PARAM_SET":
            f.send(f.mav.param_value_encode(msg.param_id.encode() if isinstance(msg.param_id, str)
                                            else msg.param_id, -999.0, 9, 1, 0))

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        target = getattr(msg, "target_system", None)
        if target is not None and target not in (0, self.cfg.system_id):
            return
        self._spoof(msg)
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(getattr(msg, "mission_type", 0) or 0)
        if kind == "MISSION_COUNT":
            self._on_count(msg, peer, mtype)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._on_item(msg, peer, mtype)
        elif kind == "MISSION_REQUEST_LIST":
            if self.receiving:
                self._ack(peer, DENIED, mtype)
                return
            if mtype == MISSION_TYPE_FENCE and not self.cfg.fences:
                self._ack(peer, 3, mtype)   # MAV_MISSION_UNSUPPORTED
                return
            items = self.mission if mtype == MISSION_TYPE_MISSION else self.fence
            self._send(self.mav.mission_count_encode(peer[0], peer[1], len(items), mtype))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._on_request(msg, peer, mtype, legacy=(kind == "MISSION_REQUEST"))
        elif kind == "MISSION_CLEAR_ALL":
            if self.receiving:
                self._ack(peer, ERROR, mtype)
                return
            if mtype == MISSION_TYPE_MISSION:
                self.mission = [self.home]
            else:
                self.fence = []
            self._ack(peer, ACCEPTED, mtype)
        elif kind == "PARAM_SET":
            self._on_param_set(msg)
        elif kind == "PARAM_REQUEST_READ":
            self._on_param_request_read(msg)
        elif kind == "PARAM_REQUEST_LIST":
            self._on_param_request_list()
        elif kind == "TIMESYNC":
            self._on_timesync(msg)

    def _on_count(self, msg: Any, peer: tuple[int, int], mtype: int) -> None:
        if self.receiving and peer != self.rx_peer:
            self._ack(peer, DENIED, mtype)
            return
        count = int(msg.count)
        if self.cfg.nack_result is not None and self.cfg.nack_at_seq < 0 and mtype == self.cfg.nack_mission_type:
            self.nacks_sent += 1
            self._ack(peer, self.cfg.nack_result, mtype)
            return
        if count > self.cfg.max_items or time.monotonic() - self._boot < self.cfg.storage_ready_after_s:
            self._ack(peer, NO_SPACE, mtype)
            return
        self.receiving = False
        if mtype == MISSION_TYPE_MISSION:
            if count == 0:
                self.mission = [self.home]
            else:
                self.mission = self.mission[:count]  # ArduPilot truncates, then writes in place
        if count == 0:
            if mtype != MISSION_TYPE_MISSION:
                self.fence = []
            self._ack(peer, ACCEPTED, mtype)
            return
        self.receiving, self.rx_type, self.rx_count, self.request_i, self.rx_peer = True, mtype, count, 0, peer
        self.rx_buffer = []
        self.last_receive = time.monotonic()
        self._request()

    def _on_item(self, msg: Any, peer: tuple[int, int], mtype: int) -> None:
        try:
            received = _item_int(msg)
        except aps.StorageError as exc:   # GCS_MAVLINK::handle_mission_item: a legacy item that cannot convert
            self._ack(peer, exc.result, mtype)
            return
        if not self.receiving or mtype != self.rx_type:
            # GCS_MAVLINK::handle_mission_item (GCS_Common.cpp): no transfer open for this mission type
            self.errors_outside_transfer += 1
            self._ack(peer, ERROR, mtype)
            return
        if int(msg.seq) != self.request_i:
            self._ack(peer, INVALID_SEQUENCE, mtype)
            return
        if peer != self.rx_peer:
            self._ack(peer, DENIED, mtype)
            return
        seq = self.request_i
        if (self.cfg.nack_result is not None and self.cfg.nack_at_seq == seq
                and mtype == self.cfg.nack_mission_type):
            self.receiving = False
            self.nacks_sent += 1
            self._ack(peer, self.cfg.nack_result, mtype)
            return
        try:   # MissionItemProtocol::handle_mission_item: replace_item / append_item, else ERROR
            item = _stored(received, seq)
            if mtype == MISSION_TYPE_MISSION and seq > len(self.mission):
                raise aps.StorageError(ERROR, "beyond the end of the list")
            if item.command == 177 and ((item.param1 >= len(self.mission) and item.param1 > self.rx_count - 1)
                                        or item.param1 == 0):
                raise aps.StorageError(ERROR, "DO_JUMP to a missing item")   # the DO_JUMP sanity check
        except aps.StorageError as exc:
            self.receiving = False
            self.nacks_sent += 1
            self._ack(peer, exc.result, mtype)
            return
        if mtype == MISSION_TYPE_MISSION:
            if seq == 0:
                pass  # seq 0 is home: ArduPilot reads back its own (AP_Mission::read_cmd_from_storage)
            elif seq < len(self.mission):
                self.mission[seq] = item
            else:
                self.mission.append(item)
        else:
            self.rx_buffer.append(item)
        self.items_received += 1
        self.last_receive = time.monotonic()
        self.request_i += 1
        if self.cfg.reboot_at_seq is not None and seq == self.cfg.reboot_at_seq and self.reboots == 0:
            self.reboots += 1
            self.receiving = False
            self.down_until = time.monotonic() + self.cfg.reboot_downtime_s
            return
        if self.cfg.silent_after_items is not None and self.items_received >= self.cfg.silent_after_items:
            self.silent = True
            return
        if self.request_i >= self.rx_count:
            self.receiving = False
            if mtype == MISSION_TYPE_FENCE:
                self.fence = list(self.rx_buffer)
            self.uploads_completed += 1
            if self.final_acks_lost < self.cfg.lose_final_acks:
                self.final_acks_lost += 1
                return
            self._ack(peer, ACCEPTED, mtype)
            return
        self._request()

    def _on_request(self, msg: Any, peer: tuple[int, int], mtype: int, legacy: bool) -> None:
        if self.receiving:
            self._ack(peer, DENIED, mtype)
            return
        items = self.mission if mtype == MISSION_TYPE_MISSION else self.fence
        seq = int(msg.seq)
        if mtype == MISSION_TYPE_MISSION and seq != 0 and seq >= len(items):
            # MissionItemProtocol_Waypoints::get_item: tell the GCS the real size, then refuse
            self._send(self.mav.mission_count_encode(peer[0], peer[1], len(items), mtype))
            self._ack(peer, ERROR, mtype)
            return
        if not 0 <= seq < len(items):
            self._ack(peer, INVALID_SEQUENCE, mtype)   # MissionItemProtocol_Fence::get_item
            return
        it = items[seq]
        if legacy:   # AP_Mission::convert_MISSION_ITEM_INT_to_MISSION_ITEM: degE7 × 1e-7f in float32
            lat = float(np.float32(it.x_lat_e7) * np.float32(1e-7))
            lon = float(np.float32(it.y_lon_e7) * np.float32(1e-7))
            self._send(self.mav.mission_item_encode(peer[0], peer[1], seq, it.frame, it.command, it.current,
                                                    it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                                    lat, lon, it.z_alt_m, mtype))
        else:
            self._send(self.mav.mission_item_int_encode(peer[0], peer[1], seq, it.frame, it.command, it.current,
                                                        it.autocontinue, it.param1, it.param2, it.param3,
                                                        it.param4, it.x_lat_e7, it.y_lon_e7, it.z_alt_m, mtype))

    def _on_param_set(self, msg: Any) -> None:
        name = _pname(msg.param_id)
        spec = self.cfg.params.get(name)
        if spec is None:
            return  # ArduPilot ignores unknown names: no PARAM_VALUE
        kind = spec[1]
        value = float(msg.param_value)
        if not math.isfinite(value):
            value = self.params[name]   # AP_Param::set_float ignores NaN and inf
        elif kind != "float":
            # AP_Param::set_float: add 0.01 away from zero, saturate, then the C cast truncates toward zero,
            # so 11.5 is stored as 11 in an AP_Int16 (observed in ArduPlane 4.6.2 SITL: AIRSPEED_MIN 11.5 -> 11)
            bits = {"int8": 8, "int16": 16, "int32": 32}[kind]
            v = float(np.float32(value) + np.float32(math.copysign(0.01, value)))
            value = float(math.trunc(min(max(v, -(1 << (bits - 1))), (1 << (bits - 1)) - 1)))
        self.params[name] = value
        self._param_value(name)

    def _param_value(self, name: str) -> None:
        names = sorted(self.params)
        kind = self.cfg.params[name][1]
        ptype = {"int8": 2, "int16": 4, "int32": 6, "float": 9}[kind]   # MAV_PARAM_TYPE
        self._send(self.mav.param_value_encode(name.encode("ascii"), self.params[name], ptype,
                                               len(names), names.index(name)))


def _pname(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).rstrip("\x00")

