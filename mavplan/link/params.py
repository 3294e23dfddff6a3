"""Set autopilot parameters with PARAM_SET and read each one back from the PARAM_VALUE the vehicle sends.

Every parameter ends as exactly one ``ParamOutcome``: ``ok`` (the vehicle holds the value, compared as the
float32 the wire carries), ``changed`` (it holds another value: rounded to an integer type, clamped to its
range), or ``refused`` (no PARAM_VALUE for it after the retries: ArduPilot ignores unknown names).
Nothing is skipped silently.
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass

from mavplan.errors import InputError
from mavplan.link.connection import VehicleLink
from mavplan.link.mission_protocol import Timeouts

MAV_PARAM_TYPE_REAL32 = 9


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


def _f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _name(msg_id: object) -> str:
    if isinstance(msg_id, bytes):
        msg_id = msg_id.decode("ascii", "replace")
    return str(msg_id).rstrip("\x00")


def set_params(link: VehicleLink, params: tuple[tuple[str, float], ...], timeouts: Timeouts = Timeouts(),
               ) -> tuple[ParamOutcome, ...]:
    """PARAM_SET each (name, value) in order and read it back; see the module docstring."""
    out: list[ParamOutcome] = []
    for name, value in params:
        if not name or len(name) > 16 or not name.isascii():
            raise InputError(f"parameter {name!r}: MAVLink parameter names are 1..16 ASCII characters")
        want = _f32(float(value))
        msg = link.mav.param_set_encode(link.target_system, link.target_component, name.encode("ascii"),
                                        float(value), MAV_PARAM_TYPE_REAL32)
        got: float | None = None
        for _ in range(timeouts.retries + 1):
            link.send(msg)
            deadline = time.monotonic() + timeouts.default_s
            while got is None and (left := deadline - time.monotonic()) > 0:
                reply = link.recv(left)
                if reply is not None and reply.get_type() == "PARAM_VALUE" and _name(reply.param_id) == name:
                    got = float(reply.param_value)
            if got is not None:
                break
        if got is None:
            out.append(ParamOutcome(name, float(value), None, "refused"))
        else:
            out.append(ParamOutcome(name, float(value), got, "ok" if _f32(got) == want else "changed"))
    return tuple(out)
