"""Autopilot parameters: check them, read the vehicle's values, set them with PARAM_SET and read each back.

``check_params`` runs before anything is sent: every name must be an ArduPilot name and every value a
finite number that fits the float32 PARAM_SET carries, so a bad ``.parm`` changes nothing on the vehicle.
``read_onboard`` asks for each name with PARAM_REQUEST_READ (by name, param_index -1, as ArduPilot's
``GCS_MAVLINK::param_io_timer`` in GCS_Param.cpp answers it) and ``differences`` compares them with the
mission's values as float32.

``set_params``: every parameter ends as exactly one ``ParamOutcome``: ``ok`` (the vehicle holds the value,
compared as the float32 the wire carries), ``changed`` (it holds another value: rounded to an integer type,
clamped to its range), or ``refused`` (no PARAM_VALUE for it after the retries: ArduPilot ignores unknown
names).  Nothing is skipped silently.  If the link fails midway, the error names the parameters the vehicle
had already taken.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

from mavplan.errors import InputError, LinkError
from mavplan.io.parm import _PARAM_NAME
from mavplan.link.connection import VehicleLink
from mavplan.link.mission_protocol import Timeouts
from mavplan.mission.items import FLOAT32_MAX, f32

MAV_PARAM_TYPE_REAL32 = 9
Params = tuple[tuple[str, float], ...]


@dataclass(frozen=True)
class ParamOutcome:
    """One parameter: ``requested`` sent, ``onboard`` read back (None if never answered)."""

    name: str
    requested: float
    onboard: float | None
    status: str  # "ok" | "changed" | "refused"

    def describe(self) -> str:
        if self.status == "ok":
            return f"{self.name} = {self.onboard:g}"
        if self.status == "changed":
            return f"{self.name}: {self.requested:g} sent, the vehicle holds {self.onboard:g}"
        return f"{self.name}: no PARAM_VALUE answer (unknown to this vehicle, or refused)"


def _name(msg_id: object) -> str:
    if isinstance(msg_id, bytes):
        msg_id = msg_id.decode("ascii", "replace")
    return str(msg_id).rstrip("\x00")


def check_params(params: Params, source: str = "parameters") -> None:
    """InputError naming ``source`` and every bad entry, before any PARAM_SET goes out."""
    bad: list[str] = []
    seen: set[str] = set()
    for name, value in params:
        if not isinstance(name, str) or not _PARAM_NAME.match(name):
            bad.append(f"{name!r} is not an ArduPilot parameter name (A-Z, 0-9, _, at most 16)")
        elif name in seen:
            bad.append(f"{name} is given twice")
        seen.add(str(name))
        try:
            v = float(value)
        except (TypeError, ValueError, OverflowError):
            bad.append(f"{name} = {value!r} is not a number")
            continue
        if not math.isfinite(v):
            bad.append(f"{name} = {v} is not finite")
        elif abs(v) > FLOAT32_MAX:
            bad.append(f"{name} = {v:g} does not fit the float32 PARAM_SET carries (|x| <= 3.4e38)")
    if bad:
        raise InputError(f"{source}: {'; '.join(bad)}; no parameter was sent")


def _collect(link: VehicleLink, wanted: set[str], got: dict[str, float], wait_s: float) -> None:
    """Read PARAM_VALUEs for ``wanted`` names into ``got`` until all arrived or ``wait_s`` of silence."""
    deadline = time.monotonic() + wait_s
    while wanted - got.keys() and (left := deadline - time.monotonic()) > 0:
        reply = link.recv(left)
        if reply is not None and reply.get_type() == "PARAM_VALUE":
            name = _name(reply.param_id)
            if name in wanted and name not in got:
                got[name] = float(reply.param_value)
                deadline = time.monotonic() + wait_s


READ_BATCH = 8
"""PARAM_REQUEST_READs in flight at once: ArduPilot queues at most 20 (``param_requests(20)``, GCS_Param.cpp)."""


def read_onboard(link: VehicleLink, names: tuple[str, ...], timeouts: Timeouts = Timeouts(),
                 rounds: int = 2) -> dict[str, float | None]:
    """The vehicle's value of each name (None: no answer in ``rounds`` rounds of PARAM_REQUEST_READ)."""
    got: dict[str, float] = {}
    for _ in range(max(1, rounds)):
        missing = [n for n in names if n not in got]
        if not missing:
            break
        for k in range(0, len(missing), READ_BATCH):
            batch = missing[k:k + READ_BATCH]
            for name in batch:
                link.send(link.mav.param_request_read_encode(link.target_system, link.target_component,
                                                             name.encode("ascii"), -1))
            _collect(link, set(batch), got, timeouts.default_s)
    return {n: got.get(n) for n in names}


def differences(onboard: dict[str, float | None], params: Params) -> list[str]:
    """'NAME vehicle (mission)' for each parameter whose value on board is not the mission's float32."""
    out = []
    for name, value in params:
        have = onboard.get(name)
        if have is None:
            out.append(f"{name} unknown to the vehicle (mission: {value:g})")
        elif f32(have) != f32(float(value)):
            out.append(f"{name} {have:g} (mission: {value:g})")
    return out


def set_params(link: VehicleLink, params: Params, timeouts: Timeouts = Timeouts(),
               ) -> tuple[ParamOutcome, ...]:
    """PARAM_SET each (name, value) in order and read it back; see the module docstring."""
    check_params(params)
    out: list[ParamOutcome] = []
    for name, value in params:
        try:
            out.append(_set_one(link, name, float(value), timeouts))
        except LinkError as exc:
            taken = [o.name for o in out if o.status != "refused"]
            rest = [n for n, _ in params[len(out) + 1:]]
            raise type(exc)(f"{exc}; while setting {name} (whether it was taken is unknown): the vehicle had "
                            f"already taken {', '.join(taken) if taken else 'no parameter'}"
                            f"{'; not sent: ' + ', '.join(rest) if rest else ''}") from None
    return tuple(out)


def _set_one(link: VehicleLink, name: str, value: float, timeouts: Timeouts) -> ParamOutcome:
    msg: Any = link.mav.param_set_encode(link.target_system, link.target_component, name.encode("ascii"),
                                         value, MAV_PARAM_TYPE_REAL32)
    got: dict[str, float] = {}
    for _ in range(timeouts.retries + 1):
        link.send(msg)
        _collect(link, {name}, got, timeouts.default_s)
        if name in got:
            break
    if name not in got:
        return ParamOutcome(name, value, None, "refused")
    have = got[name]
    return ParamOutcome(name, value, have, "ok" if f32(have) == f32(value) else "changed")
