"""The fake vehicle's TIMESYNC answer and parameter list, each written from ArduPilot's code.

``TimesyncAndParamList`` is mixed into ``FakeVehicle``: it answers TIMESYNC requests (the signed-session
challenge of ``mavplan.link.connection``), PARAM_REQUEST_READ by name or by index, and PARAM_REQUEST_LIST by
streaming every parameter.  ``ARDUPLANE_PARAMS`` is a realistic ArduPlane 4.6 parameter set (see
``mavplan.link.testing.arduplane_params``) for ``mavplan fake-vehicle``, big enough that MAVProxy's parameter
download and ``param set`` work against it.
"""

from __future__ import annotations

import time
from typing import Any

from mavplan.link.testing.arduplane_params import arduplane_params

ARDUPLANE_PARAMS: dict[str, tuple[float, str]] = arduplane_params()
"""name -> (default, storage type), for ``FakeVehicleConfig(params=ARDUPLANE_PARAMS)``."""


def _pname(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).rstrip("\x00")


class TimesyncAndParamList:
    """Methods of ``FakeVehicle`` (which provides ``params``, ``mav``, ``_send`` and ``_param_value``)."""

    params: dict[str, float]
    mav: Any
    param_queue: list[str]
    _boot: float

    def _send(self, msg: Any) -> None:  # provided by FakeVehicle
        raise NotImplementedError

    def _param_value(self, name: str) -> None:  # provided by FakeVehicle
        raise NotImplementedError

    def _on_timesync(self, msg: Any) -> None:
        """ArduPilot's ``GCS_MAVLINK::handle_timesync`` (libraries/GCS_MAVLink/GCS_Common.cpp): a request
        (tc1 == 0) is answered on the same channel with tc1 = the time it arrived, in ns since boot, and ts1
        echoed unchanged; a message with tc1 != 0 is a response to a request of ours and gets no answer."""
        if int(msg.tc1) != 0:
            return
        self._send(self.mav.timesync_encode(int((time.monotonic() - self._boot) * 1e9) + 1, int(msg.ts1)))

    def _on_param_request_read(self, msg: Any) -> None:
        """``GCS_MAVLINK::param_io_timer`` (GCS_Param.cpp): param_index != -1 reads by index
        (``AP_Param::find_by_index``), else by name; an unknown name or index gets no answer (ArduPlane 4.6)."""
        index = int(msg.param_index)
        if index != -1:
            names = sorted(self.params)
            if 0 <= index < len(names):
                self._param_value(names[index])
            return
        name = _pname(msg.param_id)
        if name in self.params:
            self._param_value(name)

    def _on_param_request_list(self) -> None:
        """``GCS_MAVLINK::handle_param_request_list`` (GCS_Param.cpp) starts the queue at the first
        parameter; ``queued_param_send`` then sends it out over the following updates."""
        self.param_queue = sorted(self.params)

    def _stream_params(self, per_tick: int = 40) -> None:
        """``GCS_MAVLINK::queued_param_send`` (GCS_Param.cpp): every parameter goes out as PARAM_VALUE with
        its index and the total count, a bounded batch per update rather than all at once."""
        if not self.param_queue:
            return
        batch, self.param_queue = self.param_queue[:per_tick], self.param_queue[per_tick:]
        for name in batch:
            self._param_value(name)
