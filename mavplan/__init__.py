"""mavplan: MILP trajectories for fixed-wing UAVs, as MAVLink missions, validated in JSBSim.

Flow: ``Scenario → plan → Trajectory → mission → io | link → flight → validate → ValidationReport``, one
subpackage per stage.  The public API is below (``__all__``); a script needs only ``import mavplan``::

    import mavplan
    scenario = mavplan.load_scenario("missions/paper-1.toml")
    trajectory = mavplan.plan_trajectory(scenario)
    mission = mavplan.build_mission(scenario, trajectory, end="loiter")
    mavplan.write_mission(mission, "out/paper-1.waypoints", force=True)
    report = mavplan.fly_and_validate(scenario, mission)
    with mavplan.connect("udp:127.0.0.1:14550") as link:
        mavplan.upload(link, mission)

Names are resolved on first use (PEP 562), so importing the package imports nothing heavy: pymavlink (which
changes the environment on import), JSBSim and HiGHS load only when a function that needs them is called.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: public name -> the module that defines it
_WHERE = {
    # scenario and plan
    "load_scenario": "mavplan.core.scenario", "Scenario": "mavplan.core.scenario", "Box": "mavplan.core.scenario",
    "Trajectory": "mavplan.core.trajectory", "plan_trajectory": "mavplan.api",
    # mission and files
    "Mission": "mavplan.mission.items", "MissionItem": "mavplan.mission.items",
    "MissionOptions": "mavplan.mission.options", "build_mission": "mavplan.api",
    "write_mission": "mavplan.api", "read_mission": "mavplan.api",
    # vehicle
    "connect": "mavplan.link.connection", "VehicleLink": "mavplan.link.connection",
    "upload": "mavplan.api", "download": "mavplan.api", "UploadReport": "mavplan.link.upload",
    # flight and verdict
    "fly": "mavplan.api", "FlightLog": "mavplan.flight.fly", "validate_flight": "mavplan.api",
    "fly_and_validate": "mavplan.api", "ValidationReport": "mavplan.validate",
    # errors
    "MavplanError": "mavplan.errors", "InputError": "mavplan.errors", "InfeasibleError": "mavplan.errors",
    "NoSolutionError": "mavplan.errors", "UnsafePlanError": "mavplan.errors", "LinkError": "mavplan.errors",
    "MissionMismatchError": "mavplan.errors", "ValidationFailed": "mavplan.errors",
    "EnvelopeError": "mavplan.errors",
}

__all__ = ["__version__", *_WHERE]


def __getattr__(name: str) -> Any:
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'mavplan' has no attribute {name!r}")
    value = getattr(importlib.import_module(where), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names load on first use
    from mavplan.api import (build_mission, download, fly, fly_and_validate, plan_trajectory, read_mission,
                             upload, validate_flight, write_mission)
    from mavplan.core.scenario import Box, Scenario, load_scenario
    from mavplan.core.trajectory import Trajectory
    from mavplan.errors import (EnvelopeError, InfeasibleError, InputError, LinkError, MavplanError,
                                MissionMismatchError, NoSolutionError, UnsafePlanError, ValidationFailed)
    from mavplan.flight.fly import FlightLog
    from mavplan.link.connection import VehicleLink, connect
    from mavplan.link.upload import UploadReport
    from mavplan.mission.items import Mission, MissionItem
    from mavplan.mission.options import MissionOptions
    from mavplan.validate import ValidationReport
