"""Talking to a vehicle: the only part of mavplan that imports pymavlink.

Public API::

    connect(url, target_system=, target_component=, signing_key=, heartbeat_timeout_s=) -> VehicleLink
        (with a signing key: after a signed TIMESYNC challenge, bound to the stream that answered it)
    upload_mission(link, mission, Timeouts(), send_params=, progress=, log=) -> UploadReport
    download_mission(link, Timeouts(), fence=) -> Mission
    clear_mission(link, Timeouts(), fence=)
    load_signing_key(value) -> bytes

Layers, bottom up: ``transport`` (bytes: pymavlink's ``mavutil`` connections for UDP, TCP and serial,
and an in-memory pair for tests), ``connection`` (MAVLink 2 packing,
signing, heartbeat and target selection), ``mission_protocol`` (one mission type up/down/clear),
``verify`` (item-by-item comparison), ``params`` (checks, PARAM_REQUEST_READ, PARAM_SET + read-back),
``upload`` (a whole Mission, verified).  ``testing/`` holds the test bench: ``fake_vehicle`` (with
``fake_params``: TIMESYNC and the parameter list) and ``fault_proxy``.
"""

from __future__ import annotations

from mavplan.link.connection import VehicleLink, connect, load_signing_key
from mavplan.link.mission_protocol import MISSION_RESULTS, Timeouts
from mavplan.link.upload import UploadReport, clear_mission, download_mission, upload_mission

__all__ = ["VehicleLink", "connect", "load_signing_key", "MISSION_RESULTS", "Timeouts", "UploadReport",
           "upload_mission", "download_mission", "clear_mission"]
